"""File uploads in chunks, with a size limit checked in the browser and on the server.

`pn.widgets.FileInput` sends a whole file in one websocket message: a file over
the server's ``--websocket-max-message-size`` (4 MiB in the Docker image,
``GEARCORE_WEBSOCKET_MAX_MESSAGE_BYTES``) closes the connection, and the user
loses the page instead of getting a message.  `ChunkedUpload` is a
`pn.widgets.FileDropper` (FilePond) that

- refuses a file over `max_bytes` in the browser, before sending anything,
  with FilePond's own message in the widget ("File is too large / Maximum file
  size is 1 MB");
- sends an accepted file in chunks of `CHUNK_BYTES`, well below any websocket
  limit;
- drops, on the server, the chunks of a file past `max_bytes` (a page that
  skips the browser's check) and keeps at most one unfinished file, so a
  session never holds more than `max_bytes` of upload;
- hands each whole file to ``on_file(name, data)`` and keeps nothing: its
  ``value`` stays empty.

A view gives its own message for a file it cannot use (malformed JSON, not a
sweep table...), as it did with `FileInput`.
"""

from __future__ import annotations

import math

import panel as pn
import param

__all__ = ["CHUNK_BYTES", "ChunkedUpload", "browser_limit"]

#: Bytes per websocket message of an upload: far below the server's message limit.
CHUNK_BYTES = 500_000


def browser_limit(max_bytes):
    """FilePond's ``max_file_size`` for a limit of `max_bytes` [bytes].

    FilePond reads "KB" and "MB" as 1000 and 1000² bytes and takes whole numbers
    only; the limit is rounded up to whole kB, so a file the browser lets
    through a little over `max_bytes` still gets the server's message.
    """
    if max_bytes % 1_000_000 == 0:
        return f"{max_bytes // 1_000_000}MB"
    return f"{math.ceil(max_bytes / 1000)}KB"


class ChunkedUpload(pn.widgets.FileDropper):
    """A `FileDropper` for one file of at most `max_bytes`, handed to a callback.

    Parameters
    ----------
    on_file : callable
        ``on_file(name, data)`` with the file's name and its bytes, once the
        last chunk arrived.
    on_too_large : callable, optional
        ``on_too_large(name, nbytes)`` when the server drops a file past
        `max_bytes`; `nbytes` is what had arrived by then [bytes].
    **params
        `max_bytes` and the parameters of `pn.widgets.FileDropper`.
        `max_file_size` defaults to `browser_limit` of `max_bytes`.
    """

    max_bytes = param.Integer(default=1_000_000, bounds=(1, None), doc="""
        Largest file taken [bytes]; checked in the browser (max_file_size) and
        on the server.""")

    _rename = {"max_bytes": None}

    def __init__(self, on_file, on_too_large=None, **params):
        params.setdefault("chunk_size", CHUNK_BYTES)
        params.setdefault("multiple", False)
        super().__init__(**params)
        if self.max_file_size is None:
            self.max_file_size = browser_limit(self.max_bytes)
        self.on_file = on_file
        self.on_too_large = on_too_large
        self._name = None  # the file arriving, its chunks and their bytes
        self._chunks = []
        self._got = 0

    def _process_event(self, event):
        if event.event_name != "upload_event":
            return  # a removed file: nothing is kept, nothing to forget
        data = event.data
        name, chunk = data["name"], data["data"]
        if data["chunk"] == 1:  # a new file replaces an unfinished one
            self._name, self._chunks, self._got = name, [], 0
        elif name != self._name:
            return  # the rest of a dropped file
        self._got += len(chunk)
        if self._got > self.max_bytes:
            got, self._name, self._chunks = self._got, None, []
            if self.on_too_large is not None:
                self.on_too_large(name, got)
            return
        self._chunks.append(chunk)
        if data["chunk"] < data["total_chunks"]:
            return
        whole = b"".join(self._chunks)
        self._name, self._chunks = None, []
        self.on_file(name, whole)
