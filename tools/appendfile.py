"""An append-only output file that hands each batch of records to the operating system without a system
call per batch where it can: a shared memory mapping of the file, grown a window at a time.

::

    out = open_append("run.mcap")
    out.append([head, data, head2, data2])    # in the page cache once this returns
    out.close()                               # the file cut to what was appended

Why. The recorder hands every segment of a run to the file as soon as the segment ends, so that a run
killed with SIGKILL leaves a log readable up to its last tick. With ``os.writev`` that is one system call
per tick of the tree; on the 2-vCPU machine the benchmarks run on a call costs about 4 us on its own but
16-18 us of the run's time (``benchmarks/tick_work_cost.py``, docs/recording.md "Cost"), the rest being
the simulator running slower after each entry into the kernel. A copy into a shared mapping of the file
is a ``memcpy``: the bytes are in the page cache when it returns, so a SIGKILL loses none of them, as with
a write (a power cut may lose either, the file not being synced).

How. :class:`MappedAppendFile` reserves the file's blocks a window at a time (``WINDOW_BYTES``) with
``posix_fallocate``, so that a full disk is an ``OSError`` when a window is added and never a SIGBUS when
the mapping is written; maps the window shared; and makes its pages writable at once
(``madvise(MADV_POPULATE_WRITE)``, Linux 5.14 and later; elsewhere by writing zeros into the window), so
that copying into it takes no page fault either. :meth:`close` cuts the file to the bytes appended. A
process killed before that leaves the rest of its last window as zero bytes after the last record:
:func:`iauv.tools.logcheck.content_size` is where a reader finds the end of such a file (a segment always
ends in its checkpoint's JSON text, never in a zero byte).

Where the file cannot be mapped (not a regular file, a file system without ``posix_fallocate``, a platform
without ``os.posix_fallocate``), :func:`open_append` returns a :class:`WritevFile`: the same interface,
one ``os.writev`` per batch. A mapped file that cannot reserve its next window (a disk with less than
``WINDOW_BYTES`` free) goes on the same way from there: it fails only where a write would.
"""

from __future__ import annotations

import mmap
import os
import stat
import sys
import weakref
from collections.abc import Sequence
from pathlib import Path

WINDOW_BYTES = 1 << 20          # grown 1 MiB at a time: a killed log's zero tail is below this
_IOV_MAX = 1024                 # the buffers one writev takes (POSIX's minimum for IOV_MAX)
_writev = getattr(os, "writev", None)
# madvise advice 23 on Linux (include/uapi/asm-generic/mman-common.h); Python 3.11 has no name for it.
_MADV_POPULATE_WRITE = getattr(mmap, "MADV_POPULATE_WRITE", 23 if sys.platform.startswith("linux") else None)


class _Writes:
    """One ``os.writev`` per batch (``os.write`` where there is no ``writev``) at the file's position."""

    def __init__(self, fd: int, path: Path) -> None:
        self.path = path
        self._fd = fd

    def append(self, parts: Sequence[bytes], size: int) -> None:
        """Write ``parts`` (``size`` bytes in all) at the file's position."""
        if _writev is not None and len(parts) <= _IOV_MAX:
            done = _writev(self._fd, parts)
            if done == size:
                return
            rest = b"".join(parts)[done:]
        else:
            rest = b"".join(parts)
        while rest:                             # a short write (a signal, a full disk): write the rest
            done = os.write(self._fd, rest)
            if done <= 0:
                raise OSError(f"cannot write to {self.path}")
            rest = rest[done:]


class WritevFile(_Writes):
    """Appends with one ``os.writev`` per batch (where the file cannot be mapped)."""

    mapped = False

    def __init__(self, fd: int, path: Path) -> None:
        super().__init__(fd, path)
        self._release = weakref.finalize(self, os.close, fd)    # dropped unclosed: no fd leak

    def close(self) -> None:
        self._release()


class _Tail:
    """What the mapped file and its finaliser share: the window mapped now and the bytes appended so far
    (the file's size once it is cut)."""

    __slots__ = ("window", "size")

    def __init__(self) -> None:
        self.window: mmap.mmap | None = None
        self.size = 0


def _finish_mapped(fd: int, tail: _Tail) -> None:
    # (Also the finaliser of a file dropped unclosed: no reference to the object itself.)
    if tail.window is not None:
        tail.window.close()
        tail.window = None
    try:
        os.ftruncate(fd, tail.size)
    finally:
        os.close(fd)


