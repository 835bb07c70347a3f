"""The byte stream of a dump file (readers/dump.py cuts it into snapshots): a plain file, or a gzip
file decompressed megabytes at a time and read ahead in a thread."""

from __future__ import annotations

import os
import zlib
from concurrent.futures import ThreadPoolExecutor

from orchestrator.core.errors import ParseError


def open_dump(path):
    """The dump file as a byte stream: plain, or gunzipped in a read-ahead thread when it starts
    with the gzip magic bytes; ParseError if it cannot be opened."""
    path = os.fspath(path)
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise ParseError(f"{path}: cannot open dump: {exc.strerror}") from exc
    if fh.read(2) == b"\x1f\x8b":
        fh.seek(0)
        return _Prefetch(_Gunzip(fh, path))
    fh.seek(0)
    return fh


class _Gunzip:
    """gzip reader that hands zlib megabytes at a time (one GIL release per call, unlike
    gzip.GzipFile's 128 kB steps); handles multi-member files (`dump_modify append` on .gz)."""

    def __init__(self, fh, path):
        self.fh, self.path, self.z = fh, path, zlib.decompressobj(wbits=31)

    def read(self, n: int) -> bytes:
        size = max(n // 4, 1 << 16)  # compressed bytes per call
        while True:
            if self.z.eof:  # end of one member; another may follow
                rest, self.z = self.z.unused_data, zlib.decompressobj(wbits=31)
                comp = rest or self.fh.read(size)
                if not comp:
                    return b""
            else:
                comp = self.fh.read(size)
                if not comp:  # end of file (of a cut file, too)
                    return self.z.flush()
            try:
                out = self.z.decompress(comp)
            except zlib.error as exc:
                raise ParseError(f"{self.path}: corrupt gzip data: {exc}") from exc
            if out:
                return out

    def close(self):
        self.fh.close()


class _Prefetch:
    """Reads (decompresses) the next chunk in a thread while the caller parses this one: zlib
    releases the GIL, so a gzip dump streams at about the speed of a plain one on 2 cores."""

    def __init__(self, fh):
        self.fh, self.pool, self.next = fh, ThreadPoolExecutor(1), None

    def read(self, n: int) -> bytes:
        fut, self.next = self.next or self.pool.submit(self.fh.read, n), None
        data = fut.result()
        if data:
            self.next = self.pool.submit(self.fh.read, n)
        return data

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.pool.shutdown(wait=True)
        self.fh.close()
