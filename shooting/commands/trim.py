"""`shooting trim` (not yet implemented)."""
from __future__ import annotations

import sys


def register(sub):
    p = sub.add_parser("trim", help="(not yet implemented)")
    p.set_defaults(func=run)


def run(args) -> int:
    print("shooting trim: not implemented yet", file=sys.stderr)
    return 1
