"""rve.util.validation's TableReader: every typed read on good values, on each kind of bad value
(the message '<field> = <value>; allowed: <what>'), bounds at and beside their edges, defaults,
missing and unknown keys, and the recorder that builds the scene reference."""

from __future__ import annotations

import math

import pytest

from rve.util.validation import MISSING, SceneError, TableReader, fail, is_number, read_toml, show


def err(call, message):
    with pytest.raises(SceneError) as e:
        call()
    assert str(e.value) == message


def test_fail_show_is_number():
    e = fail("a.b", 3, "an integer")
    assert isinstance(e, ValueError) and e.collective and str(e) == "a.b = 3; allowed: an integer"
    assert show("x" * 118) == repr("x" * 118) and show("x" * 119) == repr("x" * 119)[:117] + "..."
    assert [is_number(v) for v in (1, 1.5, True, "1", None, math.nan)] == [
        True,
        True,
        False,
        False,
        False,
        True,
    ]


def test_reader_basics_and_unknown_keys():
    err(lambda: TableReader([1], "grains"), "grains = [1]; allowed: a table (TOML [section] or inline {...})")
    t = TableReader({"a": 1, "b": 2, "zz": 3, "c": 4}, "cell")
    assert t.f("a") == "cell.a" and TableReader({}, "").f("a") == "a"
    assert t.has("a") and not t.has("x")
    assert t.get("a") == 1 and t.get("nope", 5) == 5 and t.get("none", None) is None
    err(lambda: t.get("absent"), "cell.absent is missing; allowed: it is required here")
    err(t.done, "cell.b: unknown key 'b' (also 'c', 'zz'); allowed keys here: a, absent, none, nope")
    err(TableReader({"q": 1}, "s").done, "s.q: unknown key 'q'; allowed keys here: (none)")
    r = TableReader({"q": 1}, "s")
    r.get("q")
    assert r.done() is None


@pytest.mark.parametrize(
    "kw,good,bad,want",
    [
        ({}, [0, -1e300, 2.5], [], "a finite number"),
        ({"lo": 0.0}, [0, 0.0, 3], [-1e-300], "a finite number >= 0.0"),
        ({"lo": 0.0, "lo_open": True}, [1e-300], [0.0, -1], "a finite number > 0.0"),
        ({"hi": 1.0}, [1.0, -5], [1.0000001], "a finite number <= 1.0"),
        ({"hi": 1.0, "hi_open": True}, [0.999], [1.0, 2], "a finite number < 1.0"),
        ({"lo": 0, "hi": 1, "lo_open": True}, [0.5, 1], [0, 1.5], "a finite number > 0 and <= 1"),
    ],
)
def test_num(kw, good, bad, want):
    for v in good:
        r = TableReader({"x": v}, "t").num("x", **kw)
        assert r == v and isinstance(r, float)
    for v in bad + [math.nan, math.inf, "1", True, None]:
        err(lambda v=v: TableReader({"x": v}, "t").num("x", **kw), f"t.x = {v!r}; allowed: {want}")
    assert TableReader({}, "t").num("x", 0.25, **kw) == 0.25
    assert TableReader({}, "t").num("x", None, **kw) is None
    err(lambda: TableReader({}, "t").num("x", **kw), "t.x is missing; allowed: it is required here")


def test_int_bool_str():
    t = TableReader({"n": 3, "b": True, "s": "abc", "f": 2.0, "nb": False}, "")
    assert t.int("n", lo=3, hi=3) == 3 and isinstance(t.int("n"), int)
    err(lambda: t.int("n", lo=4), "n = 3; allowed: an integer >= 4")
    err(lambda: t.int("n", hi=2), "n = 3; allowed: an integer <= 2")
    err(lambda: t.int("n", lo=0, hi=2), "n = 3; allowed: an integer >= 0 <= 2")
    err(lambda: t.int("f"), "f = 2.0; allowed: an integer")
    err(lambda: t.int("b"), "b = True; allowed: an integer")
    assert t.int("none", 5) == 5 and t.int("none2", None, lo=1) is None
    assert t.bool("b") is True and t.bool("nb") is False and t.bool("nob", False) is False
    err(lambda: t.bool("n"), "n = 3; allowed: true or false")
    assert t.str("s") == "abc" and t.str("s", choices=("abc", "d")) == "abc"
    assert t.str("nos", "dflt", choices=("x",)) == "dflt"
    err(lambda: t.str("n"), "n = 3; allowed: a string")
    err(lambda: t.str("n", choices=("a", "b")), "n = 3; allowed: a string, one of 'a', 'b'")
    err(lambda: t.str("s", choices=("a", "b")), "s = 'abc'; allowed: one of 'a', 'b'")


