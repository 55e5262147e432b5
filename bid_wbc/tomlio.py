"""Reading TOML files and validating their values with errors that name the field."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from .errors import ConfigError


MAX_TOML_BYTES = 1_000_000
"""Largest TOML file read [bytes] (the shipped ones are a few kB)."""


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file; every failure is one :class:`ConfigError` naming the file: unreadable,
    larger than :data:`MAX_TOML_BYTES`, not UTF-8, or malformed TOML."""
    path = Path(path)
    try:
        with path.open("rb") as handle:
            raw = handle.read(MAX_TOML_BYTES + 1)
    except OSError as exc:
        raise ConfigError("file", str(path), f"cannot be read ({exc.strerror or exc})") from None
    if len(raw) > MAX_TOML_BYTES:
        raise ConfigError("file", str(path), f"larger than {MAX_TOML_BYTES:,} bytes; a TOML "
                          "file of bid-wbc is a few kB")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError("toml", str(path), f"not UTF-8 text (byte {raw[exc.start]:#04x} at "
                          f"offset {exc.start}); TOML files are UTF-8") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("toml", str(path), f"malformed TOML ({exc})") from None
    except RecursionError:
        raise ConfigError("toml", str(path), "malformed TOML (nested too deeply)") from None


def take_table(data: dict, key: str, source: str, required: bool = True) -> dict:
    """Return the sub-table ``key`` of ``data`` (empty when optional and absent)."""
    if key not in data:
        if required:
            raise ConfigError(key, None, "required table is missing", source)
        return {}
    value = data[key]
    if not isinstance(value, dict):
        raise ConfigError(key, value, "must be a table", source)
    return value


def check_keys(table: dict, allowed: set[str], prefix: str, source: str) -> None:
    """Reject keys that are not known (typos would otherwise be silently ignored)."""
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ConfigError(f"{prefix}.{unknown[0]}", table[unknown[0]],
                          f"unknown key; known: {', '.join(sorted(allowed))}", source)


def number(table: dict, key: str, prefix: str, source: str | None, *, default: float | None = None,
           minimum: float | None = None, maximum: float | None = None, strict_min: bool = False,
           required: bool = True) -> float:
    """A finite float from ``table[key]`` within the given bounds."""
    field = f"{prefix}.{key}" if prefix else key
    if key not in table:
        if default is not None or not required:
            return default  # type: ignore[return-value]
        raise ConfigError(field, None, "required value is missing", source)
    return finite_float(table[key], field, source, minimum=minimum, maximum=maximum,
                        strict_min=strict_min)


def finite_float(value: Any, field: str, source: str | None = None, *, minimum: float | None = None,
                 maximum: float | None = None, strict_min: bool = False) -> float:
    """Validate one number: finite, and within ``minimum`` / ``maximum``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(field, value, "must be a number", source)
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(field, value, "must be finite", source)
    if minimum is not None:
        if strict_min and value <= minimum:
            raise ConfigError(field, value, f"must be > {minimum:g}", source)
        if not strict_min and value < minimum:
            raise ConfigError(field, value, f"must be >= {minimum:g}", source)
    if maximum is not None and value > maximum:
        raise ConfigError(field, value, f"must be <= {maximum:g}", source)
    return value
