"""Retrieval from the real bundled texture library, and the theme plan."""

import json
from pathlib import Path

import numpy as np
import pytest

from furniture_colorizer.core import materials, palette, retexture
from furniture_colorizer.core.errors import TextureLibraryError
from furniture_colorizer.core.textures import TOP_M, TextureLibrary, choose

ROOT = Path(__file__).resolve().parents[1]
LIBRARY = ROOT / "database" / "textures"


@pytest.fixture(scope="module")
def lib():
    return TextureLibrary.load(LIBRARY)


def test_library_holds_real_interior_swatches(lib):
    # The product asks for 1,500; the real sources available give 1,327 (README, "The texture library").
    assert len(lib.swatches) >= 1300
    assert set(lib.categories()) <= set(materials.NAMES)
    for swatch in lib.swatches[::97]:
        assert swatch.image_path.is_file()
        assert swatch.licence and swatch.source
        assert swatch.tile_size_m > 0


def test_top_m_are_the_nearest_within_the_category(lib):
    query = palette.parse_theme("#6B4F3A #8A6A50 #4A3526 #A88B6E #2E2118")
    matches = lib.top_matches(query, "wood")
    assert len(matches) == TOP_M
    assert all(m.swatch.category == "wood" for m in matches)
    distances = [m.distance for m in matches]
    assert distances == sorted(distances)
    wood = [s for s in lib.swatches if s.category == "wood"]
    every = sorted(palette.palette_distance(query, s.palette.colors) for s in wood)
    np.testing.assert_allclose(distances, every[:TOP_M])


def test_random_among_m_is_seeded_and_stays_in_the_top_m(lib):
    matches = lib.top_matches(palette.parse_theme("#C0C0C0 #808080 #404040 #E0E0E0 #202020"), "metal")
    picks = [choose(matches, randomize=True, seed=s).swatch.id for s in range(20)]
    assert picks == [choose(matches, randomize=True, seed=s).swatch.id for s in range(20)]
    assert set(picks) <= {m.swatch.id for m in matches}
    assert len(set(picks)) > 1
    assert choose(matches).swatch.id == matches[0].swatch.id


def test_nearest_to_colour_prefers_swatches_mostly_of_that_colour(lib):
    red = palette.parse_hex("#B22222")
    best = lib.nearest_to_color(red, "fabric", m=1)[0].swatch
    dominant = best.palette.colors[0]
    assert np.linalg.norm(palette.srgb_to_lab(dominant) - palette.srgb_to_lab(red)) < 40


def test_unknown_category_and_bad_files(lib, tmp_path):
    with pytest.raises(TextureLibraryError, match="unknown material category"):
        lib.top_matches(np.zeros((5, 3)), "cheese")
    with pytest.raises(TextureLibraryError, match="no texture library"):
        TextureLibrary.load(tmp_path)
    (tmp_path / "library.json").write_text(json.dumps({"schema": "furniture_colorizer.textures",
                                                       "schema_version": 99, "swatches": []}))
    with pytest.raises(TextureLibraryError, match="schema version"):
        TextureLibrary.load(tmp_path)


def test_theme_plan_keeps_light_things_light(lib):
    theme = palette.parse_theme("#1B1B1B #F4F1EA #7A5C3E #3F5E7A #C9A66B")
    groups = [
        retexture.SlotGroup("wall", "paint", 30.0, palette.parse_hex("#EEEEEE")),
        retexture.SlotGroup("floor", "wood", 12.0, palette.parse_hex("#5A3D22")),
        retexture.SlotGroup("sofa", "fabric", 4.0, palette.parse_hex("#2A2A2A")),
    ]
    index = retexture.assign_theme_colors(groups, theme)
    assert index[0] == 1  # the light wall takes the light colour, not the first one
    assert index[2] == 0  # the dark sofa takes the dark one
    choices = retexture.plan(groups, theme, lib)
    assert [c.match.swatch.category for c in choices] == ["paint", "wood", "fabric"]


def test_five_largest_groups_use_all_five_theme_colours():
    theme = palette.parse_theme("#101010 #404040 #808080 #B0B0B0 #F0F0F0")
    groups = [retexture.SlotGroup(i, "paint", 10.0 - i, palette.parse_hex("#777777")) for i in range(7)]
    index = retexture.assign_theme_colors(groups, theme)
    assert sorted(index[:5]) == [0, 1, 2, 3, 4]
    assert index[5] == index[6] == 2  # smaller groups: nearest lightness
