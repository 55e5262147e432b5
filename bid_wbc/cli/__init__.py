"""The ``bid-wbc`` command line: ``run``, ``view``, ``bench``, ``reproduce``, ``check-robot``,
``sweep``, ``sweep-report`` and ``tune``, one module each (``sweep`` holds both sweep commands, ``tools``
bench, reproduce and check-robot); :mod:`.parser` builds the parser.

The contract (docs/contract.md): every option is checked, and every output path created or
refused, before any simulation starts; a user error prints one line
``bid-wbc: error: <field> = <value>: <what is allowed>`` on stderr and exits 2 with nothing
written; a run ends with its summary and exits 0 (ok) or 1 (the robot fell); Ctrl-C exits 130
and removes what the command had begun to write.  Outputs appear whole or not at all.
"""
from __future__ import annotations

import sys

from ..errors import BidError
from .common import EXIT_CODES, EXIT_FELL, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, UsageError
from .parser import build_parser, join_negative_values, parse_push
from .run import HTML_NOTE_BYTES, cmd_run
from .sweep import cmd_sweep, cmd_sweep_report
from .tools import cmd_bench, cmd_check_robot, cmd_reproduce
from .tune import cmd_tune
from .view import cmd_view

__all__ = ["COMMANDS", "EXIT_CODES", "EXIT_FELL", "EXIT_INTERRUPTED", "EXIT_OK", "EXIT_USAGE",
           "HTML_NOTE_BYTES", "UsageError", "build_parser", "join_negative_values", "main",
           "parse_push"]

COMMANDS = {"run": cmd_run, "view": cmd_view, "bench": cmd_bench, "reproduce": cmd_reproduce,
            "check-robot": cmd_check_robot, "sweep": cmd_sweep, "sweep-report": cmd_sweep_report,
            "tune": cmd_tune}


def _error(message: str) -> None:
    """Print ``bid-wbc: error: message`` as one line on stderr."""
    text = " ".join(str(message).replace("\r", "\n").split("\n")).strip()
    print(f"bid-wbc: error: {text}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit status (see :data:`EXIT_CODES`)."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = parser.parse_args(join_negative_values(argv, parser))
        if args.command is None:
            raise UsageError(f"a command is required: {', '.join(COMMANDS)} (bid-wbc --help)")
        return COMMANDS[args.command](args)
    except SystemExit as exc:  # --help, --version
        return exc.code if isinstance(exc.code, int) else EXIT_OK
    except (UsageError, BidError) as exc:
        _error(str(exc))
        return EXIT_USAGE
    except OSError as exc:  # e.g. a disk that fills up while writing
        where = f" ({exc.filename})" if exc.filename else ""
        _error(f"{exc.strerror or exc}{where}")
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("bid-wbc: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
