"""Library-rooted exception hierarchy of bid-wbc.

Every error a user can cause derives from :class:`BidError`; the CLI turns these into one line
and exit status 2.  Errors of the control loop (no plan, solver failure) carry what is needed to
replay them.
"""
from __future__ import annotations


class BidError(Exception):
    """Base class of every bid-wbc error."""


class ConfigError(BidError, ValueError):
    """A configuration value is missing, malformed or out of range.

    The message names the field, its value and what is allowed.
    """

    def __init__(self, field: str, value: object, allowed: str, source: str | None = None):
        self.field = field
        self.value = value
        self.allowed = allowed
        self.source = source
        where = f" in {source}" if source else ""
        super().__init__(f"{field} = {short_repr(value)}{where}: {allowed}")


def short_repr(value: object, limit: int = 160) -> str:
    """``repr(value)`` cut to about ``limit`` characters (a whole TOML table typed by mistake
    stays one readable line)."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + " ..."


class NoPlanError(BidError, RuntimeError):
    """The template cannot plan a stance from this state (e.g. the apex height is unreachable).

    Raised instead of returning NaN, which would otherwise spread silently through the loop.
    ``state`` holds what the planner saw.
    """

    def __init__(self, reason: str, state: dict | None = None):
        self.reason = reason
        self.state = state or {}
        super().__init__(reason)
