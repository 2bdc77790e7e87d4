"""Theme adaptation (core/theme_adapt.py) on the bundled database's image objects and the shipped scheme model."""

from pathlib import Path

import numpy as np
import pytest

from furniture_colorizer.core import mrf
from furniture_colorizer.core import scheme_model as sm
from furniture_colorizer.core import theme_adapt as ta
from furniture_colorizer.core.database import Database
from furniture_colorizer.core.palette import palette_distances, parse_theme, srgb_to_lab

ROOT = Path(__file__).resolve().parents[1]
THEMES = [parse_theme(t) for t in ("#264653 #2A9D8F #E9C46A #F4A261 #E76F51",   # teal to orange
                                    "#1B3A4B #3E7CB1 #81A4CD #DBE4EE #F17300",   # blues
                                    "#F7D6E0 #F2B5D4 #EFF7F6 #B2F7EF #7BDFF2")]  # pastel
BAD = {"identical": np.tile([0.2, 0.5, 0.4], (5, 1)), "black": np.zeros((5, 3)), "white": np.ones((5, 3))}


@pytest.fixture(scope="module")
def db():
    return Database.load(ROOT / "database")


@pytest.fixture(scope="module")
def model():
    return sm.SchemeModel.load(ROOT / "database" / "scheme_model")


def adaptable(db, category=None, min_parts=1):
    objs = sorted(db.image_objects.values(), key=lambda o: o.id)
    return [o for o in objs if (category is None or o.category == category)
            and len(ta.layout(o).parts) >= min_parts]


def recoloured_lab(obj, adapted):
    """CIELAB of every recolourable part's palette colours, before and after."""
    lay = ta.layout(obj)
    before = np.concatenate([srgb_to_lab(obj.parts[k].palette.colors) for k in lay.parts])
    after = np.concatenate([srgb_to_lab(adapted.parts[k].palette.colors) for k in lay.parts])
    return before, after


def test_the_database_has_objects_to_adapt_and_photo_parts_are_left_alone(db):
    several = adaptable(db, min_parts=2)
    assert len(several) > 100
    for obj in db.image_objects.values():
        lay = ta.layout(obj)
        for k in lay.parts:
            assert ta.is_recolourable(ta.part_category(obj.parts[k]))
        if obj.source == "photo" and all(p.material_category is None and not p.roles for p in obj.parts):
            assert lay.parts == ()  # their materials are known only once matched to a model
    assert ta.is_recolourable("fabric") and ta.is_recolourable("paint")
    assert not ta.is_recolourable("wood") and not ta.is_recolourable("metal") and not ta.is_recolourable(None)


@pytest.mark.parametrize("strength", [0.25, 0.5, 1.0])
def test_adaptation_keeps_the_lightness_order_and_moves_toward_the_theme(db, strength):
    checked, gaps = 0, []
    for theme in THEMES:
        for obj in adaptable(db, min_parts=2)[::7]:
            adapted = ta.adapt_image_object(obj, theme, strength)
            before, _ = recoloured_lab(obj, adapted)
            lay = ta.layout(obj)
            t = ta.transfer(lay.sources, srgb_to_lab(theme), strength)
            owner = np.repeat(np.arange(len(lay.parts)), [len(obj.parts[k].palette.colors) for k in lay.parts])
            after = t.apply(before, owner)  # the recolouring in CIELAB, before clipping to sRGB
            # Every pair clearly ordered in lightness (0.5 apart) stays ordered (1 unit for 8-bit rounding).
            lighter = before[:, None, 0] > before[None, :, 0] + 0.5
            a = after[:, 0]
            assert np.all((a[:, None] >= a[None, :] - 1.0)[lighter]), obj.id
            # And so do the colours as written: sRGB, brought into the gamut at their own lightness.
            _, written = recoloured_lab(obj, adapted)
            w = written[:, 0]
            assert np.all((w[:, None] >= w[None, :] - 1.0)[lighter]), obj.id
            lay = ta.layout(obj)
            src = lay.sources
            dst = srgb_to_lab(np.stack([adapted.parts[k].palette.colors[0] for k in lay.parts]))
            assigned = srgb_to_lab(theme)[ta.assign(src, srgb_to_lab(theme))]
            gap_before = np.linalg.norm(src - assigned, axis=-1)
            gap_after = np.linalg.norm(dst - assigned, axis=-1)
            # Each main colour moves toward its theme colour by the strength: exactly onto it at 1
            # (theme colours are in gamut); on the way, clipping to sRGB may cost a little.
            if strength == 1:
                assert np.all(gap_after < 2.0), obj.id
            gaps.append((gap_before.sum(), gap_after.sum()))
            # Natural parts are untouched.
            for k, part in enumerate(obj.parts):
                if k not in lay.parts:
                    assert np.array_equal(adapted.parts[k].palette.colors, part.palette.colors)
            assert np.all((adapted.palette.colors >= 0) & (adapted.palette.colors <= 1))
            checked += 1
    assert checked > 50
    before, after = np.array(gaps).T
    assert after.sum() <= (1 - strength) * before.sum() * 1.1 + 0.01 * len(gaps)
    assert np.mean(after < before + 1e-6) > 0.97


