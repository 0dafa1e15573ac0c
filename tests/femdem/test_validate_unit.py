"""femdem.validate's Table reader and checks (no DOLFINx): every typed read on a good value, on
each kind of bad value (the message names the field, the value and what is allowed), bounds at
and beside their edges, defaults, unknown keys, and the recorder that builds the scene reference."""

from __future__ import annotations

import math

import pytest

from femdem.validate import REQUIRED, SceneError, Table, check_matrix, check_vector, fail


def err(call, message):
    with pytest.raises(SceneError) as e:
        call()
    assert str(e.value) == message
    return e.value


def test_fail_and_long_values():
    e = fail("a.b", 3, "an integer")
    assert isinstance(e, SceneError) and isinstance(e, ValueError) and e.collective
    assert str(e) == "a.b = 3; allowed: an integer"
    long = "x" * 200
    assert str(fail("f", long, "short")) == f"f = {repr(long)[:117]}...; allowed: short"
    s = "y" * 118  # repr is 120 characters: shown whole
    assert str(fail("f", s, "ok")) == f"f = {s!r}; allowed: ok"


def test_check_vector():
    assert check_vector("v", [1, 2.5]) == [1.0, 2.5] and isinstance(check_vector("v", (1,))[0], float)
    assert check_vector("v", [1, 2, 3], 3) == [1.0, 2.0, 3.0]
    assert check_vector("v", [1, 2], (2, 3)) == [1.0, 2.0]
    assert check_vector("v", [math.inf], finite=False) == [math.inf]
    err(lambda: check_vector("v", [1, 2], 3), "v = [1, 2]; allowed: a list of numbers of length 3")
    err(lambda: check_vector("v", [1], (2, 3)), "v = [1]; allowed: a list of numbers of length 2 or 3")
    err(lambda: check_vector("v", "12"), "v = '12'; allowed: a list of numbers")
    err(lambda: check_vector("v", [1, True]), "v = [1, True]; allowed: a list of numbers")
    err(lambda: check_vector("v", [1, math.nan]), "v = [1, nan]; allowed: a list of numbers (finite)")
    err(
        lambda: check_vector("v", [math.inf], 1), "v = [inf]; allowed: a list of numbers of length 1 (finite)"
    )


def test_check_matrix():
    assert check_matrix("m", [[1, 2], (3, 4.5)], 2, 2) == [[1.0, 2.0], [3.0, 4.5]]
    want = "allowed: a 2 x 2 list of lists of finite numbers"
    for bad in (
        [[1, 2]],
        [[1, 2], [3]],
        [[1, 2], [3, math.inf]],
        [[1, 2], "ab"],
        "ab",
        [[1, 2], [3, False]],
        [[1, 2], [3, 4], [5, 6]],
    ):
        err(lambda bad=bad: check_matrix("m", bad, 2, 2), f"m = {bad!r}; {want}")


def test_table_basics_and_unknown_keys():
    err(lambda: Table([1], "load"), "load = [1]; allowed: a table (TOML [section] or inline {...})")
    err(lambda: Table({1: 2}, "load"), "load = 1; allowed: string keys")
    t = Table({"a": 1, "b": 2, "zz": 3, "c": 4}, "load")
    assert t.field("a") == "load.a" and Table({}, "").field("a") == "a"
    assert t.has("a") and not t.has("x")
    assert t.raw("a") == 1 and t.raw("missing", 7) == 7
    err(lambda: t.raw("absent"), "load.absent is missing; allowed: it is required here")
    err(t.done, "load.b: unknown key 'b' (also 'c', 'zz'); allowed keys here: a, absent, missing")
    t2 = Table({"q": 1}, "s")
    err(t2.done, "s.q: unknown key 'q'; allowed keys here: (none)")
    t3 = Table({"q": 1}, "s")
    t3.raw("q")
    assert t3.done() is None


@pytest.mark.parametrize(
    "kw,good,bad,want",
    [
        ({}, [0, -1e300, 2.5], [], "a finite number"),
        ({"minimum": 0.0}, [0, 0.0, 3], [-1e-300], "a finite number >= 0.0"),
        ({"minimum": 0.0, "exclusive_min": True}, [1e-300], [0.0, -1], "a finite number > 0.0"),
        ({"maximum": 1.0}, [1.0, -5], [1.0000001], "a finite number <= 1.0"),
        ({"maximum": 1.0, "exclusive_max": True}, [0.999], [1.0, 2], "a finite number < 1.0"),
        (
            {"minimum": 0, "maximum": 1, "exclusive_min": True},
            [0.5, 1],
            [0, 1.5],
            "a finite number > 0 and <= 1",
        ),
    ],
)
def test_number(kw, good, bad, want):
    for v in good:
        r = Table({"x": v}, "t").number("x", **kw)
        assert r == v and isinstance(r, float)
    for v in bad + [math.nan, math.inf, "1", True, None]:
        err(lambda v=v: Table({"x": v}, "t").number("x", **kw), f"t.x = {v!r}; allowed: {want}")
    assert Table({}, "t").number("x", 0.25, **kw) == 0.25  # a default is returned as it is
    assert Table({}, "t").number("x", None, **kw) is None
    err(lambda: Table({}, "t").number("x", **kw), "t.x is missing; allowed: it is required here")


