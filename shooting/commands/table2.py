"""`shooting table2` (not yet implemented)."""
from __future__ import annotations

import sys


def register(sub):
    p = sub.add_parser("table2", help="(not yet implemented)")
    p.set_defaults(func=run)


def run(args) -> int:
    print("shooting table2: not implemented yet", file=sys.stderr)
    return 1
