"""Dashboard latency as a user feels it (a benchmark, not a test).

Starts ``panel serve app`` and a bare Panel slider-to-plot page, drives both in
Debian's Chromium with Playwright, and measures in the page, from the moment a
slider's value changes (set on the slider's model, exactly what dragging the
handle does) until all five plots hold the new data (the measure the targets
are set on: the moment the plots' data source is replaced, from its change
signal), and, reported beside it, until the next frame has been painted:

- the steady view, 30 changes (the live value, as while dragging);
- the full run, 30 changes (value and release, as the full run waits for release);
- the bare baseline, 30 changes of a one-line plot of 7,680 points, a Panel page
  with Panel's defaults (and, for context, the same page without Panel's 50 ms
  server-side wait before a widget's watchers run, which the dashboard turns
  off, and the same page with five such plots);
- plot updates per second while the C_s slider is dragged continuously
  (a new value every animation frame for 5 s);
- the compare tab (steady view): until its overlay of two signals holds the new data;
- with ``--baseline-app DIR``: the steady view (and the drag) of another checkout's
  dashboard (e.g. the code before a change), served from that checkout, in the same
  run and in turns with this code's (``--rounds``), with the ratio of the painted p50s;
- where a change's time goes, for the steady and compare views (`breakdown`): until the
  patch with the data has arrived (the server: request, solve, frame, patch), from there
  to the data held and to the next frame painted (the page), the bytes and messages
  received, the model changes the patches make ("Type:name.attribute" per change), and
  Chrome's counters of the page's main thread per change (script, style recalculation,
  layout: DevTools Performance.getMetrics);
- the solver alone: `gearcore.simulate` of the same C_s values in each checkout (its own
  code, a process of its own), so that the solver's share is told apart from the page's:
  the painted p50 minus the solver's median is printed for both.

Every dashboard is given the same C_s values (LOG_VALUES back and forth): positions
log10(1 + C_s) on today's log-like slider (app.views.LogSlider), the values themselves on
an earlier checkout's linear one, so that each solves the same runs.  The servers run with
the result cache off (GEARCORE_CACHE_MB=0), so a value met again is solved again and
every change, on every server, is timed with its solve.

Usage: ``python benchmarks/ui_latency.py [--changes 30] [--json out.json]
[--baseline-app /path/to/other/checkout/app] [--rounds 3] [--solves 30]``.
Prints medians and 95th percentiles and the machine's load average before and after;
targets: steady p50 <= 100 ms and p95 <= 250 ms, full p50 <= 400 ms, steady p50 at most
40 ms above the bare baseline, >= 10 plot updates per second while dragging; and those
of issue 18 (a drag as an animation): steady painted p50 <= 40 ms and p95 <= 60 ms, full
run painted p50 <= 150 ms, >= 30 plot updates per second while dragging.
"""

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import textwrap
import time
import urllib.request
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = os.environ.get("GEARCORE_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--no-first-run"]

BARE_APP = textwrap.dedent('''
    import numpy as np
    import panel as pn
    from bokeh.models import ColumnDataSource, Range1d
    from bokeh.plotting import figure

    pn.extension()
    n = int(pn.state.session_args.get("n", [b"1"])[0])  # 1: the baseline; 5: five bare plots
    names = ["bare-line"] if n == 1 else ["Kd-line", "Da-line", "Dv-line", "Kd1-line", "Ad-line"]
    t = np.linspace(0.0, 0.18, 7680)
    xr = Range1d(0, 180)
    sources, figs = [], []
    for name in names:
        src = ColumnDataSource({"x": t * 1e3, "y": np.sin(2 * np.pi * 326.7 * t)}, name=name)
        fig = figure(height=300 if n == 1 else 150, sizing_mode="stretch_width", x_range=xr)
        fig.line("x", "y", source=src)
        sources.append(src)
        figs.append(fig)
    slider = pn.widgets.FloatSlider(name="C_s", start=0, end=2000, value=50, step=1,
                                    css_classes=["gc-w-C_s"])
    if pn.state.session_args.get("debounce", [b""])[0] == b"0":
        slider._debounce = 0  # as the dashboard's widgets (context, not the baseline)

    def update(event):
        y = np.sin(2 * np.pi * 326.7 * t) * (1 + event.new / 2000)
        with pn.io.hold():
            for src in sources:
                src.data = {"x": t * 1e3, "y": y}

    slider.param.watch(update, "value")
    pn.Column(slider, *figs, sizing_mode="stretch_width").servable()
''')

