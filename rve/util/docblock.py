"""Generated blocks in the docs: one marker style, one writer.

A block is the text between ``<!-- NAME:begin -->`` and ``<!-- NAME:end -->`` (each marker on a
line of its own). The scripts that print a doc's numbers (``benchmarks/``, ``examples/``,
``tools/``) rewrite their block with ``--write`` through :func:`replace_doc_block`; everything
outside the markers is left as it is.
"""

from __future__ import annotations

import os

from .files import atomic_write

__all__ = ["doc_block_markers", "replace_doc_block"]


def doc_block_markers(name: str) -> tuple[str, str]:
    """The begin and end markers of the block ``name``."""
    return f"<!-- {name}:begin -->", f"<!-- {name}:end -->"


def replace_doc_block(path: str | os.PathLike, name: str, text: str) -> str:
    """Replace the block ``name`` of the file ``path`` by ``text`` (its trailing newlines
    dropped: the block is ``begin``, the text's lines, ``end``); atomic. Returns the path.

    A missing marker, an end before its begin or a block written twice is one plain
    ``ValueError`` naming the file and the two markers."""
    path = os.fspath(path)
    begin, end = doc_block_markers(name)
    with open(path) as fh:
        src = fh.read()
    nb, ne = src.count(begin), src.count(end)
    if nb == 0 or ne == 0:
        raise ValueError(
            f"doc block {name!r}: {path} has no block {begin} ... {end}; add the two markers, "
            "each on a line of its own, where the block belongs"
        )
    if nb > 1 or ne > 1 or src.index(end) < src.index(begin):
        raise ValueError(
            f"doc block {name!r}: {path} has {nb} {begin} and {ne} {end}"
            + (" (the end first)" if nb == ne == 1 else "")
            + "; allowed: one begin marker followed by one end marker"
        )
    a, b = src.index(begin) + len(begin), src.index(end)
    atomic_write(path, src[:a] + "\n" + text.rstrip("\n") + "\n" + src[b:], what="a doc block")
    return path
