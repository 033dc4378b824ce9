"""A damaged container is never read silently: salvaged in order up to the damage with a warning
saying where the data stop and how many messages were read (the data equal to the intact file's
prefix), or refused in one line.

The damaged files are written here from the intact sample logs; where the data should stop is
derived from the intact file's layout as the mcap library reads it (its chunk indexes and the
messages in each chunk), not from impercept's scanner.
"""

from __future__ import annotations

import json
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader, breakup_chunk
from test_cli import run

from impercept.errors import InputError
from impercept.read import Recording, read_log

SAMPLES = ROOT / "sample_logs"
JSON_MCAP = SAMPLES / "weighing-machine.mcap"  # written by the mcap library: CRCs everywhere
CDR_MCAP = SAMPLES / "weighing-machine-ros2.mcap"  # written by rosbags: no CRCs
BAG = SAMPLES / "weighing-machine-ros2"


def _chunks(path: Path) -> list[tuple[int, int, int]]:
    """(start offset, record length, messages) of each chunk, in file order, from the summary's
    chunk indexes and the chunks' own records (the mcap library's reading of the intact file)."""
    with path.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None
    with path.open("rb") as fh:
        counts = [
            sum(1 for r in breakup_chunk(c) if type(r).__name__ == "Message")
            for c in StreamReader(fh, emit_chunks=True).records
            if isinstance(c, Chunk)
        ]
    indexes = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(indexes) == len(counts) >= 2
    return [(c.chunk_start_offset, c.chunk_length, n) for c, n in zip(indexes, counts, strict=True)]


def _footer_at(data: bytes) -> int:
    at = len(data) - 8 - 29  # the Footer record (opcode, length 20, three fields) before the magic
    assert data[at] == 0x02 and struct.unpack_from("<Q", data, at + 1)[0] == 20
    return at


def _is_prefix(part: Recording, full: Recording) -> None:
    n = part.n_samples
    assert 0 < n < full.n_samples
    np.testing.assert_array_equal(part.time_s, full.time_s[:n])
    np.testing.assert_array_equal(part.p_r_m, full.p_r_m[:n])
    np.testing.assert_array_equal(part.f_N, full.f_N[:n])


def _equal(part: Recording, full: Recording) -> None:
    np.testing.assert_array_equal(part.time_s, full.time_s)
    np.testing.assert_array_equal(part.p_r_m, full.p_r_m)
    np.testing.assert_array_equal(part.f_N, full.f_N)


def _one_warning(rec: Recording) -> str:
    (warning,) = map(str, rec.details["warnings"])
    assert "\n" not in warning
    return str(warning)


@pytest.mark.parametrize("sample", [JSON_MCAP, CDR_MCAP], ids=["json", "cdr"])
def test_truncated_mcap_is_read_up_to_the_last_whole_chunk(sample: Path, tmp_path: Path) -> None:
    data = sample.read_bytes()
    full = read_log(sample)
    chunks = _chunks(sample)
    first_end = chunks[0][0] + chunks[0][1]
    for cut in np.linspace(first_end + 1, chunks[-1][0] + chunks[-1][1] - 1, 7).astype(int).tolist():
        log = tmp_path / f"cut{cut}.mcap"
        log.write_bytes(data[:cut])
        whole = [c for c in chunks if c[0] + c[1] <= cut]
        stop = max(c[0] + c[1] for c in whole)
        rec = read_log(log)
        warning = _one_warning(rec)
        assert warning.startswith(f"{log}: the file is damaged at byte ")
        assert (
            f"; read in order up to there, {sum(c[2] for c in whole)} messages; analysed up to t = "
            in warning
        )
        at = int(warning.split("damaged at byte ")[1].split(" ")[0])
        assert stop <= at <= cut  # after the last whole chunk (message indexes may follow it)
        _is_prefix(rec, full)
        assert rec.time_s[-1] == pytest.approx(float(warning.rsplit("t = ", 1)[1].split(" ")[0]), abs=1e-6)


