"""`shooting replay` (not yet implemented)."""
from __future__ import annotations

import sys


def register(sub):
    p = sub.add_parser("replay", help="(not yet implemented)")
    p.set_defaults(func=run)


def run(args) -> int:
    print("shooting replay: not implemented yet", file=sys.stderr)
    return 1
