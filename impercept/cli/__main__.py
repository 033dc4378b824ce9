"""``python -m impercept.cli``: the same as the ``impercept`` command."""

from impercept.cli.main import cli

cli(prog_name="impercept")
