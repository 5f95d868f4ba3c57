"""app.panel_fix: every model change queued for a busy websocket is written.

The race, played step by step on Panel's own write queue with a stand-in socket:
message 1 is being written when message 2 is queued, and the write of message 1
ends before message 2's task starts.  Panel's task leaves message 2 in the queue;
the repaired one writes it, after message 1.
"""

import asyncio

import panel.io.document as pdoc
import pytest

from app import panel_fix


class _Socket:
    pass


class _Protocol:
    def __init__(self):
        self.n = 0

    def create(self, kind, events):
        self.n += 1
        return f"m{self.n}"


class _Conn:
    def __init__(self):
        self._socket = _Socket()
        self.protocol = _Protocol()


class _Doc:
    pass


def _play(dispatch, monkeypatch):
    """Written messages, and the queue left, when message 2 is queued while message 1
    is on the wire and the wire frees before message 2's task runs."""
    monkeypatch.setattr(pdoc, "_dispatch_msgs", dispatch)
    sent = []

    async def scenario():
        loop = asyncio.get_running_loop()
        wire = loop.create_future()  # message 1's write, done when we say

        def handler(conn, msg=None):
            sent.append(msg)
            return [wire] if msg == "m1" else []

        monkeypatch.setitem(pdoc.extra_socket_handlers, _Socket, handler)
        doc, conn = _Doc(), _Conn()
        pdoc.schedule_write_events(doc, [conn], ["change 1"])
        for _ in range(3):
            await asyncio.sleep(0)
        assert sent == ["m1"]
        wire.set_result(None)  # the wire frees ...
        pdoc.schedule_write_events(doc, [conn], ["change 2"])  # ... as message 2 is queued
        for _ in range(20):
            await asyncio.sleep(0.001)
        left = sum(len(m) for m in pdoc._WRITE_MSGS.get(doc, {}).values())
        pdoc._WRITE_MSGS.pop(doc, None)
        pdoc._WRITE_BLOCK.pop(doc, None)
        return left

    left = asyncio.run(scenario())
    return sent, left


def test_the_repair_is_installed_for_this_panel():
    import app.page  # noqa: F401  (installs it, as every served page does)

    assert panel_fix.installed(), "Panel's write queue changed: look at app/panel_fix.py again"


def test_a_message_queued_while_the_wire_frees_is_written(monkeypatch):
    panel_fix.install()
    sent, left = _play(pdoc._dispatch_msgs, monkeypatch)
    assert sent == ["m1", "m2"] and left == 0


def test_panels_own_task_leaves_it_in_the_queue(monkeypatch):
    """The defect repaired: if this fails, Panel writes message 2 itself and the repair
    can go."""
    panel_fix.install()
    original = pdoc._dispatch_msgs.__wrapped__
    sent, left = _play(original, monkeypatch)
    assert sent == ["m1"] and left == 1


@pytest.mark.parametrize("n", [2, 5])
def test_many_changes_behind_a_busy_wire_arrive_in_order(monkeypatch, n):
    """Changes queued one after another while each write is still on the wire."""
    panel_fix.install()
    monkeypatch.setattr(pdoc, "_dispatch_msgs", pdoc._dispatch_msgs)
    sent = []

    async def scenario():
        loop = asyncio.get_running_loop()
        wires = {}

        def handler(conn, msg=None):
            sent.append(msg)
            wires[msg] = loop.create_future()
            return [wires[msg]]

        monkeypatch.setitem(pdoc.extra_socket_handlers, _Socket, handler)
        doc, conn = _Doc(), _Conn()
        for k in range(1, n + 1):
            pdoc.schedule_write_events(doc, [conn], [f"change {k}"])
            for _ in range(3):
                await asyncio.sleep(0)
            for w in wires.values():
                if not w.done():
                    w.set_result(None)
        for _ in range(30):
            await asyncio.sleep(0.001)
            for w in wires.values():
                if not w.done():
                    w.set_result(None)
        pdoc._WRITE_MSGS.pop(doc, None)
        pdoc._WRITE_BLOCK.pop(doc, None)

    asyncio.run(scenario())
    assert sent == [f"m{k}" for k in range(1, n + 1)]
