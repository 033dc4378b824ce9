"""Result folder names: safe on any filesystem, inside OUTDIR whatever the input, never colliding.

A log's name is its file name without the extension (``demo.csv`` -> ``demo``), as for a single
log. Where names collide, parent folders are prepended (relative to the common parent of all
inputs, joined by ``__``: ``day1__demo``, ``day2__demo``); logs of one folder that differ only by
format get the format (``x-csv``, ``x-bag``); anything still equal (after sanitising, compared
case-insensitively) gets ``-2``, ``-3``, ... in order of the input paths. Names come from file
names only, never from the content (topic names) of a log.

A run never replaces another input's results: where OUTDIR already holds a folder of that name
with another log's results (``weighing-machine/`` from ``weighing-machine.mcap``, and now
``weighing-machine.bag``), or a folder that is not impercept's, the new log gets the next name the
same rules give (``weighing-machine-bag``, then ``-2``, ...); a folder of the same input is reused.
"""

from __future__ import annotations

import collections
import hashlib
import json
import os
import unicodedata
from collections.abc import Iterable, Sequence
from pathlib import Path

from impercept.batch.discover import LOG_SUFFIXES
from impercept.read.entry import safe_resolve

__all__ = ["JOIN", "MAX_NAME_BYTES", "apart_from_existing", "assign_names", "folder_input", "safe_name"]

JOIN = "__"
"""Between the folders and the file of a log's relative path, in a flattened name."""

MAX_NAME_BYTES = 120
"""Leaves room under the usual 255-byte limit for ``.NAME.XXXXXXXX.partial`` beside it."""

_KEEP = frozenset("-_.+")
_RESERVED = frozenset(
    ["con", "prn", "aux", "nul"] + [f"com{i}" for i in range(10)] + [f"lpt{i}" for i in range(10)]
)


def safe_name(text: str, max_bytes: int = MAX_NAME_BYTES) -> str:
    """One folder name from any text: unicode letters, digits and marks kept, ``-_.+`` kept,
    everything else (separators, spaces, controls, ``:*?"<>|``) as ``_``; no ``..``, no leading
    dot or dash, no trailing dot; at most ``max_bytes`` of UTF-8 (a cut name ends in a hash of
    the whole, so cut names stay distinct); never empty."""
    text = unicodedata.normalize("NFC", text)
    out = "".join(c if unicodedata.category(c)[0] in "LNM" or c in _KEEP else "_" for c in text)
    while ".." in out:
        out = out.replace("..", ".")
    out = out.lstrip(".-").rstrip(". ")
    if not out:
        out = "log"
    if out.split(".", 1)[0].lower() in _RESERVED:
        out = "_" + out
    if len(out.encode("utf-8")) > max_bytes:
        digest = hashlib.sha1(out.encode("utf-8")).hexdigest()[:8]
        cut = out
        while len(cut.encode("utf-8")) > max_bytes - 9:
            cut = cut[:-1]
        out = f"{cut.rstrip('. ')}-{digest}"
    return out


def _split_suffix(name: str, is_file: bool) -> tuple[str, str]:
    """``demo.csv`` -> (``demo``, ``csv``); a ROS 2 bag folder keeps its name (tag ``ros2``)."""
    if not is_file:
        return name, "ros2"
    lower = name.lower()
    for suffix in LOG_SUFFIXES:
        if lower.endswith(suffix) and len(name) > len(suffix):
            return name[: -len(suffix)], suffix[1:]
    stem, dot, ext = name.rpartition(".")
    return (stem, ext) if dot and stem else (name, "")


def _parts(paths: Sequence[Path]) -> list[list[str]]:
    """Each path's components below the common parent of all (absolute, ``..`` resolved)."""
    # normpath, not resolve(): a link keeps its own name
    absolute = [Path(os.path.normpath(Path(p).absolute())) for p in paths]
    if not absolute:
        return []
    common = Path(os.path.commonpath([str(p.parent) for p in absolute]))
    return [list(p.relative_to(common).parts) or [p.name] for p in absolute]


