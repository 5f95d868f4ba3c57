"""The students of scripts/proxy-smoke: Chromium pages behind HAProxy, one container killed.

    python3 -m scripts.proxy_smoke_pages --url http://127.0.0.1:PORT/app \
        --containers NAME-0,NAME-1 --socket STATE/haproxy.sock --out DIR [--students 20]

Each student is a browser context of its own (its own cookies, as on a student's own
machine), and all come from 127.0.0.1, as a classroom comes from one NAT address:

1. the students open the page at once, each with its own e1_um in the address; each
   page must show its five plots.  Each page's container is read from HAProxy's cookie
   and counted against each container's own log ("WebSocket connection opened"): both
   containers must hold students, and the counts must agree;
2. each student drags the C_s slider to a place of its own: the plots answer and the
   address takes the new value;
3. the container holding the first student is killed (docker kill).  Its students' pages
   must notice (their websocket closes); they reload (F5) and must land on the other
   container with their parameters from the address: the same C_s shown, the same
   e1_um, and the same plotted numbers as before the kill (one model, one image: the
   same parameters give the same samples);
4. the other students' pages must not notice: no websocket closed, no reload, no console
   error, and a new slider change still answers.

Prints what it measured and writes it to OUT/proxy-smoke.json; exits 1 on any failure.
"""

import argparse
import asyncio
import csv
import io
import json
import socket
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

from playwright.async_api import async_playwright

from gearcore import preset  # this checkout's model (run from its root): its default C_s

CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--no-first-run"]
COOKIE = "GEARCORE_SERVER"
NAMES = ["Kd", "Da", "Dv", "Kd1", "Ad"]

JS = """
window.gcp = {
  src(name) { const d = window.Bokeh && Bokeh.documents[0]; return d ? d.get_model_by_name(name) : null },
  ready() {
    const s = gcp.src('lines')
    return !!s && %s.every(n => s.data[n] && s.data[n].length > 100)
  },
  fingerprint(name) {
    const y = gcp.src('lines').data[name]; let s = 0
    for (let i = 0; i < y.length; i++) { if (Number.isFinite(y[i])) s += y[i] * (1 + (i %% 7)) }
    return [s, y.length]
  },
  canvases() {
    let n = 0
    const walk = (root) => root.querySelectorAll('*').forEach((el) => {
      if (el.tagName === 'CANVAS' && el.width > 200 && el.height > 50) n += 1
      if (el.shadowRoot) walk(el.shadowRoot)
    })
    walk(document)
    return n
  },
}
""" % json.dumps(NAMES)


C_S_DEFAULT = float(preset("default").C_s)
T_OPEN = 180_000  # ms: a burst of pages on two busy cores


def say(text):
    print(f"[proxy-smoke] {text}", file=sys.stderr, flush=True)


def haproxy_stats(sock_path):
    """{server: row} of HAProxy's `show stat` for the gearcore backend."""
    s = socket.socket(socket.AF_UNIX)
    s.settimeout(5)
    s.connect(sock_path)
    s.sendall(b"show stat\n")
    data = b""
    while chunk := s.recv(65536):
        data += chunk
    s.close()
    rows = csv.DictReader(io.StringIO(data.decode().lstrip("# ")))
    return {r["svname"]: r for r in rows
            if r["pxname"] == "gearcore" and r["svname"] not in ("FRONTEND", "BACKEND")}


def container_log(name):
    out = subprocess.run(["/usr/bin/docker", "logs", name], capture_output=True, text=True,
                         timeout=60)
    return out.stdout + out.stderr


def ws_opened(name):
    """Websockets (Bokeh sessions) the container's server opened, from its own log."""
    return container_log(name).count("WebSocket connection opened")


