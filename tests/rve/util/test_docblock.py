"""rve.util.docblock: the one writer of the docs' generated blocks."""

import glob
import os
import re

import pytest

from rve.util.docblock import doc_block_markers, replace_doc_block

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..")


def test_the_block_between_the_markers_is_replaced_and_nothing_else(tmp_path):
    doc = tmp_path / "d.md"
    doc.write_text(
        "head\n<!-- t:begin -->\nold\nlines\n<!-- t:end -->\ntail\n<!-- u:begin -->\nkept\n<!-- u:end -->\n"
    )
    replace_doc_block(doc, "t", "new | table\n\n")  # trailing newlines dropped: begin, lines, end
    assert doc.read_text() == (
        "head\n<!-- t:begin -->\nnew | table\n<!-- t:end -->\ntail\n<!-- u:begin -->\nkept\n<!-- u:end -->\n"
    )
    replace_doc_block(doc, "t", "new | table")  # a second write of the same text changes nothing
    assert doc.read_text().count("new | table") == 1
    assert not [p for p in os.listdir(tmp_path) if p != "d.md"]  # no temporary left beside it


@pytest.mark.parametrize(
    "text, says",
    [
        ("no markers\n", "has no block <!-- t:begin --> ... <!-- t:end -->"),
        ("<!-- t:begin -->\nx\n", "has no block"),
        ("<!-- t:end -->\n<!-- t:begin -->\n", "the end first"),
        ("<!-- t:begin -->\n<!-- t:end -->\n<!-- t:begin -->\n<!-- t:end -->\n", "has 2 <!-- t:begin -->"),
    ],
)
def test_missing_or_misplaced_markers_are_one_plain_error_and_the_file_is_untouched(tmp_path, text, says):
    doc = tmp_path / "d.md"
    doc.write_text(text)
    with pytest.raises(ValueError, match=re.escape(says)) as e:
        replace_doc_block(doc, "t", "new")
    assert str(doc) in str(e.value)
    assert doc.read_text() == text


def test_every_generated_block_in_the_docs_has_the_one_marker_style():
    """Each begin marker of docs/*.md has its end marker after it, and no other style is left
    (the writers in benchmarks/, examples/ and tools/ all go through replace_doc_block)."""
    names = set()
    for path in glob.glob(os.path.join(ROOT, "docs", "*.md")):
        src = open(path).read()
        assert "<!-- BEGIN " not in src and "<!-- /" not in src, path
        for name in re.findall(r"^<!-- (\S+):begin -->$", src, flags=re.M):  # a marker is a line
            begin, end = doc_block_markers(name)
            assert src.count(begin) == 1 and src.count(end) == 1 and src.index(begin) < src.index(end)
            names.add(name)
    written = {  # the blocks the scripts write (their --write)
        "ch2_friction_sweep",
        "ch2_critical_state",
        "ch2_peak_strength",
        "ch2_sliding_gap",
        "ch3_morphology_study",
        "bench_macro_drivers",
        "fe2_band_study_band",
        "fe2_footing",
        "engine_accuracy",
        "bench_tradeoffs",
        "bench_band",
        "bench_batch",
        "bench_cost",
        "mutation",
    }
    assert written <= names, written - names