def _spread(
    groups: Iterable[list[int]],
    parts: list[list[str]],
    split: list[tuple[str, str]],
    depth: list[int],
    tagged: list[bool],
) -> bool:
    """One step apart for each group of equal names: prepend a folder where their folders
    differ, else add the format; whether anything changed."""
    changed = False
    for members in groups:
        if len(members) < 2:
            continue
        folders = {tuple(parts[i][:-1]) for i in members}
        for i in members:
            if len(folders) > 1 and depth[i] < len(parts[i]) - 1:
                depth[i] += 1
                changed = True
            elif len(folders) == 1 and not tagged[i] and split[i][1]:
                tagged[i] = True
                changed = True
    return changed


def assign_names(paths: Sequence[Path]) -> list[str]:
    """A distinct safe name for each log (module docstring), deterministic for the same inputs."""
    parts = _parts(paths)
    split = [_split_suffix(p[-1], not Path(path).is_dir()) for p, path in zip(parts, paths, strict=True)]
    depth = [0] * len(paths)
    tagged = [False] * len(paths)

    def name(i: int) -> str:
        stem, tag = split[i]
        last = f"{stem}-{tag}" if tagged[i] and tag else stem
        folders = parts[i][len(parts[i]) - 1 - depth[i] : -1]
        return safe_name(JOIN.join([*(safe_name(f) for f in folders), safe_name(last)]))

    for _ in range(4 * max((len(p) for p in parts), default=0) + 4):
        groups: dict[str, list[int]] = collections.defaultdict(list)
        for i in range(len(paths)):
            groups[name(i).casefold()].append(i)
        if not _spread(groups.values(), parts, split, depth, tagged):
            break

    names = [name(i) for i in range(len(paths))]
    used: set[str] = set()
    out = [""] * len(paths)
    for i in sorted(range(len(paths)), key=lambda i: (names[i].casefold(), str(paths[i]))):
        candidate, n = names[i], 1
        while candidate.casefold() in used:
            n += 1
            candidate = safe_name(f"{names[i]}-{n}")
        used.add(candidate.casefold())
        out[i] = candidate
    return out


def folder_input(folder: Path) -> str | None:
    """The absolute input path a result folder was made from (report.json's provenance, else
    its source); "" for a folder that is not an impercept result; None where nothing is there,
    or for a damaged result (its report.json unreadable): that one is ours to redo."""
    if not folder.exists():
        return None
    try:
        report = json.loads((folder / "report.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        ours = any((folder / f).is_file() for f in ("report.json", "segments.csv", "estimates.csv"))
        return None if ours else ""
    if not isinstance(report, dict):
        return None
    prov = report.get("provenance")
    if isinstance(prov, dict) and isinstance(prov.get("input"), str):
        return str(prov["input"])
    source = report.get("source")
    return str(safe_resolve(Path(source))) if isinstance(source, str) else None


def apart_from_existing(outdir: Path, paths: Sequence[Path], names: Sequence[str]) -> list[str]:
    """``names`` (from assign_names), each moved off a folder of OUTDIR that holds another
    input's results or is not impercept's (module docstring): first the format tag, then
    ``-2``, ``-3``, ...; a folder made from the same input keeps its name."""
    out = list(names)
    used = {n.casefold() for n in names}
    for i, (path, name) in enumerate(zip(paths, names, strict=True)):
        mine = str(safe_resolve(Path(path)))
        if (Path(outdir) / name).is_symlink():
            continue  # refused as it is (run.py: a link is never followed out of OUTDIR)
        held = folder_input(Path(outdir) / name)
        if held is None or held == mine:
            continue
        used.discard(name.casefold())
        tag = _split_suffix(Path(path).name, not Path(path).is_dir())[1]
        tagged = safe_name(f"{name}-{tag}") if tag and not name.endswith(f"-{tag}") else name
        candidates = [tagged] + [safe_name(f"{tagged}-{n}") for n in range(2, 10_000)]
        for candidate in candidates:
            if candidate.casefold() in used:
                continue
            held = folder_input(Path(outdir) / candidate)
            if held is None or held == mine:
                break
        out[i] = candidate
        used.add(candidate.casefold())
    return out
