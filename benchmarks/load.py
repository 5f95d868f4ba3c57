"""A class at once: many sessions moving sliders on one dashboard server.

    python benchmarks/load.py [--sessions 20] [--seconds 60] [--json FILE]
    python benchmarks/load.py --url http://127.0.0.1:5006/app --server-pid PID

Starts ``panel serve app`` on a free port (or uses ``--url``; for the Docker
image, ``--server-pid $(docker inspect -f '{{.State.Pid}}' NAME)`` lets it read
the server's memory), then:

1. warm-up: one session opens, gets its plots and closes; once the server has
   dropped it, the server's memory is the baseline;
2. ``--sessions`` bokeh.client sessions open the page at once (or spread over
   ``--ramp`` seconds); as soon as its plots are shown, each moves one of the
   sliders C_s, e1_um, l_um or mu to a new value, waits until all five plots hold
   new data, pauses 0.2-1.0 s (a student looking) and goes on, until ``--seconds``
   after the last page has opened.  They drive the page's own widget models, the
   same ones a browser drives.  They run in ``--client-procs`` processes (default
   4), so that their own work (each deserialises the whole page and every update)
   is not queued behind one interpreter lock; their CPU is reported apart from
   the server's.  The server runs as ``scripts/serve`` and the Docker image run
   it (``PYTHONMALLOC=malloc``, docs/deploy.md "Capacity");
3. beside them, one real Chromium page (Playwright, Debian's Chromium) does the
   same with the C_s slider and measures, in the page, the time from the change
   to all five plots holding the new data: what a student sees;
4. all sessions close; once the server has dropped them, its memory is compared
   with the baseline.

An error is a session that fails to open, a change whose plots do not come within
10 s, a message shown on the page (a warning or a failure), a console error in
Chromium or an error in the server's log.

Targets (issue 6): no errors; p95 slider-to-plots <= 1 s; server memory after the
sessions close within 10 % of the baseline.  Issue 17, the burst: every page opens at
the same moment (``--ramp 0``, the default), and the last of them shows its plots
within ``--open-per-page`` (0.4 s) times the pages opened: 8 s for 20 pages
(``--sessions 19`` and the Chromium page), 16 s for 40 (``--sessions 39``; 40 pages
is the server's limit, GEARCORE_MAX_SESSIONS).  Exit code 1 if one is missed.

The hostile mix (issue 16)::

    python benchmarks/load.py --hostile --baseline-root /work/main

``--hostile`` adds, beside the students, two pages opened with stiff in-range
parameters (``C=1e11&I_1p=1e-06&I_2p=1e-06``: fastest mode 12 MHz) that open the
Sweep tab, click "Fig. 5" twice and then move C_s every 2 s, and two loops of
bare HTTP GETs of that link every 2 s (no websocket).  Their own messages are
expected and not counted as errors.  ``--baseline-root DIR`` runs the same load
first against the app of checkout DIR (today's code), then against this one,
and prints the students' slider-to-plots p95 of both and their ratio; the
target is this code's p95 <= 1 s.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing as mp
import os
import random
import socket
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

from app.controls import LogSlider

ROOT = Path(__file__).resolve().parents[1]
NAMES = ["Kd", "Da", "Dv", "Kd1", "Ad"]
#: Sliders whose every value in range is valid on its own (no cross-condition).
SLIDERS = ["C_s", "e1_um", "l_um", "mu"]
#: C_s values a page is set to: the series its slider snaps to (app.controls.LogSlider), up to 2000
C_S_SERIES = [v * 10.0 ** k for k in range(4) for v in LogSlider.NICE if v * 10.0 ** k <= 2000]
CHANGE_TIMEOUT = 10.0  # s
OPEN_TIMEOUT = 120.0  # s: opening is timed, and only counted an error past this
CHROMIUM = os.environ.get("GEARCORE_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--no-first-run"]


# ---------------------------------------------------------------------------
# the server and its memory
# ---------------------------------------------------------------------------
def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def children(pid):
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    out.append(int(d.name))
            except (OSError, ValueError, IndexError):
                pass
    return out


def rss_mb(pid):
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return 0.0


def memory(pid):
    """(server RSS, server + its child processes RSS) in MB."""
    own = rss_mb(pid)
    return own, own + sum(rss_mb(c) for c in children(pid))


def cpu_seconds(pid):
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def steady_memory(pid, seconds=3.0):
    samples = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        samples.append(memory(pid))
        time.sleep(0.25)
    return (statistics.median(s[0] for s in samples), statistics.median(s[1] for s in samples))


class Server:
    """`panel serve app` on a free port, with short session lifetimes."""

    def __init__(self, check_ms=1000, lifetime_ms=3000, root=ROOT):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}/app"
        self.log = Path(tempfile.mkstemp(prefix="gearcore-load-", suffix=".log")[1])
        self.linger = (check_ms + lifetime_ms) / 1000
        self._fh = open(self.log, "w")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "panel", "serve", "app", "--port", str(self.port),
             "--address", "127.0.0.1", "--allow-websocket-origin", f"127.0.0.1:{self.port}",
             "--liveness", "--check-unused-sessions", str(check_ms),
             "--unused-session-lifetime", str(lifetime_ms), "--log-level", "debug"],
            cwd=root, stdout=self._fh, stderr=subprocess.STDOUT,
            # as scripts/serve and the Docker image run it (docs/deploy.md, "Capacity")
            env=dict(os.environ, PYTHONUNBUFFERED="1",
                     PYTHONMALLOC=os.environ.get("PYTHONMALLOC", "malloc")))
        self.pid = self.proc.pid
        deadline = time.monotonic() + 120
        while True:
            if self.proc.poll() is not None:
                raise RuntimeError(f"panel serve exited:\n{self.log.read_text()}")
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{self.port}/liveness", timeout=5):
                    break
            except OSError:
                if time.monotonic() > deadline:
                    self.stop()
                    raise RuntimeError(f"panel serve did not answer:\n{self.log.read_text()}")
                time.sleep(0.3)

    def discarded(self):
        """Sessions the server has dropped so far (bokeh logs each at debug level)."""
        return self.log.read_text(errors="replace").count("Discarding session")

    def errors(self):
        lines = self.log.read_text(errors="replace").splitlines()
        return [ln for ln in lines if " ERROR " in ln or "Traceback" in ln or ln.startswith("ERROR")]

    def descendants(self):
        """Pids of the server's child processes and theirs (its solver workers)."""
        found, todo = [], [self.pid]
        while todo:
            pid = todo.pop()
            for task in Path(f"/proc/{pid}/task").glob("*"):
                try:
                    kids = [int(k) for k in (task / "children").read_text().split()]
                except OSError:
                    continue
                found.extend(kids)
                todo.extend(kids)
        return found

    def stop(self):
        """Stop the server; workers it leaves behind are killed (and counted in
        `self.leftovers`), so that the next run does not share the cores with them."""
        kids = self.descendants()
        self.proc.terminate()
        try:
            self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        time.sleep(2.0)
        self.leftovers = 0
        for pid in kids:
            try:
                os.kill(pid, signal.SIGKILL)
                self.leftovers += 1
            except OSError:  # gone already, as it should be
                pass
        if self.leftovers:
            print(f"  the server left {self.leftovers} worker process(es) running after it stopped: "
                  "killed", flush=True)
        self._fh.close()