class MappedAppendFile:
    """Appends by copying into a shared mapping of the file (see the module docstring)."""

    mapped = True

    def __init__(self, fd: int, path: Path) -> None:
        self.path = path
        self._fd = fd
        self._tail = _Tail()                    # the window, and the file offset of the next byte appended
        self._base = 0                          # the file offset of the window's first byte
        self._end = 0                           # ... and of the byte after it
        self._writes: _Writes | None = None     # set once the file can grow no further window
        self._map(0)
        self._release = weakref.finalize(self, _finish_mapped, fd, self._tail)

    def _map(self, base: int) -> None:
        tail = self._tail
        if tail.window is not None:
            tail.window.close()
            tail.window = None
        os.posix_fallocate(self._fd, base, WINDOW_BYTES)     # ENOSPC here, not SIGBUS later
        window = mmap.mmap(self._fd, WINDOW_BYTES, flags=mmap.MAP_SHARED,
                           prot=mmap.PROT_READ | mmap.PROT_WRITE, offset=base)
        try:
            if _MADV_POPULATE_WRITE is None:
                raise OSError("no MADV_POPULATE_WRITE")
            window.madvise(_MADV_POPULATE_WRITE)
        except (OSError, ValueError):
            window[:] = bytes(WINDOW_BYTES)     # the pages faulted in now, all together
        tail.window = window
        self._base, self._end = base, base + WINDOW_BYTES

    def append(self, parts: Sequence[bytes], size: int) -> None:
        """Copy ``parts`` (``size`` bytes in all) to the end of the file."""
        tail = self._tail
        at, window, base = tail.size, tail.window, self._base
        if window is not None and at + size <= self._end:    # the usual case: the batch fits in the window
            for part in parts:
                n = len(part)
                window[at - base:at - base + n] = part
                at += n
            tail.size = at
            return
        if self._writes is not None:
            self._writes.append(parts, size)
            tail.size = at + size
            return
        for i, part in enumerate(parts):
            view = memoryview(part)
            while view:
                if at == self._end:
                    tail.size = at
                    try:
                        self._map(self._end)
                    except OSError:
                        # No room for another window (a disk nearly full, say): the rest goes to the file
                        # with writes, as where it cannot be mapped, until the disk itself is full.
                        self._write_from(at, [bytes(view), *parts[i + 1:]])
                        return
                    window, base = tail.window, self._base
                n = min(len(view), self._end - at)
                window[at - base:at - base + n] = view[:n]        # type: ignore[index]
                at += n
                view = view[n:]
        tail.size = at

    def _write_from(self, at: int, rest: Sequence[bytes]) -> None:
        os.ftruncate(self._fd, at)              # no reserved bytes after what was written
        os.lseek(self._fd, at, os.SEEK_SET)
        self._writes = _Writes(self._fd, self.path)
        size = sum(len(p) for p in rest)
        self._writes.append(rest, size)
        self._tail.size = at + size

    def close(self) -> None:
        """Unmap the window and cut the file to what was appended."""
        self._release()


def open_append(path: str | Path) -> WritevFile | MappedAppendFile:
    """A new, empty file at ``path`` to append to: mapped where possible (the module docstring)."""
    path = Path(path)
    binary = getattr(os, "O_BINARY", 0)
    if hasattr(os, "posix_fallocate"):
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_TRUNC | binary, 0o666)
        except OSError:
            fd = -1                             # e.g. a file one may write but not read: written below
        if fd >= 0:
            try:
                if not _is_regular(fd):
                    raise OSError("not a regular file")
                return MappedAppendFile(fd, path)
            except (OSError, ValueError):
                # Cannot be mapped here (a pipe, a device, a file system without fallocate or mmap).
                if _is_regular(fd):
                    os.ftruncate(fd, 0)         # what a failed window may have reserved
                return WritevFile(fd, path)
    return open_writev(path)


def open_writev(path: str | Path) -> WritevFile:
    """A new, empty file at ``path`` to append to with ``os.writev`` (never mapped)."""
    path = Path(path)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_BINARY", 0), 0o666)
    return WritevFile(fd, path)


def _is_regular(fd: int) -> bool:
    return stat.S_ISREG(os.fstat(fd).st_mode)
