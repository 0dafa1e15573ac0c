"""Validation of scene tables, for both packages: one reader, one error, one message style.

Every bad input raises :class:`SceneError` (a ``ValueError``) whose message names the field as a
dotted path (``bcs[2].side``, ``path[1].confining``), the value given and what is allowed:
``<field> = <value>; allowed: <what is allowed>`` (:func:`fail`), ``<field> is missing;
allowed: it is required here`` (:func:`missing`), raised before any work. :class:`Table` reads
one TOML table field by field with typed readers and, at :meth:`Table.done`, rejects the keys
nobody read, so a misspelt knob is never silently replaced by its default. The FE² scenes
(:mod:`femdem.scene`, which re-exports this module as :mod:`femdem.validate`), the RVE scenes
(:mod:`rve.scene`) and their loading paths (:mod:`rve.loading`) all read with it. The readers
have long names (``number``, ``integer``, ``boolean``, ``string``) and the short ones the RVE
readers use (``num``, ``int``, ``bool``, ``str``, ``get``); both are the same checks.

While :attr:`Table.recorder` is a list, every typed read appends (field, kind, default, allowed)
to it: the scene reference (tools/scene_reference.py, docs/scenes.md) is built from these records.
"""

from __future__ import annotations

import builtins
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

__all__ = [
    "MISSING",
    "REQUIRED",
    "SceneError",
    "Table",
    "TableReader",
    "check_matrix",
    "check_vector",
    "fail",
    "is_number",
    "missing",
    "read_toml",
    "show",
]


class SceneError(ValueError):
    """A scene (or material parameter) field has a bad value; the message names the field, the
    value and what is allowed. Raised alike on every MPI rank (validation is deterministic)."""

    collective = True


class _Required:
    def __repr__(self) -> builtins.str:  # pragma: no cover - cosmetic
        return "REQUIRED"


#: the default of a field that must be given (``MISSING`` is the same object)
REQUIRED: Any = _Required()
MISSING: Any = REQUIRED


def show(v: Any) -> builtins.str:
    """A value as a message shows it (repr, cut at 120 characters)."""
    s = repr(v)
    return s if len(s) <= 120 else s[:117] + "..."


def fail(fld: builtins.str, value: Any, allowed: builtins.str) -> SceneError:
    """The error (built, not raised) for ``fld`` holding ``value``: '<fld> = <value>; allowed: <allowed>'."""
    return SceneError(f"{fld} = {show(value)}; allowed: {allowed}")


def missing(fld: builtins.str, allowed: builtins.str = "it is required here") -> SceneError:
    """The error (built, not raised) for a required field that is not given."""
    return SceneError(f"{fld} is missing; allowed: {allowed}")


def read_toml(path, examples: builtins.str = "scenes/*.toml") -> dict:
    """The tables of the scene file ``path`` (TOML); a missing, unreadable, binary or invalid file
    is one :class:`SceneError` in the validator's style (``scene = 'PATH' ...; allowed: ...``).
    ``examples``: where the message points for a valid file. The one reader of the FE² and the
    RVE scene files."""
    import os
    import tomllib

    name = repr(str(os.fspath(path)))
    if not os.path.isfile(path):
        raise SceneError(f"scene = {name} does not exist; allowed: an existing TOML file")
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"scene = {name}: not valid TOML ({exc}); allowed: a TOML file") from None
    except UnicodeDecodeError:
        raise SceneError(
            f"scene = {name}: not a text file (binary data); allowed: a TOML text file (see {examples})"
        ) from None
    except OSError as exc:
        raise SceneError(f"scene = {name} cannot be read ({exc.strerror})") from None


