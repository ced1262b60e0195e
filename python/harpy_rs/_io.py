"""Writing files the way careful tools do, for every writer of the package (results, figures,
animations, exports, sweeps):

- atomically: into a temporary file beside the target, flushed and fsynced, then ``os.replace``
  — a reader never sees a half-written file, and a crash or Ctrl-C leaves the old one;
- through a symlink to its target (the link stays a link), never onto a special file (a
  directory, a device, a FIFO, a socket): those are refused, naming the path;
- into missing parent directories, made as needed;
- with the mode a plain ``open`` would give a new file, or the mode of the file it replaces;
- leaving no temporary behind: removed on any exception or interrupt, and one left by a killed
  process is removed by the next write to the same path.

Errors name the path asked for, never the temporary file.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from . import _core

__all__ = ["atomic_open", "atomic_path", "atomic_write_text", "file_mode"]


def _read_umask() -> int:
    # Linux reports it without changing it; elsewhere it can only be read by setting it (once, at
    # import, before any thread of ours exists).
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _read_umask()

# Temporaries: ".<name>.<pid>.<random>.tmp" beside the target, the name cut so that the whole
# stays within a file system's 255 bytes.
_NAME_PART = 96


def _kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def atomic_path(path: str | os.PathLike[str]) -> Path:
    """The file a write of `path` replaces: the path itself, or the target of a symlink; refused
    (InvalidInputError naming `path`) when that exists and is not a regular file."""
    if os.fspath(path) == "":  # Path("") would be the current directory
        raise _core.InvalidInputError("path: expected a file name, got an empty path")
    target = Path(os.path.realpath(os.fspath(path))) if os.path.islink(path) else Path(os.fspath(path))
    try:
        st = os.stat(target)
    except FileNotFoundError:
        return target
    except NotADirectoryError:
        raise _core.InvalidInputError(
            f"{os.fspath(path)}: expected a path in a directory, got one under a file"
        ) from None
    if not stat.S_ISREG(st.st_mode):
        raise _core.InvalidInputError(
            f"{os.fspath(path)}: expected a regular file to replace (or a new one), got {_kind(st.st_mode)}"
        )
    return target


def file_mode(target: Path) -> int:
    """The mode a written file gets: that of the file it replaces, else a new file's."""
    try:
        return os.stat(target).st_mode & 0o777
    except FileNotFoundError:
        return 0o666 & ~_UMASK


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True  # someone else's, or it cannot be told: leave it
    return True


def _remove_stale(target: Path) -> None:
    """Removes temporaries of `target` left by processes that no longer exist."""
    prefix = f".{target.name[:_NAME_PART]}."
    with contextlib.suppress(OSError):
        for entry in os.scandir(target.parent):
            name = entry.name
            if not (name.startswith(prefix) and name.endswith(".tmp")):
                continue
            parts = name[len(prefix) :].split(".")
            if len(parts) >= 3 and parts[0].isdigit() and not _alive(int(parts[0])):
                with contextlib.suppress(OSError):
                    os.unlink(entry.path)


def _named(e: OSError, path: str | os.PathLike[str]) -> OSError:
    """The same error, naming the path asked for instead of a temporary file."""
    out = type(e)(e.errno or errno.EIO, e.strerror or str(e), os.fspath(path))
    return out


@contextlib.contextmanager
def atomic_temporary(path: str | os.PathLike[str], suffix: str = "") -> Iterator[Path]:
    """A temporary path beside `path`'s target for a writer that needs a file name (an encoder);
    moved onto the target when the block ends without an exception, removed otherwise."""
    target = atomic_path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        _remove_stale(target)
        fd, tmp = tempfile.mkstemp(
            prefix=f".{target.name[:_NAME_PART]}.{os.getpid()}.", suffix=f"{suffix}.tmp", dir=target.parent
        )
        os.close(fd)
    except OSError as e:
        raise _named(e, path) from None
    try:
        yield Path(tmp)
        os.chmod(tmp, file_mode(target))
        os.replace(tmp, target)
    except OSError as e:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise _named(e, path) from None
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "wb", **kwargs: Any) -> Iterator[IO[Any]]:
    """`open(path, mode)` for writing, atomically (see the module's doc)."""
    with atomic_temporary(path) as tmp, open(tmp, mode, **kwargs) as f:
        yield f
        f.flush()
        os.fsync(f.fileno())


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    with atomic_open(path, "w", encoding="utf-8") as f:
        f.write(text)