def test_full_strength_keeps_the_written_lightness_order_of_every_object(db):
    # Strong (a, b) shifts leave the sRGB gamut; clipping channel by channel used to darken a light
    # colour below a darker one (render-sh3d-default-blind-v0 under a blue theme).
    objs = adaptable(db, min_parts=1)
    assert "render-sh3d-default-blind-v0" in {o.id for o in objs}
    for theme in THEMES:
        for obj in objs:
            before, after = recoloured_lab(obj, ta.adapt_image_object(obj, theme, 1.0))
            lighter = before[:, None, 0] > before[None, :, 0] + 0.5
            a = after[:, 0]
            assert np.all((a[:, None] >= a[None, :] - 1.0)[lighter]), (obj.id, theme)


def test_out_of_gamut_colours_come_in_at_their_lightness():
    lab = np.array([[70.0, -90.0, -60.0], [30.0, 80.0, -120.0], [95.0, 0.0, 90.0], [50.0, 10.0, 10.0]])
    rgb = ta.lab_to_srgb(lab)
    assert np.all((rgb >= 0) & (rgb <= 1))
    back = srgb_to_lab(rgb)
    assert np.allclose(back[:, 0], lab[:, 0], atol=0.05)       # lightness kept
    assert np.allclose(back[3], lab[3], atol=1e-6)             # an in-gamut colour exactly
    hue = np.arctan2(lab[:3, 2], lab[:3, 1])
    assert np.allclose(np.arctan2(back[:3, 2], back[:3, 1]), hue, atol=0.05)  # hue kept, chroma lowered
    assert np.all(np.hypot(back[:3, 1], back[:3, 2]) < np.hypot(lab[:3, 1], lab[:3, 2]))


def test_full_strength_puts_each_source_on_a_theme_colour(db):
    theme = THEMES[0]
    tl = srgb_to_lab(theme)
    for obj in adaptable(db, "sofa")[:40]:
        adapted = ta.adapt_image_object(obj, theme, 1.0)
        lay = ta.layout(obj)
        dst = srgb_to_lab(np.stack([adapted.parts[k].palette.colors[0] for k in lay.parts]))
        # (a, b) exactly a theme colour's; the lightness is a theme lightness in the sources' order.
        gap_ab = np.linalg.norm(dst[:, None, 1:] - tl[None, :, 1:], axis=-1).min(axis=1)
        gap_l = np.abs(dst[:, None, 0] - tl[None, :, 0]).min(axis=1)
        assert np.all(gap_ab < 3.0) and np.all(gap_l < 1.5), obj.id


def test_the_object_palette_follows_and_gets_nearer_the_theme_with_strength(db):
    objs = adaptable(db, "armchair")
    adapter = ta.Adapter()
    for theme in THEMES:
        d = [palette_distances(theme, adapter.palettes(objs, theme, s), "lab").mean() for s in (0.0, 0.5, 1.0)]
        assert d[0] > d[1] > d[2]
        assert d[2] < 0.9 * d[0]