def is_number(v: Any) -> builtins.bool:
    """A real number that is not a bool."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def check_vector(
    fld: builtins.str,
    value: Any,
    length: builtins.int | Sequence[builtins.int] | None = None,
    *,
    finite: builtins.bool = True,
    positive: builtins.bool = False,
) -> list[float]:
    """A list of numbers, optionally of a given length (or one of several lengths), finite, > 0."""
    lengths = (length,) if isinstance(length, int) else tuple(length or ())
    want = ("a list of positive numbers" if positive else "a list of numbers") + (
        f" of length {' or '.join(map(builtins.str, lengths))}" if lengths else ""
    )
    if not isinstance(value, (list, tuple)) or not all(is_number(x) for x in value):
        raise fail(fld, value, want)
    if lengths and len(value) not in lengths:
        raise fail(fld, value, want)
    if finite and not all(math.isfinite(x) for x in value):
        raise fail(fld, value, want + " (finite)")
    if positive and not all(x > 0 for x in value):
        raise fail(fld, value, want)
    return [float(x) for x in value]


def check_matrix(fld: builtins.str, value: Any, rows: builtins.int, cols: builtins.int) -> list[list[float]]:
    """A rows x cols list of lists of finite numbers."""
    want = f"a {rows} x {cols} list of lists of finite numbers"
    if not isinstance(value, (list, tuple)) or len(value) != rows:
        raise fail(fld, value, want)
    out = []
    for r in value:
        if (
            not isinstance(r, (list, tuple))
            or len(r) != cols
            or not all(is_number(x) and math.isfinite(x) for x in r)
        ):
            raise fail(fld, value, want)
        out.append([float(x) for x in r])
    return out


def _one_of(choices) -> builtins.str:
    return "one of " + ", ".join(map(repr, choices))


class Table:
    """Field-by-field reader of one table of a scene; ``done()`` rejects the keys nobody read.

    ``path`` is the table's dotted field path (``"path[1]"``; ``""`` at the top level).

    >>> t = Table({"n": 3}, "load")
    >>> t.integer("n", minimum=1)
    3
    >>> t.done()
    """

    #: when a list, every typed read appends (field, kind, default, allowed) to it
    recorder: list | None = None

    def __init__(self, data: Any, path: builtins.str):
        if not isinstance(data, Mapping):
            raise fail(path, data, "a table (TOML [section] or inline {...})")
        for k in data:
            if not isinstance(k, builtins.str):
                raise fail(path, k, "string keys")
        self.data = dict(data)
        self.path = path
        self.seen: set[builtins.str] = set()

    # -- helpers ----------------------------------------------------------------------------
    def _note(self, key, kind, default, allowed="") -> None:
        if Table.recorder is not None:
            Table.recorder.append((self.field(key), kind, default, allowed))

    def field(self, key: builtins.str) -> builtins.str:
        """The dotted field name of ``key`` in this table."""
        return f"{self.path}.{key}" if self.path else key

    f = field

    def has(self, key: builtins.str) -> builtins.bool:
        return key in self.data

    def _get(self, key: builtins.str, default: Any) -> tuple[builtins.bool, Any]:
        self._note(key, "value", default)
        self.seen.add(key)
        if key in self.data:
            return True, self.data[key]
        if default is REQUIRED:
            raise missing(self.field(key))
        return False, default

    def get(self, key: builtins.str, default: Any = REQUIRED) -> Any:
        """The raw value of ``key`` (or ``default``), unchecked."""
        return self._get(key, default)[1]

    def raw(
        self,
        key: builtins.str,
        default: Any = REQUIRED,
        kind: builtins.str = "value",
        allowed: builtins.str = "",
    ) -> Any:
        """As :meth:`get`, recording ``kind`` and ``allowed`` for the scene reference."""
        self._note(key, kind, default, allowed)
        return self._get(key, default)[1]

    def done(self) -> None:
        """Reject keys that were never read (misspelt or unsupported)."""
        unknown = sorted(set(self.data) - self.seen)
        if unknown:
            extra = f" (also {', '.join(map(repr, unknown[1:]))})" if unknown[1:] else ""
            raise SceneError(
                f"{self.field(unknown[0])}: unknown key {unknown[0]!r}{extra}; allowed keys here: "
                f"{', '.join(sorted(self.seen)) or '(none)'}"
            )

    # -- typed readers ------------------------------------------------------------------------
    def number(
        self,
        key: builtins.str,
        default: Any = REQUIRED,
        *,
        minimum: float | None = None,
        maximum: float | None = None,
        exclusive_min: builtins.bool = False,
        exclusive_max: builtins.bool = False,
    ) -> float:
        """A finite number in the given bounds."""
        want = "a finite number"
        if minimum is not None:
            want += f" {'>' if exclusive_min else '>='} {minimum}"
        if maximum is not None:
            want += f"{' and' if minimum is not None else ''} {'<' if exclusive_max else '<='} {maximum}"
        self._note(key, "number", default, want)
        given, v = self._get(key, default)
        if not given:
            return v
        if not is_number(v) or not math.isfinite(v):
            raise fail(self.field(key), v, want)
        if minimum is not None and (v < minimum or (exclusive_min and v == minimum)):
            raise fail(self.field(key), v, want)
        if maximum is not None and (v > maximum or (exclusive_max and v == maximum)):
            raise fail(self.field(key), v, want)
        return float(v)

    def integer(
        self,
        key: builtins.str,
        default: Any = REQUIRED,
        *,
        minimum: builtins.int | None = None,
        maximum: builtins.int | None = None,
    ) -> builtins.int:
        """An integer (not a bool) in the given bounds."""
        want = (
            "an integer"
            + (f" >= {minimum}" if minimum is not None else "")
            + (f" <= {maximum}" if maximum is not None else "")
        )
        self._note(key, "integer", default, want)
        given, v = self._get(key, default)
        if not given:
            return v
        if not isinstance(v, int) or isinstance(v, bool):
            raise fail(self.field(key), v, want)
        if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
            raise fail(self.field(key), v, want)
        return builtins.int(v)

    def boolean(self, key: builtins.str, default: Any = REQUIRED) -> builtins.bool:
        """true or false."""
        self._note(key, "boolean", default, "true or false")
        given, v = self._get(key, default)
        if given and not isinstance(v, bool):
            raise fail(self.field(key), v, "true or false")
        return v

    def string(
        self,
        key: builtins.str,
        default: Any = REQUIRED,
        *,
        choices: Sequence[builtins.str] | None = None,
        aliases: Mapping[builtins.str, builtins.str] | None = None,
    ) -> builtins.str:
        """A string, one of ``choices`` when given (``aliases`` map other accepted names onto them)."""
        self._note(key, "string", default, _one_of(choices) if choices else "a string")
        given, v = self._get(key, default)
        if not given:
            return v
        if not isinstance(v, builtins.str):
            raise fail(self.field(key), v, "a string" + (f", {_one_of(choices)}" if choices else ""))
        if aliases and v in aliases:
            v = aliases[v]
        if choices is not None and v not in choices:
            names = list(choices) + [
                a for a, target in (aliases or {}).items() if a not in choices and target in choices
            ]
            raise fail(self.field(key), v, _one_of(names))
        return v

    def vector(
        self,
        key: builtins.str,
        default: Any = REQUIRED,
        length: builtins.int | Sequence[builtins.int] | None = None,
        *,
        positive: builtins.bool = False,
    ) -> list[float]:
        """A list of finite numbers (of ``length``, each > 0 when ``positive``)."""
        lengths = (length,) if isinstance(length, int) else tuple(length or ())
        self._note(
            key,
            "list of numbers",
            default,
            (f"{' or '.join(map(builtins.str, lengths))} " if lengths else "")
            + ("positive " if positive else "")
            + "finite numbers",
        )
        given, v = self._get(key, default)
        if not given:
            return v
        return check_vector(self.field(key), v, length, positive=positive)

    def points(self, key: builtins.str, dim: builtins.int, min_n: builtins.int) -> tuple:
        """At least ``min_n`` points of ``dim`` finite coordinates each (a tuple of tuples)."""
        want = f"a list of >= {min_n} points, each a list of {dim} finite numbers"
        self._note(key, "list of points", REQUIRED, want)
        v = self.get(key)
        if (
            not isinstance(v, list)
            or len(v) < min_n
            or not all(
                isinstance(p, list) and len(p) == dim and all(is_number(x) and math.isfinite(x) for x in p)
                for p in v
            )
        ):
            raise fail(self.field(key), v, want)
        return tuple(tuple(float(x) for x in p) for p in v)

    def table(self, key: builtins.str, default: Any = REQUIRED) -> Table | None:
        """A sub-table (None when absent and ``default`` is None)."""
        given, v = self._get(key, default)
        if not given:
            return None if v is None else Table(v, self.field(key))
        return Table(v, self.field(key))

    def list_of_tables(self, key: builtins.str, default: Any = REQUIRED) -> list[Table]:
        """An array of tables ([[...]] in TOML)."""
        given, v = self._get(key, default)
        if not given:
            return [Table(x, f"{self.field(key)}[{i}]") for i, x in enumerate(v or [])]
        if not isinstance(v, (list, tuple)):
            raise fail(self.field(key), v, "an array of tables ([[...]] in TOML)")
        return [Table(x, f"{self.field(key)}[{i}]") for i, x in enumerate(v)]

    def custom(
        self,
        key: builtins.str,
        default: Any,
        convert: Callable[[builtins.str, Any], Any],
        kind: builtins.str = "value",
        allowed: builtins.str = "",
    ) -> Any:
        """Read ``key`` and pass ``(field_name, value)`` to ``convert`` (which raises SceneError)."""
        self._note(key, kind, default, allowed)
        given, v = self._get(key, default)
        return convert(self.field(key), v) if given else v

    # -- the short names of the RVE readers ---------------------------------------------------
    def num(self, key, default=REQUIRED, lo=None, hi=None, lo_open=False, hi_open=False) -> float:
        return self.number(key, default, minimum=lo, maximum=hi, exclusive_min=lo_open, exclusive_max=hi_open)

    def int(self, key, default=REQUIRED, lo=None, hi=None) -> builtins.int:
        return self.integer(key, default, minimum=lo, maximum=hi)

    def bool(self, key, default=REQUIRED) -> builtins.bool:
        return self.boolean(key, default)

    def str(self, key, default=REQUIRED, choices=None) -> builtins.str:
        return self.string(key, default, choices=choices)


#: the name the RVE readers used; the same class
TableReader = Table
