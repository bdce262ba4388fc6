"""Run Table 5 (parameterized cases P1-P5) as the command does: ``shooting table5``.

Usage: ``python runs/table5.py [table5 options]`` (e.g. ``--out runs/out/table5 --json``).
It calls the same code path (:func:`shooting.commands.table5.run` through the CLI; the pipeline is
:mod:`shooting.study.table5`).
"""
from __future__ import annotations

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from shooting.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(["table5", *sys.argv[1:]]))