class Student:
    def __init__(self, i, url):
        self.i = i
        self.e1 = 12.0 + 0.5 * i  # each student's own value, in its address
        self.url = f"{url}?e1_um={self.e1:g}"
        self.errors = []  # console errors since the page was last (re)loaded
        self.failed = []  # requests that failed, with their address
        self.address_problem = None  # set if a slider change did not reach the address
        self.sockets = []  # [url, opened at, closed at or None]

    async def open(self, browser, gate):
        async with gate:
            await self._open(browser)

    async def _open(self, browser):
        self.ctx = await browser.new_context(viewport={"width": 1280, "height": 900})
        self.page = await self.ctx.new_page()
        await self.page.add_init_script(JS)
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))
        self.page.on("requestfailed", lambda r: self.failed.append(f"{r.url} ({r.failure})"))
        self.page.on("websocket", self._websocket)
        t = time.monotonic()
        await self.page.goto(self.url, wait_until="commit", timeout=T_OPEN)
        await self.wait_ready()
        self.t_open = time.monotonic() - t

    def _websocket(self, ws):
        if not urlsplit(ws.url).path.endswith("/ws"):  # Bokeh's session websocket only
            return
        rec = [ws.url, time.monotonic(), None]
        self.sockets.append(rec)
        ws.on("close", lambda _ws: rec.__setitem__(2, time.monotonic()))

    def open_sockets(self):
        return [s for s in self.sockets if s[2] is None]

    async def wait_ready(self, timeout=T_OPEN):
        await self.page.wait_for_function("() => window.gcp && gcp.ready()", timeout=timeout,
                                          polling=200)

    async def js(self, expr):
        return await self.page.evaluate(expr)

    async def container(self):
        for c in await self.ctx.cookies():
            if c["name"] == COOKIE:
                return c["value"]
        return None

    async def view(self):
        """What the page shows: the C_s in force, the address, the plotted numbers."""
        return {
            "C_s": await self.page.locator(".gc-w-C_s .bk-slider-value").first.inner_text(),
            "search": await self.js("location.search"),
            "Da": await self.js("gcp.fingerprint('Da')"),
            "Kd": await self.js("gcp.fingerprint('Kd')"),
        }

    async def drag_C_s(self, fraction):
        """Drag the C_s slider like a user; returns once Δa's data has changed and the
        address holds the new C_s."""
        page = self.page
        before = await self.js("gcp.fingerprint('Da')")
        search = await self.js("location.search")
        handle = page.locator(".gc-w-C_s .noUi-handle").first
        track = page.locator(".gc-w-C_s .noUi-base").first
        await handle.scroll_into_view_if_needed()
        hb, tb = await handle.bounding_box(), await track.bounding_box()
        x0, y0 = hb["x"] + hb["width"] / 2, hb["y"] + hb["height"] / 2
        x1 = tb["x"] + fraction * tb["width"]
        await page.mouse.move(x0, y0)
        await page.mouse.down()
        for k in range(1, 9):
            await page.mouse.move(x0 + (x1 - x0) * k / 8, y0)
        await page.mouse.up()
        t = time.monotonic()
        await page.wait_for_function(
            "(b) => { const f = gcp.fingerprint('Da'); return f[0] !== b[0] || f[1] !== b[1] }",
            arg=before, timeout=T_OPEN, polling=100)
        took = time.monotonic() - t
        # the address takes the C_s the slider shows (read through Playwright: the slider
        # lives in a shadow root)
        shown, q = None, {}
        while time.monotonic() - t < took + 60:
            shown = await page.locator(".gc-w-C_s .bk-slider-value").first.inner_text()
            q = parse_qs((await self.js("location.search"))[1:])
            # the address holds the values that differ from the defaults
            in_address = float(q["C_s"][0]) if q.get("C_s") else C_S_DEFAULT
            if in_address == float(shown.replace(",", "")):
                break
            await asyncio.sleep(0.2)
        else:
            self.address_problem = (f"C_s shows {shown}; address {await self.js('location.search')}, "
                                    f"before the change {search}")
        return took


def same_numbers(a, b):
    return a[1] == b[1] and abs(a[0] - b[0]) <= 1e-9 * max(1.0, abs(a[0]), abs(b[0]))


