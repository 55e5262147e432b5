"""What every ``bid-wbc`` command shares: exit codes, the usage error and the summary's words."""
from __future__ import annotations

import json

EXIT_OK, EXIT_FELL, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
EXIT_CODES = ("exit status: 0 ok; 1 the robot fell (after its summary); 2 user error (one line "
              "naming the field; nothing ran, nothing written); 130 interrupted (Ctrl-C)")


class UsageError(Exception):
    """A command-line usage error (one line, exit 2)."""


def _robot_mass(name_or_path) -> float | None:
    """Mass [kg] of a multibody robot (a log's or ``--robot``), None for the point mass."""
    from ..robot import load_robot

    robot = load_robot(name_or_path)
    return robot.mass if robot.contact_model == "rigid_foot" else None


def _plural(count: int, word: str) -> str:
    """``1 step``, ``2 steps``."""
    return f"{count} {word}" + ("" if count == 1 else "s")


def _fmt(value, spec: str) -> str:
    """``value`` formatted with ``spec``; "n/a" for None (a summary's non-finite number)."""
    return "n/a" if value is None else format(value, spec)


def _summary_json(summary: dict) -> str:
    """The summary as strict JSON (no NaN or Infinity)."""
    return json.dumps(summary, indent=2, allow_nan=False)


def _fell_note(summary: dict) -> str | None:
    """The HTML note of a fallen run ("fell: <reason>"), None for a run that ended ok."""
    if summary.get("status") == "fell":
        return f"fell: {summary.get('reason') or 'no reason recorded'}"
    return None