JS = """
// every websocket message: its arrival (when the page's thread takes it), its size, and for
// a patch's content the models and attributes it changes; every message sent, its time
window.bm_ws = {recv: [], sent: []}
;(() => {
  const WS = window.WebSocket
  const Wrapped = function (...args) {
    const ws = new WS(...args)
    ws.addEventListener('message', (e) => {
      const text = typeof e.data === 'string' ? e.data : null
      bm_ws.recv.push({t: performance.now(), bytes: text !== null ? text.length : (e.data.byteLength || e.data.size || 0),
                       text: text !== null && text.includes('"events"') ? text : null})
    })
    const send = ws.send.bind(ws)
    ws.send = (data) => { bm_ws.sent.push({t: performance.now(), bytes: data.length || data.byteLength || 0}); send(data) }
    return ws
  }
  Wrapped.prototype = WS.prototype
  Object.assign(Wrapped, {CONNECTING: 0, OPEN: 1, CLOSING: 2, CLOSED: 3})
  window.WebSocket = Wrapped
})()
window.bm = {
  doc() { return Bokeh.documents[0] },
  slider() {
    for (const m of bm.doc()._all_models.values())
      if (m.css_classes && m.css_classes.includes('gc-w-C_s') && 'value' in m) return m
  },
  sources(names) { return names.map(n => bm.doc().get_model_by_name(n)) },
  // change the slider; resolve with [ms until every source holds the new data, ms until the
  // next frame has been painted].  "Holds" is the moment the source's data is replaced
  // (its change signal, after the glyphs listening to it): a poll would only see it once
  // the browser is free again, after a paint of the plots that may have started meanwhile.
  change(names, value, release) {
    const srcs = bm.sources(names)
    const before = srcs.map(s => s.data)
    const m = bm.slider()
    return new Promise(resolve => {
      let t0 = 0, done = false
      const slots = srcs.map(s => s.properties.data.change)
      let r0 = 0, s0 = 0
      const check = () => {
        if (done || !srcs.every((s, i) => s.data !== before[i])) return
        done = true
        const held = performance.now() - t0
        slots.forEach(sig => sig.disconnect(check))
        const recv = bm_ws.recv.slice(r0), sent = bm_ws.sent.slice(s0)
        requestAnimationFrame(() => resolve([held, performance.now() - t0,
          recv.length ? recv[0].t - t0 : NaN, recv.length ? recv[recv.length - 1].t - t0 : NaN,
          recv.reduce((a, m) => a + m.bytes, 0), recv.length, sent.length,
          sent.length ? sent[sent.length - 1].t - t0 : NaN, bm.events(recv)]))
      }
      slots.forEach(sig => sig.connect(check))
      r0 = bm_ws.recv.length, s0 = bm_ws.sent.length
      t0 = performance.now()
      m.value = value
      if (release) m.value_throttled = value
    })
  },
  // "Type.attribute" of each model change in the patches received
  events(recv) {
    const out = []
    for (const m of recv) {
      if (!m.text) continue
      let c
      try { c = JSON.parse(m.text) } catch (err) { continue }
      for (const e of c.events || []) {
        const model = e.model && bm.doc()._all_models.get(e.model.id)
        const type = model ? model.type.replace(/^panel\.models\.[a-z_]+\./, '') : '?'
        const css = model && model.css_classes && model.css_classes.find(c => c.startsWith('gc-'))
        const who = model && model.name ? `:${model.name}` : css ? `:${css}` : ''
        out.push(`${type}${who}.${e.attr || e.kind}`)
      }
    }
    return out
  },
  // a new value every animation frame for `ms`; count data replacements of the first source
  drag(names, ms, start, step) {
    const src = bm.sources(names)[0]
    const m = bm.slider()
    let count = 0, v = start
    const lo = m.start, hi = m.end
    const cb = () => { count += 1 }
    src.properties.data.change.connect(cb)
    return new Promise(resolve => {
      const t0 = performance.now()
      const frame = () => {
        const t = performance.now() - t0
        if (t >= ms) {
          src.properties.data.change.disconnect(cb)
          m.value_throttled = v
          resolve({count, seconds: t / 1000})
          return
        }
        v += step
        if (v > hi || v < lo) { step = -step; v += 2 * step }  // back and forth on the track
        m.value = v
        requestAnimationFrame(frame)
      }
      requestAnimationFrame(frame)
    })
  },
}
"""