@pytest.mark.parametrize("sample", [JSON_MCAP, CDR_MCAP], ids=["json", "cdr"])
def test_mcap_cut_inside_its_first_chunk_is_refused(sample: Path, tmp_path: Path) -> None:
    chunks = _chunks(sample)
    log = tmp_path / "stub.mcap"
    log.write_bytes(sample.read_bytes()[: chunks[0][0] + chunks[0][1] // 2])
    with pytest.raises(InputError) as info:
        read_log(log)
    assert str(info.value) == (
        f"{log}: not a readable MCAP file: it breaks off before any message (a record (opcode 0x06) of "
        f"{chunks[0][1] - 9} bytes runs past the end of the file)"
    )


def test_chunk_crc_mismatch_stops_there(tmp_path: Path) -> None:
    """A flipped byte inside the second chunk's compressed records, or in its CRC field: the
    library's CRC check fails there; the first chunk's messages are the data."""
    chunks = _chunks(JSON_MCAP)
    full = read_log(JSON_MCAP)
    start = chunks[1][0]
    for name, at in (("records", start + chunks[1][1] - 100), ("crc field", start + 9 + 24)):
        data = bytearray(JSON_MCAP.read_bytes())
        data[at] ^= 0x10
        log = tmp_path / f"{name.replace(' ', '_')}.mcap"
        log.write_bytes(bytes(data))
        rec = read_log(log)
        warning = _one_warning(rec)
        assert warning.startswith(
            f"{log}: the file is damaged at byte {start} (a chunk does not check: CRCValidationError: crc "
            "validation failed in Chunk"
        )
        assert f"read in order up to there, {chunks[0][2]} messages;" in warning
        _is_prefix(rec, full)


def test_damaged_first_chunk_is_refused(tmp_path: Path) -> None:
    chunks = _chunks(JSON_MCAP)
    data = bytearray(JSON_MCAP.read_bytes())
    data[chunks[0][0] + 200] ^= 0x01
    log = tmp_path / "first.mcap"
    log.write_bytes(bytes(data))
    with pytest.raises(InputError) as info:
        read_log(log)
    message = str(info.value)
    assert message.startswith(
        f"{log}: not a readable MCAP file: damaged at byte {chunks[0][0]}, before any message "
        "(a chunk does not check: CRCValidationError"
    )
    assert "\n" not in message


def test_damaged_summary_or_footer_warns_with_all_the_data(tmp_path: Path) -> None:
    """The data section is whole: every message is read, and the warning says the file is damaged."""
    data = JSON_MCAP.read_bytes()
    full = read_log(JSON_MCAP)
    footer = _footer_at(data)
    summary_start = struct.unpack_from("<Q", data, footer + 9)[0]
    with JSON_MCAP.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None
    index_at = min(c.chunk_start_offset for c in summary.chunk_indexes)
    where = data.find(struct.pack("<Q", index_at), summary_start)  # inside the first chunk index
    assert summary_start < where < footer
    cases = {
        "index": (where, "the summary's CRC does not match"),
        "footer": (footer + 9, "the footer's offsets (summary at byte"),
        "summary crc": (footer + 9 + 16, "the summary's CRC does not match"),
    }
    for name, (at, why) in cases.items():
        damaged = bytearray(data)
        damaged[at] ^= 0x04
        log = tmp_path / f"{name.replace(' ', '_')}.mcap"
        log.write_bytes(bytes(damaged))
        rec = read_log(log)
        warning = _one_warning(rec)
        assert f"({why}" in warning, warning
        assert f"its data section was read to the end, {full.n_samples * 2} messages;" in warning
        _equal(rec, full)
    log = tmp_path / "no_magic.mcap"
    log.write_bytes(data[:-1])
    warning = _one_warning(rec := read_log(log))
    assert warning.startswith(
        f"{log}: the file is damaged at byte {len(data) - 1} (no MCAP magic after the footer)"
    )
    _equal(rec, full)


def test_chunk_index_without_crc_is_checked_against_the_chunks(tmp_path: Path) -> None:
    """rosbags writes no CRCs: a chunk index pointing elsewhere is still found."""
    data = bytearray(CDR_MCAP.read_bytes())
    full = read_log(CDR_MCAP)
    chunks = _chunks(CDR_MCAP)
    footer = _footer_at(bytes(data))
    summary_start = struct.unpack_from("<Q", data, footer + 9)[0]
    at = bytes(data).find(struct.pack("<QQ", chunks[1][0], chunks[1][1]), summary_start)
    assert at > summary_start
    data[at] ^= 0x01  # the second chunk's start offset, in its index
    log = tmp_path / "index.mcap"
    log.write_bytes(bytes(data))
    rec = read_log(log)
    assert rec.details["reader"] == "rosbag"
    warning = _one_warning(rec)
    assert (
        f"(a chunk index points at byte {chunks[1][0] ^ 1} ({chunks[1][1]} bytes), where no chunk" in warning
    )
    _equal(rec, full)


@pytest.mark.parametrize(
    ("size", "why"),
    [
        (0, "empty file (0 bytes): nothing to analyse"),  # as for every format (read.entry)
        (5, "the file is 5 bytes, shorter than the 8-byte MCAP magic"),
        (8, "the file ends after its 8-byte magic: it holds no records"),
    ],
)
def test_tiny_mcap_is_refused_in_one_line(size: int, why: str, tmp_path: Path) -> None:
    log = tmp_path / "tiny.mcap"
    log.write_bytes(JSON_MCAP.read_bytes()[:size])
    out = run("analyze", log, "-o", tmp_path / "out")
    assert out.returncode == 1
    said = why if size == 0 else f"not a readable MCAP file: it breaks off before any message ({why})"
    assert out.stderr.strip().splitlines() == [f"impercept: error: {log}: {said}"]
    assert not (tmp_path / "out").exists()


def test_salvaged_cdr_mcap_warning_reaches_report_json(tmp_path: Path) -> None:
    chunks = _chunks(CDR_MCAP)
    log = tmp_path / "cut.mcap"
    log.write_bytes(CDR_MCAP.read_bytes()[: chunks[1][0] + chunks[1][1] // 2])
    out = run("analyze", log, "-o", tmp_path / "out", "--no-figure")
    assert out.returncode == 0, out.stderr
    (line,) = [ln for ln in out.stderr.strip().splitlines() if ln.startswith("impercept: warning: ")]
    assert "damaged at byte" in line
    report = json.loads((tmp_path / "out" / "cut" / "report.json").read_text())
    assert [w["message"] for w in report["warnings"]] == [line.removeprefix("impercept: warning: ")]


def _damaged_bag(tmp_path: Path, page: int) -> Path:
    bag = tmp_path / f"page{page}"
    shutil.copytree(BAG, bag)
    (db,) = bag.glob("*.db3")
    data = bytearray(db.read_bytes())
    size = struct.unpack_from(">H", data, 16)[0]  # the SQLite header's page size
    data[(page - 1) * size : page * size] = bytes(size)
    db.write_bytes(bytes(data))
    return bag


@pytest.mark.parametrize("page", [3, 100, 300])
def test_sqlite_bag_with_a_damaged_page_is_refused(page: int, tmp_path: Path) -> None:
    bag = _damaged_bag(tmp_path, page)
    (db,) = bag.glob("*.db3")
    with pytest.raises(InputError) as info:
        read_log(bag)
    message = str(info.value)
    assert message.startswith(f"{db}: the database is damaged (SQLite's integrity check: ")
    assert message.endswith(
        f"); rows may be missing, so it is not read: recover what is left with `sqlite3 {db.name} .recover`, "
        "or re-record"
    )
    assert "\n" not in message
    out = run("analyze", bag, "-o", tmp_path / "out")
    assert out.returncode == 1 and out.stderr.strip().splitlines() == [f"impercept: error: {message}"]
    assert not (tmp_path / "out").exists()


def test_intact_sqlite_bag_passes_the_integrity_check() -> None:
    rec = read_log(BAG)
    assert rec.n_samples == 7201 and "warnings" not in rec.details


@pytest.mark.parametrize(
    ("text", "what"),
    [
        ("", "empty"),
        ("   \n", "empty"),
        ("just: text\n", "not a ROS 2 bag's metadata (no rosbag2_bagfile_information)"),
    ],
)
def test_bad_metadata_yaml_is_refused_in_one_line(text: str, what: str, tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    shutil.copytree(BAG, bag)
    (bag / "metadata.yaml").write_text(text)
    with pytest.raises(InputError) as info:
        read_log(bag)
    assert str(info.value) == (
        f"{bag / 'metadata.yaml'}: {what}; it lists the bag's storage files and topics: restore it, or "
        f"recreate it with `ros2 bag reindex {bag}`"
    )


def test_metadata_yaml_that_does_not_parse_is_refused(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    shutil.copytree(BAG, bag)
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [\n")
    with pytest.raises(InputError) as info:
        read_log(bag)
    assert str(info.value) == (
        f"{bag / 'metadata.yaml'}: not valid YAML "
        "(line 2: expected the node content, but found '<stream end>')"
    )
