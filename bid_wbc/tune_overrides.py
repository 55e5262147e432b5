"""Hand changes to a tuned controller, each with its reason:
``bid-wbc tune ROBOT --out FILE.toml --overrides OVERRIDES.toml``.

An overrides file holds one ``[[override]]`` table per value that is not tune's::

    [[override]]
    key = "template.stance_time"   # <table>.<key> of the controller file
    value = 0.15                   # written instead of tune's value
    reason = "why tune's value is not kept"

or ``unset = true`` instead of ``value``: tune's line is left out (commented), so the key's
default applies.  Keys: ``template.<key>``, ``wbc.<key>``, ``wbc.stance.<weight>``,
``wbc.flight.<weight>`` (:data:`bid_wbc.wbc.settings.WEIGHTS`) and ``wbc.posture.<joint>`` (an
actuated joint of the robot); a key tune does not write is added to its table.  The written
file has each override in place of tune's line, the comment giving the reason and tune's value.
A bare name (``--overrides g1``) is the shipped controllers/overrides/<name>.toml, from which
the shipped controllers/<name>.toml is written (tests/test_tune.py); a path is the user's file.

Every mistake is one :class:`~bid_wbc.errors.ConfigError`, before anything is written: an
unknown key, a value of another kind than the key's (a number, an integer, true/false, a
string, or for a schedule over speed, ``template.stance_time_schedule`` and
``template.flat_landing_speed_schedule``, a list of [number, number] pairs), a value the
controller's own checks reject, a value equal to tune's (nothing to override), ``unset`` of a
key tune does not write, a key given twice.
"""
from __future__ import annotations

import json
import textwrap
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path
from typing import Any

from .config import TemplateParams, template_from_table
from .errors import ConfigError
from .resources import _is_path, resolve
from .tomlio import check_keys, read_toml, tomllib
from .wbc.settings import WEIGHTS, WbcSettings

COMMENT_COLUMN = 32   # a value's comment starts after this column
WRAP = 65             # an override's comment lines are wrapped to this width
_TABLES = ("template", "wbc", "wbc.stance", "wbc.flight", "wbc.posture")
_KINDS = {"number": "a number", "integer": "an integer", "bool": "true or false",
          "string": "a string", "pairs": "a list of [number, number] pairs"}


@dataclass(frozen=True)
class Override:
    """One hand change: ``key`` (``table.key``), its ``value`` (None with ``unset``), why."""

    key: str
    value: Any
    reason: str
    unset: bool = False


@dataclass(frozen=True)
class Overrides:
    """The overrides of one file: ``argument`` its name or path as given (the written file's
    command line), ``source`` the file (``controllers/overrides/<name>.toml`` for a name)."""

    argument: str
    source: str
    items: tuple[Override, ...] = ()


def toml_value(value) -> str:
    """``value`` (a bool, str, int, float, or a list or tuple of them) as TOML text."""
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a TOML basic string
    return repr(value) if isinstance(value, float) else str(value)


@dataclass
class Entry:
    """One key of a table: tune's value and comment (``value`` None: tune does not write it,
    ``note`` says what applies then), and the override that replaces it, if any."""

    key: str
    value: Any
    comment: str = ""
    override: Override | None = None
    note: str = ""

    def lines(self) -> list[str]:
        if self.override is None:
            line = f"{self.key} = {toml_value(self.value)}"
            return [f"{line:<{COMMENT_COLUMN}} # {self.comment}" if self.comment else line]
        o = self.override
        head = f"# {self.key}: not set" if o.unset else f"{self.key} = {toml_value(o.value)}"
        tuned = ("not set" + (f" ({self.note})" if self.note else "") if self.value is None
                 else toml_value(self.value) + (f" ({self.comment})" if self.comment else ""))
        wrap = dict(width=WRAP, break_long_words=False, break_on_hyphens=False)
        comments = [*textwrap.wrap(f"override: {o.reason}", **wrap),
                    *textwrap.wrap(f"tuned: {tuned}", **wrap)]
        first = f"{head:<{COMMENT_COLUMN}} "
        return [first + f"# {comments[0]}", *(" " * len(first) + f"# {c}" for c in comments[1:])]


@dataclass
class Table:
    """The entries of one TOML table, written as ``key = value  # comment`` lines."""

    name: str
    entries: list[Entry] = field(default_factory=list)

    def add(self, key: str, value, comment: str = "") -> None:
        self.entries.append(Entry(key, value, comment))

    def get(self, key: str) -> Entry | None:
        return next((e for e in self.entries if e.key == key), None)

    def text(self) -> str:
        return "\n".join([f"[{self.name}]", *(line for e in self.entries for line in e.lines())]) \
            + "\n"