FIVE = ["Kd-line", "Da-line", "Dv-line", "Kd1-line", "Ad-line"]  # the bare page's five plots
LINES = ["lines"]  # the dashboard: one table holds the five lines


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve(target, port, log):
    proc = subprocess.Popen([sys.executable, "-m", "panel", "serve", str(target), "--port", str(port),
                             "--address", "127.0.0.1", "--allow-websocket-origin",
                             f"127.0.0.1:{port}"], cwd=ROOT, stdout=log, stderr=subprocess.STDOUT,
                            # as scripts/serve and the Docker image run the dashboard
                            env=dict(os.environ, GEARCORE_CACHE_MB="0", PYTHONMALLOC=os.environ.get("PYTHONMALLOC", "malloc")))
    name = Path(target).stem if Path(target).suffix else Path(target).name
    url = f"http://127.0.0.1:{port}/{name}"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(url, timeout=10) as r:
                if r.status == 200:
                    return proc, url
        except OSError:
            time.sleep(0.3)
    proc.kill()
    raise RuntimeError(f"{target} did not start")


def serve_baseline(app_dir, port, log):
    """`panel serve` of another checkout's app, run from that checkout (its own gearcore)."""
    root = app_dir.resolve().parent
    proc = subprocess.Popen([sys.executable, "-m", "panel", "serve", "app", "--port", str(port),
                             "--address", "127.0.0.1", "--allow-websocket-origin",
                             f"127.0.0.1:{port}"], cwd=root, stdout=log, stderr=subprocess.STDOUT,
                            env=dict(os.environ, GEARCORE_CACHE_MB="0", PYTHONMALLOC=os.environ.get("PYTHONMALLOC", "malloc"),
                                     PYTHONPATH=str(root)))
    url = f"http://127.0.0.1:{port}/app"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(url, timeout=10) as r:
                if r.status == 200:
                    return proc, url
        except OSError:
            time.sleep(0.3)
    proc.kill()
    raise RuntimeError(f"{app_dir} did not start")


def open_page(browser, url, names):
    page = browser.new_page(viewport={"width": 1500, "height": 1000})
    page.add_init_script(JS)
    page.goto(url)
    page.wait_for_function(
        "(names) => window.Bokeh && Bokeh.documents.length && names.every(n => { const s = "
        "Bokeh.documents[0].get_model_by_name(n); const y = s && (s.data.y || s.data.Kd); "
        "return y && y.length > 0 })",
        arg=names, timeout=120_000, polling=100)
    return page


#: C_s values [N m s/rad] for a slider on a log-like scale (app.views.LogSlider: its
#: positions snap to such values, so each change is a new value)
LOG_VALUES = (60.0, 80.0, 100.0, 120.0, 150.0, 200.0, 250.0, 300.0, 400.0, 500.0, 600.0, 800.0)


def slider_values(n, start=None):
    """n successive C_s values [N m s/rad]: the LOG_VALUES back and forth (from `start` up
    by 13 N m s/rad per change if given: the full run's series)."""
    if start is not None:
        return [start + 13.0 * (k + 1) for k in range(n)]
    cycle = list(LOG_VALUES) + list(LOG_VALUES[-2:0:-1])
    return [cycle[k % len(cycle)] for k in range(n)]


def slider_positions(page, n, start=None):
    """n successive slider positions of `slider_values`: the value itself on a linear
    slider (an earlier checkout's), log10(1 + C_s) on the log-like one.  Every dashboard is
    given the same values, so that each solves the same runs."""
    values = slider_values(n, start)
    if page.evaluate("() => bm.slider().end") >= 50:  # a linear slider in N m s/rad
        return values
    return [float(np.log10(1.0 + v)) for v in values]