# ---------------------------------------------------------------------------
# one bokeh.client session
# ---------------------------------------------------------------------------
def _import_panel_models():
    # the page's document holds Panel's own models: their classes must be known here
    import panel  # noqa: F401
    import panel.models  # noqa: F401
    import panel.template  # noqa: F401
    import panel.models.file_dropper  # noqa: F401  (the uploads, app/uploads.py)


def _classes(m):
    return m.css_classes if "css_classes" in m.properties() else ()


def _widget(doc, name):
    for m in doc.models:
        if f"gc-w-{name}" in _classes(m) and "value" in m.properties():
            return m
    raise LookupError(f"no widget gc-w-{name} in the page")


def _message_model(doc):
    for m in doc.models:
        if "gc-message" in _classes(m):
            return m
    return None


class ClientSession(threading.Thread):
    """A student: opens the page at `start_at`, then moves sliders until results["stop"][0]."""

    def __init__(self, index, url, start_at, _unused, results):
        super().__init__(name=f"session-{index}", daemon=True)
        self.index, self.url = index, url
        self.start_at = start_at
        self.results = results  # shared dict of lists, appended under the GIL
        self.rng = random.Random(index)

    def run(self):
        try:
            asyncio.set_event_loop(asyncio.new_event_loop())
            self._run()
        except Exception as exc:  # noqa: BLE001 - every failure is counted
            self.results["errors"].append(f"session {self.index}: {type(exc).__name__}: {exc}")
        finally:
            self.results.get("hooks", {}).get("ended", _noop)()

    def _run(self):
        from bokeh.client import pull_session
        from bokeh.events import DocumentReady

        while time.monotonic() < self.start_at:
            time.sleep(0.005)
        t_open = time.monotonic()
        session = pull_session(url=self.url)
        doc = session.document
        sources = {"lines": doc.get_model_by_name("lines")}
        widgets = {n: _widget(doc, n) for n in SLIDERS}
        message = _message_model(doc)
        changed = {n: 0.0 for n in sources}
        self.wake = None  # asyncio.Event of the session's loop, set on every data change

        def on_data(n):
            def cb(attr, old, new):
                changed[n] = time.monotonic()
                if self.wake is not None:
                    self.wake.set()
            return cb

        for n, src in sources.items():
            src.on_change("data", on_data(n))
            if len(src.data.get("Kd", [])):  # the first plots came with the page itself
                changed[n] = time.monotonic()
        doc.callbacks.send_event(DocumentReady())  # as a browser does once the page is drawn

        async def drive():
            self.wake = asyncio.Event()
            try:
                await self._drive(session, sources, widgets, message, changed, t_open)
            except Exception as exc:  # noqa: BLE001
                self.results["errors"].append(f"session {self.index}: {type(exc).__name__}: {exc}")
            finally:
                session.close()

        session._connection.io_loop.add_callback(drive)
        session._loop_until_closed()

    async def _wait_plots(self, changed, since, timeout=CHANGE_TIMEOUT):
        """Seconds from `since` until all five sources changed (None past `timeout`)."""
        while min(changed.values()) < since:
            left = since + timeout - time.monotonic()
            if left <= 0:
                return None
            self.wake.clear()
            try:
                await asyncio.wait_for(self.wake.wait(), timeout=left)
            except asyncio.TimeoutError:
                pass
        return max(changed.values()) - since

    async def _drive(self, session, sources, widgets, message, changed, t_open):
        opened = await self._wait_plots(changed, t_open, OPEN_TIMEOUT)
        if opened is None:
            self.results["errors"].append(f"session {self.index}: no plots {OPEN_TIMEOUT:g} s "
                                          "after opening")
            return
        self.results["open"].append(opened)
        self.results["opened_at"].append(t_open + opened)
        self.results.get("hooks", {}).get("opened", _noop)()
        seen, shown = set(), set()
        while time.monotonic() < self.results["stop"][0]:
            name = self.rng.choice(SLIDERS)
            w = widgets[name]
            step = getattr(w, "step", None) or (w.end - w.start) / 1000
            while name == "C_s":  # a position of the slider's series (LogSlider), not the one shown
                value = LogSlider.to_u(self.rng.choice(C_S_SERIES))
                if abs(value - w.value) > 1e-9 and (name, value) not in seen:
                    break
            while name != "C_s":
                # a value on the slider's grid, clearly away from the current one: two floats
                # a rounding apart (0.095 and 0.09500000000000001) are one slider value, and
                # the page rightly does not solve again for it
                value = round(round(self.rng.uniform(w.start, w.end) / step) * step, 9)
                value = min(max(value, w.start), w.end)
                if abs(value - w.value) > step / 2 and (name, value) not in seen:
                    break
            seen.add((name, value))
            t0 = time.monotonic()
            w.value = value
            latency = await self._wait_plots(changed, t0)
            if latency is None:
                self.results["errors"].append(f"session {self.index}: {name} = {value:g} at "
                                              f"+{t0 - self.start_at:.0f} s: no new plots within "
                                              f"{CHANGE_TIMEOUT:g} s")
            else:
                self.results["latency"].append((t0, latency))
            text = str(message.text or "") if message is not None and "text" in message.properties() else ""
            if text.strip() and getattr(message, "visible", True) and text not in shown:
                shown.add(text)
                self.results["errors"].append(f"session {self.index}: message: {text[:200]}")
            await asyncio.sleep(self.rng.uniform(0.2, 1.0))


