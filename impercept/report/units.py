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
    "report_units",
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
    # the environment's stiffness per axis and along the contact normal (segment table)
    **{f"k_env_{ax}_{w}N_per_m": "N/m" for ax in ("xx", "yy", "zz", "normal") for w in ("", "band_")},
    **{f"normal_{a}": "1" for a in "xyz"},
    "k_normal_N_per_m": "N/m",
    "k_normal_band_N_per_m": "N/m",
    "normal_label": TEXT,
    # summary.csv's leading columns (then those of segments.csv)
    "log": TEXT,
    "source": TEXT,
    "status": TEXT,
    "error": TEXT,
    "warnings": TEXT,
}

SUMMARY_LEAD = ("log", "source", "status", "error", "warnings")
"""summary.csv's first columns, before those of segments.csv (impercept.batch.summary)."""

_AXES = ("x", "y", "z")
_SUFFIXES = (
    ("_N_per_m", "N/m"),
    ("_N_s_per_m", "N s/m"),
    ("_kg", "kg"),
    ("_s", "s"),
    ("_m", "m"),
    ("_N", "N"),
    ("_label", TEXT),
)
"""Units spelled in a column's name, for columns this table does not list yet."""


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
    try:
        return element_unit(name)
    except KeyError:
        pass
    for suffix, unit in _SUFFIXES:  # a newer column named by the convention (INTERFACE.md)
        if column.endswith(suffix):
            return unit
    raise KeyError(column)


def report_units(columns: Iterable[str]) -> dict[str, str | None]:
    """``{column: unit}`` for report.json: like column_units, but a column without a unit gets
    "unknown" instead of stopping the analysis (tests/test_units.py holds every column to a unit)."""
    out: dict[str, str | None] = {}
    for c in columns:
        try:
            out[c] = unit_of(c)
        except KeyError:
            out[c] = "unknown"
    return out


def column_units(columns: Iterable[str]) -> dict[str, str | None]:
    """``{column: unit}`` for these columns, in their order (KeyError for an unknown one)."""
    return {c: unit_of(c) for c in columns}