def test_strength_zero_is_todays_palettes(db):
    objs = sorted(db.of_category("bookcase"), key=lambda o: o.id)
    adapter = ta.Adapter()
    stored = np.stack([o.palette.colors for o in objs])
    assert np.array_equal(adapter.palettes(objs, THEMES[0], 0.0), stored)
    for obj in objs[:20]:
        assert ta.adapt_image_object(obj, THEMES[0], 0) is obj


def test_batched_palettes_equal_one_by_one(db):
    adapter = ta.Adapter()
    for category in ("sofa", "chair", "lamp"):
        objs = sorted(db.of_category(category), key=lambda o: o.id)
        for theme in THEMES + list(BAD.values()):
            for s in (0.3, 1.0):
                one = np.stack([ta.adapt_palette(o, theme, s) for o in objs])
                assert np.abs(adapter.palettes(objs, theme, s) - one).max() < 1e-9
                # adapt_image_object's palette is the same one
                assert np.allclose(ta.adapt_image_object(objs[3], theme, s).palette.colors, one[3])


@pytest.mark.parametrize("value", [-0.01, 1.01, float("nan"), float("inf"), True, "0.5", None])
def test_strength_outside_0_1_is_refused(value):
    with pytest.raises(ta.ThemeAdaptError, match="theme strength"):
        ta.check_strength(value)


def test_strength_inside_0_1_is_taken():
    assert ta.check_strength(0) == 0.0 and ta.check_strength(1) == 1.0 and ta.check_strength(0.25) == 0.25


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_themes_give_sensible_palettes(db, name):
    theme = BAD[name]
    tl = srgb_to_lab(theme)
    objs = adaptable(db, "sofa")
    pal = ta.Adapter().palettes(objs, theme, 1.0)
    assert np.all(np.isfinite(pal)) and pal.min() >= 0 and pal.max() <= 1
    for obj in objs[:30]:
        adapted = ta.adapt_image_object(obj, theme, 1.0)
        lay = ta.layout(obj)
        main = srgb_to_lab(np.stack([adapted.parts[k].palette.colors[0] for k in lay.parts]))
        assert np.all(np.abs(main[:, 0] - tl[0, 0]) < 1.5), obj.id  # every source on the one lightness
        before, after = recoloured_lab(obj, adapted)
        assert np.all(np.isfinite(after))
    with pytest.raises(ta.ThemeAdaptError):
        ta.adapt_palette(objs[0], np.full((5, 3), 2.0), 0.5)


def test_e_c_on_adapted_palettes_ranks_the_samples(db, model):
    cats = ["sofa", "armchair", "armchair", "coffee_table", "bookcase", "lamp"]
    theme = THEMES[1]
    adapter = ta.Adapter()
    palettes = [adapter.palettes(sorted(db.of_category(c), key=lambda o: o.id), theme, 1.0) for c in cats]
    paper = sm.build_problem(model, db, cats, theme)
    adapted = sm.build_problem(model, db, cats, theme, theme_palettes=palettes)
    # E_C and E_D are those of the palettes that will be written; the states that have nothing to
    # adapt (all wood, say) keep the stored palettes' E_D.
    for i in range(len(cats)):
        written = srgb_to_lab(palettes[i])
        assert np.allclose(adapted.data[i], model.data_energy(cats[i], written))
        unchanged = np.all(np.isclose(palettes[i], paper.palettes[i]), axis=(1, 2))
        assert unchanged.any() and not unchanged.all()
        assert np.allclose(adapted.data[i][unchanged], paper.data[i][unchanged])
        expect = model.theme_distance(theme, written) / model.theme_scale
        assert np.allclose(adapted.theme[i], expect)
        assert adapted.theme[i].mean() < paper.theme[i].mean()
    best_paper = mrf.sample(paper.problem, seed=0).best
    found = mrf.sample(adapted.problem, seed=0)
    best = found.best
    assert adapted.terms(best)["E_C"] < adapted.terms(best_paper)["E_C"]
    assert adapted.terms(best)["total"] <= adapted.terms(best_paper)["total"] + 1e-9
    assert list(found.energies) == sorted(found.energies)
    # Locked nodes keep their stored palette for E_C (None), and bad shapes are refused.
    locked = sm.build_problem(model, db, cats, theme, theme_palettes=[None] + palettes[1:])
    assert np.array_equal(locked.theme[0], paper.theme[0])
    with pytest.raises(sm.SchemeModelError, match="theme palettes"):
        sm.build_problem(model, db, cats, theme, theme_palettes=palettes[:2])
    with pytest.raises(sm.SchemeModelError, match="theme palettes of node 0"):
        sm.build_problem(model, db, cats, theme, theme_palettes=[palettes[0][:3]] + palettes[1:])