def _noop():
    pass


# ---------------------------------------------------------------------------
# hostile visitors (--hostile, issue 16)
# ---------------------------------------------------------------------------
#: In range, but the fastest natural frequency is 12 MHz: every solve of today's code runs
#: to its wall-time limit (10 s steady).
STIFF_ARGS = {"C": "1e11", "I_1p": "1e-06", "I_2p": "1e-06"}


class HostilePage(threading.Thread):
    """A page opened with stiff in-range parameters that asks for work all along: opens the
    Sweep tab, clicks "Fig. 5" twice, then moves C_s every 2 s (each a stiff solve)."""

    def __init__(self, index, url, start_at, results):
        super().__init__(name=f"hostile-{index}", daemon=True)
        self.index, self.url, self.start_at, self.results = index, url, start_at, results

    def run(self):
        try:
            asyncio.set_event_loop(asyncio.new_event_loop())
            self._run()
        except Exception as exc:  # noqa: BLE001 - reported apart: not a student's error
            self.results["hostile"].append(f"hostile page {self.index}: {type(exc).__name__}: {exc}")

    def _run(self):
        from bokeh.client import pull_session
        from bokeh.events import ButtonClick, DocumentReady

        while time.monotonic() < self.start_at:
            time.sleep(0.01)
        session = pull_session(url=self.url, arguments=STIFF_ARGS)
        doc = session.document
        doc.callbacks.send_event(DocumentReady())
        w = _widget(doc, "C_s")
        tabs = next(m for m in doc.models if "gc-main-tabs" in _classes(m))
        rng = random.Random(1000 + self.index)

        async def drive():
            try:
                # the Sweep tab (found by its title: its position has changed before), built
                # on the server when first shown
                tabs.active = next(i for i, t in enumerate(tabs.tabs) if t.title == "Sweep")
                end = time.monotonic() + 30
                button = None
                while button is None and time.monotonic() < end:
                    await asyncio.sleep(0.2)
                    button = next((m for m in list(doc.models) if "label" in m.properties()
                                   and str(m.label).startswith("Fig. 5")), None)
                if button is None:
                    self.results["hostile"].append(f"hostile page {self.index}: no Fig. 5 button "
                                                   "in the Sweep tab")
                for _ in range(2 if button is not None else 0):
                    doc.callbacks.send_event(ButtonClick(button))
                    self.results["hostile_clicks"].append(time.monotonic())
                    await asyncio.sleep(0.5)
                while time.monotonic() < self.results["stop"][0]:
                    w.value = round(rng.uniform(w.start, w.end))
                    self.results["hostile_moves"].append(self.index)
                    await asyncio.sleep(2.0)
            except Exception as exc:  # noqa: BLE001
                self.results["hostile"].append(f"hostile page {self.index}: {exc}")
            finally:
                m = _message_model(doc)
                text = str(getattr(m, "text", "") or "") if m is not None else ""
                if text.strip():
                    self.results["hostile"].append(f"hostile page {self.index} shows: {text[:300]}")
                session.close()

        session._connection.io_loop.add_callback(drive)
        session._loop_until_closed()


