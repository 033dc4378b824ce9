"""Options shared by several commands, and how errors reach the user."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

import click

from impercept.params import Params, load_config, parse_param_overrides

F = TypeVar("F", bound=Callable[..., Any])

__all__ = ["Reporter", "config_options", "params_from_options", "quiet_option"]


def config_options(func: F) -> F:
    """--config FILE.toml and --param NAME=VALUE (repeatable; wins over the config)."""
    func = click.option(
        "--param",
        "param_items",
        multiple=True,
        metavar="NAME=VALUE",
        help="Set an estimator parameter (Kv, Bv, TH, XH, A, U, S0, reseed, refine, TH_samples, or a "
        "refinement constant as refinement.NAME, e.g. refinement.MERGE_FACTOR); repeatable.",
    )(func)
    return click.option(
        "--config",
        "config_path",
        type=click.Path(dir_okay=False, path_type=Path),
        help="TOML file with a [params] table of estimator parameters.",
    )(func)


def quiet_option(func: F) -> F:
    return click.option("--quiet", "-q", is_flag=True, help="Print nothing but errors.")(func)


def params_from_options(
    config_path: Path | None, param_items: Sequence[str]
) -> tuple[Params, dict[str, Any]]:
    """Defaults, then the config's [params], then each --param."""
    config: dict[str, Any] = {}
    values: dict[str, Any] = {}
    if config_path is not None:
        config = load_config(config_path)
        values.update(config.get("params", {}))
        source = str(config_path)
    else:
        source = "--param"
    overrides = parse_param_overrides(param_items)
    values.update(overrides)
    return Params.from_mapping(values, source=source if not overrides else "--param / config"), config


class Reporter:
    """What a command tells its user on stderr: one line per result and a last tally whether or
    not stderr is a terminal (a script, a notebook, CI and a job scheduler read them too);
    progress (bars, running scores) only on a terminal; with --quiet nothing but errors."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self.progress = not quiet and sys.stderr.isatty()
        """Progress bars and running lines: only for a person watching a terminal."""

    def info(self, message: str) -> None:
        """A result line (what was written, skipped, replaced; a tally) unless --quiet."""
        if not self.quiet:
            click.echo(message, err=True)

    def step(self, message: str) -> None:
        """A progress line: on a terminal only (a log file would fill with them)."""
        if self.progress:
            click.echo(message, err=True)

    def warning(self, message: str) -> None:
        """One line on stderr unless --quiet: something the user must know about a result."""
        if not self.quiet:
            click.echo(f"impercept: warning: {message}", err=True)

    @staticmethod
    def error(message: str) -> None:
        """One line on stderr, whatever the mode: errors are never silenced."""
        click.echo(f"impercept: error: {message}", err=True)
