"""`app.uploads.ChunkedUpload`: whole files to the callback, nothing past the limit kept.

The browser's side (FilePond refusing a file over ``max_file_size``, the chunks
it sends) is in tests/browser/test_dashboard.py; here the chunks are made up as
the page would send them.
"""

from types import SimpleNamespace

import pytest

pytest.importorskip("panel")

from app.sweep_view import SweepView  # noqa: E402
from app.uploads import (CHUNK_BYTES, MAX_TABLE_BYTES, ChunkedUpload, browser_limit,  # noqa: E402
                         read_table_checked)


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


# ---------------------------------------------------------------------------
# Sweep files: sized from their metadata before they are read (issue 16, item 2)
# ---------------------------------------------------------------------------
_BOMB = """
import io, resource, sys
import numpy as np, pyarrow as pa, pyarrow.parquet as pq
from app.sweep_view import SweepView
n = 5_000_000  # rows of equal values: a file of a few kB, 120 MB unpacked
buf = io.BytesIO()
pq.write_table(pa.table({"point": np.zeros(n, np.int64), "e1_um": np.zeros(n),
                         "Kd_max": np.ones(n)}), buf, compression="zstd")
data = buf.getvalue()
view = SweepView()
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
view._upload.on_file("bomb.parquet", data)
grew = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
print(len(data), grew, view._status.object, sep="\\n")
"""


def test_a_small_parquet_file_of_millions_of_rows_is_refused_before_it_is_unpacked():
    """The file is a few kB; unpacked it is 120 MB.  Refused from its metadata: the
    process's peak memory does not grow by the table (measured in a fresh process)."""
    import subprocess
    import sys
    from pathlib import Path

    root = str(Path(__file__).resolve().parents[1])
    r = subprocess.run([sys.executable, "-c", _BOMB, root], capture_output=True, text=True,
                       timeout=120, cwd=root)
    assert r.returncode == 0, r.stderr
    size, grew, status = r.stdout.strip().split("\n", 2)
    assert int(size) < 100_000
    assert "5,000,000 rows" in status and "200,000" in status, status
    assert float(grew) < 30.0, f"peak memory grew by {grew} MB"


def test_read_table_checked_caps_rows_unpacked_size_and_expanded_text():
    import io

    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    def parquet(table):
        buf = io.BytesIO()
        pq.write_table(table, buf, compression="zstd")
        return buf.getvalue()

    ok = pa.table({"point": np.arange(1000), "Kd_max": np.linspace(1, 2, 1000),
                   "status": ["ok"] * 1000})
    assert read_table_checked(parquet(ok)).equals(ok)  # a good table comes back unchanged
    with pytest.raises(ValueError, match="rows; allowed: at most 10 rows"):
        read_table_checked(parquet(ok), max_rows=10)
    # 8 columns x 200,000 rows of doubles: 12.8 MB of values in a file of a few kB
    wide = pa.table({f"c{i}": np.zeros(200_000) for i in range(8)})
    with pytest.raises(ValueError, match="MB unpacked; allowed: at most 10 MB"):
        read_table_checked(parquet(wide), max_bytes=10_000_000)
    # one 1 kB text repeated 150,000 times: 150 MB once expanded, 19 kB in the file
    text = pa.table({"params": pa.DictionaryArray.from_arrays(
        np.zeros(150_000, dtype=np.int32), pa.array(["y" * 1000]))})
    data = parquet(text)
    assert len(data) < 100_000
    with pytest.raises(ValueError, match="'params'"):
        read_table_checked(data, max_bytes=MAX_TABLE_BYTES)
    with pytest.raises(ValueError, match="not a Parquet file"):
        read_table_checked(b"PAR1 and then nothing")


def test_a_sweep_file_is_read_off_the_event_loop():
    """In a server the upload callback returns at once; the table is read in a thread and
    shown afterwards (the other sessions' events go on meanwhile)."""
    import asyncio
    import io

    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    n = 150_000
    buf = io.BytesIO()
    pq.write_table(pa.table({"point": np.arange(n), "e1_um": np.random.default_rng(0).random(n),
                             "Kd_max": np.random.default_rng(1).random(n)}), buf)
    view = SweepView()

    async def main():
        ticks = 0

        async def ticker():
            nonlocal ticks
            while True:
                ticks += 1
                await asyncio.sleep(0.001)

        t = asyncio.ensure_future(ticker())
        await asyncio.sleep(0.01)
        view._upload.on_file("big.parquet", buf.getvalue())
        assert "Reading" in view._status.object  # not read yet: the call returned at once
        for _ in range(3000):
            await asyncio.sleep(0.01)
            if "rows" in view._status.object:
                break
        t.cancel()
        return ticks

    ticks = asyncio.run(main())
    assert view._status.object == "big.parquet: 150000 rows"
    assert ticks > 5  # the loop kept running while the file was read
