"""What a path names before any reader opens it: a file with data, a folder, or something that
cannot be a log (a symbolic link loop or one to nowhere, a named pipe, a socket, a device, an
empty or unreadable file), refused in one line that says which."""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

from impercept.errors import InputError

__all__ = ["check_entry", "link_chain", "safe_resolve"]


def link_chain(path: Path, limit: int = 40) -> list[str]:
    """The names a symbolic link leads through, ``path`` first, until one repeats, one is not a
    link, or ``limit`` links: ["a.csv", "b.csv", "a.csv"]."""
    names = [str(path)]
    seen = {path.absolute()}
    here = path.absolute()
    for _ in range(limit):
        try:
            target = here.readlink()
        except OSError:
            break
        here = Path(os.path.normpath(here.parent / target))  # lexically, as the link reads
        names.append(str(target))
        if here in seen:
            break
        seen.add(here)
    return names


def safe_resolve(path: Path) -> Path:
    """``path.resolve()``, or the absolute path where it cannot be resolved (a link loop)."""
    try:
        return path.resolve()
    except (OSError, RuntimeError):
        return path.absolute()


def check_entry(path: Path) -> None:
    """InputError unless ``path`` is a folder or a non-empty regular file this process can open."""
    try:
        st = path.stat()
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            chain = " -> ".join(link_chain(path))
            raise InputError(f"{path}: a loop of symbolic links ({chain}); point the link at a log") from None
        if exc.errno == errno.ENOENT and path.is_symlink():
            raise InputError(
                f"{path}: a symbolic link to {str(path.readlink())!r}, which does not exist"
            ) from None
        if exc.errno == errno.ENOENT:
            raise InputError(f"{path}: no such file or folder") from None
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
    mode = st.st_mode
    if stat.S_ISDIR(mode):
        return
    kind = (
        "a named pipe (FIFO)" if stat.S_ISFIFO(mode)
        else "a socket" if stat.S_ISSOCK(mode)
        else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
        else None
    )  # fmt: skip
    if kind is not None:
        raise InputError(f"{path}: {kind}, not a log file; impercept reads logs from regular files")
    if st.st_size == 0:
        raise InputError(f"{path}: empty file (0 bytes): nothing to analyse")
    try:
        with path.open("rb") as fh:
            fh.read(1)
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
