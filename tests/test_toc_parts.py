"""The sidebar's parts (tools/studies.py): every chapter in exactly one part, the toc in reading order."""

import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tools"))
import studies as S  # noqa: E402

CHAPTERS = {c: {"title": c.upper(), "notebook": "t.md", "parameters": {}} for c in ("one", "two", "three")}


def write(tmp_path, parts):
    p = tmp_path / "studies.yml"
    p.write_text(yaml.safe_dump({"chapters": CHAPTERS, **({"parts": parts} if parts is not None else {})}))
    return p


def test_the_toc_follows_the_parts_with_the_intro_first_and_the_references_last(tmp_path):
    parts = [{"caption": "B", "chapters": ["three"]}, {"caption": "A", "chapters": ["one", "two"]}]
    path = write(tmp_path, parts)
    chapters = S.load_studies(path)
    toc = yaml.safe_load(S.toc_yml(chapters, S.load_parts(path, chapters)))
    assert [p["caption"] for p in toc["parts"]] == ["B", "A"]
    assert [e["file"] for e in toc["parts"][0]["chapters"]] == ["intro", "three"]
    assert [e["file"] for e in toc["parts"][1]["chapters"]] == ["one", "two", "references"]
    assert all(p["numbered"] for p in toc["parts"])
    assert S.load_parts(write(tmp_path, None), chapters) is None          # no parts: the flat toc


@pytest.mark.parametrize("parts, message", [
    ([{"caption": "A", "chapters": ["one", "two"]}], r"missing \['three'\]"),
    ([{"caption": "A", "chapters": ["one", "two", "three", "two"]}], r"twice \['two'\]"),
    ([{"caption": "A", "chapters": ["one", "two", "three", "four"]}], r"unknown \['four'\]"),
    ([{"title": "A", "chapters": ["one"]}], r"must be a list of"),
])
def test_bad_parts_are_refused(tmp_path, parts, message):
    path = write(tmp_path, parts)
    with pytest.raises(S.StudiesError, match=message):
        S.load_parts(path, S.load_studies(path))


def test_the_books_parts_list_every_chapter_and_keep_the_thesis_order():
    chapters = S.load_studies(REPO / "notebooks" / "studies.yml")
    parts = S.load_parts(REPO / "notebooks" / "studies.yml", chapters)
    assert len(parts) >= 3
    order = [c for _, ids in parts for c in ids]
    assert order.index("high-flow-agr") < order.index("nominal-ors")      # thesis 6.2 before 6.3
    assert order[0] == "claims"                                           # the ledger first