class BareGets(threading.Thread):
    """Plain HTTP GETs of the stiff link every 2 s (curl, a chat's link preview): no browser,
    no websocket."""

    def __init__(self, index, url, start_at, results):
        super().__init__(name=f"get-{index}", daemon=True)
        self.index, self.url, self.start_at, self.results = index, url, start_at, results

    def run(self):
        from urllib.parse import urlencode

        while time.monotonic() < self.start_at:
            time.sleep(0.01)
        link = f"{self.url}?{urlencode(STIFF_ARGS)}"
        while time.monotonic() < self.results["stop"][0]:
            try:
                with urllib.request.urlopen(link, timeout=30) as r:
                    r.read()
                self.results["gets"].append((self.index, time.monotonic()))
            except OSError as exc:
                self.results["hostile"].append(f"GET {self.index}: {exc}")
            time.sleep(2.0)


def _deep_message_loop():
    """Room for bokeh.client's message loop, which nests one await chain per message.

    ``ClientConnection._next`` awaits ``_handle_messages``, which awaits ``_next``
    for the next message, so a session that has received a few hundred messages
    passes Python's default recursion limit (a minute of slider changes does).
    """
    sys.setrecursionlimit(1_000_000)
    threading.stack_size(512 * 1024 * 1024)  # the C stack of each session's thread


class _SharedStop:
    """results["stop"] of a client process: [0] reads the main process's stop time."""

    def __init__(self, value):
        self.value = value

    def __getitem__(self, i):
        return self.value.value