async def main(args):
    names = args.containers.split(",")
    assert len(names) == 2, "two containers"
    servers = {f"g{k}": n for k, n in enumerate(names)}  # HAProxy's cookie value -> container
    out = Path(args.out)
    report = {"students": args.students}
    failures = []

    def check_address(s):
        # the slider's text, the address and the plots hold one value once the page is
        # quiet (the dashboard's own browser tests check it too): a page that keeps
        # another C_s in its address would reload onto other parameters
        if s.address_problem:
            check(False, f"student {s.i}: {s.address_problem}")
            s.address_problem = None

    def check(ok, what):
        if not ok:
            failures.append(what)
            say(f"FAILED: {what}")
        return ok

    st = haproxy_stats(args.socket)
    for sv, row in st.items():
        say(f"HAProxy sees {sv}: {row['status']}, health check {row['check_status']} "
            f"{row['check_code']} in {row['check_duration']} ms")
        check(row["status"] == "UP" and row["check_status"] == "L7OK" and row["check_code"] == "200",
              f"{sv} is not UP through its /liveness check")
    opened_before = {sv: ws_opened(n) for sv, n in servers.items()}

    async with async_playwright() as pw:
        browser = await pw.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
        students = [Student(i, args.url) for i in range(args.students)]
        try:
            # 1. the class opens the page at once
            gate = asyncio.Semaphore(args.at_once)
            await asyncio.gather(*(s.open(browser, gate) for s in students))
            opens = sorted(s.t_open for s in students)
            say(f"{len(students)} pages opened, {args.at_once} at a time, show their plots: median "
                f"{opens[len(opens) // 2]:.1f} s, last {opens[-1]:.1f} s")
            report["open_s"] = {"median": opens[len(opens) // 2], "last": opens[-1]}
            for s in students:
                s.server = await s.container()
                check(s.server in servers, f"student {s.i}: cookie {COOKIE}={s.server}")
                check(len(s.open_sockets()) == 1,
                      f"student {s.i}: {len(s.open_sockets())} websockets {s.sockets}")
                n_canvas = await s.js("gcp.canvases()")
                check(n_canvas >= 5, f"student {s.i}: {n_canvas} plots drawn")
            by_cookie = {sv: sum(s.server == sv for s in students) for sv in servers}
            by_log = {sv: ws_opened(n) - opened_before[sv] for sv, n in servers.items()}
            st = haproxy_stats(args.socket)
            by_proxy = {sv: int(st[sv]["scur"]) for sv in servers}
            say(f"students per container: by cookie {by_cookie}, by each container's log "
                f"{by_log}, HAProxy's open connections {by_proxy}")
            report["per_container"] = {"cookie": by_cookie, "container_log": by_log,
                                       "haproxy_scur": by_proxy}
            check(by_cookie == by_log, "the containers' logs disagree with the cookies")
            check(all(n >= args.students // 4 for n in by_cookie.values()),
                  f"students not spread over both containers: {by_cookie}")

            # 2. each student changes C_s: the plots answer, the address takes it
            for s in students:
                s.place = 0.25 + 0.5 * s.i / max(1, args.students - 1)
            waits = await asyncio.gather(*(s.drag_C_s(s.place) for s in students))
            say(f"a C_s change on every page answered: median {sorted(waits)[len(waits) // 2]:.2f} s, "
                f"slowest {max(waits):.2f} s")
            for s in students:
                check_address(s)
                s.before = await s.view()
                check(f"e1_um={s.e1:g}" in s.before["search"], f"student {s.i}: address {s.before['search']}")
                await s.js(f"window.gcp_mark = {s.i}")  # gone if the page reloads
            report["C_s_values"] = sorted({s.before["C_s"] for s in students})

            # 3. one container dies
            dead = students[0].server
            victims = [s for s in students if s.server == dead]
            others = [s for s in students if s.server != dead]
            say(f"killing {servers[dead]} ({dead}): {len(victims)} students on it, "
                f"{len(others)} on the other")
            t_kill = time.monotonic()
            subprocess.run(["/usr/bin/docker", "kill", servers[dead]], check=True,
                           capture_output=True, timeout=60)

            async def noticed(s):
                while s.open_sockets():
                    if time.monotonic() - t_kill > 60:
                        return None
                    await asyncio.sleep(0.1)
                return max(x[2] for x in s.sockets) - t_kill

            seen = await asyncio.gather(*(noticed(s) for s in victims))
            check(all(x is not None for x in seen), "a killed container's page kept its websocket")
            say(f"its students' pages lost their websocket within {max(x or 99 for x in seen):.1f} s")

            async def reload(s):
                async with gate:
                    s.errors.clear()  # the lost connection's messages belong to the old page
                    s.failed.clear()
                    t = time.monotonic()
                    await s.page.reload(wait_until="commit", timeout=T_OPEN)
                    await s.wait_ready()
                    return time.monotonic() - t

            reloads = await asyncio.gather(*(reload(s) for s in victims))
            say(f"they reloaded (F5): plots after median {sorted(reloads)[len(reloads) // 2]:.1f} s, "
                f"last {max(reloads):.1f} s")
            report["reload_s"] = {"median": sorted(reloads)[len(reloads) // 2], "last": max(reloads)}
            survivor = next(sv for sv in servers if sv != dead)
            for s in victims:
                after = await s.view()
                where = await s.container()
                check(where == survivor, f"student {s.i} reloaded onto {where}, not {survivor}")
                q0, q1 = parse_qs(s.before["search"][1:]), parse_qs(after["search"][1:])
                check(all(q1.get(k) == q0.get(k) for k in ("C_s", "e1_um")),
                      f"student {s.i}: address {s.before['search']} before, {after['search']} after")
                if q0 != q1:  # the page may add its view (zoom window) to the address: say so
                    say(f"student {s.i}: the address after the reload differs in " + ", ".join(
                        f"{k}: {q0.get(k)} -> {q1.get(k)}"
                        for k in sorted(q0.keys() | q1.keys()) if q0.get(k) != q1.get(k)))
                c_addr = float(q0["C_s"][0]) if q0.get("C_s") else C_S_DEFAULT
                check(float(after["C_s"].replace(",", "")) == c_addr,
                      f"student {s.i}: C_s {after['C_s']} after the reload, {c_addr:g} in the address")
                for n in ("Da", "Kd"):
                    check(same_numbers(after[n], s.before[n]),
                          f"student {s.i}: {n} {after[n]} after the reload, {s.before[n]} before")
                check(len(s.open_sockets()) == 1, f"student {s.i}: no websocket after the reload")
                check(await s.js("gcp.canvases()") >= 5, f"student {s.i}: plots not drawn after the reload")
            opened_after = ws_opened(servers[survivor]) - opened_before[survivor]
            check(opened_after == by_log[survivor] + len(victims),
                  f"{servers[survivor]} opened {opened_after} sessions, expected "
                  f"{by_log[survivor]} + {len(victims)}")
            say(f"all {len(victims)} reloaded on {servers[survivor]} with the C_s, e1_um and "
                f"plotted numbers they had; it has now opened {opened_after} sessions")
            await victims[0].page.screenshot(path=str(out / "reloaded-page.png"))

            st = haproxy_stats(args.socket)
            say(f"HAProxy: {dead} {st[dead]['status']} (check {st[dead]['check_status']}), "
                f"{survivor} {st[survivor]['status']}, {st[survivor]['scur']} open connections")
            check(st[dead]["status"].startswith("DOWN"), f"HAProxy still sees {dead} {st[dead]['status']}")
            report["after_kill"] = {sv: {"status": r["status"], "check": r["check_status"],
                                         "scur": r["scur"]} for sv, r in st.items()}

            # 4. the others did not notice
            for s in others:
                check(all(x[2] is None for x in s.sockets), f"student {s.i}: a websocket closed")
                check(await s.js("window.gcp_mark") == s.i, f"student {s.i}: the page was reloaded")
            # a fifth of the track away from the first place: another value of C_s
            waits = await asyncio.gather(*(s.drag_C_s(s.place + (0.2 if s.place < 0.5 else -0.2))
                                           for s in others))
            say(f"the other {len(others)} pages kept their websocket; a new C_s change answered in "
                f"median {sorted(waits)[len(waits) // 2]:.2f} s, slowest {max(waits):.2f} s")
            report["others_change_s"] = {"median": sorted(waits)[len(waits) // 2], "slowest": max(waits)}
            for s in others:
                check(all(x[2] is None for x in s.sockets), f"student {s.i}: a websocket closed")
                check(await s.container() == survivor, f"student {s.i} moved")
                check_address(s)
            for s in students:
                check(not s.errors, f"student {s.i}: console errors {s.errors[:3]}, "
                                    f"failed requests {s.failed[:3]}")
        finally:
            await browser.close()

    report["failures"] = failures
    (out / "proxy-smoke.json").write_text(json.dumps(report, indent=1))
    return 1 if failures else 0


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--url", required=True)
    ap.add_argument("--containers", required=True, help="the two containers, comma separated")
    ap.add_argument("--socket", required=True, help="HAProxy's stats socket")
    ap.add_argument("--out", required=True)
    ap.add_argument("--students", type=int, default=20)
    ap.add_argument("--at-once", type=int, default=4,
                    help="pages opened (and reloaded) at the same time")
    sys.exit(asyncio.run(main(ap.parse_args())))