#: Chrome's counters of the page's main thread (DevTools Performance.getMetrics), per change
METRICS = ("TaskDuration", "ScriptDuration", "RecalcStyleDuration", "LayoutDuration",
           "RecalcStyleCount", "LayoutCount")


def _metrics(cdp):
    got = {m["name"]: m["value"] for m in cdp.send("Performance.getMetrics")["metrics"]}
    return np.array([got.get(k, np.nan) for k in METRICS])


def series(page, names, n, release, start=None, settle_ms=60, counters=None):
    """n slider changes; rows of (ms to the data held by every plot, ms to the next frame,
    and the details `breakdown` reads).  `counters`: a dict that gets Chrome's main-thread
    counters per change (METRICS; durations in ms), settle time included."""
    cdp = None
    if counters is not None:
        cdp = page.context.new_cdp_session(page)
        cdp.send("Performance.enable")
        m0 = _metrics(cdp)
    out = []
    for value in slider_positions(page, n, start):
        out.append(page.evaluate("([names, v, rel]) => bm.change(names, v, rel)",
                                 [names, value, release]))
        page.wait_for_timeout(settle_ms)
    if cdp is not None:
        d = (_metrics(cdp) - m0) / n
        counters.update({k: float(v * (1e3 if k.endswith("Duration") else 1.0))
                         for k, v in zip(METRICS, d)})
        cdp.detach()
    return out


SOLVER_TIMING = textwrap.dedent('''
    import json, sys, time
    import numpy as np
    import gearcore
    own, shared, n = json.loads(sys.argv[1]), json.loads(sys.argv[2]), int(sys.argv[3])
    gearcore.simulate({"C_s": own[0]}, "steady", max_seconds=None)  # compiled and warm
    def timed(values):
        ts = []
        for k in range(n):
            t0 = time.perf_counter()
            gearcore.simulate({"C_s": values[k % len(values)]}, "steady")
            ts.append(time.perf_counter() - t0)
        return float(np.median(ts)) * 1e3
    print(json.dumps({"own_values": timed(own), "shared_values": timed(shared)}))
''')
#: C_s values both checkouts' solvers are timed on [N m s/rad]
SHARED_VALUES = (113.0, 200.0, 300.0, 400.0, 490.0)


