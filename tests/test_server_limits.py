"""The server against hostile visitors (issue 16): `panel serve app` in a subprocess.

- a bad ``GEARCORE_*`` variable stops the server at once with one line (item 8);
- bare HTTP GETs (curl, a link preview) neither start a solve nor count as open
  pages; a page counts, and solves, once its websocket is open (items 4 and 6);
- SIGTERM stops the server within a few seconds even while a worker is in the
  middle of a long run (item 3).

Pages are opened with `bokeh.client.pull_session`, which opens the websocket as a
browser does (without running the page's JavaScript).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

pytest.importorskip("panel")

from app.cache import ResultCache  # noqa: E402
from app.cost import estimate_steps, HEAVY_STEPS  # noqa: E402
from app.pool import SolverPool  # noqa: E402
from app.runner import SessionRunner  # noqa: E402
from app.state import DashboardState, Run  # noqa: E402
from gearcore import GearboxParams  # noqa: E402

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
#: A full run of several seconds that is within the dashboard's step budget (fastest
#: mode 173 kHz, about 10 million steps).
LONG_FULL = {"scenario": "full", "I_1p": "0.0001", "I_2p": "0.0001"}
#: In range, but its fastest mode (1.7 MHz) makes every solve run to its time limit.
STIFF = "I_1p=1e-06&I_2p=1e-06"


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    def __init__(self, tmp_path, **env):
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}/app"
        self.log = tmp_path / f"server-{self.port}.log"
        self._fh = open(self.log, "w")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "panel", "serve", "app", "--port", str(self.port),
             "--address", "127.0.0.1", "--allow-websocket-origin", f"127.0.0.1:{self.port}",
             "--liveness"],
            cwd=ROOT, stdout=self._fh, stderr=subprocess.STDOUT,
            env={**os.environ, "PYTHONUNBUFFERED": "1", "GEARCORE_LOG_SOLVES": "1",
                 "GEARCORE_WORKERS": "1", **env})

    def wait_up(self, timeout=120):
        end = time.monotonic() + timeout
        while True:
            assert self.proc.poll() is None, f"the server exited:\n{self.text()}"
            try:
                with urllib.request.urlopen(self.url.replace("/app", "/liveness"), timeout=5):
                    pass
                with urllib.request.urlopen(self.url, timeout=30) as r:
                    if r.status == 200:
                        return self
            except OSError:
                pass
            assert time.monotonic() < end, f"the server did not answer:\n{self.text()}"
            time.sleep(0.3)

    def text(self):
        return self.log.read_text(errors="replace")

    def requests(self):
        """The solve requests the sessions made (GEARCORE_LOG_SOLVES lines)."""
        return [line for line in self.text().splitlines() if ": request " in line]

    def stop(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        self._fh.close()


@pytest.fixture
def start(tmp_path):
    servers = []

    def _start(**env):
        s = Server(tmp_path, **env)
        servers.append(s)
        return s

    yield _start
    for s in servers:
        s.stop()


def get(url):
    with urllib.request.urlopen(url, timeout=30) as r:
        return r.read()


def full_notice(doc):
    return any("gc-full" in (m.css_classes if "css_classes" in m.properties() else ())
               for m in doc.models)


@pytest.fixture(autouse=True)
def _panel_models():
    # the page's document holds Panel's own models: their classes must be known here
    import panel.models  # noqa: F401
    import panel.models.file_dropper  # noqa: F401
    import panel.template  # noqa: F401


@pytest.mark.parametrize("name, value, allowed", [
    ("GEARCORE_WORKERS", "0", "an integer from 1 to 64"),
    ("GEARCORE_MAX_QUEUED", "many", "an integer from 1 to 1000"),
    ("GEARCORE_START_METHOD", "fork", "spawn, forkserver"),
])
def test_a_bad_setting_stops_the_server_with_one_line(start, name, value, allowed):
    s = start(**{name: value})
    try:
        code = s.proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        pytest.fail(f"the server kept running with {name}={value}:\n{s.text()[-2000:]}")
    last = s.text().strip().splitlines()[-1]
    assert code == 2
    assert last.startswith("gearcore: ") and name in last and repr(value) in last
    assert allowed in last
    assert "Traceback" not in s.text()


def test_bare_gets_neither_solve_nor_count_and_a_page_with_a_websocket_does(start):
    from bokeh.client import pull_session

    s = start(GEARCORE_MAX_SESSIONS="2").wait_up()
    before = len(s.requests())
    for _ in range(3):  # three curls of a stiff link: more than the server's pages
        assert b"<html" in get(f"{s.url}?{STIFF}").lower()
    time.sleep(4.0)  # well past the page's first-solve timer (1.5 s)
    assert len(s.requests()) == before, s.requests()
    # a page with a websocket is served the dashboard (the GETs took no place) and solves
    with pull_session(url=s.url) as session:
        assert not full_notice(session.document)
        end = time.monotonic() + 30
        while len(s.requests()) == before:
            assert time.monotonic() < end, "the connected page never solved"
            time.sleep(0.2)
        with pull_session(url=s.url) as second:
            assert not full_notice(second.document)
            time.sleep(2.5)  # its first-solve timer counts it as open
            with pull_session(url=s.url) as third:  # two pages open: the limit
                assert full_notice(third.document)


def test_sigterm_stops_the_server_within_seconds_during_a_long_run(start):
    from bokeh.client import pull_session

    s = start().wait_up()
    session = pull_session(url=s.url, arguments=LONG_FULL)
    try:
        end = time.monotonic() + 30
        while not any("(full)" in line for line in s.requests()):
            assert time.monotonic() < end, f"the long run never started:\n{s.text()[-2000:]}"
            time.sleep(0.2)
        time.sleep(1.0)  # the worker is in the middle of it (about 10 s of work)
        t0 = time.monotonic()
        s.proc.send_signal(signal.SIGTERM)
        try:
            s.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            pytest.fail("the server ignored SIGTERM for 30 s")
        took = time.monotonic() - t0
    finally:
        try:
            session.close()
        except Exception:  # noqa: BLE001 - the server is gone
            pass
    assert took < 4.0, f"the server took {took:.1f} s to stop"


def _session_id(html):
    """The Bokeh session id of a page's HTML (its render item carries the session's token)."""
    import re

    from bokeh.util.token import get_session_id

    token = re.search(rb'"token":\s*"([^"]+)"', html).group(1).decode()
    return get_session_id(token)


def test_a_bare_get_builds_only_the_empty_template(start):
    """A GET (curl, a link preview) costs the template, not the dashboard (app/page.py):
    its session holds a few dozen models, not the page's hundreds, and stays so when a
    client that runs no JavaScript opens its websocket (a browser's ready report builds
    the dashboard: tests/browser/test_lazy_tabs.py)."""
    from bokeh.client import pull_session

    s = start().wait_up()
    with pull_session(url=s.url) as direct:  # a websocket session: the dashboard at once
        full = len(direct.document.models)
    assert full > 300, full
    html = get(f"{s.url}?{STIFF}")
    session_id = _session_id(html)
    with pull_session(session_id=session_id, url=s.url) as session:
        shell = len(session.document.models)
        assert shell < 50, f"a bare GET built {shell} models (the whole page has {full})"
        assert "dashboard built (the" not in s.text()
        # connected but never "ready" (bokeh.client runs no JavaScript): the session
        # stays the template, with no solve started (app/page.py says why nothing is
        # built for it after a delay)
        time.sleep(3.0)
        session.pull()
        assert len(session.document.models) < 50, len(session.document.models)
        assert "dashboard built (the" not in s.text()


def test_the_page_passes_bokehs_document_checks(start):
    """The server skips Bokeh's document checks for every page (app_hooks.py): they run here."""
    from bokeh.client import pull_session
    from bokeh.core.validation.check import check_integrity

    s = start().wait_up()
    with pull_session(url=s.url) as session:
        issues = check_integrity(list(session.document.models))
    assert not issues.error, issues.error
    assert not issues.warning, issues.warning