def test_the_theme_weighs_more_with_strength_and_is_the_papers_at_zero():
    assert ta.theme_gamma(sm.GAMMA, 0.0) == sm.GAMMA
    weights = [ta.theme_gamma(sm.GAMMA, s) for s in (0.0, 0.25, 0.5, 0.75, 1.0)]
    assert weights == sorted(weights) and len(set(weights)) == len(weights)
    assert ta.theme_gamma(sm.GAMMA, 1.0) == pytest.approx(sm.GAMMA * ta.THEME_WEIGHT)
    assert ta.theme_gamma(0.0, 1.0) == 0.0  # gamma 0 (no theme) stays no theme at any strength


def test_surface_targets_follow_lightness_and_strength():
    from furniture_colorizer.core.retexture import SlotGroup

    groups = [SlotGroup("wall", "paint", 20.0, np.array([0.9, 0.9, 0.88])),
              SlotGroup("floor", "wood", 12.0, np.array([0.45, 0.3, 0.2]))]
    theme = THEMES[0]
    full = ta.surface_targets(groups, theme, 1.0)
    light = srgb_to_lab(theme)[:, 0]
    assert light[full[0][0]] > light[full[1][0]]  # the light wall takes the lighter theme colour
    assert np.allclose(full[0][1], theme[full[0][0]], atol=2 / 255)
    half = ta.surface_targets(groups, theme, 0.5)
    zero = ta.surface_targets(groups, theme, 0.0)
    assert np.allclose(zero[0][1], groups[0].color, atol=2 / 255)
    gap = lambda c: np.linalg.norm(srgb_to_lab(c) - srgb_to_lab(theme[full[0][0]]))  # noqa: E731
    assert gap(zero[0][1]) > gap(half[0][1]) > gap(full[0][1])


def test_a_room_spreads_the_theme_over_its_largest_part_groups(db):
    """assign_room: the room's largest recolourable groups take distinct theme colours in lightness order,
    an image object chosen twice is one group, and each object is adapted toward its room colours."""
    objs = [adaptable(db, c)[k] for c, k in (("sofa", 0), ("armchair", 0), ("bed", 0), ("lamp", 0),
                                              ("coffee_table", 0))]
    weights = [4.0, 2.0, 5.0, 0.5, 1.0]
    for theme in THEMES:
        tl = srgb_to_lab(theme)
        picked = ta.assign_room(objs, weights, theme)
        assert [p.shape for p in picked] == [ta.layout(o).sources.shape for o in objs]
        groups = [(weights[i] * o.parts[k].area, ta.layout(o).sources[s, 0], picked[i][s])
                  for i, o in enumerate(objs) for s, k in enumerate(ta.layout(o).parts)]
        largest = sorted(groups, key=lambda g: -g[0])[:5]
        colours = [tuple(np.round(g[2], 6)) for g in largest]
        assert len(set(colours)) == len(colours)  # distinct theme colours
        assert all(any(np.allclose(c, t) for t in tl) for c in colours)
        by_l = sorted(largest, key=lambda g: g[1])
        assert all(a[2][0] <= b[2][0] + 1e-9 for a, b in zip(by_l, by_l[1:]))  # lighter keeps lighter
        # The same image object twice (two chairs): one group, one colouring.
        twice = ta.assign_room(objs + [objs[1]], weights + [2.0], theme)
        assert np.allclose(twice[1], twice[-1])
        # Adapted toward the room's colours; strength 0 is the stored object.
        adapter = ta.Adapter()
        room = adapter.room(objs, weights, theme, 1.0)
        for o, a, p in zip(objs, room, picked):
            lay = ta.layout(o)
            main = srgb_to_lab(np.stack([a.parts[k].palette.colors[0] for k in lay.parts]))
            t = ta.transfer_to(lay.sources, p, 1.0)
            assert np.abs(main - t.targets).max() < 3.0  # on its (lightness-sorted) room colour, gamut aside
            assert np.allclose(a.palette.colors, ta.adapt_palette(o, theme, 1.0, picked=p))
        pals = adapter.room_palettes(objs, weights, theme, 1.0)
        assert all(np.allclose(p, a.palette.colors) for p, a in zip(pals, room))
        assert all(a is o for a, o in zip(adapter.room(objs, weights, theme, 0.0), objs))
    with pytest.raises(ta.ThemeAdaptError):
        ta.adapt_palette(objs[0], THEMES[0], 0.5, picked=np.zeros((9, 3)))


