"""Command-line interface: ``shooting <command> ...``.

Each command lives in ``shooting/commands/<name>.py`` and provides
``register(subparsers)``, which adds its parser and sets ``func`` to a callable
``func(args) -> int``.  Errors of user input (:class:`~shooting.errors.InputError`) and
telemetry files that cannot be written or read (:class:`~logging_tools.errors.LogFileError`)
are printed as one line with exit code 2, without a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from logging_tools.errors import LogFileError

from .errors import InputError

COMMANDS = ["trim", "steady", "table5", "table2", "solve", "sweep", "replay", "reproduce"]


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line and exit with code 2; no abbreviated options (an
    error names the flag the user typed, not the one argparse expanded it to)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="shooting", description=__doc__.splitlines()[0])
    from . import __version__

    parser.add_argument("--version", action="version", version=f"shooting {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMANDS:
        mod = importlib.import_module(f"shooting.commands.{name}")
        mod.register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # report unknown options against the command, with the options it takes
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        sp = sub.choices[args.command]
        opts = sorted({o for a in sp._actions for o in a.option_strings if o.startswith("--")})
        sp.error(f"unrecognized arguments: {' '.join(extra)} (allowed options: {' '.join(opts)})")
    try:
        rc = args.func(args)
    except (InputError, LogFileError) as exc:
        print(f"shooting {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. piped into `head`
        return 0
    except OSError as exc:  # an output path that cannot be written, a scheduler that cannot be reached
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"shooting {args.command}: error:{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"shooting {args.command}: interrupted", file=sys.stderr)
        return 130
    return 0 if rc is None else int(rc)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
