"""The unit of every column impercept writes, from one table: estimates.csv, segments.csv,
summary.csv, estimates.parquet's field metadata, report.json's ``units``, the figure's axis
labels and the units table of the docs all read it. Column names stay as users script against
them (INTERFACE.md); the units come beside them.

Units are SI, written as text: ``"N/m"``, ``"N s/m"``; ``"1"`` for a dimensionless number
(e, a direction's components, a count of samples); ``None`` for a text column (a label, a
status). ``motion`` is the forgetting scale's distance, the sum of du (ALGORITHM.md eq. 23):
one unit of it halves the weight of older samples, so its unit is the half-life.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

__all__ = [
    "ELEMENT_UNITS",
    "HALF_LIVES",
    "PARAMETER_UNITS",
    "SUMMARY_LEAD",
    "TEXT",
    "column_units",
    "element_unit",
    "unit_of",
]

TEXT = None
"""The unit of a text column: none."""

HALF_LIVES = "half-lives"
"""The forgetting scale's distance u (sum of du): the weight of older samples halves per unit."""

ELEMENT_UNITS: Mapping[str, str] = {"c": "N", "K": "N/m", "B": "N s/m", "M": "kg"}
"""Theta_I's rows by their letter (ALGORITHM.md: f = c + K p + B v + M a)."""

PARAMETER_UNITS: Mapping[str, str | None] = {
    "Kv": "N/m",
    "Bv": "N s/m",
    "TH": "s",
    "XH": "m",
    "A": "1",
    "U": HALF_LIVES,
    "S0": "N",
    "reseed": TEXT,
    "refine": TEXT,
    "TH_samples": "1",
}
"""The estimator's parameters (impercept.params.Params); booleans have no unit."""

_FIXED: Mapping[str, str | None] = {
    # estimates.csv
    "time_s": "s",
    **{f"{p}{a}_m": "m" for p in ("pr", "p") for a in "xyz"},
    **{f"f{a}_N": "N" for a in "xyz"},
    "e": "1",
    # segments.csv
    "segment": TEXT,
    "t_start_s": "s",
    "t_end_s": "s",
    "t_detected_s": "s",
    "n_samples": "1",
    "motion": HALF_LIVES,
    "t_end_estimate_s": "s",
    "t_best_s": "s",
    **{
        f"dir{d}_{what}": unit
        for d in (1, 2, 3)
        for what, unit in (
            ("x", "1"),
            ("y", "1"),
            ("z", "1"),
            ("k_N_per_m", "N/m"),
            ("band_N_per_m", "N/m"),
            ("label", TEXT),
            ("k_env_N_per_m", "N/m"),
        )
    },
    # summary.csv's leading columns (then those of segments.csv)
    "log": TEXT,
    "source": TEXT,
    "status": TEXT,
    "error": TEXT,
}

SUMMARY_LEAD = ("log", "source", "status", "error")
"""summary.csv's first columns, before those of segments.csv (impercept.batch.summary)."""

_AXES = ("x", "y", "z")


def element_unit(name: str) -> str:
    """The unit of an element of Theta_I (``K_xy``, ``c_z``, ...): by its letter."""
    letter, _, axes = name.partition("_")
    if letter not in ELEMENT_UNITS or not axes or any(a not in _AXES for a in axes):
        raise KeyError(name)
    if len(axes) != (1 if letter == "c" else 2):
        raise KeyError(name)
    return ELEMENT_UNITS[letter]


def unit_of(column: str) -> str | None:
    """The unit of a column written by impercept; KeyError for a column it does not write.

    Elements and their bands (``K_xx``, ``K_xx_band``), the on-line estimates of segments.csv
    (``end_K_xx``, ``best_K_xx_band``) carry the element's unit."""
    if column in _FIXED:
        return _FIXED[column]
    name = column.removesuffix("_band")
    for prefix in ("end_", "best_"):
        name = name.removeprefix(prefix)
    return element_unit(name)


def column_units(columns: Iterable[str]) -> dict[str, str | None]:
    """``{column: unit}`` for these columns, in their order (KeyError for an unknown one)."""
    return {c: unit_of(c) for c in columns}
