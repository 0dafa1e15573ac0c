"""Input validation for scenes and material parameters.

Every bad input raises :class:`SceneError` with a message that names the field (a dotted path such
as ``bcs[2].side``), the value that was given and what is allowed. :class:`Table` reads one TOML
table field by field and, at :meth:`Table.done`, rejects the keys nobody asked for, so that a
misspelt knob is an error instead of a silently ignored default.

Pure Python and numpy; no DOLFINx here.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

__all__ = ["SceneError", "Table", "REQUIRED", "check_vector", "check_matrix"]


class SceneError(ValueError):
    """A scene (or material parameter) field has a bad value. The message names the field.

    Raised alike on every MPI rank (validation is deterministic, setup checks are reduced)."""

    collective = True


class _Required:
    def __repr__(self) -> str:  # pragma: no cover - cosmetic
        return "REQUIRED"


REQUIRED: Any = _Required()


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _describe(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 120 else text[:117] + "..."


def fail(field: str, value: Any, allowed: str) -> SceneError:
    """Build (not raise) the standard error ``field = value: expected allowed``."""
    return SceneError(f"{field} = {_describe(value)}: expected {allowed}")


def check_vector(field: str, value: Any, length: int | Sequence[int] | None = None,
                 *, finite: bool = True) -> list[float]:
    """A list of numbers, optionally of a given length (or one of several lengths)."""
    lengths = (length,) if isinstance(length, int) else tuple(length or ())
    want = "a list of numbers" + (f" of length {' or '.join(map(str, lengths))}" if lengths else "")
    if not isinstance(value, (list, tuple)) or not all(_is_number(x) for x in value):
        raise fail(field, value, want)
    if lengths and len(value) not in lengths:
        raise fail(field, value, want)
    if finite and not all(math.isfinite(x) for x in value):
        raise fail(field, value, want + " (finite)")
    return [float(x) for x in value]


def check_matrix(field: str, value: Any, rows: int, cols: int) -> list[list[float]]:
    want = f"a {rows} x {cols} list of lists of finite numbers"
    if not isinstance(value, (list, tuple)) or len(value) != rows:
        raise fail(field, value, want)
    out = []
    for r in value:
        if (not isinstance(r, (list, tuple)) or len(r) != cols
                or not all(_is_number(x) and math.isfinite(x) for x in r)):
            raise fail(field, value, want)
        out.append([float(x) for x in r])
    return out


class Table:
    """Field-by-field reader of one table of a scene.

    >>> t = Table({"n": 3}, "load")
    >>> t.integer("n", minimum=1)
    3
    >>> t.done()
    """

    #: when a list, every typed read appends (field, kind, default, allowed) to it: the scene
    #: reference (tools/scene_reference.py, docs/scenes.md) is built from these records
    recorder: list | None = None

    def _note(self, key: str, kind: str, default: Any, allowed: str = "") -> None:
        if Table.recorder is not None:
            Table.recorder.append((self.field(key), kind, default, allowed))

    def __init__(self, data: Any, path: str):
        if not isinstance(data, Mapping):
            raise fail(path, data, "a table (TOML [section] or inline {...})")
        for k in data:
            if not isinstance(k, str):
                raise fail(path, k, "string keys")
        self.data = dict(data)
        self.path = path
        self._seen: set[str] = set()

    # -- helpers ----------------------------------------------------------------------------
    def field(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def has(self, key: str) -> bool:
        return key in self.data

    def _get(self, key: str, default: Any) -> tuple[bool, Any]:
        self._note(key, "value", default)
        self._seen.add(key)
        if key in self.data:
            return True, self.data[key]
        if default is REQUIRED:
            raise SceneError(f"{self.field(key)} is missing: it is required")
        return False, default

    def raw(self, key: str, default: Any = REQUIRED, kind: str = "value", allowed: str = "") -> Any:
        self._note(key, kind, default, allowed)
        return self._get(key, default)[1]

    def done(self) -> None:
        """Reject keys that were never read (misspelt or unsupported)."""
        unknown = sorted(set(self.data) - self._seen)
        if unknown:
            allowed = ", ".join(sorted(self._seen)) or "(none)"
            raise SceneError(
                f"{self.field(unknown[0])}: unknown key {unknown[0]!r}"
                f"{' (also ' + ', '.join(map(repr, unknown[1:])) + ')' if unknown[1:] else ''};"
                f" allowed keys here: {allowed}")

    # -- typed readers ------------------------------------------------------------------------
    def number(self, key: str, default: Any = REQUIRED, *, minimum: float | None = None,
               maximum: float | None = None, exclusive_min: bool = False,
               exclusive_max: bool = False) -> float:
        lo = "" if minimum is None else (f"> {minimum}" if exclusive_min else f">= {minimum}")
        hi = "" if maximum is None else (f"< {maximum}" if exclusive_max else f"<= {maximum}")
        want = "a finite number" + (f" {lo}" if lo else "") + (" and" if lo and hi else "") + (
            f" {hi}" if hi else "")
        self._note(key, "number", default, want)
        given, v = self._get(key, default)
        if not given:
            return v
        if not _is_number(v) or not math.isfinite(v):
            raise fail(self.field(key), v, want)
        if minimum is not None and (v < minimum or (exclusive_min and v == minimum)):
            raise fail(self.field(key), v, want)
        if maximum is not None and (v > maximum or (exclusive_max and v == maximum)):
            raise fail(self.field(key), v, want)
        return float(v)

    def integer(self, key: str, default: Any = REQUIRED, *, minimum: int | None = None,
                maximum: int | None = None) -> int:
        want = "an integer" + (f" >= {minimum}" if minimum is not None else "") + (
            f" <= {maximum}" if maximum is not None else "")
        self._note(key, "integer", default, want)
        given, v = self._get(key, default)
        if not given:
            return v
        if not isinstance(v, int) or isinstance(v, bool):
            raise fail(self.field(key), v, want)
        if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
            raise fail(self.field(key), v, want)
        return int(v)

    def boolean(self, key: str, default: Any = REQUIRED) -> bool:
        self._note(key, "boolean", default, "true or false")
        given, v = self._get(key, default)
        if given and not isinstance(v, bool):
            raise fail(self.field(key), v, "true or false")
        return v

    def string(self, key: str, default: Any = REQUIRED, *, choices: Sequence[str] | None = None,
               aliases: Mapping[str, str] | None = None) -> str:
        self._note(key, "string", default, f"one of {', '.join(map(repr, choices))}" if choices else "a string")
        given, v = self._get(key, default)
        if not given:
            return v
        if not isinstance(v, str):
            raise fail(self.field(key), v, "a string" + (
                f", one of {', '.join(map(repr, choices))}" if choices else ""))
        if aliases and v in aliases:
            v = aliases[v]
        if choices is not None and v not in choices:
            names = list(choices) + [a for a, target in (aliases or {}).items()
                                     if a not in choices and target in choices]
            raise fail(self.field(key), v, f"one of {', '.join(map(repr, names))}")
        return v

    def vector(self, key: str, default: Any = REQUIRED,
               length: int | Sequence[int] | None = None) -> list[float]:
        lengths = (length,) if isinstance(length, int) else tuple(length or ())
        self._note(key, "list of numbers", default,
                   f"{' or '.join(map(str, lengths))} finite numbers" if lengths else "finite numbers")
        given, v = self._get(key, default)
        if not given:
            return v
        return check_vector(self.field(key), v, length)

    def table(self, key: str, default: Any = REQUIRED) -> "Table | None":
        given, v = self._get(key, default)
        if not given:
            return None if v is None else Table(v, self.field(key))
        return Table(v, self.field(key))

    def list_of_tables(self, key: str, default: Any = REQUIRED) -> list["Table"]:
        given, v = self._get(key, default)
        if not given:
            return [Table(x, f"{self.field(key)}[{i}]") for i, x in enumerate(v or [])]
        if not isinstance(v, (list, tuple)):
            raise fail(self.field(key), v, "an array of tables ([[...]] in TOML)")
        return [Table(x, f"{self.field(key)}[{i}]") for i, x in enumerate(v)]

    def custom(self, key: str, default: Any, convert: Callable[[str, Any], Any], kind: str = "value",
               allowed: str = "") -> Any:
        """Read ``key`` and pass ``(field_name, value)`` to ``convert`` (which raises SceneError)."""
        self._note(key, kind, default, allowed)
        given, v = self._get(key, default)
        return convert(self.field(key), v) if given else v