# --- natural parts: toward the theme, inside their category's gamut ---------------------------------

@pytest.fixture(scope="module")
def lib():
    from furniture_colorizer.core.textures import TextureLibrary

    return TextureLibrary.load(ROOT / "database" / "textures")


def with_natural(db, category=None):
    return [o for o in sorted(db.image_objects.values(), key=lambda o: o.id)
            if (category is None or o.category == category) and ta.layout(o).natural]


def test_the_gamut_reach_is_the_exact_exit_of_the_bisection(lib):
    rng = np.random.default_rng(3)
    for category in ("wood", "metal", "stone"):
        gamut = lib.gamut(category)
        ends = rng.uniform([0, -80, -80], [100, 80, 80], (60, 3))
        starts = np.broadcast_to(gamut.centre, ends.shape)
        t = gamut.reach(starts, ends)
        for start, end, along in zip(starts, ends, t):
            bisected = np.linalg.norm(gamut.toward(start, end) - start) / np.linalg.norm(end - start)
            assert abs(along - bisected) < 1e-3
        # A start outside the gamut reaches nothing; the clamped points are inside.
        outside = np.array([[50.0, -70.0, -70.0]])
        assert not gamut.contains(ta.lab_to_srgb(outside[0])) and gamut.reach(outside, starts[:1])[0] == 0.0
        clamped = gamut.clamp_many(ends)
        assert all(gamut._inside(c) or np.linalg.norm(c - gamut.clamp_lab(c)) < 1e-3 for c in clamped)


@pytest.mark.parametrize("theme", THEMES + [BAD["black"], BAD["white"]])
def test_natural_parts_move_toward_the_theme_and_stay_in_their_gamut(db, lib, theme):
    from furniture_colorizer.core.textures import in_natural_gamut

    tl = srgb_to_lab(theme)
    objs = with_natural(db)[:150]
    assert len(objs) == 150
    moved = 0
    for obj in objs:
        lay = ta.layout(obj)
        assert all(not ta.is_recolourable(c) for c in lay.natural_categories)
        shifts = ta.natural_shifts(lay.natural_sources, lay.natural_categories, tl, 1.0, lib.gamut)
        assert np.array_equal(ta.natural_shifts(lay.natural_sources, lay.natural_categories, tl, 0.0, lib.gamut),
                              np.zeros_like(shifts))  # strength 0: the paper's retrieval
        for source, shift, category in zip(lay.natural_sources, shifts, lay.natural_categories):
            if not np.any(shift):
                continue
            moved += 1
            after = source + shift
            assert in_natural_gamut(category, ta.lab_to_srgb(after), lib), (obj.id, category)
            # straight toward one theme colour, at most NATURAL_SHARE of the way there
            way = tl - source
            along = way @ shift / np.maximum((way ** 2).sum(axis=1), 1e-12)
            straight = np.linalg.norm(np.outer(along, 1) * way - shift, axis=1) < 1e-6
            assert np.any(straight & (along > 0) & (along <= ta.NATURAL_SHARE + 1e-9)), (obj.id, category)
        # The written palette moves the natural entries, and only as their parts do.
        adapted = ta.adapt_image_object(obj, theme, 1.0, gamut_of=lib.gamut)
        for q, k in enumerate(lay.natural):
            if not np.any(shifts[q]):
                assert np.array_equal(adapted.parts[k].palette.colors, obj.parts[k].palette.colors)
            else:
                before = srgb_to_lab(obj.parts[k].palette.colors[0])
                after = srgb_to_lab(adapted.parts[k].palette.colors[0])
                assert np.linalg.norm(after - (before + shifts[q])) < 1.0  # 8-bit and sRGB rounding aside
    assert moved > 50


