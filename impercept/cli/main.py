"""The command line: a thin click layer over impercept.pipeline and impercept.simulate."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import click

from impercept.cli.analyze_batch import run_analyze
from impercept.cli.options import Reporter, config_options, params_from_options, quiet_option
from impercept.cli.report_cmd import report_command
from impercept.cli.tune import tune_command
from impercept.errors import ImperceptError
from impercept.estimate.model import ELEMENT_NAMES
from impercept.params import load_config
from impercept.pipeline import output_every
from impercept.read.validate import Limits
from impercept.report.figure import DEFAULT_ELEMENTS, draw_figure, save_figure
from impercept.report.figure_phases import shade_phases
from impercept.report.load import load_figure_data, load_phases

__all__ = ["cli"]

SCENARIOS = ("weighing-machine", "mousepad-sponge")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="impercept")
def cli() -> None:
    """Perceive the impedance that constrains a robot's tip, from its force and position logs.

    \b
    Example:
      impercept simulate weighing-machine -o wm.csv
      impercept analyze wm.csv -o results/
    """


@cli.command()
@click.argument("logs", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option(
    "-o",
    "--output",
    "outdir",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("results"),
    show_default=True,
    help="Folder for the results of each log (OUTDIR/<log name>/) and, for several logs, summary.csv.",
)
@click.option(
    "--kinematics",
    "kinematics",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Kinematic profile (TOML) for logs with joint angles or encoder counts; default: the "
    "Mini-Robot's (impercept/kinematics/minirobot.toml, copy it to edit).",
)
@click.option("--figure/--no-figure", default=True, show_default=True, help="Write impedance.png.")
@click.option(
    "--mcap-out",
    is_flag=True,
    help="Also write results.mcap (estimates, detections, segments as "
    "JSON channels on the input's time axis) for Foxglove or PlotJuggler.",
)
@click.option(
    "--jobs",
    "-j",
    type=click.IntRange(min=1),
    default=1,
    show_default=True,
    help="Logs analysed at once, each in its own worker process (1: one after the other, in this process).",
)
@click.option(
    "--every",
    type=click.IntRange(min=1),
    help="Write on-line estimates (estimates.csv, the figure, results.mcap) at every N-th sample only, "
    "for long logs; detection and segments still use every sample. Default 1 (or [output] every).",
)
@click.option(
    "--parquet",
    is_flag=True,
    help="Also write estimates.parquet: every sample's estimates (the columns of estimates.csv), "
    "written while the estimator runs, for pandas/polars/DuckDB.",
)
@click.option("--force", is_flag=True, help="Analyse again the logs whose results are up to date.")
@click.option(
    "--scheduler",
    metavar="tcp://HOST:PORT",
    help="Run the logs on this Dask scheduler's workers instead of --jobs (they must see the same "
    "files: paths are made absolute).",
)
@config_options
@quiet_option
def analyze(
    logs: tuple[Path, ...],
    outdir: Path,
    kinematics: Path | None,
    figure: bool,
    mcap_out: bool,
    every: int | None,
    parquet: bool,
    jobs: int,
    force: bool,
    scheduler: str | None,
    config_path: Path | None,
    param_items: tuple[str, ...],
    quiet: bool,
) -> None:
    """Estimate impedance, detect its changes and write OUTDIR/<log name>/ for each LOG.

    LOG is a CSV, MCAP, ROS 1 .bag or .db3 file, a ROS 2 bag folder (metadata.yaml), a folder of
    logs (searched recursively; *.truth.csv skipped) or a glob (quoted or not).

    Each result folder holds estimates.csv (every sample), segments.csv (one row per segment:
    batch and on-line estimates, principal directions labelled free/soft/rigid/non-passive/
    unknown, the environment's stiffness k_env per axis and along the contact normal),
    report.json (parameters, sample period, the paper's on-line detections, the segments,
    provenance) and impedance.png (the paper's Fig. 4/5). A folder is written aside and moved
    into place whole. Names are the file names without extension, with parent folders or the
    format added where two would collide. With several logs (or a folder or glob),
    OUTDIR/summary.csv has every segment of every log, one row each (log, source, status, error,
    then the columns of segments.csv), and the failures with their reason, and OUTDIR/index.html
    shows every log on one page (see impercept report). Each folder also holds phases.csv: the
    segments grouped into free motion and contact phases. A log whose folder
    is up to date (same input size and time, parameters, options and version) is skipped;
    --force redoes it. Exit status 1 if any log could not be analysed, 2 on bad usage.

    \b
    Example:
      impercept analyze sample_logs/weighing-machine.csv -o results/ --param A=0.5
      impercept analyze 'logs/**/*.bag' sessions/ -o results/ --jobs 2
      impercept analyze teleop-1h.mcap -o results/ --every 10 --parquet
    """
    rep = Reporter(quiet)
    try:
        params, config = params_from_options(config_path, param_items)
    except ImperceptError as exc:
        rep.error(str(exc))
        sys.exit(2)
    if kinematics is not None:
        config = {**config, "kinematics": str(kinematics)}
    # keyword options of write_results, forwarded as they are (and part of the up-to-date check)
    write_options = {"figure": figure, "mcap": mcap_out, "parquet": parquet}
    if every is not None:
        config = {**config, "output": {**config.get("output", {}), "every": every}}
    try:
        output_every(config)
        Limits.from_config(config)  # [limits]: a bad value is a usage error, before any log
    except ImperceptError as exc:
        rep.error(str(exc))
        sys.exit(2)
    sys.exit(
        run_analyze(
            rep, logs, outdir, params, config, write_options, jobs=jobs, force=force, scheduler=scheduler
        )
    )


def _size(_ctx: click.Context, _param: click.Parameter, value: str) -> tuple[float, float]:
    try:
        w, h = (float(v) for v in value.lower().split("x"))
    except ValueError:
        raise click.BadParameter(f"{value!r} is not WIDTHxHEIGHT in inches, for example 10x9") from None
    if not (0 < w <= 100 and 0 < h <= 100):
        raise click.BadParameter(f"{value!r}: width and height must be between 0 and 100 inches")
    return w, h


@cli.command()
@click.argument("resultdir", type=click.Path(path_type=Path))
@click.option(
    "-o",
    "--output",
    "out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Figure file (.png, .pdf or .svg); default RESULTDIR/impedance.png.",
)
@click.option(
    "--elements",
    default=",".join(DEFAULT_ELEMENTS),
    show_default=True,
    help="Comma-separated elements of Theta_I to draw, e.g. K_zz,K_yy,B_zz,c_z.",
)
@click.option("--from", "t_from", type=float, help="Start of the time window [s].")
@click.option("--to", "t_to", type=float, help="End of the time window [s].")
@click.option("--size", default="10x9", show_default=True, callback=_size, help="Figure size WxH [inches].")
@click.option(
    "--dpi", type=click.IntRange(20, 1200), default=120, show_default=True, help="Resolution of PNGs."
)
@click.option("--phases", "with_phases", is_flag=True, help="Shade the contact phases (phases.csv) by kind.")
@quiet_option
def plot(
    resultdir: Path,
    out: Path | None,
    elements: str,
    t_from: float | None,
    t_to: float | None,
    size: tuple[float, float],
    dpi: int,
    with_phases: bool,
    quiet: bool,
) -> None:
    """Redraw the Fig. 4/5-style figure from a results folder, without re-analysing.

    RESULTDIR is a folder written by analyze (OUTDIR/<log name>/).

    \b
    Example:
      impercept plot results/weighing-machine --elements K_zz,B_zz --from 2 --to 5 -o zoom.pdf
      impercept plot results/mousepad-sponge --phases -o phases.png
    """
    rep = Reporter(quiet)
    names = [e.strip() for e in elements.split(",") if e.strip()]
    unknown = [n for n in names if n not in ELEMENT_NAMES]
    if unknown or not names:
        what = f"unknown element {unknown[0]!r}" if unknown else "no element to draw"
        rep.error(f"{what}; elements are: {', '.join(ELEMENT_NAMES)}")
        sys.exit(2)
    try:
        data = load_figure_data(resultdir)
        window = None
        if t_from is not None or t_to is not None:
            window = (t_from if t_from is not None else -math.inf, t_to if t_to is not None else math.inf)
        fig = draw_figure(data, elements=names, size_in=size, window_s=window, dpi=dpi)
        if with_phases:
            shade_phases(fig, load_phases(resultdir))
        path = save_figure(fig, out or resultdir / "impedance.png", dpi=dpi)
    except ImperceptError as exc:
        rep.error(str(exc))
        sys.exit(1)
    shown = "" if window is None else f", {window[0]:g} to {window[1]:g} s"
    rep.info(f"{resultdir}: figure of {', '.join(names)}{shown} -> {path}")


@cli.command()
@click.argument("log", type=click.Path(path_type=Path))
@click.option("--kinematics", type=click.Path(dir_okay=False, path_type=Path), help="As for analyze.")
@click.option(
    "--config", "config_path", type=click.Path(dir_okay=False, path_type=Path), help="As for analyze."
)
def inspect(log: Path, kinematics: Path | None, config_path: Path | None) -> None:
    """List the streams of LOG (types, counts, rates, time span) and the mapping analyze would use,
    or why none fits. Exit status 1 when analyze could not use the log.

    \b
    Example:
      impercept inspect sample_logs/weighing-machine.bag
    """
    # the container readers' modules (ROS, MCAP): only for this command, not analyze's start-up
    from impercept.read.inspect import inspect_log  # noqa: PLC0415

    try:
        config = load_config(config_path) if config_path is not None else {}
        if kinematics is not None:
            config = {**config, "kinematics": str(kinematics)}
        result = inspect_log(log, config)
    except ImperceptError as exc:
        Reporter.error(str(exc))
        sys.exit(1)
    click.echo("\n".join(result.lines()))
    sys.exit(0 if result.mapping is not None else 1)


@cli.command()
@click.argument("scenario", type=click.Choice(SCENARIOS))
@click.option(
    "-o",
    "--output",
    "out",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="CSV file to write; the ground truth goes beside it as <name>.truth.csv.",
)
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["csv", "csv-encoders", "mcap", "ros1", "ros1-encoders", "ros2", "ros2-mcap"]),
    help="Default from the suffix: .csv, .mcap (JSON channels), .bag (ROS 1); none: ROS 2 bag folder.",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed of hand and sensor.")
@click.option(
    "--rate",
    "rate_hz",
    type=click.FloatRange(min=10.0),
    default=1000.0,
    show_default=True,
    help="Sample rate [Hz].",
)
@click.option(
    "--family",
    type=click.Choice(["a", "b", "c"]),
    default="a",
    show_default=True,
    help="Simulator family: a (the paper's numbers), b or c (independent physics; --seed picks a take "
    "of that family's suite). docs/simulator.md describes each.",
)
@quiet_option
def simulate(
    scenario: str, out: Path, fmt: str | None, seed: int, rate_hz: float, family: str, quiet: bool
) -> None:
    """Simulate one of the paper's experiments as a log with ground truth.

    weighing-machine: Experiment I. Free approach, a 312 N/m spring that bottoms out at 4.9 N
    and turns rigid, release (phases A-E).

    mousepad-sponge: Experiment II. Touch down on a rubber board (nearly rigid in z, stick-slip
    friction in the plane), slide in -y to a 300 N/m progressive sponge, push into it three
    times, slide back in +y, lift off (phases A-E).

    The CSV has INTERFACE.md's columns plus the true phase of each sample; <name>.truth.csv
    lists the true changes (t_s,event,from,to,kind): kind "constraint" where the set of contacts
    changes, "stick-slip" where friction starts or stops slipping.

    --family b and c simulate the same experiments with other physics (stiffness, hand and
    noise drawn per take): c is the held-out family nobody tunes on.

    \b
    Example:
      impercept simulate weighing-machine -o wm.csv --seed 3
      impercept simulate mousepad-sponge -o ms.csv --rate 500
      impercept simulate mousepad-sponge -o c.csv --family c --seed 2 --rate 100
    """
    from impercept.simulate.families import simulate_take  # noqa: PLC0415

    rep = Reporter(quiet)
    try:
        log = simulate_take(family, scenario, seed, rate_hz)
        truth = log.write(out, fmt)
    except ImperceptError as exc:
        rep.error(str(exc))
        sys.exit(1)
    which = "" if family == "a" else f"family {family}, "
    rate = 1.0 / float(log.time_s[1] - log.time_s[0])  # family b rounds to whole steps of 0.1 ms
    rep.info(
        f"{scenario} ({which}seed {seed}, {rate:g} Hz): written, {len(log.time_s)} samples, "
        f"{len(log.changes)} true changes -> {out} (truth: {truth})"
    )


cli.add_command(tune_command)
cli.add_command(report_command)
