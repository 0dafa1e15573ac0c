"""The corpus of bad inputs (tests/bad_inputs/cases.toml): every case ends with one plain message
that names the field, a non-zero exit status, no traceback, before any work.

Each case runs ``femdem.cli.main`` in this process (the MPI cases also run under ``mpiexec -n 2``
in tests/femdem/test_bad_inputs_mpi.py).
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent / "bad_inputs"
CASES = tomllib.loads((HERE / "cases.toml").read_text())["case"]


def toml_text(d: dict) -> str:
    """A small TOML writer for scene dicts (tables, arrays of tables, inline values)."""

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(v) if not isinstance(v, float) or np.isfinite(v) else ("nan" if v != v else "inf")
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f'"{k}" = {value(x)}' for k, x in v.items()) + " }"
        raise TypeError(v)

    lines = []

    def table(prefix, t):
        plain = {k: v for k, v in t.items() if not isinstance(v, dict) and not _tables(v)}
        if prefix:
            lines.append(f"[{prefix}]")
        lines.extend(f'"{k}" = {value(v)}' for k, v in plain.items())
        for k, v in t.items():
            name = f"{prefix}.{k}" if prefix else k
            if isinstance(v, dict):
                table(name, v)
            elif _tables(v):
                for item in v:
                    lines.append(f"[[{name}]]")
                    lines.extend(f'"{a}" = {value(b)}' for a, b in item.items())

    table("", d)
    return "\n".join(lines) + "\n"


def _tables(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _subst(v, names: dict):
    if isinstance(v, str):
        for k, x in names.items():
            v = v.replace("{" + k + "}", x)
        return v
    if isinstance(v, list):
        return [_subst(x, names) for x in v]
    if isinstance(v, dict):
        return {k: _subst(x, names) for k, x in v.items()}
    return v


def _set(data: dict, dotted: str, v) -> None:
    keys = dotted.split(".")
    node = data
    for k in keys[:-1]:
        node = node[int(k)] if isinstance(node, list) else node.setdefault(k, {})
    last = keys[-1]
    if isinstance(node, list):
        node[int(last)] = v
    else:
        node[last] = v


def labels(path: Path) -> Path:
    yy, xx = np.mgrid[0:60, 0:30]
    lab = np.zeros((60, 30), np.int32)
    for k, cy in enumerate((15, 44)):
        lab[((yy - cy) / 10) ** 2 + ((xx - 15) / 7) ** 2 <= 1] = k + 1
    np.save(path, lab)
    return path


def prepare(case: dict, tmp: Path) -> list[str]:
    """The case's command line, with its scene written into ``tmp``."""
    names = {"in": str(HERE), "tmp": str(tmp / "t")}
    (tmp / "t").mkdir(exist_ok=True)
    if "{labels}" in " ".join(case["argv"]):
        names["labels"] = str(labels(tmp / "labels.npy"))
    scene = tmp / "scene.toml"
    if case.get("empty"):
        scene.write_text("# nothing here\n")
    elif "base" in case:
        data = copy.deepcopy(tomllib.loads((HERE / f"{case['base']}.toml").read_text()))
        for k, v in case.get("set", {}).items():
            _set(data, k, _subst(v, names))
        scene.write_text(toml_text(data))
    names["scene"] = str(scene)
    return _subst(case["argv"], names)


def check_output(case: dict, code: int, err: str, ranks: int = 1) -> None:
    assert "Traceback" not in err, err
    assert code == case["code"], (code, err)
    lines = [ln for ln in err.splitlines() if ln.startswith("femdem: error:")]
    assert len(lines) == 1, err  # one message (one rank prints)
    for want in case["expect"]:
        assert want in err, (want, err)


@pytest.mark.parametrize("case", [c for c in CASES if not c.get("mpi_only")], ids=lambda c: c["name"])
def test_bad_input(case, tmp_path, monkeypatch, capsys):
    from femdem.cli import main

    argv = prepare(case, tmp_path)
    monkeypatch.chdir(tmp_path)  # output.dir is relative to the working directory
    code = main(argv)
    check_output(case, code, capsys.readouterr().err)
    if case["name"].startswith(("output_dir", "checkpoint_dir")):
        assert not (tmp_path / "results").exists()  # refused before any work


def test_the_corpus_holds_the_issue_cases():
    names = {c["name"] for c in CASES}
    assert len(names) == len(CASES) >= 35
    assert sum(c.get("mpi", False) for c in CASES) >= 5
