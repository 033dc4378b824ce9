"""`impercept analyze`'s start-up imports only what analyze uses: the other commands' heavy
modules (the simulator's ROS bag writers, inspect's container readers) come with their command."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_cli_main_does_not_import_other_commands_modules() -> None:
    code = (
        "import sys, impercept.cli.main\n"
        "print(' '.join(m for m in ('impercept.simulate', 'impercept.simulate.log', "
        "'impercept.read.inspect', 'rosbags') if m in sys.modules))"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.strip() == ""
