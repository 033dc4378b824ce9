"""Estimator parameters (ALGORITHM.md names), their defaults, and how they are read.

Defaults are for a hand-guided arm logged at 100 Hz to 1 kHz with a small 6-axis sensor. They
were chosen by a grid search of the paper's on-line detection on 36 simulated weighing-machine
runs (12 seeds x hand speeds 0.75, 1, 1.3; ``impercept simulate weighing-machine``): every true
change within 0.15 s and no other detection on 35 of 36 runs, 144 of 144 changes found, 0 false.
Kv = 700 N/m is the value the paper's 312 -> 216 N/m implies. The half-life TH = 0.5 s (with U =
0.5, a 0.25 s window back to kappa) beat 0.05-0.3 s, which lose the spring's bottoming-out: a
window that slides past a change before e has exceeded 1 throughout it swallows the change.
S0 = 0.1 N, about sqrt(6) x the sensor noise in phi, keeps e defined on rigid contact.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from impercept.errors import ParameterError

__all__ = ["Params", "load_config", "parse_param_overrides"]


@dataclasses.dataclass(frozen=True)
class Params:
    """Design parameters of the estimator; names and units as in ALGORITHM.md.

    Kv: stiffness of the virtual soft effector [N/m]; ``inf`` switches it off.
    Bv: viscosity of the virtual soft effector [N s/m].
    TH: half-life of forgetting in time [s].
    XH: half-life of forgetting in space [m].
    A: size of the uncertainty ellipsoid and detection threshold [-].
    U: distance on the forgetting scale back to the reference instant kappa [-].
    S0: residual floor [N]; S + S0^2 I is used for bands and e. 0 is the paper.
    reseed: after a detection, re-seed R, Q, F with the samples kappa(k_c)+1 .. k_c.
    refine: build the final segments offline from the on-line detections (segment/refine.py);
        false: the segments are the paper's, cut at each on-line change instant.
    """

    Kv: float = 700.0
    Bv: float = 5.0
    TH: float = 0.5
    XH: float = 0.001
    A: float = 0.5
    U: float = 0.5
    S0: float = 0.1
    reseed: bool = False
    refine: bool = True

    def __post_init__(self) -> None:
        checks: list[tuple[str, bool, str]] = [
            ("Kv", self.Kv > 0, "a stiffness > 0 in N/m, or inf to switch the virtual effector off"),
            ("Bv", self.Bv >= 0 and math.isfinite(self.Bv), "a viscosity >= 0 in N s/m"),
            ("TH", self.TH > 0, "a half-life > 0 in s (inf: forget by distance only)"),
            ("XH", self.XH > 0, "a half-life > 0 in m (inf: forget by time only)"),
            ("A", self.A > 0 and math.isfinite(self.A), "a positive finite number"),
            ("U", self.U > 0 and math.isfinite(self.U), "a positive finite number"),
            ("S0", self.S0 >= 0 and math.isfinite(self.S0), "a force >= 0 in N (0 is the paper)"),
        ]
        for name, ok, expected in checks:
            value = getattr(self, name)
            if not ok or math.isnan(value):
                raise ParameterError(f"parameter {name}={value!r} is out of range: expected {expected}")
        if math.isinf(self.TH) and math.isinf(self.XH):
            raise ParameterError("parameters TH and XH are both inf: nothing would ever be weighted")

    def as_dict(self) -> dict[str, float | bool]:
        """The parameters by name, as written to report.json."""
        return dataclasses.asdict(self)

    def replace(self, **changes: Any) -> Params:
        """A copy with some parameters changed (validated again)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters") -> Params:
        """Parameters from a mapping of ALGORITHM.md names; unknown names are refused."""
        fields = {f.name: f for f in dataclasses.fields(cls)}
        kwargs: dict[str, Any] = {}
        for name, raw in values.items():
            if name not in fields:
                known = ", ".join(fields)
                raise ParameterError(f"{source}: unknown parameter {name!r}; known parameters: {known}")
            kwargs[name] = _coerce(name, raw, bool if name in {"reseed", "refine"} else float, source)
        return cls(**kwargs)


def _coerce(name: str, raw: Any, kind: type, source: str) -> float | bool:
    if kind is bool:
        if isinstance(raw, bool):
            return raw
        text = str(raw).strip().lower()
        if text in {"true", "1", "yes", "on"}:
            return True
        if text in {"false", "0", "no", "off"}:
            return False
        raise ParameterError(f"{source}: parameter {name}={raw!r} is not a boolean (use true or false)")
    if isinstance(raw, bool):
        raise ParameterError(f"{source}: parameter {name}={raw!r} must be a number")
    try:
        return float(raw)
    except (TypeError, ValueError):
        raise ParameterError(f"{source}: parameter {name}={raw!r} is not a number") from None


def parse_param_overrides(items: Iterable[str]) -> dict[str, str]:
    """``["Kv=700", "A=2"]`` from the command line into a mapping (values still text)."""
    out: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise ParameterError(f"--param {item!r} is not NAME=VALUE (for example --param Kv=700)")
        out[name.strip()] = value.strip()
    return out


def load_config(path: Path) -> dict[str, Any]:
    """Read a TOML config file; estimator parameters live in its ``[params]`` table.

    Example::

        [params]
        Kv = 700.0
        TH = 0.1
    """
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ParameterError(f"{path}: config file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML: {exc}") from None
    params = data.get("params", {})
    if not isinstance(params, dict):
        raise ParameterError(f"{path}: [params] must be a table of NAME = value")
    return data
