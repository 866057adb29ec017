"""The command-line reference: ``dempoly --help`` and each command's ``--help``, captured from the
installed parser when the documentation is built (so every option, ``--seeds``, ``--resume``,
``--relaxer``, … is listed as the program itself describes it)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _help(*args: str) -> str:
    command = [sys.executable, "-m", "dempoly", *args, "--help"]
    # this tree's dempoly (the build's), at a fixed width so that the page does not depend on the terminal
    env = {
        **os.environ,
        "COLUMNS": "100",
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    done = subprocess.run(command, capture_output=True, text=True, check=True, env=env, cwd=ROOT)
    return done.stdout


def markdown() -> str:
    top = _help()
    commands = re.search(r"\{([\w,-]+)\}", top).group(1).split(",")
    lines = [
        "# Command line",
        "",
        "Every command of `dempoly` with its options, as `--help` prints them (captured when these pages "
        "were built). The [user guide](user_guide.md) and the [scenes page](scenes.md) explain the "
        "workflows; the [capstone page](paper.md) shows what `dempoly paper` produces.",
        "",
        "```text",
        top.rstrip(),
        "```",
    ]
    for command in commands:
        lines += ["", f"## `dempoly {command}`", "", "```text", _help(command).rstrip(), "```"]
    return "\n".join(lines) + "\n"
