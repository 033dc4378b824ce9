"""Warnings: what a user must know about a result that was still produced.

A warning is part of the result. Each is one :class:`Note` (a short stable ``code``, a one-line
``message`` naming the file and the place, and that place as ``where``), kept in a reading's
``details["warnings"]`` list and from there written to report.json ``warnings``, to the
``warnings`` column of summary.csv and, one line each, to stderr. Warnings never change the exit
status (0); failures are exceptions (impercept.errors) and exit 1.

Any stage adds one with :func:`add_warning`::

    from impercept.notes import add_warning
    add_warning(streams.details, "stamps-reordered",
                f"{path}: topic '/ft': 3 messages arrived after a later-stamped one; taken in stamp order",
                where="/ft")

and reads them back, whatever wrote them, with :func:`warnings_of` (plain strings put there by
older code count as notes of code ``"warning"``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, MutableMapping
from typing import Any

__all__ = ["WARNINGS_KEY", "Note", "add_warning", "warnings_of", "with_warnings"]

WARNINGS_KEY = "warnings"
"""The key of a details mapping (Streams.details, Recording.details) that holds its notes."""


@dataclasses.dataclass(frozen=True)
class Note:
    """One warning.

    code: short, stable, kebab-case kind (``stamps-reordered``, ``container-damaged``,
        ``force-stuck``, ...): what a script filters on.
    message: one line for a person, naming the file and the place, saying what was done.
    where: the place alone (a file, topic, column, message or line), "" when the whole log.
    """

    code: str
    message: str
    where: str = ""

    def __post_init__(self) -> None:
        if "\n" in self.message:  # one line each on stderr and in summary.csv
            object.__setattr__(self, "message", " ".join(self.message.split()))

    def __str__(self) -> str:
        return self.message

    def as_dict(self) -> dict[str, str]:
        """As report.json keeps it."""
        return {"code": self.code, "message": self.message, "where": self.where}

    @classmethod
    def of(cls, value: Note | str | Mapping[str, Any]) -> Note:
        """A note from a Note, a plain message, or its report.json form."""
        if isinstance(value, Note):
            return value
        if isinstance(value, str):
            return cls("warning", value)
        return cls(str(value.get("code", "warning")), str(value["message"]), str(value.get("where", "")))


def add_warning(details: MutableMapping[str, Any], code: str, message: str, where: str = "") -> Note:
    """Append a warning to ``details["warnings"]`` (created if absent); returns it."""
    note = Note(code, message, where)
    details[WARNINGS_KEY] = [*details.get(WARNINGS_KEY, []), note]
    return note


def warnings_of(details: Mapping[str, Any]) -> tuple[Note, ...]:
    """The warnings kept in ``details``, in the order they were added."""
    return tuple(Note.of(v) for v in details.get(WARNINGS_KEY, ()) or ())


def with_warnings(details: Mapping[str, Any], notes: tuple[Note, ...] | list[Note]) -> dict[str, Any]:
    """A copy of ``details`` with ``notes`` appended to its warnings."""
    out = dict(details)
    if notes:
        out[WARNINGS_KEY] = [*warnings_of(details), *notes]
    return out