def solver_ms(root, own_values, n):
    """Median wall time [ms] of gearcore.simulate in the checkout at `root` (its own code, a
    process of its own, after a warm-up), on the C_s values its slider changes send and on
    SHARED_VALUES: the solver's share of a change, apart from the page's."""
    out = subprocess.run([sys.executable, "-c", SOLVER_TIMING, json.dumps(list(own_values)),
                          json.dumps(list(SHARED_VALUES)), str(n)], cwd=root, capture_output=True,
                         text=True, timeout=600, env=dict(os.environ, PYTHONPATH=str(root)))
    if out.returncode:
        raise RuntimeError(f"solver timing in {root} failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def drag_args(page):
    """(start, step) of the continuous drag: from C_s = 300 by 2 on a linear slider, a new
    snapped value every frame on a log-like one."""
    if page.evaluate("() => bm.slider().end") >= 50:
        return 300.0, 2.0
    return float(np.log10(301.0)), 0.1


def stats(rows):
    """Medians and 95th percentiles of the data-held times (and of the painted times), and
    where the time goes (`breakdown`)."""
    a = np.array([r[:2] for r in rows], dtype=float)
    held, painted = a[:, 0], a[:, 1]
    return {"p50_ms": float(np.median(held)), "p95_ms": float(np.percentile(held, 95)),
            "min_ms": float(held.min()), "max_ms": float(held.max()), "n": int(held.size),
            "painted_p50_ms": float(np.median(painted)),
            "painted_p95_ms": float(np.percentile(painted, 95)),
            "breakdown": breakdown(rows)}


def breakdown(rows):
    """Medians per change: until the last message before the data are held arrives (the
    patch with the data: the request, the solve, the frame and the patch, and the network),
    from it to the data held (the page takes in the patch), from there to the next frame
    painted; bytes and messages received; the
    model changes of the patches ("Type.attribute": count per change)."""
    a = np.array([r[:8] for r in rows], dtype=float)
    held, painted, first, last, nbytes, nmsg = (a[:, i] for i in range(6))
    counts = {}
    for r in rows:
        for e in r[8]:
            counts[e] = counts.get(e, 0) + 1
    # the data arrive with the last message before they are held (its buffers come last)
    return {"server_ms": float(np.nanmedian(last)), "first_ms": float(np.nanmedian(first)),
            "last_to_held_ms": float(np.nanmedian(held - last)),
            "held_to_painted_ms": float(np.median(painted - held)),
            "kB": float(np.median(nbytes)) / 1e3, "messages": float(np.median(nmsg)),
            "changes": {k: v / len(rows) for k, v in sorted(counts.items(), key=lambda kv: -kv[1])}}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--changes", type=int, default=30)
    ap.add_argument("--drag-seconds", type=float, default=5.0)
    ap.add_argument("--json", help="write the figures to this file too")
    ap.add_argument("--rounds", type=int, default=3, help="turns of the steady view's changes, "
                    "baseline then this code (with --baseline-app)")
    ap.add_argument("--solves", type=int, default=30, help="solves timed per set for the solver's share")
    ap.add_argument("--baseline-app", help="another checkout's app folder (e.g. /work/main/app): "
                    "its steady view is timed in the same run, as the baseline of today's code")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    load_before = os.getloadavg()
    tmp = Path(tempfile.mkdtemp(prefix="gearcore_bench_"))
    bare = tmp / "bare.py"
    bare.write_text(BARE_APP)
    log = open(tmp / "servers.log", "w")
    app_proc, app_url = serve("app", free_port(), log)
    bare_proc, bare_url = serve(bare, free_port(), log)
    base_proc = base_url = None
    if args.baseline_app:
        base_proc, base_url = serve_baseline(Path(args.baseline_app), free_port(), log)
    results = {}
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            page = open_page(browser, bare_url, ["bare-line"])
            series(page, ["bare-line"], 3, False)  # warm
            results["bare"] = stats(series(page, ["bare-line"], args.changes, False))
            page.close()
            # context, not a target: the same page without Panel's 50 ms server-side wait
            # between a widget value arriving and its watchers (the dashboard sets it to 0)
            page = open_page(browser, bare_url + "?debounce=0", ["bare-line"])
            series(page, ["bare-line"], 3, False)
            results["bare0"] = stats(series(page, ["bare-line"], args.changes, False))
            page.close()
            # context, not a target: five bare plots with nothing else
            page = open_page(browser, bare_url + "?n=5", FIVE)
            series(page, FIVE, 3, False)
            results["bare5"] = stats(series(page, FIVE, args.changes, False))
            page.close()

            # the steady view of this code and of the baseline, in turns (`--rounds`), so
            # that a change of the machine's load meets both alike
            rounds = max(1, args.rounds) if base_url is not None else 1
            per = max(1, args.changes // rounds)
            rows = {"steady": [], "baseline_steady": []}
            cnts = {"steady": [], "baseline_steady": []}

            def timed(name, url, keep_open=False):
                pg = open_page(browser, url, LINES)
                series(pg, LINES, 3, False)
                cnt = {}
                rows[name] += series(pg, LINES, per, False, counters=cnt)
                cnts[name].append(cnt)
                if keep_open:
                    return pg
                pg.close()
                return None

            def mean_counters(cs):
                return {k: float(np.mean([c[k] for c in cs])) for k in cs[0]}

            for r in range(rounds):
                last = r == rounds - 1
                if base_url is not None:
                    page = timed("baseline_steady", base_url, keep_open=last)
                    if last:
                        d0, st0 = drag_args(page)
                        d = page.evaluate("([names, ms, a, b]) => bm.drag(names, ms, a, b)",
                                          [LINES[:1], args.drag_seconds * 1000, d0, st0])
                        results["baseline_drag"] = {"updates": d["count"], "seconds": d["seconds"],
                                                    "updates_per_s": d["count"] / d["seconds"]}
                        page.close()
                page = timed("steady", app_url, keep_open=last)
            for name in rows:
                if rows[name]:
                    results[name] = stats(rows[name])
                    results[name]["main_thread_per_change"] = mean_counters(cnts[name])
            d0, st0 = drag_args(page)
            d = page.evaluate("([names, ms, a, b]) => bm.drag(names, ms, a, b)",
                              [LINES[:1], args.drag_seconds * 1000, d0, st0])
            results["drag"] = {"updates": d["count"], "seconds": d["seconds"],
                               "updates_per_s": d["count"] / d["seconds"]}
            page.wait_for_timeout(500)
            # the compare tab (steady view): until its overlay holds the new data
            page.get_by_text("Compare (overlay)", exact=True).first.click()
            page.wait_for_function("() => { const s = Bokeh.documents[0].get_model_by_name("
                                   "'compare'); return s && s.data.a.length > 0 }", timeout=60_000)
            series(page, ["compare"], 3, False)
            cnt = {}
            results["compare"] = stats(series(page, ["compare"], args.changes, False, counters=cnt))
            results["compare"]["main_thread_per_change"] = cnt
            page.get_by_text("Force and acceleration", exact=True).first.click()
            page.wait_for_function("() => !!Bokeh.documents[0].get_model_by_name('lines')",
                                   timeout=60_000)
            page.wait_for_timeout(500)
            # the full run: choose it as a user would, then change C_s on release
            before = page.evaluate("() => Bokeh.documents[0].get_model_by_name('lines').data")
            page.locator(".gc-scenario button", has_text="full").click()
            page.wait_for_function("(b) => { const s = Bokeh.documents[0].get_model_by_name("
                                   "'lines'); return s.data !== b && Array.from(s.data.period)"
                                   ".includes(1) }", arg=before, timeout=60_000)
            series(page, LINES, 2, True, settle_ms=100)
            results["full"] = stats(series(page, LINES, args.changes, True,
                                           settle_ms=100))
            browser.close()
    finally:
        for proc in (app_proc, bare_proc, base_proc):
            if proc is None:
                continue
            proc.terminate()
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
        log.close()

    results["solver_ms"] = {"n": args.solves,
                            "this": solver_ms(ROOT, slider_values(args.changes), args.solves)}
    if args.baseline_app:
        results["solver_ms"]["baseline"] = solver_ms(Path(args.baseline_app).resolve().parent,
                                                     slider_values(args.changes), args.solves)
    s, f, b, d = results["steady"], results["full"], results["bare"], results["drag"]
    over = s["p50_ms"] - b["p50_ms"]
    checks = {
        "steady p50 <= 100 ms": s["p50_ms"] <= 100,
        "steady p95 <= 250 ms": s["p95_ms"] <= 250,
        "full p50 <= 400 ms": f["p50_ms"] <= 400,
        "steady p50 - bare p50 <= 40 ms": over <= 40,
        ">= 10 updates/s while dragging": d["updates_per_s"] >= 10,
        "steady painted p50 <= 40 ms": s["painted_p50_ms"] <= 40,
        "steady painted p95 <= 60 ms": s["painted_p95_ms"] <= 60,
        "full painted p50 <= 150 ms": f["painted_p50_ms"] <= 150,
        ">= 30 updates/s while dragging": d["updates_per_s"] >= 30,
    }
    results["load_average"] = {"before": list(load_before), "after": list(os.getloadavg())}
    results["steady_minus_bare_p50_ms"] = over
    results["checks"] = checks
    print(f"slider change -> all five plots hold the new data (the targets), and -> the next "
          f"frame painted ({args.changes} changes each, {os.cpu_count()} cores)")
    print("             data held by all plots          next frame painted")
    for name in ("steady", "compare", "full", "bare", "bare0", "bare5", "baseline_steady"):
        if name not in results:
            continue
        r = results[name]
        print(f"  {name:7s} p50 {r['p50_ms']:7.1f} ms  p95 {r['p95_ms']:7.1f} ms   "
              f"p50 {r['painted_p50_ms']:7.1f} ms  p95 {r['painted_p95_ms']:7.1f} ms")
    print("  where a change's time goes (medians): server = until the patch with the data has "
          "arrived (request, solve, frame, patch); page = from there to the next frame painted")
    for name in ("steady", "baseline_steady", "compare", "full"):
        if name not in results:
            continue
        bd = results[name]["breakdown"]
        sv = results.get("solver_ms", {}).get("baseline" if name == "baseline_steady" else "this", {})
        solve = sv.get("own_values") if name != "full" else None
        extra = (f", of which the solve {solve:.1f} ms (timed apart)"
                 if solve is not None else "")
        print(f"  {name:15s} server {bd['server_ms']:6.1f} ms{extra}; page {bd['last_to_held_ms']:5.1f} ms "
              f"to the data held + {bd['held_to_painted_ms']:5.1f} ms to painted; {bd['kB']:.1f} kB in "
              f"{bd['messages']:.0f} messages")
        mt = results[name].get("main_thread_per_change")
        if mt:
            print(f"  {'':15s} page's main thread per change: busy {mt['TaskDuration']:.1f} ms (script "
                  f"{mt['ScriptDuration']:.1f}, styles {mt['RecalcStyleDuration']:.1f} in "
                  f"{mt['RecalcStyleCount']:.1f} recalcs, layout {mt['LayoutDuration']:.1f} in "
                  f"{mt['LayoutCount']:.1f})")
        top = ", ".join(f"{k} x{v:.1f}" for k, v in list(bd["changes"].items())[:14])
        print(f"  {'':15s} model changes per change: {top}")
    if "solver_ms" in results:
        sm = results["solver_ms"]
        print(f"  solver alone (gearcore.simulate, steady, median of {sm['n']} per set, in this process's "
              f"machine): this code {sm['this']['own_values']:.1f} ms on the slider's C_s values, "
              f"{sm['this']['shared_values']:.1f} ms on the shared ones"
              + (f"; baseline {sm['baseline']['own_values']:.1f} ms on the slider's values, "
                 f"{sm['baseline']['shared_values']:.1f} ms on the shared ones" if "baseline" in sm else ""))
    if "baseline_steady" in results and "solver_ms" in results:
        sm = results["solver_ms"]
        mine = results["steady"]["painted_p50_ms"] - sm["this"]["own_values"]
        theirs = results["baseline_steady"]["painted_p50_ms"] - sm["baseline"]["own_values"]
        results["steady_minus_solve_painted_p50_ms"] = mine
        results["baseline_minus_solve_painted_p50_ms"] = theirs
        print(f"  steady painted p50 minus the solver's median: this code {mine:.1f} ms, "
              f"baseline {theirs:.1f} ms (ratio {mine / theirs:.2f})")
    print(f"  steady p50 above the bare baseline: {over:+.1f} ms "
          f"(for context: bare0, the bare page without Panel's 50 ms server-side wait, "
          f"which the dashboard turns off; bare5, five bare plots)")
    print(f"  continuous drag: {d['updates']} updates in {d['seconds']:.1f} s = "
          f"{d['updates_per_s']:.1f} updates/s")
    if "baseline_steady" in results:
        bs, bd = results["baseline_steady"], results["baseline_drag"]
        results["steady_vs_baseline_painted_p50_ratio"] = s["painted_p50_ms"] / bs["painted_p50_ms"]
        print(f"  baseline ({args.baseline_app}): steady painted p50 {bs['painted_p50_ms']:.1f} ms, "
              f"data held p50 {bs['p50_ms']:.1f} ms, drag {bd['updates_per_s']:.1f} updates/s; "
              f"this code's steady painted p50 / the baseline's = "
              f"{results['steady_vs_baseline_painted_p50_ratio']:.2f}")
    la = results["load_average"]
    print(f"  load average (1, 5, 15 min) before {la['before'][0]:.2f} {la['before'][1]:.2f} "
          f"{la['before'][2]:.2f}, after {la['after'][0]:.2f} {la['after'][1]:.2f} {la['after'][2]:.2f} "
          f"({os.cpu_count()} cores)")
    for k, ok in checks.items():
        print(f"  [{'ok' if ok else 'MISSED'}] {k}")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
