"""Results as an MCAP file for Foxglove or PlotJuggler, on the input's own time axis.

Channels (JSON messages, each with a JSON schema):
  /impercept/estimate   one message per sample: e, valid, every element of Theta_I and its band
  /impercept/detection  one per on-line detection, at the detection instant
  /impercept/segment    one per segment, at its start: its span and labelled principal directions
  /impercept/phase      one per phase (free motion or contact), at its start (report/phases_out.py)
Log and publish times are the sample times in nanoseconds (plus the recording's time origin
when it has one), so the channels overlay the original recording.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mcap.writer import Writer

from impercept.estimate.model import ELEMENT_NAMES
from impercept.report.phases_out import PHASE_SCHEMA, write_phase_messages

if TYPE_CHECKING:
    from impercept.pipeline import Analysis

__all__ = ["write_results_mcap"]

_NUM = {"type": ["number", "null"]}


def _schema(title: str, properties: dict[str, Any]) -> bytes:
    return json.dumps({"title": title, "type": "object", "properties": properties}).encode()


ESTIMATE_SCHEMA = _schema(
    "impercept.Estimate",
    {
        "time_s": {"type": "number"},
        "e": _NUM,
        "valid": {"type": "boolean"},
        **{n: _NUM for n in ELEMENT_NAMES},
        **{f"{n}_band": _NUM for n in ELEMENT_NAMES},
    },
)
DETECTION_SCHEMA = _schema(
    "impercept.Detection", {"t_detected_s": {"type": "number"}, "t_change_s": {"type": "number"}}
)
SEGMENT_SCHEMA = _schema(
    "impercept.Segment",
    {
        "segment": {"type": "string"},
        "t_start_s": {"type": "number"},
        "t_end_s": {"type": "number"},
        "directions": {"type": "array", "items": {"type": "object"}},
    },
)


def _num(v: float) -> float | None:
    return None if math.isnan(v) else v


def write_results_mcap(analysis: Analysis, path: Path) -> Path:
    """Write the estimates, detections and segments of ``analysis`` to ``path``."""
    res = analysis.result
    origin_ns = int(analysis.recording.details.get("time_origin_ns", 0))

    def ns(t_s: float) -> int:
        return origin_ns + round(t_s * 1e9)

    with path.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="impercept")
        ids = {}
        for topic, title, schema in (
            ("/impercept/estimate", "impercept.Estimate", ESTIMATE_SCHEMA),
            ("/impercept/detection", "impercept.Detection", DETECTION_SCHEMA),
            ("/impercept/segment", "impercept.Segment", SEGMENT_SCHEMA),
            ("/impercept/phase", "impercept.Phase", PHASE_SCHEMA),
        ):
            sid = w.register_schema(name=title, encoding="jsonschema", data=schema)
            ids[topic] = w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        values = {n: res.element(n) for n in ELEMENT_NAMES}  # at the kept rows (every N-th sample)
        rows = res.sample_rows
        for j, (k, t) in enumerate(zip(rows.tolist(), res.time_s[rows].tolist(), strict=True)):
            msg: dict[str, Any] = {"time_s": t, "e": _num(float(res.e[k])), "valid": bool(res.valid[k])}
            for n, (val, band) in values.items():
                msg[n] = _num(float(val[j]))
                msg[f"{n}_band"] = _num(float(band[j]))
            w.add_message(
                ids["/impercept/estimate"],
                log_time=ns(t),
                publish_time=ns(t),
                data=json.dumps(msg).encode(),
                sequence=j,
            )
        det = res.detections
        for i, (td, tc) in enumerate(zip(det.t_detected_s.tolist(), det.t_change_s.tolist(), strict=True)):
            data = json.dumps({"t_detected_s": td, "t_change_s": tc}).encode()
            w.add_message(
                ids["/impercept/detection"], log_time=ns(td), publish_time=ns(td), data=data, sequence=i
            )
        for i, seg in enumerate(analysis.segments):
            doc = {
                "segment": seg.label,
                "t_start_s": seg.t_start_s,
                "t_end_s": seg.t_end_s,
                "directions": [d.as_dict() for d in seg.directions],
            }
            t0 = ns(seg.t_start_s)
            w.add_message(
                ids["/impercept/segment"],
                log_time=t0,
                publish_time=t0,
                data=json.dumps(doc).encode(),
                sequence=i,
            )
        write_phase_messages(w, ids["/impercept/phase"], analysis.phases, ns)
        w.finish()  # type: ignore[no-untyped-call]
    return path
