"""Search the parameters that segment a few labelled demonstrations best (``impercept tune``).

The logs are read once; each trial runs the estimator and the refinement on all of them and
scores the segment boundaries against the labelled change instants (segment/score.py: within
0.15 s of a change not already matched; near a stick/slip event neither way). The search is a
coordinate descent over multiplicative steps of each parameter (a parameter of this method
acts on a log scale: a half-life, a stiffness, a threshold), keeping the best pooled F1; ties go
to the smaller median |offset|, then to the parameters nearer the start. Usable from a notebook:

    from impercept.tuning import load_truth, tune
    best = tune([rec1, rec2], [truth1, truth2], Params(A=0.05))
    print(best.config_toml())
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from impercept.errors import InputError, ParameterError
from impercept.params import Params
from impercept.pipeline import analyze_recording
from impercept.read import Recording
from impercept.segment.score import Score, score_boundaries, total

__all__ = ["TUNED", "Truth", "TuneResult", "evaluate", "load_truth", "tune"]

TUNED = ("TH", "A", "U", "S0", "Kv", "XH")
"""The parameters searched by default, in the order of each sweep; the refinement's constants
are reachable too by dotted names (``tune(..., names=("refinement.MERGE_FACTOR", ...))``)."""
STEPS = (0.5, 0.7, 1.4, 2.0)
"""Multiplicative steps tried around the current value of each parameter."""


@dataclasses.dataclass(frozen=True)
class Truth:
    """Labelled change instants of one log [s]; ``neutral_s``: events that count neither way."""

    changes_s: tuple[float, ...]
    neutral_s: tuple[float, ...] = ()


def load_truth(path: Path) -> Truth:
    """A CSV with a header and a column ``t_s`` (or ``time_s``) of change instants [s]; an
    optional ``kind`` column marks rows ``stick-slip`` (or ``neutral``) as events that count
    neither way. ``impercept simulate`` writes such files (<name>.truth.csv)."""
    try:
        with Path(path).open(newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
    except FileNotFoundError:
        raise InputError(f"{path}: truth file not found") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{path}: cannot read the truth file: {exc}") from None
    if not rows:
        raise InputError(f"{path}: no change instants (expected a header with t_s, then one row per change)")
    columns = {c.strip().lower(): c for c in rows[0] if c is not None}
    time_col = columns.get("t_s") or columns.get("time_s")
    if time_col is None:
        raise InputError(f"{path}: no column t_s (columns: {', '.join(columns)}); one change instant per row")
    kind_col = columns.get("kind")
    changes: list[float] = []
    neutral: list[float] = []
    for line, row in enumerate(rows, start=2):
        text = (row.get(time_col) or "").strip()
        try:
            t = float(text)
        except ValueError:
            raise InputError(
                f"{path}: line {line}, column {time_col}: {text!r} is not a time in seconds"
            ) from None
        if not math.isfinite(t):
            raise InputError(f"{path}: line {line}, column {time_col}: {text!r} is not a finite time")
        kind = (row.get(kind_col) or "").strip().lower() if kind_col else ""
        (neutral if kind in {"stick-slip", "neutral"} else changes).append(t)
    return Truth(tuple(changes), tuple(neutral))


def evaluate(recordings: Sequence[Recording], truths: Sequence[Truth], params: Params) -> Score:
    """The pooled score of the refined segments of every log with these parameters."""
    scores = []
    for rec, truth in zip(recordings, truths, strict=True):
        starts = [s.t_start_s for s in analyze_recording(rec, params).segments[1:]]
        scores.append(score_boundaries(starts, truth.changes_s, truth.neutral_s))
    return total(scores)


@dataclasses.dataclass(frozen=True)
class TuneResult:
    """The best parameters found, their score, and the starting point's."""

    params: Params
    score: Score
    start: Params
    start_score: Score
    trials: int

    def config_toml(self) -> str:
        """A config file for ``impercept analyze --config``."""
        lines = [
            "# impercept tune: best F1 of the refined segments on the labelled logs",
            f"# F1 {self.start_score.f1:.3f} (start) -> {self.score.f1:.3f} in {self.trials} trials",
            "[params]",
        ]
        lines += [f"{name} = {_toml_float(float(self.params.get(name)))}" for name in TUNED]
        return "\n".join(lines) + "\n"


def _toml_float(v: float) -> str:
    if math.isinf(v):
        return "inf"
    return repr(float(f"{v:.4g}"))


def _key(score: Score, params: Params, start: Params) -> tuple[float, float, float]:
    """Higher is better: F1, then a smaller median |offset|, then nearness to the start."""
    off = score.median_abs_offset_s
    dist = sum(
        abs(math.log(float(params.get(n)) / float(start.get(n))))
        for n in TUNED
        if math.isfinite(params.get(n)) and math.isfinite(start.get(n)) and start.get(n) != 0
    )
    return (round(score.f1, 6), -(off if math.isfinite(off) else 1.0), -dist)


def tune(
    recordings: Sequence[Recording],
    truths: Sequence[Truth],
    start: Params | None = None,
    *,
    sweeps: int = 3,
    names: Sequence[str] = TUNED,
    progress: Callable[[int, float], None] | None = None,
) -> TuneResult:
    """Coordinate descent from ``start`` (default: the shipped defaults) over ``TUNED``.

    progress(trial, best F1 so far) is called after each trial.
    """
    if len(recordings) != len(truths) or not recordings:
        raise InputError("tune needs one truth per log, and at least one log")
    start = start or Params()
    best = start
    best_score = start_score = evaluate(recordings, truths, start)
    best_key = _key(best_score, best, start)
    trials = 1
    for _ in range(sweeps):
        improved = False
        for name in names:
            base = float(best.get(name))
            if not math.isfinite(base):
                continue
            for step in STEPS:
                try:
                    cand = best.replace(**{name: float(np.float64(base) * step)})
                except ParameterError:  # a step out of the parameter's range is skipped
                    continue
                score = evaluate(recordings, truths, cand)
                trials += 1
                key = _key(score, cand, start)
                if key > best_key:
                    best, best_score, best_key, improved = cand, score, key, True
                if progress is not None:
                    progress(trials, best_score.f1)
        if not improved:
            break
    return TuneResult(best, best_score, start, start_score, trials)