def _client_process(indices, url, starts, stop, opened, ended, queue):
    """One load-generator process: the sessions `indices`, each in a thread of its own.

    Sessions are spread over several processes so that the generator's own work
    (every bokeh.client session deserialises the whole page and every update)
    is not serialised behind one interpreter lock: in a class, each student's
    browser runs on a machine of its own.
    """
    _import_panel_models()
    _deep_message_loop()

    def bump(counter):
        def f():
            with counter.get_lock():
                counter.value += 1
        return f

    results = {"errors": [], "open": [], "opened_at": [], "latency": [], "stop": _SharedStop(stop),
               "hooks": {"opened": bump(opened), "ended": bump(ended)}}
    threads = [ClientSession(i, url, s, None, results) for i, s in zip(indices, starts)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    cpu = time.process_time()
    queue.put({k: results[k] for k in ("errors", "open", "opened_at", "latency")} | {"cpu": cpu})


# ---------------------------------------------------------------------------
# one real Chromium page
# ---------------------------------------------------------------------------
PAGE_JS = """
window.gcl = {
  doc() { return window.Bokeh && Bokeh.documents.length ? Bokeh.documents[0] : null },
  src(n) { const d = gcl.doc(); return d ? d.get_model_by_name('lines') : null },
  widget(name) {
    const d = gcl.doc(); if (!d) return null
    for (const m of d._all_models.values())
      if (m.css_classes && m.css_classes.includes('gc-w-' + name) && 'value' in m) return m
    return null
  },
  ready() { return %(names)s.every(n => { const s = gcl.src(n); return s && s.data[n] && s.data[n].length > 0 }) },
  fp(n) { const y = gcl.src(n).data[n]; let s = 0
    for (let i = 0; i < y.length; i += 7) if (Number.isFinite(y[i])) s += y[i] * (1 + i %% 5)
    return s + ':' + y.length },
  async change(value, timeout) {
    const f0 = %(names)s.map(n => gcl.fp(n)), t0 = performance.now()
    gcl.widget('C_s').value = Math.log10(1 + value)  // the slider's track is u = log10(1 + C_s)
    while (performance.now() - t0 < timeout) {
      await new Promise(r => setTimeout(r, 4))
      if (%(names)s.every((n, i) => gcl.fp(n) !== f0[i])) return performance.now() - t0
    }
    return -1
  },
}
""" % {"names": json.dumps(NAMES)}


class BrowserPage(threading.Thread):
    def __init__(self, url, start_at, _unused, results):
        super().__init__(name="chromium", daemon=True)
        self.url, self.start_at, self.results = url, start_at, results

    def run(self):
        try:
            self._run()
        except Exception as exc:  # noqa: BLE001
            self.results["errors"].append(f"chromium: {type(exc).__name__}: {exc}")

    def _run(self):
        from playwright.sync_api import sync_playwright

        rng = random.Random(12345)
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            try:
                page = browser.new_page(viewport={"width": 1500, "height": 1000})
                page.on("console", lambda m: self.results["errors"].append(
                    f"chromium console: {m.text[:200]} ({(m.location or {}).get('url', '')[:120]})")
                    if m.type == "error" else None)
                page.on("pageerror", lambda e: self.results["errors"].append(f"chromium: {e}"))
                while time.monotonic() < self.start_at:
                    time.sleep(0.005)
                t0 = time.monotonic()
                page.goto(self.url, wait_until="load", timeout=60_000)
                page.evaluate(PAGE_JS)
                page.wait_for_function("gcl.ready()", timeout=60_000, polling=50)
                self.results["browser_open"].append(time.monotonic() - t0)
                self.results["opened_at"].append(time.monotonic())
                # C_s from the slider's series (app.controls.LogSlider snaps to it), never
                # the value in force: another position between two series values would be
                # the same run, and the page rightly sends no new plots for it
                value = 0.0
                while time.monotonic() < self.results["stop"][0]:
                    value = rng.choice([v for v in C_S_SERIES if v != value])
                    t0 = time.monotonic()
                    ms = page.evaluate("([v, t]) => gcl.change(v, t)", [value, CHANGE_TIMEOUT * 1000])
                    if ms < 0:
                        self.results["errors"].append(f"chromium: C_s = {value}: no new plots "
                                                      f"within {CHANGE_TIMEOUT:g} s")
                    else:
                        self.results["browser"].append((t0, ms / 1000))
                    page.wait_for_timeout(rng.uniform(200, 1000))
                shown = page.evaluate("""() => { const d = gcl.doc(); for (const m of d._all_models.values())
                    if (m.css_classes && m.css_classes.includes('gc-message') && m.visible) return m.text || '';
                    return '' }""")
                if shown and shown.strip():
                    self.results["errors"].append(f"chromium: message shown: {shown[:200]}")
            finally:
                browser.close()


# ---------------------------------------------------------------------------
def pct(values, q):
    if not values:
        return float("nan")
    v = sorted(values)
    return v[min(len(v) - 1, int(round(q / 100 * (len(v) - 1))))]


def warm_up(url, results):
    results["stop"] = [time.monotonic() + 1.0]
    t = ClientSession(-1, url, time.monotonic(), None, results)
    t.start()
    t.join(timeout=120)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sessions", type=int, default=20, help="bokeh.client sessions (default 20)")
    ap.add_argument("--seconds", type=float, default=60.0, help="how long they move sliders")
    ap.add_argument("--ramp", type=float, default=0.0,
                    help="seconds over which the sessions open (default 0: all at once)")
    ap.add_argument("--no-browser", action="store_true", help="leave out the Chromium page")
    ap.add_argument("--url", help="an already running server's app URL (default: start one)")
    ap.add_argument("--server-pid", type=int, help="with --url: the server's pid, for its memory")
    ap.add_argument("--linger", type=float, default=None,
                    help="with --url: seconds the server keeps a closed session (check + lifetime)")
    ap.add_argument("--client-procs", type=int, default=4,
                    help="processes the bokeh.client sessions are spread over (default 4)")
    ap.add_argument("--open-per-page", type=float, default=0.4, metavar="S",
                    help="target: with all pages opened at once, the last shows its plots "
                         "within S seconds times the pages (default 0.4: 20 pages in 8 s)")
    ap.add_argument("--json", help="also write the figures to this file")
    ap.add_argument("--hostile", action="store_true",
                    help="add 2 pages with stiff in-range parameters that ask for work all "
                         "along, and 2 loops of bare HTTP GETs of that link (issue 16)")
    ap.add_argument("--server-root", default=str(ROOT),
                    help="serve the app of this checkout (default: this one)")
    ap.add_argument("--baseline-root", metavar="DIR",
                    help="first run the same load against the app of checkout DIR (e.g. "
                         "today's main), then this one, and print both figures")
    args = ap.parse_args(argv)
    if args.baseline_root:
        return _compare(args, list(sys.argv[1:] if argv is None else argv))

    _import_panel_models()
    _deep_message_loop()
    server = None
    if args.url:
        url, pid = args.url, args.server_pid
        linger = args.linger if args.linger is not None else 40.0
    else:
        server = Server(root=args.server_root)
        url, pid, linger = server.url, server.pid, server.linger
    print(f"server {url} (pid {pid})" + (f", log {server.log}" if server else ""), flush=True)
    try:
        warm = {"errors": [], "open": [], "opened_at": [], "latency": []}
        warm_up(url, warm)
        if warm["errors"]:
            print("warm-up failed:", *warm["errors"], sep="\n  ")
            return 2
        time.sleep(linger + 2.0)
        base = steady_memory(pid) if pid else (float("nan"),) * 2
        print(f"baseline memory: server {base[0]:.0f} MB, with workers {base[1]:.0f} MB", flush=True)

        # everyone opens the page at --ramp spread (0: all at once); the --seconds of slider
        # changes are counted from the moment the last page showed its plots
        results = {"errors": [], "open": [], "opened_at": [], "latency": [], "browser": [],
                   "browser_open": [], "stop": [float("inf")], "hostile": [],
                   "hostile_clicks": [], "gets": [], "hostile_moves": []}
        n = args.sessions + (0 if args.no_browser else 1)
        ctx = mp.get_context("spawn")
        stop_v, opened_v, ended_v = ctx.Value("d", float("inf")), ctx.Value("i", 0), ctx.Value("i", 0)
        queue = ctx.Queue()
        n_procs = max(1, min(args.client_procs, args.sessions))
        start = time.monotonic() + 1.0 + 3.0 * n_procs / 2  # the processes need to start first
        starts = [start + args.ramp * i / max(n, 1) for i in range(args.sessions)]
        procs = [ctx.Process(target=_client_process, daemon=True,
                             args=(list(range(k, args.sessions, n_procs)), url,
                                   starts[k::n_procs], stop_v, opened_v, ended_v, queue))
                 for k in range(n_procs)]
        threads = []
        if not args.no_browser:
            threads.append(BrowserPage(url, start + args.ramp * (n - 1) / max(n, 1), None, results))
        others = []  # hostile visitors: they end with the students, counted apart
        if args.hostile:
            others = [HostilePage(k, url, start, results) for k in range(2)]
            others += [BareGets(k, url, start, results) for k in range(2)]
        cpu0 = cpu_seconds(pid) + sum(cpu_seconds(c) for c in children(pid)) if pid else 0.0
        main0 = cpu_seconds(pid) if pid else 0.0
        peak = (0.0, 0.0)
        for pr in procs:
            pr.start()
        for t in threads + others:
            t.start()

        def alive():
            return args.sessions - ended_v.value + sum(t.is_alive() for t in threads)

        while alive() > 0:
            if results["stop"][0] == float("inf"):
                opened_n = opened_v.value + len(results["opened_at"])
                if opened_n >= alive() or time.monotonic() > start + 600:
                    results["stop"][0] = stop_v.value = time.monotonic() + args.seconds
            stop = results["stop"][0]
            if pid:
                m = memory(pid)
                peak = (max(peak[0], m[0]), max(peak[1], m[1]))
            time.sleep(0.5)
            if time.monotonic() > stop + 120:
                results["errors"].append("sessions still running 120 s after the end")
                break
        for t in others:
            t.join(timeout=30)
        wall = time.monotonic() - start
        cpu = (cpu_seconds(pid) + sum(cpu_seconds(c) for c in children(pid)) - cpu0) if pid else float("nan")
        main_cpu = (cpu_seconds(pid) - main0) if pid else float("nan")
        gen_cpu = 0.0
        for pr in procs:
            try:
                part = queue.get(timeout=30)
            except Exception:  # noqa: BLE001 - a process that died or hangs: counted below
                results["errors"].append("a load-generator process sent no results (its sessions "
                                         "hang or it died): their changes are missing")
                break
            gen_cpu += part.pop("cpu")
            for k, v in part.items():
                results[k] += v
        for pr in procs:
            pr.join(timeout=10)
            if pr.exitcode is None:
                pr.kill()
            elif pr.exitcode != 0:
                results["errors"].append(f"load-generator process ended with exit code {pr.exitcode}")

        # the server drops closed sessions after check + lifetime; give it that and a margin
        time.sleep(linger + 5.0)
        after = steady_memory(pid) if pid else (float("nan"),) * 2
        if server is not None:
            results["errors"] += [f"server log: {ln[:200]}" for ln in server.errors()]
    finally:
        if server is not None:
            server.stop()

    # stylesheet requests to Panel's CDN: seen only with bokeh.client sessions served beside
    # the page (not with browsers alone, nor in scripts/docker-smoke): reported apart
    cdn = [e for e in results["errors"] if "cdn.holoviz.org" in e]
    errors = [e for e in results["errors"] if e not in cdn]
    all_open = max(results["opened_at"], default=float("inf"))
    lat = [x for _, x in results["latency"]]
    br = [x for _, x in results["browser"]]
    settled = [x for t, x in results["latency"] + results["browser"] if t > all_open]

    def q(v):
        return {"n": len(v), "p50": pct(v, 50), "p95": pct(v, 95), "max": max(v, default=float("nan"))}

    figures = {
        "server_root": args.server_root, "hostile": args.hostile,
        "hostile_clicks": len(results["hostile_clicks"]), "bare_gets": len(results["gets"]),
        "hostile_moves": len(results["hostile_moves"]),
        "hostile_notes": results["hostile"][:10],
        "students_p95_s": pct(lat + br, 95),
        "sessions": args.sessions, "browser_page": not args.no_browser, "seconds": args.seconds,
        "changes": len(lat), "changes_per_s_after_all_opened": len(settled) / args.seconds,
        "errors": len(errors), "cdn_stylesheet_errors": len(cdn),
        "latency_s": q(lat), "browser_latency_s": q(br),
        "latency_after_all_opened_s": q(settled),
        "open_s": {"p50": pct(results["open"], 50), "max": max(results["open"], default=float("nan")),
                   "browser": results["browser_open"][0] if results["browser_open"] else float("nan"),
                   "all_open_after_s": all_open - start if results["opened_at"] else float("nan")},
        "server_cpu_cores": cpu / wall if wall else float("nan"),
        "server_process_cpu_cores": main_cpu / wall if wall else float("nan"),
        "generator_cpu_cores": gen_cpu / wall if wall else float("nan"),
        "generator_processes": n_procs,
        "memory_mb": {"baseline": base[0], "peak": peak[0], "after": after[0],
                      "baseline_with_workers": base[1], "peak_with_workers": peak[1],
                      "after_with_workers": after[1]},
    }
    if server is not None:
        figures["sessions_discarded"] = server.discarded()
    mem_ratio = after[0] / base[0] if base[0] else float("nan")
    all_lat = lat + br
    targets = {
        "no errors": not errors,
        "p95 slider-to-plots <= 1 s": pct(all_lat, 95) <= 1.0,
        "server memory after close within 10 % of baseline": mem_ratio <= 1.10,
    }
    pages = args.sessions + (0 if args.no_browser else 1)
    figures["pages"] = pages
    if args.ramp == 0:
        figures["last_page_plots_target_s"] = args.open_per_page * pages
        targets[f"burst: the last of {pages} pages shows its plots within "
                f"{args.open_per_page * pages:g} s"] = (
            figures["open_s"]["all_open_after_s"] <= args.open_per_page * pages
            and len(results["opened_at"]) >= pages)
    if args.hostile:
        # the mix itself must have happened (each of the 4 visitors did its part)
        targets["hostile mix ran: 4 clicks on Fig. 5, C_s moved on both stiff pages, "
                "bare GETs from both loops"] = (
            len(results["hostile_clicks"]) >= 4 and set(results["hostile_moves"]) == {0, 1}
            and {k for k, _ in results["gets"]} == {0, 1})
    figures["targets"] = targets

    def ms(d):
        return (f"p50 {d['p50'] * 1e3:.0f} ms, p95 {d['p95'] * 1e3:.0f} ms, max {d['max'] * 1e3:.0f} ms "
                f"({d['n']} changes)")

    print(f"\n{args.sessions} bokeh.client sessions{' + 1 Chromium page' if not args.no_browser else ''}, "
          f"{args.seconds:g} s of slider changes (server: {args.server_root})")
    if args.hostile:
        print(f"  beside them: 2 pages with {STIFF_ARGS} ({len(results['hostile_clicks'])} clicks on "
              f"Fig. 5, C_s moved {len(results['hostile_moves'])} times) and 2 loops of bare GETs "
              f"({len(results['gets'])} GETs)")
        for note in results["hostile"][:6]:
            print(f"    (hostile, not counted) {note[:160]}")
    print(f"  students' slider-to-plots p95 (sessions and Chromium): "
          f"{figures['students_p95_s'] * 1e3:.0f} ms")
    print(f"  changes answered: {len(lat)} + {len(br)} in Chromium; "
          f"{len(settled) / args.seconds:.1f}/s once all had opened")
    print(f"  slider-to-plots, sessions: {ms(figures['latency_s'])}")
    print(f"  slider-to-plots, Chromium: {ms(figures['browser_latency_s'])}")
    print(f"  slider-to-plots once every session had opened: {ms(figures['latency_after_all_opened_s'])}")
    print(f"  first plots after opening: p50 {figures['open_s']['p50']:.2f} s, "
          f"max {figures['open_s']['max']:.2f} s (Chromium page {figures['open_s']['browser']:.2f} s); "
          f"all open {figures['open_s']['all_open_after_s']:.1f} s after the start")
    print(f"  server CPU: {figures['server_cpu_cores']:.2f} cores (server + workers), of which the "
          f"server process {figures['server_process_cpu_cores']:.2f}; load generator: "
          f"{figures['generator_cpu_cores']:.2f} cores in {n_procs} processes (the sessions' own "
          "work, on this machine, which in a class runs on the students' machines)")
    print(f"  server memory: baseline {base[0]:.0f} MB, peak {peak[0]:.0f} MB, after close "
          f"{after[0]:.0f} MB ({(mem_ratio - 1) * 100:+.1f} %); with workers {base[1]:.0f} / "
          f"{peak[1]:.0f} / {after[1]:.0f} MB"
          + (f"; sessions discarded by the server: {figures['sessions_discarded']}" if server else ""))
    print(f"  errors: {len(errors)}")
    for e in errors[:20]:
        print(f"    {e}")
    if cdn:
        print(f"  (apart: {len(cdn)} Chromium console errors for stylesheets on cdn.holoviz.org, "
              "which appear only with bokeh.client sessions beside the page)")
    for name, ok in targets.items():
        print(f"  {'PASS' if ok else 'FAIL'}  {name}")
    if args.json:
        Path(args.json).write_text(json.dumps({**figures, "error_list": results["errors"]}, indent=2))
    return 0 if all(targets.values()) else 1


def _compare(args, argv):
    """--baseline-root: the same load against the baseline's app, then against this one."""
    rest, skip = [], False
    for a in argv:
        if skip:
            skip = False
            continue
        if a in ("--baseline-root", "--server-root", "--json"):
            skip = True
            continue
        if a.startswith(("--baseline-root=", "--server-root=", "--json=")):
            continue
        rest.append(a)
    runs = {}
    for label, root in (("baseline", args.baseline_root), ("this", str(ROOT))):
        out = Path(tempfile.mkstemp(prefix=f"gearcore-load-{label}-", suffix=".json")[1])
        print(f"\n=== {label}: the app of {root} ===", flush=True)
        code = subprocess.call([sys.executable, str(Path(__file__).resolve()), *rest,
                                "--server-root", root, "--json", str(out)])
        try:
            runs[label] = json.loads(out.read_text())
        except ValueError:
            print(f"{label}: no figures (exit code {code})")
            return 2
        runs[label]["exit_code"] = code
    b, t = runs["baseline"], runs["this"]
    print("\n=== students' slider-to-plots (20 sessions and the Chromium page) ===")
    for key, name in (("students_p95_s", "p95"),):
        print(f"  {name}: baseline {b[key] * 1e3:.0f} ms, this {t[key] * 1e3:.0f} ms "
              f"(ratio {t[key] / b[key]:.2f})")
    for label, r in (("baseline", b), ("this", t)):
        lat = r["latency_s"]
        print(f"  {label}: p50 {lat['p50'] * 1e3:.0f} ms, p95 {lat['p95'] * 1e3:.0f} ms, max "
              f"{lat['max'] * 1e3:.0f} ms over {lat['n']} changes; Chromium p95 "
              f"{r['browser_latency_s']['p95'] * 1e3:.0f} ms; errors {r['errors']}; targets "
              + ", ".join(f"{k}: {'PASS' if v else 'FAIL'}" for k, v in r["targets"].items()))
    ok = t["students_p95_s"] <= 1.0
    print(f"  {'PASS' if ok else 'FAIL'}  students' p95 <= 1 s with this code")
    if args.json:
        Path(args.json).write_text(json.dumps(runs, indent=2))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