# ----------------------------------------------------------------- reading the file
def load_overrides(name_or_path: str | Path) -> Overrides:
    """Read an overrides file, a shipped name (``g1``: controllers/overrides/g1.toml) or a path
    (``./g1``, ``my.toml``; docs/contract.md, "Names and paths"); its structure is checked here,
    its keys and values against a robot's tuned tables by :func:`apply_overrides`."""
    path = resolve("overrides", name_or_path)
    argument = str(name_or_path)
    source = argument if _is_path(name_or_path, ".toml") else f"controllers/overrides/{path.name}"
    data = read_toml(path)
    check_keys(data, {"override"}, "overrides", source)
    tables = data.get("override", [])
    if not isinstance(tables, list):
        raise ConfigError("override", tables, "must be [[override]] tables", source)
    items: list[Override] = []
    for number, table in enumerate(tables, start=1):
        name = f"override[{number}]"
        if not isinstance(table, dict):
            raise ConfigError(name, table, "must be an [[override]] table", source)
        check_keys(table, {"key", "value", "unset", "reason"}, name, source)
        key = table.get("key")
        if not isinstance(key, str) or not key:
            raise ConfigError(f"{name}.key", key, 'a string naming a controller value, e.g. '
                              '"template.stance_time"', source)
        reason = table.get("reason")
        if not isinstance(reason, str) or not reason.strip():
            raise ConfigError(f"{key}.reason", reason, "a non-empty string: why tune's value is "
                              "not kept", source)
        unset = table.get("unset", False)
        if unset is not True and "unset" in table:
            raise ConfigError(f"{key}.unset", unset, "only unset = true (or no unset)", source)
        if unset == ("value" in table):
            raise ConfigError(key, table.get("value"), "give value = ... or unset = true "
                              "(exactly one)", source)
        value = table.get("value")
        if value is not None and not isinstance(value, (bool, int, float, str)) \
                and not _fits(value, "pairs"):
            raise ConfigError(key, value, "must be a number, true / false, a string or a list "
                              "of [number, number] pairs", source)
        if any(o.key == key for o in items):
            raise ConfigError(f"{name}.key", key, "given twice", source)
        items.append(Override(key, value, " ".join(reason.split()), unset))
    return Overrides(argument, source, tuple(items))


# ----------------------------------------------------------------- applying it
def _kind(default, annotation="") -> str:
    if "tuple[tuple[float, float]" in str(annotation):
        return "pairs"
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, str):
        return "string"
    return "integer" if isinstance(default, int) else "number"


def _known(table: str, robot) -> dict[str, str]:
    """The keys of ``table`` a controller file may hold, each with its kind."""
    if table == "template":
        return {f.name: _kind(f.default, f.type) for f in fields(TemplateParams)
                if f.name != "source"}
    if table == "wbc":
        return {f.name: _kind(f.default) for f in fields(WbcSettings)
                if f.name not in ("stance", "flight", "posture")}
    if table in ("wbc.stance", "wbc.flight"):
        return dict.fromkeys(WEIGHTS, "number")
    return dict.fromkeys(robot.actuated_joints, "number")   # wbc.posture


def _default_note(table: str, key: str, tables: list[Table], robot) -> str:
    """What applies where tune writes no ``key`` in ``table``."""
    if table in ("template", "wbc"):
        cls = TemplateParams if table == "template" else WbcSettings
        default = next(f.default for f in fields(cls) if f.name == key)
        return "the default" + (f" {toml_value(default)}" if default not in (None, MISSING) else "")
    if table == "wbc.posture":
        joint = robot.model.joints[robot.model.getJointId(key)]
        return f"robot.toml's posture {float(robot.posture[joint.idx_q]):.4g}"
    wbc = next((t for t in tables if t.name == "wbc"), None)
    entry = wbc.get(key) if wbc else None
    if entry is not None and entry.value is not None:
        return f"[wbc]'s {toml_value(entry.value)}"
    return f"[wbc]'s, the default {toml_value(getattr(WbcSettings(), key))}"


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _fits(value, kind: str) -> bool:
    if kind == "pairs":
        return isinstance(value, list) and len(value) > 0 and all(
            isinstance(pair, list) and len(pair) == 2 and all(map(_number, pair))
            for pair in value)
    if kind == "bool":
        return isinstance(value, bool)
    if kind == "string":
        return isinstance(value, str)
    if isinstance(value, bool):
        return False
    return isinstance(value, int) if kind == "integer" else isinstance(value, (int, float))


def apply_overrides(tables: list[Table], overrides: Overrides, robot) -> list[Table]:
    """``tables`` (tune's, changed in place; a table tune does not write is appended) with each
    override in place of tune's entry; checks each key and value's kind (the module doc)."""
    source = overrides.source
    for o in overrides.items:
        name, _, key = o.key.rpartition(".")
        if name not in _TABLES:
            raise ConfigError(o.key, o.value, "unknown key: give <table>.<key>, the table one of "
                              f"{', '.join(_TABLES)}", source)
        known = _known(name, robot)
        if key not in known:
            what = "actuated joint" if name == "wbc.posture" else "key"
            raise ConfigError(o.key, o.value, f"unknown {what} of [{name}]; known: "
                              f"{', '.join(sorted(known))}", source)
        table = next((t for t in tables if t.name == name), None)
        if table is None:
            table = Table(name)
            tables.append(table)
        entry = table.get(key)
        if o.unset:
            if entry is None:
                raise ConfigError(o.key, "unset", "tune does not write this key; nothing to "
                                  "unset", source)
        elif not _fits(o.value, known[key]):
            tuned = f" (tune's: {toml_value(entry.value)})" if entry else ""
            raise ConfigError(o.key, o.value, f"must be {_KINDS[known[key]]}{tuned}", source)
        elif entry is not None and _fits(entry.value, known[key]) and o.value == entry.value:
            raise ConfigError(o.key, o.value, "equals tune's value; remove the override", source)
        if entry is None:
            entry = Entry(key, None, note=_default_note(name, key, tables, robot))
            table.entries.append(entry)
        entry.override = o
    return tables


def check_controller_text(text: str, robot, source: str | None) -> None:
    """Check a tuned controller's text as a run would: the ``[template]`` and ``[wbc]`` tables
    and the ``[wbc.posture]`` angles on ``robot``; errors name the key and ``source``."""
    data = tomllib.loads(text)
    template_from_table(data["template"], source)
    settings = WbcSettings.from_table(data.get("wbc"), source)
    robot.with_posture(settings.posture, "wbc.posture", source)