def test_vector_and_points():
    t = TableReader({"v": [1, 2], "p": [[0, 1], [2.5, 3]], "neg": [1, -1], "t": (1, 2)}, "g")
    assert t.vector("v") == [1.0, 2.0] and t.vector("v", length=2) == [1.0, 2.0]
    assert t.vector("v", positive=True) == [1.0, 2.0]
    err(lambda: t.vector("v", length=3), "g.v = [1, 2]; allowed: a list of numbers of length 3")
    err(lambda: t.vector("neg", positive=True), "g.neg = [1, -1]; allowed: a list of positive numbers")
    err(
        lambda: t.vector("neg", length=2, positive=True),
        "g.neg = [1, -1]; allowed: a list of positive numbers of length 2",
    )
    assert t.vector("t") == [1.0, 2.0]  # a tuple is a list of numbers too
    for bad, want in (
        ([1, math.inf], "a list of numbers (finite)"),
        ([1, "a"], "a list of numbers"),
        ([True], "a list of numbers"),
    ):
        err(lambda bad=bad: TableReader({"v": bad}, "g").vector("v"), f"g.v = {bad!r}; allowed: {want}")
    err(
        lambda: TableReader({"v": [0.0]}, "g").vector("v", positive=True),
        "g.v = [0.0]; allowed: a list of positive numbers",
    )
    assert t.vector("nov", default=(1.0,)) == (1.0,)
    assert t.points("p", 2, 2) == ((0.0, 1.0), (2.5, 3.0))
    want = "a list of >= 3 points, each a list of 2 finite numbers"
    err(lambda: t.points("p", 2, 3), f"g.p = [[0, 1], [2.5, 3]]; allowed: {want}")
    for bad in (
        [[0, 1], [2, 3], [4]],
        [[0, 1], [2, 3], (4, 5)],
        [[0, 1], [2, 3], [4, math.nan]],
        "abc",
        [[0, 1], [2, 3], [4, True]],
    ):
        err(lambda bad=bad: TableReader({"p": bad}, "g").points("p", 2, 3), f"g.p = {bad!r}; allowed: {want}")
    err(lambda: TableReader({}, "g").points("p", 2, 3), "g.p is missing; allowed: it is required here")


def test_recorder_notes_every_typed_read():
    rec = []
    TableReader.recorder = rec
    try:
        t = TableReader({"x": 1.0, "pts": [[0.0, 0.0]]}, "s")
        t.num("x", lo=0.0)
        t.int("n", 2, lo=1)
        t.bool("b", True)
        t.str("k", "a", choices=("a", "b"))
        t.str("w", "z")
        t.vector("v", None, length=2, positive=True)
        t.points("pts", 2, 1)
        t.get("g", 4)
    finally:
        TableReader.recorder = None
    typed = [r for r in rec if r[1] != "value"]
    assert typed == [
        ("s.x", "number", MISSING, "a finite number >= 0.0"),
        ("s.n", "integer", 2, "an integer >= 1"),
        ("s.b", "boolean", True, "true or false"),
        ("s.k", "string", "a", "one of 'a', 'b'"),
        ("s.w", "string", "z", "a string"),
        ("s.v", "list of numbers", None, "2 positive finite numbers"),
        ("s.pts", "list of points", MISSING, "a list of >= 1 points, each a list of 2 finite numbers"),
    ]
    assert ("s.g", "value", 4, "") in rec and ("s.x", "value", MISSING, "") in rec


def test_two_unknown_keys_and_defaults_in_the_records():
    err(TableReader({"a": 1, "b": 2}, "s").done, "s.a: unknown key 'a' (also 'b'); allowed keys here: (none)")
    rec = []
    TableReader.recorder = rec
    try:
        t = TableReader({}, "s")
        t.num("x", 0.5)
        t.vector("v", (1.0, 2.0), length=2)
    finally:
        TableReader.recorder = None
    assert ("s.x", "number", 0.5, "a finite number") in rec
    assert ("s.v", "list of numbers", (1.0, 2.0), "2 finite numbers") in rec


def test_read_toml_reads_a_scene_file_and_names_each_kind_of_bad_file(tmp_path):
    """The one reader of the FE² and the RVE scene files: the tables of a valid file; a missing,
    invalid or binary file is one message 'scene = <path> ...; allowed: ...'."""
    good = tmp_path / "good.toml"
    good.write_text('[mesh]\nkind = "box"\ncells = [1, 2]\n')
    assert read_toml(good) == {"mesh": {"kind": "box", "cells": [1, 2]}}
    missing_file = tmp_path / "missing.toml"
    err(
        lambda: read_toml(missing_file),
        f"scene = {str(missing_file)!r} does not exist; allowed: an existing TOML file",
    )
    broken = tmp_path / "broken.toml"
    broken.write_text("[mesh\n")
    with pytest.raises(
        SceneError, match=r"^scene = '.*broken\.toml': not valid TOML \(.*\); allowed: a TOML file$"
    ):
        read_toml(broken)
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00 not text")
    err(
        lambda: read_toml(binary, "scenes/rve_*.toml"),
        f"scene = {str(binary)!r}: not a text file (binary data); allowed: a TOML text file "
        "(see scenes/rve_*.toml)",
    )
