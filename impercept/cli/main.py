"""The command line: a thin click layer over impercept.pipeline and impercept.simulate."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from impercept.cli.options import Reporter, config_options, params_from_options, quiet_option
from impercept.errors import ImperceptError
from impercept.pipeline import analyze_log, write_results

__all__ = ["cli"]

SCENARIOS = ("weighing-machine",)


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
    help="Folder for the results of each log.",
)
@config_options
@quiet_option
def analyze(logs: tuple[Path, ...], outdir: Path, config_path: Path | None, param_items: tuple[str, ...],
            quiet: bool) -> None:  # fmt: skip
    """Estimate impedance, detect its changes and write OUTDIR/<log name>/ for each LOG.

    Each result folder holds estimates.csv (every sample), segments.csv (one row per segment)
    and report.json (parameters, sample period, the paper's on-line detections). A folder is
    written aside and moved into place whole. Exit status 1 if any log could not be analysed.

    \b
    Example:
      impercept analyze sample_logs/weighing-machine.csv -o results/ --param A=0.5
    """
    rep = Reporter(quiet)
    try:
        params, config = params_from_options(config_path, param_items)
    except ImperceptError as exc:
        rep.error(str(exc))
        sys.exit(2)
    failed = 0
    for log in logs:
        try:
            analysis = analyze_log(log, params, config)
            folder = write_results(analysis, outdir)
        except ImperceptError as exc:
            rep.error(str(exc))
            failed += 1
            continue
        except Exception as exc:  # one bad log must not stop the others
            rep.error(f"{log}: internal error ({type(exc).__name__}: {exc}); please report it")
            failed += 1
            continue
        res = analysis.result
        rep.info(
            f"{log}: {res.n_samples} samples at {1 / res.period_s:.6g} Hz, {len(res.detections)} detections, "
            f"{len(analysis.segments)} segments -> {folder}"
        )
    sys.exit(1 if failed else 0)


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
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed of hand and sensor.")
@click.option(
    "--rate",
    "rate_hz",
    type=click.FloatRange(min=10.0),
    default=1000.0,
    show_default=True,
    help="Sample rate [Hz].",
)
@quiet_option
def simulate(scenario: str, out: Path, seed: int, rate_hz: float, quiet: bool) -> None:  # noqa: ARG001
    """Simulate one of the paper's experiments as a log with ground truth.

    weighing-machine: Experiment I. Free approach, a 312 N/m spring that bottoms out at 4.9 N
    and turns rigid, release. The CSV has INTERFACE.md's columns plus the true phase of each
    sample; <name>.truth.csv lists the instants where the constraint changes.

    \b
    Example:
      impercept simulate weighing-machine -o wm.csv --seed 3
    """
    from impercept.simulate.weighing_machine import simulate_weighing_machine  # noqa: PLC0415

    rep = Reporter(quiet)
    try:
        log = simulate_weighing_machine(seed, period_s=1.0 / rate_hz)
        truth = log.write_csv(out)
    except ImperceptError as exc:
        rep.error(str(exc))
        sys.exit(1)
    rep.info(f"{out}: {len(log.time_s)} samples, {len(log.changes)} changes (truth: {truth})")
