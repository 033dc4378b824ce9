"""Read a results folder back (estimates.csv, report.json) for redrawing, without re-analysing."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from impercept.errors import InputError
from impercept.estimate.model import ELEMENT_NAMES
from impercept.report.figure import FigureData

__all__ = ["load_figure_data", "load_phases"]

REQUIRED = ("estimates.csv", "report.json")


def _not_results(folder: Path) -> InputError:
    inside = (
        sorted(p.name for p in folder.iterdir() if p.is_dir() and (p / "report.json").is_file())
        if folder.is_dir()
        else []
    )
    hint = f"; results folders inside it: {', '.join(inside)}" if inside else ""
    return InputError(
        f"{folder}: not an impercept results folder (it needs {' and '.join(REQUIRED)}, as "
        f"'impercept analyze LOG -o OUTDIR' writes into OUTDIR/<log name>/){hint}"
    )


def _read_estimates(path: Path) -> tuple[list[str], NDArray[np.float64]]:
    """Header and (R, C) table of estimates.csv, empty fields as NaN (Arrow's C++ reader: an
    hour of 100 Hz estimates reads in about a second)."""
    import pyarrow as pa  # noqa: PLC0415 - heavy; only when reading results back
    import pyarrow.csv as pacsv  # noqa: PLC0415

    try:
        table = pacsv.read_csv(path, convert_options=pacsv.ConvertOptions(strings_can_be_null=True))
    except pa.ArrowInvalid as exc:
        raise ValueError(str(exc).splitlines()[0]) from None
    header = [str(n) for n in table.column_names]
    cols = []
    for name in header:
        column = table.column(name)
        if not (
            pa.types.is_floating(column.type)
            or pa.types.is_integer(column.type)
            or pa.types.is_null(column.type)
        ):
            raise ValueError(f"{path.name}: column {name!r} is not numeric")
        cols.append(np.asarray(column.to_numpy(zero_copy_only=False), dtype=np.float64))
    n = table.num_rows
    return header, (np.column_stack(cols) if cols else np.zeros((n, 0)))


def load_figure_data(folder: Path) -> FigureData:
    """FigureData of a results folder written by ``impercept analyze``."""
    if not folder.is_dir() or not all((folder / n).is_file() for n in REQUIRED):
        raise _not_results(folder)
    try:
        report: dict[str, Any] = json.loads((folder / "report.json").read_text(encoding="utf-8"))
        header, table = _read_estimates(folder / "estimates.csv")
    except (OSError, ValueError) as exc:
        raise InputError(f"{folder}: cannot read the results: {exc}") from None
    col = {name: i for i, name in enumerate(header)}
    missing = [n for n in ("time_s", "prx_m", "fx_N", "e", *ELEMENT_NAMES) if n not in col]
    if missing:
        raise InputError(
            f"{folder / 'estimates.csv'}: missing column {missing[0]!r}; re-run impercept analyze"
        )
    elements = {n: (table[:, col[n]], table[:, col[f"{n}_band"]]) for n in ELEMENT_NAMES}
    det = report.get("detections", [])
    segs = [(s["segment"], float(s["t_start_s"]), float(s["t_end_s"])) for s in report.get("segments", [])]
    kv = float(report.get("parameters", {}).get("Kv", math.inf))
    return FigureData(
        time_s=table[:, col["time_s"]],
        p_r_m=table[:, [col["prx_m"], col["pry_m"], col["prz_m"]]],
        f_N=table[:, [col["fx_N"], col["fy_N"], col["fz_N"]]],
        e=table[:, col["e"]],
        elements=elements,
        t_detected_s=np.array([d["t_detected_s"] for d in det], dtype=np.float64),
        segments=segs,
        kv=kv,
        title=Path(str(report.get("source", folder.name))).name,
    )


def load_phases(folder: Path) -> list[dict[str, Any]]:
    """The phases report.json lists (analyze writes them; see segment/phases.py)."""
    try:
        report: dict[str, Any] = json.loads((folder / "report.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError(f"{folder / 'report.json'}: cannot read the results: {exc}") from None
    if "phases" not in report:
        raise InputError(
            f"{folder / 'report.json'}: no phases in it (written by an older impercept); "
            "re-run impercept analyze --force"
        )
    return [p for p in report["phases"] if isinstance(p, dict)]