def test_wood_never_turns_teal(db, lib):
    from furniture_colorizer.core.palette import parse_theme
    from furniture_colorizer.core.textures import in_natural_gamut

    teal = parse_theme("#008080 #00A0A0 #006060 #20B2AA #00CED1")
    for obj in with_natural(db)[:200]:
        adapted = ta.adapt_image_object(obj, teal, 1.0, gamut_of=lib.gamut)
        for k in ta.layout(obj).natural:
            category = ta.part_category(obj.parts[k])
            own = obj.parts[k].palette.colors[0]
            main = adapted.parts[k].palette.colors[0]
            if in_natural_gamut(category, own, lib):
                assert in_natural_gamut(category, main, lib), (obj.id, category)


def test_batched_palettes_with_natural_parts_equal_one_by_one(db, lib):
    adapter = ta.Adapter(gamut_of=lib.gamut)
    for category in ("wardrobe", "dining_table", "bookcase"):
        objs = sorted(db.of_category(category), key=lambda o: o.id)
        for theme in THEMES + [BAD["black"]]:
            for s in (0.4, 1.0):
                one = np.stack([ta.adapt_palette(o, theme, s, gamut_of=lib.gamut) for o in objs])
                batched = adapter.palettes(objs, theme, s)
                assert np.abs(batched - one).max() < 1e-9
                assert not np.allclose(batched, ta.Adapter().palettes(objs, theme, s))  # the natural parts moved
                assert np.allclose(adapter.image_object(objs[2], theme, s).palette.colors, one[2])


def test_a_rooms_large_natural_part_takes_a_theme_colour_it_can_come_near(db, lib):
    wardrobe = next(o for o in with_natural(db, "wardrobe")
                    if len(ta.layout(o).natural) == 1 and not ta.layout(o).parts)
    sofa = adaptable(db, "sofa", min_parts=2)[0]
    theme = THEMES[0]
    tl = srgb_to_lab(theme)
    plain = ta.room_assignment([wardrobe, sofa], [9.0, 3.0], theme)
    assert np.array_equal(plain[0][1], ta.layout(wardrobe).natural_sources)  # no gamuts: kept
    (_, wood), (picked, _) = ta.room_assignment([wardrobe, sofa], [9.0, 3.0], theme, gamut_of=lib.gamut)
    assert any(np.allclose(wood[0], t) for t in tl)
    # the largest groups take distinct colours: the sofa's parts leave the wardrobe's to it
    assert not any(np.allclose(wood[0], p) for p in picked)
    source = ta.layout(wardrobe).natural_sources[0]
    gamut = lib.gamut(ta.layout(wardrobe).natural_categories[0])
    reach = gamut.reach(np.tile(source, (5, 1)), tl)
    left = np.linalg.norm(source + reach[:, None] * (tl - source) - tl, axis=1)
    # alone in the room it takes the colour it gets nearest to
    (_, alone), = ta.room_assignment([wardrobe], [9.0], theme, gamut_of=lib.gamut)
    assert np.allclose(alone[0], tl[int(np.argmin(left))])
    room = ta.Adapter(gamut_of=lib.gamut).room([wardrobe, sofa], [9.0, 3.0], theme, 1.0)
    assert not np.allclose(room[0].palette.colors, wardrobe.palette.colors)


