"""Fixtures of the browser tests: a `panel serve app` subprocess and Debian's Chromium.

The server runs on a free port for the whole module; each test opens fresh
pages and fails if a page logged a console error.
"""

import os
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

playwright_api = pytest.importorskip("playwright.sync_api")

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = os.environ.get("GEARCORE_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--no-first-run"]

# JavaScript helpers evaluated in the page --------------------------------
JS_HELPERS = """
window.gc = {
  doc() { return window.Bokeh && Bokeh.documents.length ? Bokeh.documents[0] : null },
  src(name) { const d = gc.doc(); return d ? d.get_model_by_name(name) : null },
  ready() {
    for (const n of ['Kd', 'Da', 'Dv', 'Kd1', 'Ad']) {
      const s = gc.src('lines'); if (!s || !s.data[n] || s.data[n].length === 0) return false
    }
    return true
  },
  ys(name) { return Array.from(gc.src('lines').data[name]) },
  fingerprint(name) {
    const y = gc.src('lines').data[name]; let s = 0
    for (let i = 0; i < y.length; i++) { if (Number.isFinite(y[i])) s += y[i] * (1 + (i % 7)) }
    return s + ':' + y.length
  },
  maxabs(name) {
    const y = gc.src('lines').data[name]; let m = 0
    for (let i = 0; i < y.length; i++) { if (Number.isFinite(y[i])) m = Math.max(m, Math.abs(y[i])) }
    return m
  },
  periods() { return Array.from(new Set(Array.from(gc.src('lines').data.period))).sort() },
  model(cls) {
    const d = gc.doc(); if (!d) return null
    for (const m of d._all_models.values()) {
      if (m.css_classes && m.css_classes.includes(cls)) return m
    }
    return null
  },
  text(cls) {
    const m = gc.model(cls); if (!m || !m.visible) return ''
    // panel sends the HTML escaped: unescape, then take the text of the HTML
    const el = document.createElement('div'); el.innerHTML = m.text || ''
    el.innerHTML = el.textContent
    return el.textContent
  },
  widget(cls) {
    const d = gc.doc(); if (!d) return null
    for (const m of d._all_models.values()) {
      if (m.css_classes && m.css_classes.includes(cls) && 'value' in m) return m
    }
    return null
  },
}
"""


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _children(pid):
    """Process ids whose parent is `pid` (from /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == pid:
            out.append(int(d.name))
    return out


def worker_pids(server_pid):
    """The solver worker processes of the server (not its resource tracker)."""
    pids = []
    for pid in _children(server_pid):
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if "multiprocessing" in cmd and "resource_tracker" not in cmd:
            pids.append(pid)
    return pids


class Server:
    def __init__(self, proc, port, log=None):
        self.proc = proc
        self.port = port
        self.log = log
        self.url = f"http://127.0.0.1:{port}/app"

    def log_tail(self, n):
        try:
            return self.log.read_text(errors="replace").splitlines()[-n:]
        except (AttributeError, OSError):
            return []

    def workers(self):
        return worker_pids(self.proc.pid)


def start_server(folder, env_extra=None, first_answer_s=90, try_s=10, args_extra=()):
    """`panel serve app` on a free port, once it has answered a page: (Server, log file).

    `first_answer_s` bounds the wait for the first page, `try_s` each try of it (a
    machine loaded by other runs can take over 30 s to build the first page)."""
    port = _free_port()
    log = folder / "panel.log"
    env = dict(os.environ, PYTHONUNBUFFERED="1", GEARCORE_LOG_SOLVES="1", **(env_extra or {}))
    fh = open(log, "w")
    proc = subprocess.Popen(
        [sys.executable, "-m", "panel", "serve", "app", "--port", str(port),
         "--address", "127.0.0.1", "--allow-websocket-origin", f"127.0.0.1:{port}",
         # the Docker image's limit (scripts/docker-entrypoint): big uploads must survive it
         "--websocket-max-message-size", str(4 * 2**20), *args_extra],
        cwd=ROOT, stdout=fh, stderr=subprocess.STDOUT, env=env)
    srv = Server(proc, port, log)
    deadline = time.monotonic() + first_answer_s
    while True:
        if proc.poll() is not None:
            raise RuntimeError(f"panel serve exited:\n{log.read_text()}")
        try:
            with urllib.request.urlopen(srv.url, timeout=try_s) as r:
                if r.status == 200:
                    break
        except OSError:
            pass
        if time.monotonic() > deadline:
            proc.kill()
            raise RuntimeError(f"panel serve did not answer:\n{log.read_text()}")
        time.sleep(0.3)
    return srv, fh


def stop_server(srv, fh):
    srv.proc.terminate()
    try:
        srv.proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        srv.proc.kill()
        srv.proc.wait()
    fh.close()


@pytest.fixture(scope="session")
def server(tmp_path_factory):
    srv, fh = start_server(tmp_path_factory.mktemp("server"))
    # the workers are warm once they are all up and idle
    t_end = time.monotonic() + 60
    while len(srv.workers()) < 2 and time.monotonic() < t_end:
        time.sleep(0.2)
    yield srv
    stop_server(srv, fh)


@pytest.fixture(scope="module")
def browser():
    # module scope: Playwright's sync API keeps an event loop running in this thread
    # while it is open, and later tests call asyncio.run()
    with playwright_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


class Page:
    """A page of the dashboard with its console log and helpers."""

    def __init__(self, context, url, cpu_slowdown=None):
        self.context = context
        self.page = context.new_page()
        if cpu_slowdown:  # a slow machine's browser (Chromium's own CPU throttling)
            cdp = context.new_cdp_session(self.page)
            cdp.send("Emulation.setCPUThrottlingRate", {"rate": cpu_slowdown})
        self.errors = []
        self.warnings = []  # the page's own ("gearcore: ...")
        self.page.on("console", self._console)
        self.page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))
        self.page.add_init_script(JS_HELPERS)
        self.page.goto(url)
        # a page opened just after another test may wait for its jobs to leave the workers
        self.wait("gc.ready()", timeout=120_000)

    def _console(self, m):
        if m.type == "error":
            self.errors.append(m.text)
        elif m.type == "warning" and m.text.startswith("gearcore:"):
            self.warnings.append(m.text)

    def js(self, expr, arg=None):
        return self.page.evaluate(f"(arg) => {expr}", arg)

    def wait(self, expr, arg=None, timeout=30_000):
        self.page.wait_for_function(f"(arg) => {expr}", arg=arg, timeout=timeout, polling=50)

    def fingerprint(self, name="Da"):
        return self.js(f"gc.fingerprint('{name}')")

    def wait_changed(self, before, name="Da", timeout=30_000):
        self.wait(f"gc.ready() && gc.fingerprint('{name}') !== arg", arg=before, timeout=timeout)

    def text(self, cls):
        """Text shown by the pane with css class `cls` ('' if hidden)."""
        return self.js(f"gc.text('{cls}')")

    def message(self):
        return self.text("gc-message")

    def wait_text(self, cls, text, timeout=30_000):
        self.wait(f"gc.text('{cls}').includes(arg)", arg=text, timeout=timeout)
        return self.text(cls)

    def wait_message(self, text, timeout=30_000):
        """Wait until the message box shows `text`; returns the whole message."""
        return self.wait_text("gc-message", text, timeout)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    rep = yield
    if rep.when == "call":
        item.gc_failed = rep.failed
    return rep


def _describe(pg):
    """What a page shows, for the report of a failed test."""
    try:
        return pg.js("({status: gc.text('gc-status'), message: gc.text('gc-message'), "
                     "busy: gc.text('gc-busy'), lesson: gc.text('gc-lessons-text').slice(0, 60), "
                     "Kd: gc.src('lines') ? gc.fingerprint('Kd') : null})")
    except Exception as exc:  # noqa: BLE001 - a closed or broken page
        return f"(not readable: {exc})"


@pytest.fixture()
def open_page(browser, server, request):
    contexts = []

    def _open(query="", **kw):
        ctx = browser.new_context(viewport={"width": 1500, "height": 1000}, accept_downloads=True)
        contexts.append(ctx)
        return Page(ctx, server.url + (f"?{query}" if query else ""))

    pages = []

    def opener(query="", **kw):
        pg = _open(query, **kw)
        pages.append(pg)
        return pg

    yield opener
    if getattr(request.node, "gc_failed", False):
        # for a failure seen only in CI: what each page showed, and the server's last words
        for i, pg in enumerate(pages):
            print(f"page {i}: {_describe(pg)}")
        print("server log (last 40 lines):\n" + "\n".join(server.log_tail(40)))
    errors = [e for pg in pages for e in pg.errors]
    for ctx in contexts:
        ctx.close()
    assert not errors, f"console errors: {errors}"
