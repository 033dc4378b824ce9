"""Inputs -> logs: files, ROS 2 bag folders, folders of logs (searched recursively) and globs."""

from __future__ import annotations

import dataclasses
import glob
import os
from collections.abc import Iterator, Sequence
from pathlib import Path

from impercept.read.entry import safe_resolve

__all__ = ["LOG_SUFFIXES", "Discovery", "LogInput", "discover_logs", "is_ros2_bag"]

LOG_SUFFIXES = (".csv", ".mcap", ".bag", ".db3")
"""What a folder search or a glob picks up (besides ROS 2 bag folders)."""

_GLOB_CHARS = frozenset("*?[")


@dataclasses.dataclass(frozen=True)
class LogInput:
    """One log to analyse; ``error`` when an argument named nothing to analyse."""

    path: Path
    error: str | None = None


@dataclasses.dataclass(frozen=True)
class Discovery:
    logs: tuple[LogInput, ...]
    single: bool
    """The arguments named exactly one log (a file or a ROS 2 bag folder), not a folder or glob,
    or one argument named nothing to analyse."""


def is_ros2_bag(path: Path) -> bool:
    """A folder with metadata.yaml: one log, whatever else it holds."""
    return path.is_dir() and (path / "metadata.yaml").is_file()


def _is_candidate(path: Path) -> bool:
    """Whether a file met by a folder search or a glob is a log to analyse."""
    name = path.name.lower()
    return name.endswith(LOG_SUFFIXES) and not name.endswith(".truth.csv")


def _walk(top: Path, exclude: frozenset[Path]) -> Iterator[Path]:
    """Logs under ``top``, sorted; hidden entries, ``exclude`` (the output folder) and the files
    inside ROS 2 bag folders are left out. Entries with a log's name that are no log (a link
    loop, a pipe, a folder without logs) are yielded too: reading them says what they are."""
    if safe_resolve(top) in exclude:
        return
    for root, dirs, files in os.walk(top):
        here = Path(root)
        dirs[:] = sorted(d for d in dirs if not d.startswith(".") and safe_resolve(here / d) not in exclude)
        bags = [d for d in dirs if is_ros2_bag(here / d)]
        dirs[:] = [d for d in dirs if d not in bags]
        # a folder named like a log, holding none: one entry that fails with its reason
        empty = [d for d in dirs if _is_candidate(here / d) and not any(_walk(here / d, exclude))]
        dirs[:] = [d for d in dirs if d not in empty]
        found = [here / f for f in [*files, *empty] if not f.startswith(".") and _is_candidate(here / f)]
        yield from sorted([*found, *(here / b for b in bags)], key=lambda p: p.name)


def _in_bag(path: Path) -> Path | None:
    """The ROS 2 bag folder holding ``path``, if any."""
    return path.parent if is_ros2_bag(path.parent) else None


class _Collector:
    def __init__(self, exclude: Sequence[Path]) -> None:
        self.skip = frozenset(safe_resolve(p) for p in exclude)
        self.logs: list[LogInput] = []
        self.seen: set[Path] = set()

    def add(self, path: Path) -> None:
        key = safe_resolve(path)
        if key not in self.seen:
            self.seen.add(key)
            self.logs.append(LogInput(path))

    def add_folder(self, folder: Path) -> None:
        found = list(_walk(folder, self.skip))
        if not found:
            self.logs.append(
                LogInput(
                    folder,
                    f"{folder}: no logs in this folder (it has no metadata.yaml, so it is not a ROS 2 "
                    "bag; searched recursively for .csv, .mcap, .bag, .db3 files and ROS 2 bag folders)",
                )
            )
        for p in found:
            self.add(p)

    def add_glob(self, pattern: str) -> None:
        # glob.glob, not Path.glob: the pattern may be absolute or start with ..
        matches = sorted(glob.glob(pattern, recursive=True))  # noqa: PTH207
        if not matches:
            self.logs.append(LogInput(Path(pattern), f"{pattern}: no file or folder matches this pattern"))
        for m in map(Path, matches):
            bag = m if is_ros2_bag(m) else _in_bag(m)
            if bag is not None:
                self.add(bag)
            elif m.is_dir():
                if safe_resolve(m) not in self.skip:
                    self.add_folder(m)
            elif _is_candidate(m):
                self.add(m)


def discover_logs(args: Sequence[str | Path], exclude: Sequence[Path] = ()) -> Discovery:
    """Every log the arguments name, in argument order (folders and globs sorted), each once.

    A file named explicitly is a log whatever its suffix; a folder with metadata.yaml is one
    ROS 2 bag; any other folder is searched recursively for .csv, .mcap, .bag and .db3 files and
    ROS 2 bag folders (skipping ``*.truth.csv``, hidden entries and ``exclude``); an argument that
    does not exist and holds ``*``, ``?`` or ``[`` is expanded as a glob (``**`` recursive), so
    quoted globs work too (a match inside a ROS 2 bag folder stands for the bag). A path that
    does not exist is kept: reading it says so.
    """
    found = _Collector(exclude)
    single = len(args) == 1
    for arg in args:
        path = Path(arg)
        if not path.exists() and _GLOB_CHARS & set(str(arg)):
            single = False
            found.add_glob(str(arg))
        elif path.is_dir() and not is_ros2_bag(path):
            single = False
            found.add_folder(path)
        else:
            found.add(path)
    # one argument that names nothing to analyse fails alone, as a single log would
    nothing = len(args) == 1 and len(found.logs) == 1 and found.logs[0].error is not None
    return Discovery(tuple(found.logs), (single or nothing) and len(found.logs) == 1)