def test_a_rooms_colours_keep_every_objects_lightness_order(db, lib):
    """room_assignment: the parts of one image object that fall in different tiers of the room still take
    colours in their lightness order, so the monotonic lightness curve leaves each on its theme colour
    (a darker part given the lighter colour would have its lightness swapped and both be off theme)."""
    rng = np.random.default_rng(0)
    pool = adaptable(db, min_parts=2)
    others = adaptable(db)
    themes = THEMES + [parse_theme("#B8ECD7 #083643 #B1E001 #CEF09D #476C5E")]
    checked = 0
    for _ in range(60):
        objs = [pool[i] for i in rng.choice(len(pool), 4, replace=False)]
        objs += [others[i] for i in rng.choice(len(others), 5, replace=False)]
        weights = list(rng.uniform(0.5, 8.0, len(objs)))
        for theme in themes:
            for o, (picked, _) in zip(objs, ta.room_assignment(objs, weights, theme, gamut_of=lib.gamut)):
                lay = ta.layout(o)
                if len(lay.parts) < 2:
                    continue
                order = np.argsort(lay.sources[:, 0], kind="stable")
                assert np.all(np.diff(picked[order, 0]) >= -1e-9), o.id
                # so at full strength each part goes exactly to its colour
                assert np.allclose(ta.transfer_to(lay.sources, picked, 1.0).targets, picked)
                checked += 1
    assert checked > 500


def test_a_tier_stays_one_to_one_when_an_object_pins_one_of_its_groups(db):
    """room_assignment: when an object's part in the second tier must take the colour its lighter part took
    in the first, no map of that tier keeps the whole tier's lightness order; the tier still takes five
    distinct colours (each object's parts in their order), instead of each group its nearest colour, which
    once put a living room's TV stand, sofa frame, bookcase and side table all in the theme's darkest."""
    theme = parse_theme("#2F2933 #01A2A6 #29D9C2 #BDF271 #FFFFA6")
    darkest = int(np.argmin(srgb_to_lab(theme)[:, 0]))

    def main_l(o):
        return float(ta.layout(o).sources[0, 0])

    pinned = next(o for o in adaptable(db, min_parts=2) if len(ta.layout(o).parts) == 2
                  and 25 < ta.layout(o).sources[0, 0] < 55 and ta.layout(o).sources[1, 0] < ta.layout(o).sources[0, 0] - 5
                  and all(o.parts[k].area > 0.05 for k in ta.layout(o).parts))
    lay = ta.layout(pinned)
    light_l, dark_l = lay.sources[0, 0], lay.sources[1, 0]
    single = [o for o in adaptable(db) if len(ta.layout(o).parts) == 1 and o.parts[ta.layout(o).parts[0]].area > 0.05]
    lighter = [o for o in single if main_l(o) > light_l + 10][:4]
    darker = [o for o in single if main_l(o) < dark_l - 5][:1]
    middle = [o for o in single if main_l(o) > dark_l + 5 and o not in lighter][:3]
    assert len(lighter) == 4 and len(darker) == 1 and len(middle) == 3

    def weight(o, k, target):  # the object weight that gives part k the group weight `target`
        return target / o.parts[k].area

    objs = [pinned] + lighter + darker + middle
    weights = [weight(pinned, lay.parts[0], 100.0)]
    weights += [weight(o, ta.layout(o).parts[0], 90.0 - 5 * n) for n, o in enumerate(lighter)]
    weights += [weight(o, ta.layout(o).parts[0], 30.0 - 2 * n) for n, o in enumerate(darker + middle)]
    dark_weight = 100.0 / pinned.parts[lay.parts[0]].area * pinned.parts[lay.parts[1]].area
    assert dark_weight < 24.0, "the pinned object's darker part must fall in the second tier"
    picked = ta.room_assignment(objs, weights, theme)
    index = [int(np.argmin(np.linalg.norm(srgb_to_lab(theme) - colour, axis=1)))
             for colours, _ in picked for colour in colours]
    pinned_light, pinned_dark = index[0], index[1]
    assert pinned_light == darkest and pinned_dark == darkest
    second_tier = [pinned_dark] + index[6:]
    assert len(set(second_tier)) == 5, second_tier


def test_a_theme_in_cielab_is_remembered_by_its_colours():
    for theme in THEMES:
        got = ta.theme_lab(theme)
        assert np.array_equal(got, srgb_to_lab(np.asarray(theme, dtype=np.float64))) and not got.flags.writeable
        assert ta.theme_lab(np.array(theme)) is got
    changed = np.array(THEMES[0], dtype=np.float64)
    changed[2] = [0.1, 0.9, 0.3]
    assert np.array_equal(ta.theme_lab(changed), srgb_to_lab(changed))