def test_heavy_solves_leave_a_worker_to_the_other_pages():
    """A fair share of the workers (issue 16, item 4): two pages ask for full runs of
    about 10 million steps each (within the budget, several seconds each) on a pool of
    two workers; one runs, the other waits for it, and a third page's default solve is
    answered beside them at once instead of waiting for both."""
    import asyncio

    heavy = GearboxParams(I_1p=1e-4, I_2p=1e-4).to_dict()
    assert estimate_steps(heavy, "full")[0] > HEAVY_STEPS

    class Page:
        def __init__(self, pool, loop):
            self.runner = SessionRunner(pool, on_result=self._result, on_error=self._error,
                                               loop=loop, cache=ResultCache(0))
            self.state = DashboardState(submit=self.runner.submit)
            self.answered = None

        def _result(self, gen, scenario, out):
            self.answered = time.monotonic()
            self.state.accept(Run(gen, scenario, out.signals, out.meta, out.params_dict()))

        def _error(self, gen, text):
            self.answered = time.monotonic()
            self.state.fail(gen, text)

    pool = SolverPool(workers=2, start_method="spawn", cache_mb=0)
    pool.wait_ready(timeout=300)

    async def main():
        loop = asyncio.get_running_loop()
        a, b, c = (Page(pool, loop) for _ in range(3))
        for page in (a, b):
            page.state.apply_query(LONG_FULL, request=False)
        assert a.state.params.I_1p == 1e-4 and a.state.scenario == "full"
        submits = pool.submits
        a.state.request()
        b.state.request()
        await asyncio.sleep(1.0)
        assert pool.submits - submits == 1, "both heavy runs were sent to the workers"
        t0 = time.monotonic()
        c.state.request()  # the defaults, steady
        while c.answered is None:
            assert time.monotonic() - t0 < 60, "the default solve was never answered"
            await asyncio.sleep(0.02)
        took = c.answered - t0
        heavy_pending = a.answered is None or b.answered is None
        for page in (a, b, c):
            page.runner.close()
        return took, heavy_pending, c.state.run is not None

    try:
        took, heavy_pending, drawn = asyncio.run(main())
    finally:
        pool.shutdown()
    assert drawn and heavy_pending
    assert took < 3.0, f"the default solve waited {took:.1f} s behind the heavy runs"
