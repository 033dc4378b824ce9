"""Estimator parameters (ALGORITHM.md names), their defaults, and how they are read.

Defaults are for a hand-guided arm logged at 100 Hz to 1 kHz with a small 6-axis sensor, chosen
for the final (refined) segments on the scenario suite (impercept/simulate/scenarios.py: both
experiments, 24 takes each, environment 50-5000 N/m, hand speed and stiffness, noise, bias,
100-1000 Hz, 4000-64000 counts/rev; bench/bench_segmentation.py). Grid over TH 0.2-1.0 s,
U 0.35-0.7, A 0.35-0.7, Kv 700-3000 N/m, S0 0.05-0.2 N: TH = 0.3 s, U = 0.5, A = 0.5 gave the best
F1 on both families together (weighing machine 0.990, mousepad-sponge 0.941 with the refinement
of the time; TH = 0.5: 0.974 / 0.923; TH = 1: 0.923 / 0.829, too slow to follow a 1 s phase;
with the final refinement constants 0.990 / 0.962; there TH 0.25 / 0.35 gave 0.969 / 0.957 and
0.984 / 0.941, A 0.4 / 0.6 0.985 / 0.946 and 0.979 / 0.934, U 0.4 / 0.6 0.974 / 0.957 and
0.974 / 0.946). Kv = 700 N/m is what the paper's
312 -> 216 N/m implies, and beat 1500 and 3000 (a stiffer virtual effector makes the hand's own
compliance look like the environment's; 3000: 0.918 / 0.908). S0 = 0.1 N, about sqrt(6) x 2 x
the sensor noise in phi, keeps e defined on rigid contact; deriving it from each log's noise
(2 x the MAD of the force's second difference) did worse (0.964 / 0.908), so it stays fixed and
the measured noise is reported (report.json "data"). XH = 1 mm hardly matters: du is capped by
T/TH for any motion faster than XH/TH (3 mm/s), and the virtual position always moves that fast.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from impercept.errors import ParameterError

__all__ = ["Params", "PhaseParams", "RefineParams", "load_config", "parse_param_overrides"]


@dataclasses.dataclass(frozen=True)
class RefineParams:
    """The offline refinement's constants (segment/refine.py, segment/contrast.py), in one place.

    Reachable as ``--param refinement.NAME=VALUE``, as ``[params.refinement]`` in a config file
    and by ``tune`` (dotted names, e.g. "refinement.MERGE_FACTOR"). The defaults were chosen on
    simulator A's tuning split only (docs/segmentation.md, bench/bench_segmentation.py).

    LOOSE_E: candidates also where e > LOOSE_E (instead of 1) held for one U-window.
    MERGE_FACTOR: neighbours may merge when their contrast is at most this.
    SECOND_MINIMUM: a second placement-cost minimum within this fraction of the cost's range
        becomes a candidate too.
    PLACE_WINDOW_U, FINAL_WINDOW_U: a candidate (first placement) / a boundary after merging
        moves within this many U of forgetting distance.
    ROUNDS: merge-and-place rounds at most.
    MIN_SEGMENT_U: a segment spans at least this fraction of U of forgetting distance.
    RELATIVE_CHANGE: a different constraint changes the environment's stiffness along some
        direction by more than this fraction of the stiffer value.
    MOTION_POWER: a stiffness difference's standard error is band / motion^(MOTION_POWER / 2).
    PASSIVITY: a side's standard error is at least this many times its passivity defect.
    FORCE_JUMP: two models that disagree about the force at their boundary by more than this
        fraction of the log's force scale are different constraints.
    FORCE_SCALE_PERCENTILE: the log's force scale is this percentile of |f - median f| [%].
    DETERMINED: a fit is determined along a direction when the band of its stiffness there is at
        most this fraction of Kv (of the stiffer side's |k| without a virtual effector); where the
        merged fit or either side is not, along the direction that changed most or along any
        principal direction of the merged fit, a boundary the on-line test found is kept.
    LR_ALPHA: nominal false-boundary rate of the stiffness likelihood-ratio test
        (segment/evidence.py); its threshold is the calibrated null quantile at this level;
        0 (the default): the test keeps no boundary, its statistic is still reported (on A's
        tuning split it kept false boundaries: F1 0.941 / 0.918 at 0.01 against 0.990 / 0.936).
    PLACE_ALPHA: a boundary moves from where it is to the placement cost's minimum only when the
        cost's drop (a likelihood ratio, scaled to the effective rows) exceeds the chi2(1)
        quantile at this level; 0: it always moves (on A's tuning split 0.01 gave F1 0.990 / 0.946
        against 0.990 / 0.935 for 0, and 0.980 / 0.946 for 0.001).
    LR_ROWS_PER_U: effective independent rows per unit of forgetting distance, which scales the
        likelihood ratios of autocorrelated rows to chi-square ones (60: calibrated on stationary
        simulated data, tests/test_evidence.py); 0: scale by the log's residual correlation time
        instead (``evidence.residual_tau``: no constant; on A's tuning split it kept placements
        at the on-line instants, weighing machine 0.939 against 0.990).
    PASSIVE_DETERMINED: 1: a side that is not passive (a principal stiffness negative beyond its
        band) counts as not determined, so an on-line boundary next to it is kept (its stiffness
        is not the environment's, so it is no evidence of one constraint); 0 (the default): bands
        only. On A's tuning split both gave 0.990 / 0.946; on the real demonstrations 1 keeps a
        hand's strokes apart (rim-4: 7 boundaries around its contact against 4, 4 inside it
        against tests/test_real_demos.py's 3), so it stays off.
    PHASE_CUTS: 1 (the default): the final segments are cut at each contact phase's onset and
        release (segment/phase_cuts.py: a contact's edge is a constraint change, so no segment
        straddles one); 0: not.
    PHASE_SNAP_S: a boundary within this many seconds of a contact phase's edge moves onto it
        instead of a new boundary being added beside it [s].
    PHASE_ROUNDS: cut rounds at most (the cut segments' phases are found again, and cut again
        where an edge moved).
    PHASE_MERGE: 1 (the default): after the cuts, the boundaries inside each contact (its edges
        excepted) are judged again by the refinement's merge test with the stiffness contrast
        along the contact frame (the normals and two tangents: segment/refine.contact_frame),
        and dropped where it finds no reason to keep them (segment/phase_cuts.py: a stroke
        turning changes friction's coupling of push to tangent, not the surface). On the
        simulated hand-guided wiping seeds 0-23 it gives 4.4 boundaries per contact against 4.9,
        edges 114 of 116 either way; A's tuning split and simulator B keep their F1 (along the
        normals alone: 4.0 per contact, but the mousepad-sponge sample log loses its sponge
        contact, met sideways); 0: not.
    CONTRAST_ALONG_NORMALS: 1: the stiffness contrast is judged along the two sides' contact
        normals (the directions of their mean forces) instead of their principal directions, so
        that a change of friction alone (stick and slip, bristles' pre-sliding stiffness, all in
        the tangent plane) keeps no boundary; 0 (the default): principal directions, because a
        contact met sideways (a sponge beside the pad) changes the stiffness in the tangent plane
        of the contact already made. On A's tuning split and simulator B, 1 gives the weighing
        machine F1 1.000 / 0.970 against 0.990 / 0.941 and the mousepad-sponge 0.814 / 0.780
        against 0.946 / 0.920.
    CONTINUOUS_PLACEMENT: 1: a boundary is placed where two models that predict the same force
        there fit best (segment/placement.py: a contact met through any compliance, a spring
        bottoming out, stick and slip keep the force continuous, so the split sits at a soft
        contact's onset rather than where its force has grown); 0 (the default): the two models
        are free (an impact on a plate with mass makes the force jump). On A's tuning split and
        simulator B, 1 gives the weighing machine F1 0.948 / 0.923 against 0.990 / 0.941 and the
        mousepad-sponge 0.979 / 0.885 against 0.946 / 0.920.
    STICK_MERGE: 1 (the default): after the last round, the boundaries are judged once more with
        the stiffness contrast along the two sides' contact normals and those principal
        directions along which the stiffer side is not rigid and determined
        (segment/refine.slip_directions), and merged where nothing is left to keep them: friction
        sticking holds the tip tangentially as a rigid constraint would and sliding frees it, so
        stick and slip on one surface change the stiffness along such a direction alone, while a
        contact gained or lost changes it along its normal, and a soft contact met sideways is
        not rigid; only where both sides touch something (their largest principal stiffness
        beyond its band: a tip stuck after free motion is a contact gained). Once at the end,
        not in every round: merged first, a surface's stick and slip
        pieces blend into a tangential stiffness a soft sponge met sideways no longer differs
        from (in every round: mousepad-sponge A tuned-on 0.899). On A's tuning split and
        simulator B, 1 gives the weighing machine F1 1.000 / 0.970 against 0.990 / 0.941 and the
        mousepad-sponge 0.946 / 0.939 against 0.946 / 0.920; the real demonstrations' table is
        unchanged. A rigid wall met sideways while pushing on a surface is merged too unless its
        force turns the contact normal; 0: not.
    FENCED_PLACEMENT: 1 (the default): after a merge, each side's model of a boundary's placement
        is fitted only up to the nearest boundary the refinement had before that merge lying
        beyond PLACE_WINDOW_U of it (segment/refine.fit_edges), not over the whole merged
        segment: a merge judges two stretches one constraint by their stiffness contrast, not one
        linear model (a tip sticks and slides in one contact, a hysteretic sponge pushes and
        releases), and a model averaged over such regimes fits the rows next to the boundary
        worse than the other side's (mousepad-sponge B seed 7102: the sponge met at 2.49 s was
        moved to 2.64 s, the window's edge, by a right-hand model over 2.49-4.01 s whose stick
        episodes start at 2.82 s). No new constant: the fences and reach are the refinement's
        own. Inside one contact it places a boundary where the local models differ most (a
        wiping push's ramp ends), which the merge within contacts judges along each side's
        stiffest left eigenvector of K in the friction cone (refine._Segments.frame_normals), not
        along the mean force, where friction's coupling of the push to the stroke's tangent
        shows. On A's tuning split and simulator B, 1 gives the weighing machine F1 1.000 / 0.970
        (unchanged) and the mousepad-sponge 0.957 / 0.959 against 0.946 / 0.939; 0: the merged
        segments.
    SLIDE_MERGE: 1 (the default): inside a contact (PHASE_MERGE's boundaries), a boundary whose
        two sides are one sliding contact is judged along their normals alone (segment/sliding.py):
        where one Coulomb law f_t = c_t + (mu f_n + d) u, fitted over both sides, explains each
        side's tangential force (wiping circles, a raster's strokes and reversals), the stiffness
        contrast is taken along each side's friction-free force axis, the force jump along their
        mean, and an on-line boundary is kept where a side is not determined along them; 0: not.
        On the simulated hand-guided wiping seeds 0-23 it gives 2.5 boundaries per contact (at
        most 6 around one) against 4.3 (9), edges 114 of 116 either way; on the rastering seeds
        0-11 7.3 (51, a contact the phases split) against 40.5 (69). Every bench_segmentation F1
        is unchanged.
    SLIDE_SHARE: one Coulomb law explains a sliding contact's tangential force when its mean
        squared residual on each side is at most 1 - SLIDE_SHARE of the tangential force's
        variance over both sides (chosen on the simulated hand-guided seeds, where wiping's
        boundaries explain 0.9-1; on the development sets, A's tuning split and B, no boundary
        reaches 0.9: at most 0.67, mousepad-sponge A tuned-on, whose segments stay bit for bit).
    SLIDE_SPEED: below this tangential speed the tip is not sliding: the sliding direction u =
        v_t / sqrt(|v_t|^2 + SLIDE_SPEED^2) fades to 0 [m/s].
    """

    LOOSE_E: float = 0.5
    MERGE_FACTOR: float = 1.0
    SECOND_MINIMUM: float = 0.5
    PLACE_WINDOW_U: float = 2.0
    FINAL_WINDOW_U: float = 1.0
    ROUNDS: float = 2.0
    MIN_SEGMENT_U: float = 0.25
    RELATIVE_CHANGE: float = 0.5
    MOTION_POWER: float = 1.0
    PASSIVITY: float = 2.0
    FORCE_JUMP: float = 0.3
    FORCE_SCALE_PERCENTILE: float = 98.0
    DETERMINED: float = 0.5
    LR_ALPHA: float = 0.0
    PLACE_ALPHA: float = 0.01
    PASSIVE_DETERMINED: float = 0.0
    LR_ROWS_PER_U: float = 60.0
    PHASE_CUTS: float = 1.0
    PHASE_SNAP_S: float = 0.3
    PHASE_ROUNDS: float = 3.0
    PHASE_MERGE: float = 1.0
    CONTRAST_ALONG_NORMALS: float = 0.0
    CONTINUOUS_PLACEMENT: float = 0.0
    STICK_MERGE: float = 1.0
    FENCED_PLACEMENT: float = 1.0
    SLIDE_MERGE: float = 1.0
    SLIDE_SHARE: float = 0.9
    SLIDE_SPEED: float = 0.005

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ParameterError(
                    f"parameter refinement.{f.name}={value!r} is out of range: "
                    "expected a finite number >= 0"
                )
        if not 0 <= self.LR_ALPHA < 1:
            raise ParameterError(
                f"parameter refinement.LR_ALPHA={self.LR_ALPHA!r} is out of range: expected 0 <= LR_ALPHA < 1"
            )
        if not 0 < self.FORCE_SCALE_PERCENTILE <= 100:
            raise ParameterError(
                f"parameter refinement.FORCE_SCALE_PERCENTILE={self.FORCE_SCALE_PERCENTILE!r} "
                "is out of range: expected 0 < p <= 100"
            )


@dataclasses.dataclass(frozen=True)
class PhaseParams:
    """The constants of phase grouping (segment/phases.py), in one place.

    Reachable as ``--param phases.NAME=VALUE``, as ``[params.phases]`` in a config file and by
    ``tune`` (dotted names). The defaults were chosen on simulator A's tuning split and the
    simulated hand-guided wiping demonstrations (simulate/hand_wiping.py, seeds 0-23) only."""

    contact_fraction: float = 0.05
    """A segment is in contact when its median normal force exceeds this fraction of the log's
    force scale (98th percentile of |f - free level|) ..."""
    contact_sigmas: float = 10.0
    """... and this many force-noise standard deviations along the normal ..."""
    contact_spread: float = 4.0
    """... and this many robust spreads (1.4826 MAD) of the force in the free-level segment."""
    edge_sigmas: float = 5.0
    """An edge is where the normal force comes within this many noise sigma of the free level ..."""
    edge_spread: float = 4.0
    """... or within this many robust spreads (1.4826 MAD) of the free phase's own normal force."""
    level_spread: float = 3.0
    """... and never tighter than this many times the free level's own variation over the log
    (the largest |median f - f0| of a free run of segments, without level_skip_s at its ends):
    a hand-held tool's sensor offset moves by newtons as the tool tilts, so its free level is
    known no better; a segment is in contact only beyond it too. 0: off."""
    edge_window_s: float = 1.0
    """An edge is searched this far [s] outside the contact's first/last segment boundary."""
    local_level_s: float = 1.0
    """The free level an edge is refined against is the median normal force over this long [s]
    beyond the force's crossing of half the contact's mean (leaving level_skip_s of ramp out),
    within the search, where the contact has no free phase on that side: where the force has
    come down to, whatever the sensor's offset there (a hand tilts the tool). 0: the free-level
    segment's level, as where it has one."""
    level_skip_s: float = 0.3
    """The free level is taken from the free phase without its last/first this many seconds
    next to the contact (where a late boundary leaves part of the ramp)."""
    min_lift_s: float = 0.5
    """A contact is cut in two where its normal force stays at the free level this long [s] ..."""
    lift_share: float = 0.2
    """... the free level there known no better than this share of the contact's mean normal
    force (the tool's offset shifts as the hand lifts and tilts it)."""
    kind_share: float = 0.1
    """A stiffness kind counts for a phase's kind when its segments hold this share of the
    phase's determined samples."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ParameterError(
                    f"parameter phases.{f.name}={value!r} is out of range: expected a finite number >= 0"
                )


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
    TH_samples: a half-life spans at least this many samples (``for_period``); 0: TH as given.
    refinement: the offline refinement's constants (``RefineParams``), by dotted names
        ("refinement.MERGE_FACTOR").
    phases: the contact phases' constants (``PhaseParams``), by dotted names
        ("phases.level_spread").
    """

    Kv: float = 700.0
    Bv: float = 5.0
    TH: float = 0.3
    XH: float = 0.001
    A: float = 0.5
    U: float = 0.5
    S0: float = 0.1
    reseed: bool = False
    refine: bool = True
    TH_samples: float = 50.0
    refinement: RefineParams = RefineParams()
    phases: PhaseParams = PhaseParams()

    def for_period(self, period_s: float) -> tuple[Params, dict[str, Any]]:
        """The parameters used for a log of this sample period, and what was derived from it.

        A half-life of forgetting spans at least TH_samples samples (TH >= TH_samples * T): the
        30 unknowns of Theta need that many rows, and at the suite's rates (>= 100 Hz) TH = 0.3 s
        already gives 30-300; a 74 Hz demonstration gets 0.68 s. TH_samples = 0 disables it.
        """
        floor = self.TH_samples * period_s
        if not floor > self.TH:
            return self, {}
        why = f"TH raised from {self.TH:g} s to {floor:g} s: {self.TH_samples:g} samples of {period_s:g} s"
        return self.replace(TH=floor), {"TH": floor, "reason": why}

    def __post_init__(self) -> None:
        checks: list[tuple[str, bool, str]] = [
            ("Kv", self.Kv > 0, "a stiffness > 0 in N/m, or inf to switch the virtual effector off"),
            ("Bv", self.Bv >= 0 and math.isfinite(self.Bv), "a viscosity >= 0 in N s/m"),
            ("TH", self.TH > 0, "a half-life > 0 in s (inf: forget by distance only)"),
            ("XH", self.XH > 0, "a half-life > 0 in m (inf: forget by time only)"),
            ("A", self.A > 0 and math.isfinite(self.A), "a positive finite number"),
            ("U", self.U > 0 and math.isfinite(self.U), "a positive finite number"),
            ("S0", self.S0 >= 0 and math.isfinite(self.S0), "a force >= 0 in N (0 is the paper)"),
            ("TH_samples", self.TH_samples >= 0 and math.isfinite(self.TH_samples), "a count >= 0"),
        ]
        for name, ok, expected in checks:
            value = getattr(self, name)
            if not ok or math.isnan(value):
                raise ParameterError(f"parameter {name}={value!r} is out of range: expected {expected}")
        if math.isinf(self.TH) and math.isinf(self.XH):
            raise ParameterError("parameters TH and XH are both inf: nothing would ever be weighted")

    def as_dict(self) -> dict[str, float | bool]:
        """The parameters by name, as written to report.json (the refinement's as
        "refinement.NAME", the phases' as "phases.NAME"); ``from_mapping`` reads it back."""
        out: dict[str, float | bool] = {
            f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in _GROUPS
        }
        for group, kind in _GROUPS.items():
            for f in dataclasses.fields(kind):
                out[f"{group}.{f.name}"] = getattr(getattr(self, group), f.name)
        return out

    def get(self, name: str) -> float | bool:
        """A parameter by name, the refinement's by "refinement.NAME", the phases' by "phases.NAME"."""
        head, dot, tail = name.partition(".")
        if dot:
            return float(getattr(getattr(self, head), tail))
        value: float | bool = getattr(self, name)
        return value

    def replace(self, **changes: Any) -> Params:
        """A copy with some parameters changed (validated again); "refinement.NAME" and
        "phases.NAME" keys (pass them as ``**{"refinement.NAME": v}``) change one constant of
        the group."""
        plain = {k: v for k, v in changes.items() if k.partition(".")[0] not in _GROUPS}
        for group in _GROUPS:
            dotted = {k.partition(".")[2]: v for k, v in changes.items() if k.startswith(group + ".")}
            if dotted:
                plain[group] = dataclasses.replace(plain.get(group, getattr(self, group)), **dotted)
        return dataclasses.replace(self, **plain)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters") -> Params:
        """Parameters from a mapping of ALGORITHM.md names; unknown names are refused."""
        fields = {f.name: f for f in dataclasses.fields(cls) if f.name not in _GROUPS}
        group_fields = {g: [f.name for f in dataclasses.fields(k)] for g, k in _GROUPS.items()}
        flat: dict[str, Any] = {}
        for name, raw in values.items():
            if name in _GROUPS and isinstance(raw, Mapping):  # [params.refinement] in TOML
                flat.update({f"{name}.{k}": v for k, v in raw.items()})
            else:
                flat[name] = raw
        kwargs: dict[str, Any] = {}
        grouped: dict[str, dict[str, Any]] = {}
        for name, raw in flat.items():
            head, dot, tail = name.partition(".")
            if dot and tail in group_fields.get(head, ()):
                grouped.setdefault(head, {})[tail] = _coerce(name, raw, float, source)
                continue
            if name not in fields:
                dotted = [f"{g}.{r}" for g, names in group_fields.items() for r in names]
                known = ", ".join([*fields, *dotted])
                raise ParameterError(f"{source}: unknown parameter {name!r}; known parameters: {known}")
            kwargs[name] = _coerce(name, raw, bool if name in {"reseed", "refine"} else float, source)
        for group, values_of in grouped.items():
            kwargs[group] = _GROUPS[group](**values_of)
        return cls(**kwargs)


_GROUPS: dict[str, type[RefineParams] | type[PhaseParams]] = {
    "refinement": RefineParams,
    "phases": PhaseParams,
}
"""The parameter groups reachable by dotted names: group name -> its dataclass."""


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
