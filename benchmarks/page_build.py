"""Server CPU to build one dashboard page, this code beside another checkout's (same run).

    python benchmarks/page_build.py --baseline-root /work/main [--pages 7]

For each app (first the baseline's, then this checkout's) it starts ``panel serve
app`` as benchmarks/load.py does, opens two pages to warm it up, then, one page at a
time with a pause between them:

- opens ``--pages`` pages with `bokeh.client.pull_session` (the websocket a browser
  opens: the server builds the page and sends the whole document) and reads the
  server process's CPU time (user + system, /proc) just before and just after each;
  the page's first solve is not in it (it starts when the page is ready);
- sends ``--pages`` bare HTTP GETs of the page (curl, a chat's link preview: no
  websocket) and reads the same for each;
- counts the Bokeh models of one page's document.

It prints the median of each beside the baseline's and their ratio.  Target (issue
17): a page's build at most 0.3 s of server CPU.  Exit code 1 if missed.

The workers' CPU is not counted (they only warm up); the server process does
nothing else meanwhile, so on a busy machine the CPU time still measures the work
of a build (wall time would not).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import urllib.request
from pathlib import Path

from load import ROOT, Server, _import_panel_models, cpu_seconds  # benchmarks/load.py, beside this file

TARGET_S = 0.3


def measure(root, pages, pause):
    from bokeh.client import pull_session

    server = Server(root=root)
    try:
        for _ in range(2):  # warm-up: imports, the first page's caches
            with pull_session(url=server.url) as s:
                s.document  # noqa: B018
            time.sleep(pause)
        builds, gets, models = [], [], 0
        for _ in range(pages):
            t0 = cpu_seconds(server.pid)
            session = pull_session(url=server.url)
            t1 = cpu_seconds(server.pid)
            models = len(session.document.models)
            session.close()
            builds.append(t1 - t0)
            time.sleep(pause)
        for _ in range(pages):
            t0 = cpu_seconds(server.pid)
            with urllib.request.urlopen(server.url, timeout=60) as r:
                r.read()
            gets.append(cpu_seconds(server.pid) - t0)
            time.sleep(pause)
        errors = server.errors()
    finally:
        server.stop()
    return {"root": str(root), "page_cpu_s": statistics.median(builds), "page_cpu_all_s": builds,
            "bare_get_cpu_s": statistics.median(gets), "bare_get_cpu_all_s": gets,
            "models": models, "server_errors": errors[:5]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline-root", metavar="DIR",
                    help="another checkout (e.g. today's main) measured first, in the same run")
    ap.add_argument("--pages", type=int, default=7, help="pages (and bare GETs) per app (default 7)")
    ap.add_argument("--pause", type=float, default=6.0,
                    help="seconds between two pages (the server settles and hands back a closed page's memory; default 6)")
    ap.add_argument("--json", help="also write the figures to this file")
    args = ap.parse_args(argv)
    _import_panel_models()
    runs = {}
    for label, root in (("baseline", args.baseline_root), ("this", str(ROOT))):
        if root is None:
            continue
        print(f"measuring {label}: {root}", flush=True)
        runs[label] = measure(root, args.pages, args.pause)
    t = runs["this"]
    b = runs.get("baseline")
    print(f"\nserver CPU per page (median of {args.pages}; pull_session: build + sending the page)")
    for label, r in runs.items():
        print(f"  {label:8s} page {r['page_cpu_s']:.3f} s, bare GET {r['bare_get_cpu_s']:.3f} s, "
              f"{r['models']} Bokeh models  ({r['root']})")
        if r["server_errors"]:
            print("    server log errors:", *r["server_errors"], sep="\n      ")
    if b:
        print(f"  ratio this/baseline: page {t['page_cpu_s'] / b['page_cpu_s']:.2f}, bare GET "
              f"{t['bare_get_cpu_s'] / b['bare_get_cpu_s']:.2f}, models {t['models'] / b['models']:.2f}")
    ok = t["page_cpu_s"] <= TARGET_S
    print(f"  {'PASS' if ok else 'FAIL'}  page build <= {TARGET_S} s of server CPU "
          f"({t['page_cpu_s']:.3f} s)")
    if args.json:
        Path(args.json).write_text(json.dumps(runs, indent=2))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
