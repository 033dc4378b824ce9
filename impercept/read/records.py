"""The record types, where readers have always found them (they live in impercept.records)."""

from __future__ import annotations

from impercept.records import Recording, Streams

__all__ = ["Recording", "Streams"]
