"""Reading an input file without trusting it (model and FRF files), and where the package keeps its own
files (`ros_home`).

A path may name a FIFO (whose open() blocks until a writer appears, and then ignores SIGINT),
/dev/zero (endless), a directory or a file far larger than any model. So the file is opened with
O_NONBLOCK, checked with fstat to be a regular file no larger than the cap, and read with a bound;
only then is it decoded or parsed. Problems raise `InputFileError` whose message names the file.
"""
from __future__ import annotations

import os
import stat
from pathlib import Path

__all__ = ["InputFileError", "check_regular_file", "read_regular_file", "decode_utf8", "ros_home"]


def ros_home() -> Path:
    """$ROS_HOME, defaulting to ~/.ros as ROS 2 does: the root of the package's own files
    (rotor_dynamics/boundaries, sessions, posteriors)."""
    return Path(os.environ.get("ROS_HOME") or os.path.join(os.path.expanduser("~"), ".ros"))

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


class InputFileError(ValueError):
    """An input file that cannot be read safely; the message is ``"<path>: <problem>"``."""

    def __init__(self, path, problem: str):
        self.path, self.problem = str(path), problem
        super().__init__(f"{path}: {problem}")


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def _open(path) -> int:
    try:
        # O_NONBLOCK: opening a FIFO for reading returns at once instead of waiting for a writer
        return os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InputFileError(path, "file not found") from None
    except OSError as exc:
        raise InputFileError(path, f"cannot read: {exc.strerror or exc}") from None


def _checked_size(fd: int, path, max_bytes: int, what: str) -> int:
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(path, f"{_kind(st.st_mode)}, not a regular file; a {what} must be a file")
    if st.st_size > max_bytes:
        raise InputFileError(path, f"{st.st_size} bytes is larger than the {max_bytes}-byte limit for a {what}")
    return st.st_size


def check_regular_file(path, max_bytes: int, what: str = "file") -> int:
    """The size in bytes of ``path`` if it is a regular file of at most ``max_bytes``; else
    InputFileError (for readers such as pyuff that open the path themselves)."""
    path = os.fspath(path)
    fd = _open(path)
    try:
        return _checked_size(fd, path, int(max_bytes), what)
    finally:
        os.close(fd)


def read_regular_file(path, max_bytes: int, what: str = "file") -> bytes:
    """The bytes of ``path``: a regular file of at most ``max_bytes`` (checked before reading, and the
    read itself stops one byte past the cap should the file grow meanwhile). InputFileError otherwise."""
    path = os.fspath(path)
    max_bytes = int(max_bytes)
    fd = _open(path)
    try:
        _checked_size(fd, path, max_bytes, what)
        chunks, total = [], 0
        while total <= max_bytes:
            try:
                chunk = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            except OSError as exc:
                raise InputFileError(path, f"cannot read: {exc.strerror or exc}") from None
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > max_bytes:
            raise InputFileError(path, f"grew past the {max_bytes}-byte limit for a {what} while being read")
        return b"".join(chunks)
    finally:
        os.close(fd)


def decode_utf8(data: bytes, path) -> str:
    """``data`` decoded as UTF-8 (a leading BOM dropped); InputFileError naming the file, the byte
    offset and the byte otherwise."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise InputFileError(path, f"not UTF-8 text: byte 0x{data[exc.start]:02x} at offset {exc.start} "
                                   f"(line {line})") from None
