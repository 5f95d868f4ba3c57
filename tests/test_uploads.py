"""`app.uploads.ChunkedUpload`: whole files to the callback, nothing past the limit kept.

The browser's side (FilePond refusing a file over ``max_file_size``, the chunks
it sends) is in tests/browser/test_dashboard.py; here the chunks are made up as
the page would send them.
"""

from types import SimpleNamespace

import pytest

pytest.importorskip("panel")

from app.uploads import CHUNK_BYTES, ChunkedUpload, browser_limit  # noqa: E402


def send(widget, name, data, chunk_size=None, kind="application/json"):
    """Send `data` to `widget` in chunks, as FileDropper's page does."""
    size = chunk_size or widget.chunk_size
    total = -(-(len(data) + 1) // size)  # the page counts one more byte, for empty files
    for i in range(total):
        widget._process_event(SimpleNamespace(event_name="upload_event", data={
            "chunk": i + 1, "total_chunks": total, "name": name, "type": kind,
            "data": data[i * size:(i + 1) * size]}))


def made(**kw):
    files, refused = [], []
    w = ChunkedUpload(on_file=lambda n, d: files.append((n, d)),
                      on_too_large=lambda n, b: refused.append((n, b)), **kw)
    return w, files, refused


def test_browser_limit_is_filepond_units_rounded_up():
    assert browser_limit(1_000_000) == "1MB"
    assert browser_limit(10_000_000) == "10MB"
    assert browser_limit(1_500_000) == "1500KB"
    assert browser_limit(1_000_001) == "1001KB"


def test_chunked_upload_defaults_to_small_chunks_one_file_and_the_browser_limit():
    w, _, _ = made(max_bytes=1_000_000)
    assert w.max_file_size == "1MB" and w.chunk_size == CHUNK_BYTES and not w.multiple
    assert CHUNK_BYTES < 4 * 2**20 // 2  # far below the Docker image's websocket limit


def test_chunked_upload_hands_the_whole_file_over_and_keeps_nothing():
    w, files, refused = made(max_bytes=1000)
    data = bytes(range(256)) * 3
    send(w, "p.json", data, chunk_size=100)
    assert files == [("p.json", data)] and refused == []
    assert w.value == {} and w._chunks == []
    send(w, "text.txt", b"abc", kind="text/plain")  # bytes, whatever the type
    assert files[-1] == ("text.txt", b"abc")


def test_chunked_upload_at_the_limit_is_taken_one_byte_over_is_dropped():
    w, files, refused = made(max_bytes=1000)
    send(w, "ok.json", b"x" * 1000, chunk_size=300)
    assert files == [("ok.json", b"x" * 1000)]
    send(w, "big.json", b"x" * 1001, chunk_size=300)
    assert files == [("ok.json", b"x" * 1000)]
    assert refused == [("big.json", 1001)]
    assert w._chunks == [] and w._name is None


def test_chunked_upload_drops_the_rest_of_a_file_past_the_limit():
    w, files, refused = made(max_bytes=1000)
    send(w, "huge.json", b"x" * 50_000, chunk_size=400)  # 126 chunks: one refusal
    assert files == [] and refused == [("huge.json", 1200)]
    send(w, "p.json", b"{}", chunk_size=400)  # the next file loads
    assert files == [("p.json", b"{}")]


def test_chunked_upload_a_new_file_replaces_an_unfinished_one():
    w, files, _ = made(max_bytes=1000)
    w._process_event(SimpleNamespace(event_name="upload_event", data={
        "chunk": 1, "total_chunks": 2, "name": "a.json", "type": "", "data": b"x" * 900}))
    send(w, "b.json", b"y" * 900, chunk_size=500)  # not 1800 bytes: a.json is gone
    assert files == [("b.json", b"y" * 900)]
    # a stray chunk of a file whose start never came is ignored
    w._process_event(SimpleNamespace(event_name="upload_event", data={
        "chunk": 2, "total_chunks": 2, "name": "a.json", "type": "", "data": b"x"}))
    assert files == [("b.json", b"y" * 900)]


def test_chunked_upload_removing_a_file_changes_nothing():
    w, files, refused = made(max_bytes=1000)
    send(w, "p.json", b"{}")
    w._process_event(SimpleNamespace(event_name="delete_event", data={"name": "p.json"}))
    assert files == [("p.json", b"{}")] and refused == [] and w.value == {}
