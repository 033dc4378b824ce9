"""``impercept tune``: a thin click layer over impercept.tuning."""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

import click

from impercept.cli.options import Reporter, config_options, params_from_options, quiet_option
from impercept.errors import ImperceptError
from impercept.read import read_log
from impercept.report.atomic import atomic_write_text
from impercept.tuning import STEPS, TUNED, load_truth, tune

__all__ = ["tune_command"]


@click.command("tune")
@click.argument("logs", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option(
    "--truth",
    "truth_paths",
    multiple=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="CSV of the change instants of each LOG, in order (a header with t_s, one row per "
    "change; kind=stick-slip rows count neither way). Default: <log stem>.truth.csv beside each LOG.",
)
@click.option(
    "-o",
    "--output",
    "out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write the config file here (default: print it).",
)
@click.option(
    "--sweeps", type=click.IntRange(1, 10), default=3, show_default=True, help="Passes over the parameters."
)
@config_options
@quiet_option
def tune_command(
    logs: tuple[Path, ...],
    truth_paths: tuple[Path, ...],
    out: Path | None,
    sweeps: int,
    config_path: Path | None,
    param_items: tuple[str, ...],
    quiet: bool,
) -> None:
    """Search the parameters that segment labelled demonstrations best (the F1 of the refined
    segments' boundaries against the labelled changes, within 0.15 s), starting from the
    defaults or from --config/--param, and print a config file for analyze --config.

    \b
    Example:
      impercept tune demo1.csv demo2.csv --truth demo1.truth.csv --truth demo2.truth.csv -o tuned.toml
      impercept analyze demos/ --config tuned.toml
    """
    # the simulator's writers (ROS bag libraries) come with truth_path: only for this command
    from impercept.simulate.log import truth_path  # noqa: PLC0415

    rep = Reporter(quiet)
    if truth_paths and len(truth_paths) != len(logs):
        rep.error(f"{len(logs)} logs but {len(truth_paths)} --truth files: give one per log, in order")
        sys.exit(2)
    try:
        start, config = params_from_options(config_path, param_items)
    except ImperceptError as exc:
        rep.error(str(exc))
        sys.exit(2)
    try:
        truths = [load_truth(p) for p in (truth_paths or tuple(truth_path(log) for log in logs))]
        recordings = [read_log(log, config) for log in logs]
        changes = sum(len(t.changes_s) for t in truths)
        logs_n = f"{len(logs)} log{'s' if len(logs) != 1 else ''}"
        rep.step(f"tuning {', '.join(TUNED)} on {logs_n} with {changes} labelled changes")
        with contextlib.ExitStack() as stack:
            progress = None
            if rep.progress:  # a bar over the most trials the sweeps can take
                most = 1 + sweeps * len(TUNED) * len(STEPS)
                bar = stack.enter_context(
                    click.progressbar(length=most, label="tune", file=sys.stderr, show_pos=True)
                )

                def progress(trial: int, f1: float) -> None:
                    bar.label = f"tune (best F1 {f1:.3f})"
                    bar.update(trial - bar.pos)

            result = tune(recordings, truths, start, sweeps=sweeps, progress=progress)
        text = result.config_toml()
        if out is not None:
            atomic_write_text(out, text)
    except ImperceptError as exc:
        rep.error(str(exc))
        sys.exit(1)
    s0, s1 = result.start_score, result.score
    where = f" -> {out}" if out is not None else ""
    rep.info(
        f"tuned on {len(logs)} log{'s' if len(logs) != 1 else ''}: F1 {s0.f1:.3f} -> {s1.f1:.3f} "
        f"(precision {s1.precision:.3f}, recall {s1.recall:.3f}, {result.trials} trials){where}"
    )
    if out is None:
        click.echo(text, nl=False)
