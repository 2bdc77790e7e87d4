"""The pictures of docs/conventions.md: every sheet is there and small, shows library models, and its legend fits."""

import pytest

from dev import paths
from dev.build import convention_sheets as cs
from dev.build import model_library as ml

IMAGES = paths.ROOT / "docs" / "images"
MAX_TOTAL_BYTES = 300_000  # a few pictures in the repository, not a gallery


def test_every_sheet_has_its_picture_and_they_are_small():
    pictures = [IMAGES / f"conventions_{name}.png" for name in cs.SHEETS]
    assert all(p.is_file() for p in pictures), [p.name for p in pictures if not p.is_file()]
    assert sum(p.stat().st_size for p in pictures) <= MAX_TOTAL_BYTES
    text = (paths.ROOT / "docs" / "conventions.md").read_text(encoding="utf-8")
    assert all(f"images/{p.name}" in text for p in pictures)


def test_a_legend_too_wide_for_the_sheet_takes_more_lines():
    vocabulary = ("frame", "headboard", "mattress", "bedclothes", "pillow", "legs", "body", "door")
    narrow = ml.contact_sheet(None, [], vocabulary, "a title", cell=60, columns=1)
    wide = ml.contact_sheet(None, [], vocabulary, "a title", cell=600, columns=1)
    assert wide.size == (1200, 28)  # one line
    assert narrow.size[0] == 120 and narrow.size[1] >= 28 + 20 * 4  # two entries a line at the most


def test_the_legend_has_every_role_of_the_sheets_categories_once():
    records = [(None, {"category": "dining_table"}), (None, {"category": "desk"}), (None, {"category": "rug"})]
    assert cs.vocabulary_of(records) == ("top", "base", "legs", "drawer", "glass", "rug", "border")


@pytest.mark.library  # the labelled libraries, from `make models`
def test_the_sheets_show_models_of_the_libraries():
    found = cs.library_records(paths.MODELS, paths.OUTSIDE_MODELS)
    assert [i for _, ids in cs.SHEETS.values() for i in ids if i not in found] == []
