"""Validation of scene tables: one message per bad value, naming the field, the value and what is allowed.

:class:`TableReader` reads one TOML table field by field with typed readers (``num``, ``int``,
``bool``, ``str``, ``vector``, ``points``); each read names the field as a dotted path
(``path[1].confining``), and :meth:`TableReader.done` rejects the keys nobody read, so a misspelt
knob is never silently replaced by its default. Every error is a :class:`SceneError` (a
``ValueError``) with the message ``<field> = <value>; allowed: <what is allowed>``, raised before
any work. The RVE scenes (:mod:`rve.scene`) and their loading paths (:mod:`rve.loading`) read
with it; while :attr:`TableReader.recorder` is a list, every typed read is recorded there (the
scene reference, tools/scene_reference.py, is built from the records).
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["MISSING", "SceneError", "TableReader", "fail", "is_number", "show"]

MISSING = object()


class SceneError(ValueError):
    """A scene field has a bad value; the message names the field, the value and what is allowed."""

    collective = True


def show(v: Any) -> str:
    """A value as a message shows it (repr, cut at 100 characters)."""
    s = repr(v)
    return s if len(s) <= 100 else s[:97] + "..."


def fail(fld: str, value: Any, allowed: str) -> SceneError:
    """The error for field ``fld`` holding ``value``: '<fld> = <value>; allowed: <allowed>'."""
    return SceneError(f"{fld} = {show(value)}; allowed: {allowed}")


def is_number(v) -> bool:
    """A real number that is not a bool."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class TableReader:
    """Reads one table field by field; ``done()`` rejects the keys nobody read.

    ``prefix`` is the table's dotted field path (``"path[1]"``; ``""`` at the top level).
    """

    #: when a list, every typed read appends (field, kind, default, allowed) to it: the scene
    #: reference (tools/scene_reference.py, docs/scenes.md) is built from these records
    recorder: list | None = None

    def __init__(self, data, prefix: str):
        if not isinstance(data, dict):
            raise fail(prefix, data, "a table")
        self.data, self.prefix, self.seen = data, prefix, set()

    def note(self, key, kind, default, allowed=""):
        if TableReader.recorder is not None:
            TableReader.recorder.append((self.f(key), kind, None if default is MISSING else default, allowed))

    def f(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def has(self, key: str) -> bool:
        return key in self.data

    def get(self, key: str, default=MISSING):
        self.note(key, "value", default)
        self.seen.add(key)
        if key in self.data:
            return self.data[key]
        if default is MISSING:
            raise SceneError(f"{self.f(key)} is missing; allowed: it is required here")
        return default

    def num(self, key, default=MISSING, lo=None, hi=None, lo_open=False, hi_open=False):
        want = "a finite number"
        if lo is not None:
            want += f" {'>' if lo_open else '>='} {lo}"
        if hi is not None:
            want += f"{' and' if lo is not None else ''} {'<' if hi_open else '<='} {hi}"
        self.note(key, "number", default, want)
        v = self.get(key, default)
        if v is default and not self.has(key):
            return v
        if not is_number(v) or not math.isfinite(v):
            raise fail(self.f(key), v, want)
        if lo is not None and (v < lo or (lo_open and v == lo)):
            raise fail(self.f(key), v, want)
        if hi is not None and (v > hi or (hi_open and v == hi)):
            raise fail(self.f(key), v, want)
        return float(v)

    def int(self, key, default=MISSING, lo=None, hi=None):
        want = (
            "an integer" + (f" >= {lo}" if lo is not None else "") + (f" <= {hi}" if hi is not None else "")
        )
        self.note(key, "integer", default, want)
        v = self.get(key, default)
        if v is default and not self.has(key):
            return v
        if (
            not isinstance(v, int)
            or isinstance(v, bool)
            or (lo is not None and v < lo)
            or (hi is not None and v > hi)
        ):
            raise fail(self.f(key), v, want)
        return int(v)

    def bool(self, key, default=MISSING):
        self.note(key, "boolean", default, "true or false")
        v = self.get(key, default)
        if not isinstance(v, bool):
            raise fail(self.f(key), v, "true or false")
        return v

    def str(self, key, default=MISSING, choices=None):
        self.note(
            key, "string", default, "one of " + ", ".join(map(repr, choices)) if choices else "a string"
        )
        v = self.get(key, default)
        if v is default and not self.has(key):
            return v
        if not isinstance(v, str) or (choices is not None and v not in choices):
            raise fail(self.f(key), v, "one of " + ", ".join(map(repr, choices)) if choices else "a string")
        return v

    def vector(self, key, length=None, default=MISSING, positive=False):
        want = (
            "a list of "
            + (f"{length} " if length else "")
            + ("positive " if positive else "")
            + "finite numbers"
        )
        self.note(key, "list of numbers", default, want)
        v = self.get(key, default)
        if v is default and not self.has(key):
            return v
        if (
            not isinstance(v, list)
            or not all(is_number(x) and math.isfinite(x) for x in v)
            or (length is not None and len(v) != length)
            or (positive and not all(x > 0 for x in v))
        ):
            raise fail(self.f(key), v, want)
        return tuple(float(x) for x in v)

    def points(self, key, dim, min_n):
        want = f"a list of >= {min_n} points, each a list of {dim} finite numbers"
        self.note(key, "list of points", MISSING, want)
        v = self.get(key)
        if (
            not isinstance(v, list)
            or len(v) < min_n
            or not all(
                isinstance(p, list) and len(p) == dim and all(is_number(x) and math.isfinite(x) for x in p)
                for p in v
            )
        ):
            raise fail(self.f(key), v, want)
        return tuple(tuple(float(x) for x in p) for p in v)

    def done(self):
        unknown = sorted(set(self.data) - self.seen)
        if unknown:
            extra = f" (also {', '.join(map(repr, unknown[1:]))})" if unknown[1:] else ""
            raise SceneError(
                f"{self.f(unknown[0])}: unknown key {unknown[0]!r}{extra}; allowed keys here: "
                f"{', '.join(sorted(self.seen)) or '(none)'}"
            )
