"""Recolouring in core: targets, written palettes, natural gamuts, and the plans that use them (real library)."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from furniture_colorizer.core import materials, part_swatches, recolour, retexture
from furniture_colorizer.core.database import Database
from furniture_colorizer.core.palette import Palette, parse_hex, srgb_to_lab
from furniture_colorizer.core.textures import TextureLibrary, in_natural_gamut

ROOT = Path(__file__).resolve().parents[1] / "database"


@pytest.fixture(scope="module")
def lib():
    return TextureLibrary.load(ROOT / "textures")


def _palette(hex_code):
    c = parse_hex(hex_code)
    return Palette(np.array([c, c * 0.94, np.clip(c * 1.05, 0, 1), c * 0.8, c * 0.6]),
                   np.array([0.3, 0.2, 0.15, 0.1, 0.05]))


def test_every_category_is_recolourable_or_natural():
    assert set(materials.RECOLOURABLE) | set(materials.NATURAL) == set(materials.NAMES)
    assert not set(materials.RECOLOURABLE) & set(materials.NATURAL)
    assert all(materials.category(n).recolourable for n in materials.RECOLOURABLE)
    assert not any(materials.category(n).recolourable for n in materials.NATURAL)


def test_lab_round_trip_and_target_colour():
    rng = np.random.default_rng(0)
    colors = rng.random((200, 3))
    np.testing.assert_allclose(recolour.lab_to_srgb(srgb_to_lab(colors)), colors, atol=1e-6)
    # A red-and-white palette is red (the white bins are another colour), a shaded one its shades' mean.
    red, white = parse_hex("#B22222"), parse_hex("#F5F5F5")
    assert recolour.delta_e(recolour.target_colour([red, red * 0.97, white, white, red * 1.02]), red) < 2
    assert recolour.delta_e(recolour.target_colour([red] * 5), red) < 1e-6


def test_a_recoloured_palette_averages_to_its_tint(lib):
    teal = parse_hex("#008080")
    for category in materials.RECOLOURABLE:
        if not lib.categories().get(category):
            continue
        for swatch in [s for s in lib.swatches if s.category == category][:5]:
            written = swatch.tinted(teal).written_colors
            mean = recolour.palette_mean(written, swatch.palette.weights)
            assert recolour.delta_e(mean, teal) < 1.0, swatch.id
            # The texture's light and dark detail survives, around the new colour.
            raw_l, new_l = srgb_to_lab(swatch.palette.colors)[:, 0], srgb_to_lab(written)[:, 0]
            if np.ptp(raw_l) > 2:
                assert np.corrcoef(raw_l, new_l)[0, 1] > 0.9


def test_natural_gamuts_keep_wood_brown(lib):
    assert not in_natural_gamut("wood", parse_hex("#008080"), lib)
    assert not in_natural_gamut("wood", parse_hex("#1F4E9C"), lib)
    assert in_natural_gamut("wood", parse_hex("#8B5A2B"), lib)
    assert in_natural_gamut("fabric", parse_hex("#008080"), lib)  # any colour for a recolourable category
    assert in_natural_gamut("glass", parse_hex("#008080"), lib)  # no swatches: nothing to bound it
    # The odd few swatches aside, a category's swatches are inside its own gamut.
    for category in ("wood", "stone", "metal", "tile", "concrete"):
        swatches = [s for s in lib.swatches if s.category == category]
        inside = [in_natural_gamut(category, recolour.palette_mean(s.palette.colors, s.palette.weights), lib)
                  for s in swatches]
        assert np.mean(inside) >= recolour.GAMUT_QUANTILE - 0.02, category


def test_natural_shifts_are_bounded_and_stay_in_gamut(lib):
    rng = np.random.default_rng(1)
    shifted = 0
    for target in rng.random((40, 3)):
        for category in ("wood", "stone", "metal", "tile", "concrete"):
            swatch = lib.top_matches(np.tile(target, (5, 1)), category, m=1)[0].swatch
            written = lib.as_written(swatch, target)
            if written.tint is None:
                continue
            shifted += 1
            own = recolour.palette_mean(swatch.palette.colors, swatch.palette.weights)
            assert in_natural_gamut(category, written.tint, lib)
            gamut = lib.gamut(category)
            if gamut.contains(own, tolerance=0.0):  # (an odd swatch is first brought into the gamut)
                assert recolour.delta_e(written.tint, own) <= recolour.MAX_NATURAL_SHIFT + 0.5
                # Never farther from the target than the swatch as it was.
                assert recolour.delta_e(written.tint, target) <= recolour.delta_e(own, target) + 0.5
    assert shifted > 50


def test_plan_parts_writes_an_adapted_image_objects_colours(lib):
    database = Database.load(ROOT)
    io = next(o for o in sorted(database.of_category("sofa", "render"), key=lambda o: o.id) if len(o.parts) >= 2)
    colours = {"fabric": "#1F4E9C", "wood": "#008080"}
    parts = []
    for k, part in enumerate(io.parts):
        category = ("fabric", "wood")[k % 2]
        parts.append(dataclasses.replace(part, material_category=category, palette=_palette(colours[category])))
    adapted = dataclasses.replace(io, parts=tuple(parts))
    for plan in part_swatches.plan_parts(adapted, lib):
        assert plan.target is not None and len(plan.matches) == 10
        for match in plan.matches:
            assert match.raw_distance is not None
            if plan.material_category == "fabric":
                np.testing.assert_allclose(match.swatch.tint, plan.target)
                assert match.distance < match.raw_distance
            else:
                shown = match.swatch.tint if match.swatch.tint is not None else recolour.palette_mean(
                    match.swatch.palette.colors, match.swatch.palette.weights)
                assert in_natural_gamut("wood", shown, lib)
        # Ranked by what is written: the listed distance is the written palette's, in order, the first the chosen.
        from furniture_colorizer.core.palette import palette_distance

        shown = [palette_distance(plan.reference, m.swatch.written_colors) if m.swatch.tint is not None
                 else m.raw_distance for m in plan.matches]
        np.testing.assert_allclose([m.distance for m in plan.matches], shown, rtol=1e-9, atol=1e-9)
        assert shown == sorted(shown) and plan.chosen == 0
        # Picking an alternative writes it as the plan did.
        other = plan.matches[3].swatch
        again = part_swatches.written_swatch(lib, lib.by_id[other.id], plan.reference)
        if other.tint is None:
            assert again.tint is None
        else:
            np.testing.assert_allclose(again.tint, other.tint)


def test_recolour_palettes_is_recolour_palette_of_each(lib):
    rng = np.random.default_rng(3)
    picked = [s for c in ("fabric", "leather", "wood", "metal", "carpet") for s in lib.swatches if s.category == c][::7]
    tints = rng.random((len(picked), 3))
    many = recolour.recolour_palettes(np.stack([s.palette.colors for s in picked]),
                                      np.stack([s.palette.weights for s in picked]), tints,
                                      [s.category for s in picked])
    assert {s.category for s in picked} >= {"fabric", "wood"}
    for row, swatch, tint in zip(many, picked, tints):
        np.testing.assert_allclose(row, recolour.recolour_palette(swatch.palette, tint, swatch.category), atol=1e-12)


def test_retexture_recolours_to_the_theme_and_keeps_natural_groups_natural(lib):
    theme = np.array([parse_hex(h) for h in ("#264653", "#2A9D8F", "#E9C46A", "#F4A261", "#E76F51")])
    groups = [retexture.SlotGroup(k, c, 1.0 + k, None) for k, c in
              enumerate(("paint", "fabric", "wood", "leather", "tile", "carpet", "metal"))]
    for choice in retexture.plan(groups, theme, lib):
        if materials.category(choice.group.category).recolourable:
            np.testing.assert_allclose(choice.tint, choice.color)
            assert choice.match.distance < choice.match.raw_distance
        elif choice.tint is not None:
            assert in_natural_gamut(choice.group.category, choice.tint, lib)


def test_remembered_natural_tints_are_the_ones_computed_afresh(lib):
    """natural_tint keeps what does not depend on the target (a swatch's own colour in its gamut) and a
    target's CIELAB: the tints are those natural_tint_of computes from nothing, for new targets too, and a
    swatch palette changed is another swatch."""
    rng = np.random.default_rng(7)
    swatches = [lib.top_matches(np.tile(t, (5, 1)), "wood", m=3) for t in rng.random((4, 3))]
    for target in rng.random((6, 3)):
        for match in (m for found in swatches for m in found):
            gamut = lib.gamut("wood")
            remembered = recolour.natural_tint(match.swatch.palette, target, gamut)
            afresh = recolour.natural_tint_of(match.swatch.palette, target, gamut)
            assert (remembered is None and afresh is None) or np.array_equal(remembered, afresh)
    palette = swatches[0][0].swatch.palette
    darker = Palette(np.asarray(palette.colors) * 0.5, np.asarray(palette.weights))
    target = np.array([0.8, 0.6, 0.4])
    assert np.array_equal(recolour.natural_tint(darker, target, lib.gamut("wood")),
                          recolour.natural_tint_of(darker, target, lib.gamut("wood")))
