"""`shooting solve` (not yet implemented)."""
from __future__ import annotations

import sys


def register(sub):
    p = sub.add_parser("solve", help="(not yet implemented)")
    p.set_defaults(func=run)


def run(args) -> int:
    print("shooting solve: not implemented yet", file=sys.stderr)
    return 1
