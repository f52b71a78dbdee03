"""A failing or stalling "disk" for BagWriter's public ``opener`` (fault injection without
touching any library's attributes); no rclpy needed."""
import errno
import os
import time


class Disk:
    """An ``opener`` for BagWriter: real files (through ``open``) that fail like a full disk
    (``OSError(ENOSPC)`` on write and flush) once ``full`` is set, or take ``stall_s`` per write.
    ``only``: the suffix of the files affected ('.mcap': metadata.yaml still fits); ``opened``:
    every (path, mode) asked for."""

    def __init__(self, only='.mcap'):
        self.only = only
        self.full = False
        self.stall_s = 0.0
        self.opened = []

    def __call__(self, path, mode):
        self.opened.append((path, mode))
        f = open(path, mode)
        return _File(f, self) if path.endswith(self.only) else f


class _File:
    def __init__(self, f, disk):
        self._f = f
        self._disk = disk

    def _check(self):
        if self._disk.full:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        if self._disk.stall_s:
            time.sleep(self._disk.stall_s)

    def write(self, b):
        self._check()
        return self._f.write(b)

    def flush(self):
        self._check()
        return self._f.flush()

    def fileno(self):
        return self._f.fileno()

    def tell(self):                 # (mcap's own Writer asks; ours counts bytes itself)
        return self._f.tell()

    def close(self):
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