def test_integer_boolean_string():
    t = Table({"n": 3, "b": True, "s": "abc", "f": 2.0, "nb": False, "al": "old"}, "")
    assert t.integer("n", minimum=3, maximum=3) == 3
    err(lambda: t.integer("n", minimum=4), "n = 3; allowed: an integer >= 4")
    err(lambda: t.integer("n", maximum=2), "n = 3; allowed: an integer <= 2")
    err(lambda: t.integer("n", minimum=0, maximum=2), "n = 3; allowed: an integer >= 0 <= 2")
    err(lambda: t.integer("f"), "f = 2.0; allowed: an integer")
    err(lambda: t.integer("b"), "b = True; allowed: an integer")
    assert t.integer("none", 5) == 5 and t.integer("none2", None, minimum=1) is None
    assert t.boolean("b") is True and t.boolean("nb") is False and t.boolean("nob", False) is False
    err(lambda: t.boolean("n"), "n = 3; allowed: true or false")
    assert t.string("s") == "abc" and t.string("s", choices=["abc", "d"]) == "abc"
    assert t.string("nos", "dflt", choices=["x"]) == "dflt"
    err(lambda: t.string("n"), "n = 3; allowed: a string")
    err(lambda: t.string("n", choices=["a", "b"]), "n = 3; allowed: a string, one of 'a', 'b'")
    err(lambda: t.string("s", choices=["a", "b"]), "s = 'abc'; allowed: one of 'a', 'b'")
    assert t.string("al", choices=["new"], aliases={"old": "new"}) == "new"
    err(
        lambda: t.string("s", choices=["new"], aliases={"old": "new", "x": "other", "new": "new"}),
        "s = 'abc'; allowed: one of 'new', 'old'",
    )


def test_vector_table_list_of_tables_custom():
    t = Table({"v": [1, 2], "sub": {"k": 1}, "arr": [{"a": 1}, {"b": 2}], "c": 5, "bad": 3}, "top")
    assert t.vector("v", length=2) == [1.0, 2.0]
    err(lambda: t.vector("v", length=(3, 4)), "top.v = [1, 2]; allowed: a list of numbers of length 3 or 4")
    assert t.vector("nov", [0.0]) == [0.0]
    sub = t.table("sub")
    assert isinstance(sub, Table) and sub.path == "top.sub" and sub.integer("k") == 1
    assert t.table("nosub", None) is None
    d = t.table("nosub2", {"z": 1})
    assert d.path == "top.nosub2" and d.data == {"z": 1}
    arr = t.list_of_tables("arr")
    assert [a.path for a in arr] == ["top.arr[0]", "top.arr[1]"] and arr[1].data == {"b": 2}
    assert t.list_of_tables("noarr", None) == []
    assert [x.path for x in t.list_of_tables("noarr2", [{}])] == ["top.noarr2[0]"]
    err(lambda: t.list_of_tables("bad"), "top.bad = 3; allowed: an array of tables ([[...]] in TOML)")
    err(
        lambda: Table({"arr": [1]}, "p").list_of_tables("arr"),
        "p.arr[0] = 1; allowed: a table (TOML [section] or inline {...})",
    )
    assert t.custom("c", 0, lambda f, v: (f, v * 2)) == ("top.c", 10)
    assert t.custom("noc", "d", lambda f, v: 1 / 0) == "d"
    t.done()


def test_recorder_notes_every_typed_read():
    rec = []
    Table.recorder = rec
    try:
        t = Table({"x": 1.0}, "s")
        t.number("x", minimum=0.0)
        t.integer("n", 2, minimum=1)
        t.boolean("b", True)
        t.string("k", "a", choices=["a", "b"])
        t.string("w", "z")
        t.vector("v", None, length=(2, 3))
        t.vector("u", None)
        t.raw("r", 1, kind="thing", allowed="anything")
        t.custom("c", 3, lambda f, v: v, kind="special", allowed="what")
    finally:
        Table.recorder = None
    notes = [r for r in rec if r[1] != "value"]
    assert notes == [
        ("s.x", "number", REQUIRED, "a finite number >= 0.0"),
        ("s.n", "integer", 2, "an integer >= 1"),
        ("s.b", "boolean", True, "true or false"),
        ("s.k", "string", "a", "one of 'a', 'b'"),
        ("s.w", "string", "z", "a string"),
        ("s.v", "list of numbers", None, "2 or 3 finite numbers"),
        ("s.u", "list of numbers", None, "finite numbers"),
        ("s.r", "thing", 1, "anything"),
        ("s.c", "special", 3, "what"),
    ]
    Table({"y": 1}, "q").number("y")  # recorder off: nothing appended
    assert len(rec) == len(notes) + sum(r[1] == "value" for r in rec)


def test_message_edges_and_value_records():
    """A repr of exactly 121 characters is cut; two unknown keys name the second in '(also ...)';
    every read also records (field, 'value', default, '') (raw's and custom's kinds default to
    'value'); REQUIRED shows as REQUIRED."""
    s = "z" * 119  # repr: 121 characters
    assert str(fail("f", s, "ok")) == f"f = {repr(s)[:117]}...; allowed: ok"
    t = Table({"a": 1, "b": 2}, "s")
    err(t.done, "s.a: unknown key 'a' (also 'b'); allowed keys here: (none)")
    rec = []
    Table.recorder = rec
    try:
        t = Table({"x": 1.0}, "s")
        t.raw("x")
        t.raw("y", 2)
        t.custom("z", 3, lambda f, v: v)
        t.vector("v", [1.0])
    finally:
        Table.recorder = None
    assert rec == [
        ("s.x", "value", REQUIRED, ""),
        ("s.x", "value", REQUIRED, ""),
        ("s.y", "value", 2, ""),
        ("s.y", "value", 2, ""),
        ("s.z", "value", 3, ""),
        ("s.z", "value", 3, ""),
        ("s.v", "list of numbers", [1.0], "finite numbers"),
        ("s.v", "value", [1.0], ""),
    ]
    assert repr(REQUIRED) == "REQUIRED"
