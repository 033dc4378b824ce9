"""``impercept report``: the overview page of a results folder (impercept/report/overview.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from impercept.cli.options import Reporter, quiet_option
from impercept.errors import ImperceptError
from impercept.report.overview import INDEX_NAME, overview_rows, write_overview

__all__ = ["report_command"]


@click.command("report")
@click.argument("outdir", type=click.Path(path_type=Path))
@quiet_option
def report_command(outdir: Path, quiet: bool) -> None:
    """Write OUTDIR/index.html: every log of a results folder on one page.

    One row per log: a strip chart of its force magnitude with the contact phases shaded by
    kind (rigid, soft, mixed, unknown) and the phase boundaries ticked, its status and
    warnings, counts, the first contact's kind and k_env, and links to its figure, tables and
    report.json. Columns sort on a click, a box filters the rows. One self-contained file that
    opens from a file browser without network. analyze of several logs writes it too.

    \b
    Example:
      impercept analyze sample_logs/ -o results/
      impercept report results/ && xdg-open results/index.html
    """
    rep = Reporter(quiet)
    try:
        rows = overview_rows(outdir) if outdir.is_dir() else []
        if outdir.is_dir() and not rows:
            raise ImperceptError(
                f"{outdir}: no results in it (no <log>/report.json, no summary.csv); "
                "run 'impercept analyze LOG... -o OUTDIR' first"
            )
        path = write_overview(outdir, rows)
    except ImperceptError as exc:
        rep.error(str(exc))
        sys.exit(1)
    rep.info(f"{len(rows)} logs -> {path}")
    assert path.name == INDEX_NAME
