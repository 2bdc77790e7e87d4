"""core/photo_match.py: model role statistics and the assignment of roles to photo parts."""

import itertools
import math

import numpy as np
import pytest

from furniture_colorizer.core import photo_match as pm
from furniture_colorizer.core.errors import ColorizerError

CHAIR = ("frame", "seat", "back", "cushion", "legs", "arms")


def stat(role, area, centre, low, high):
    return pm.RoleStats(role, area, centre, (low, high))


def part(area, centre, low, high, material=None):
    return {"area": area, "centroid_y": centre, "y_range": [low, high], "material_category": material}


def as_map(match):
    return {role: i for i, roles in enumerate(match.parts) for role in roles}


# seat and back have the same area, so only the layout tells {back} | {seat, legs} from {seat} | {back, legs}
CHAIR_STATS = [stat("back", 0.4, 0.78, 0.55, 1.0), stat("seat", 0.4, 0.45, 0.4, 0.5), stat("legs", 0.2, 0.2, 0.0, 0.42)]
CHAIR_PHOTO = [part(0.42, 0.77, 0.56, 1.0), part(0.58, 0.36, 0.0, 0.52)]


def test_chair_top_part_is_the_back_by_layout():
    match = pm.match_photo_parts(CHAIR_PHOTO, CHAIR_STATS)
    assert match.parts == (("back",), ("seat", "legs"))
    assert match.confidence > 0.9
    assert match.alternatives == 2 ** 3 - 2  # every split of 3 roles into 2 non-empty parts
    # with the layout ignored the two splits cost the same: the layout is what decided
    flat = pm.match_photo_parts(CHAIR_PHOTO, CHAIR_STATS, weights={"centroid": 0.0, "range": 0.0})
    assert flat.confidence < 0.9


def test_very_different_areas_decide_when_layouts_agree():
    stats = [stat("frame", 0.8, 0.5, 0.0, 1.0), stat("cushion", 0.2, 0.5, 0.0, 1.0)]
    photo = [part(0.23, 0.5, 0.0, 1.0), part(0.77, 0.5, 0.0, 1.0)]
    assert pm.match_photo_parts(photo, stats).parts == (("cushion",), ("frame",))


@pytest.mark.parametrize("perm", list(itertools.permutations(range(3))))
def test_invariant_to_the_order_of_photo_parts_and_stats(perm):
    stats = [stat("top", 0.3, 0.9, 0.8, 1.0), stat("drawer", 0.3, 0.55, 0.35, 0.75), stat("base", 0.25, 0.2, 0.0, 0.4),
             stat("legs", 0.15, 0.1, 0.0, 0.25)]
    photo = [part(0.32, 0.9, 0.8, 1.0), part(0.28, 0.56, 0.36, 0.74), part(0.4, 0.16, 0.0, 0.4)]
    reference = as_map(pm.match_photo_parts(photo, stats))
    assert reference == {"top": 0, "drawer": 1, "base": 2, "legs": 2}
    shuffled = [photo[i] for i in perm]
    match = pm.match_photo_parts(shuffled, stats[::-1])
    assert {role: perm[i] for role, i in as_map(match).items()} == reference


def test_every_role_exactly_once_and_no_empty_part_when_roles_suffice():
    rng = np.random.default_rng(3)
    for _ in range(30):
        n_roles, n_parts = int(rng.integers(1, 7)), int(rng.integers(1, 5))
        area = rng.dirichlet(np.ones(n_roles))
        lows = rng.random(n_roles) * 0.6
        stats = [stat(CHAIR[i], float(area[i]), float(lows[i] + 0.15), float(lows[i]), float(lows[i] + 0.3))
                 for i in range(n_roles)]
        shares = rng.dirichlet(np.ones(n_parts))
        photo = [part(float(a), float(c), max(0.0, c - 0.2), min(1.0, c + 0.2))
                 for a, c in zip(shares, rng.random(n_parts))]
        match = pm.match_photo_parts(photo, stats)
        assigned = [r for roles in match.parts for r in roles]
        assert sorted(assigned) == sorted(s.role for s in stats)
        assert len(match.parts) == n_parts
        if n_parts <= n_roles:
            assert all(match.parts)
            # surjections of n_roles onto n_parts
            surjections = sum((-1) ** k * math.comb(n_parts, k) * (n_parts - k) ** n_roles for k in range(n_parts + 1))
            assert match.alternatives == surjections
        else:
            assert match.alternatives == n_parts ** n_roles
        assert 0.0 <= match.confidence <= 1.0 and math.isfinite(match.cost)


def test_more_photo_parts_than_roles_leaves_the_misfit_empty():
    stats = [stat("rod", 0.1, 0.97, 0.94, 1.0), stat("curtain", 0.9, 0.45, 0.0, 0.93)]
    photo = [part(0.8, 0.45, 0.0, 0.93), part(0.12, 0.5, 0.3, 0.7), part(0.08, 0.97, 0.94, 1.0)]
    match = pm.match_photo_parts(photo, stats)
    assert match.parts == (("curtain",), (), ("rod",))
    assert match.alternatives == 3 ** 2


def test_one_photo_part_takes_every_role_with_confidence_one():
    match = pm.match_photo_parts([part(1.0, 0.5, 0.0, 1.0)], CHAIR_STATS)
    assert match.parts == (("back", "seat", "legs"),)
    assert match.confidence == 1.0 and match.alternatives == 1


def test_a_tie_halves_the_confidence():
    stats = [stat("seat", 0.5, 0.5, 0.0, 1.0), stat("back", 0.5, 0.5, 0.0, 1.0)]
    photo = [part(0.5, 0.5, 0.0, 1.0), part(0.5, 0.5, 0.0, 1.0)]
    assert pm.match_photo_parts(photo, stats).confidence == pytest.approx(0.5)


def test_known_materials_decide_what_layout_cannot():
    stats = [stat("frame", 0.5, 0.5, 0.0, 1.0), stat("cushion", 0.5, 0.5, 0.0, 1.0)]
    photo = [part(0.5, 0.5, 0.0, 1.0, "fabric"), part(0.5, 0.5, 0.0, 1.0, "wood")]
    match = pm.match_photo_parts(photo, stats, {"frame": "wood", "cushion": "fabric"})
    assert match.parts == (("cushion",), ("frame",))
    assert match.confidence > 0.9


def test_database_parts_with_only_extent_y():
    photo = [{"area": 0.42, "centroid_y": 0.77, "extent_y": 0.44}, {"area": 0.58, "centroid_y": 0.3, "extent_y": 0.6}]
    assert pm.match_photo_parts(photo, CHAIR_STATS).parts == (("back",), ("seat", "legs"))


@pytest.mark.parametrize("photo", [
    [],
    None,
    ["not a dict"],
    [{"centroid_y": 0.5, "y_range": [0, 1]}],
    [{"area": "big", "centroid_y": 0.5, "y_range": [0, 1]}],
    [{"area": float("nan"), "centroid_y": 0.5, "y_range": [0, 1]}],
    [{"area": -0.1, "centroid_y": 0.5, "y_range": [0, 1]}],
    [{"area": 0.0, "centroid_y": 0.5, "y_range": [0, 1]}],
    [{"area": 1.0, "centroid_y": 0.5, "y_range": [0.8, 0.2]}],
    [{"area": 1.0, "centroid_y": 0.5, "y_range": [0.2]}],
    [{"area": 1.0, "centroid_y": 0.5}],
    [{"area": 1.0, "centroid_y": True, "y_range": [0, 1]}],
])
def test_bad_photo_parts_raise_a_clear_error(photo):
    with pytest.raises(pm.PhotoMatchError) as info:
        pm.match_photo_parts(photo, CHAIR_STATS)
    assert isinstance(info.value, ColorizerError) and str(info.value)


@pytest.mark.parametrize("stats", [[], None, [{"role": "seat"}], [CHAIR_STATS[0], CHAIR_STATS[0]]])
def test_bad_or_missing_roles_raise_a_clear_error(stats):
    with pytest.raises(pm.PhotoMatchError):
        pm.match_photo_parts(CHAIR_PHOTO, stats)


def test_unknown_weight_is_refused():
    with pytest.raises(pm.PhotoMatchError, match="unknown cost weights"):
        pm.match_photo_parts(CHAIR_PHOTO, CHAIR_STATS, weights={"colour": 1.0})


# --- role_stats on synthetic meshes -----------------------------------------------------------------

def box(lo, hi):
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)], dtype=np.float32)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    t = np.array([tri for a, b, c, d in quads for tri in ((a, b, c), (a, c, d))])
    return v, t


def mesh(*boxes):
    """Boxes as one mesh, box k being component k."""
    vs, ts, comps, offset = [], [], [], 0
    for k, (lo, hi) in enumerate(boxes):
        v, t = box(lo, hi)
        vs.append(v), ts.append(t + offset), comps.append(np.full(len(t), k))
        offset += len(v)
    return np.concatenate(vs), np.concatenate(ts), np.concatenate(comps)


def test_role_stats_two_boxes_from_the_front():
    # a seat 1.0 wide, 0.5 tall under a back 0.5 wide, 0.5 tall: 2/3 and 1/3 of the front view
    v, t, comp = mesh(((0, 0, 0), (1, 1, 0.5)), ((0.25, 0.5, 0.5), (0.75, 1, 1.0)))
    stats = pm.role_stats(v, t, comp, np.array([1, 2], np.int16), CHAIR, view=(0.0, -1.0, 0.0))
    by = {s.role: s for s in stats}
    assert [s.role for s in stats] == ["seat", "back"]  # present roles only, in the category's order
    assert sum(s.area for s in stats) == pytest.approx(1.0)
    assert by["seat"].area == pytest.approx(2 / 3, abs=0.03)
    assert by["back"].area == pytest.approx(1 / 3, abs=0.03)
    assert by["seat"].centroid_y == pytest.approx(0.25, abs=0.03)
    assert by["back"].centroid_y == pytest.approx(0.75, abs=0.03)
    assert by["seat"].y_range == pytest.approx((0.0, 0.5), abs=0.02)
    assert by["back"].y_range == pytest.approx((0.5, 1.0), abs=0.02)


def test_role_stats_hidden_surface_counts_nothing():
    # a cushion box entirely behind the frame box, seen from the front
    v, t, comp = mesh(((0, 0, 0), (1, 0.2, 1)), ((0.2, 0.5, 0.2), (0.8, 0.9, 0.8)))
    roles = np.array([0, 3], np.int16)
    front = {s.role: s for s in pm.role_stats(v, t, comp, roles, CHAIR, view=(0, -1, 0))}
    # a few cells miss both faces of the frame and show the cushion; without occlusion
    # (area times |normal . view|) it would have 0.36 / 1.36 = 0.26
    assert front["cushion"].area < 0.03
    dense = {s.role: s for s in pm.role_stats(v, t, comp, roles, CHAIR, view=(0, -1, 0), samples=300_000)}
    assert dense["cushion"].area < 0.002
    assert 0.3 < front["cushion"].centroid_y < 0.7  # a hidden role keeps its layout
    # seen from above (the default photo views) the cushion's top shows
    default = {s.role: s for s in pm.role_stats(v, t, comp, np.array([0, 3], np.int16), CHAIR)}
    assert 0.05 < default["cushion"].area < 0.5
    assert sum(s.area for s in default.values()) == pytest.approx(1.0)


def test_role_stats_feed_the_matching():
    v, t, comp = mesh(((0, 0, 0), (1, 1, 0.5)), ((0.25, 0.5, 0.5), (0.75, 1, 1.0)))
    stats = pm.role_stats(v, t, comp, np.array([1, 2], np.int16), CHAIR, view=(0.0, -1.0, 0.0))
    photo = [part(0.35, 0.75, 0.5, 1.0), part(0.65, 0.25, 0.0, 0.5)]
    assert pm.match_photo_parts(photo, stats).parts == (("back",), ("seat",))


@pytest.mark.parametrize("broken", ["vertices", "triangles", "tri_component", "component_role", "view"])
def test_role_stats_bad_mesh_raises(broken):
    v, t, comp = mesh(((0, 0, 0), (1, 1, 1)))
    args = {"vertices": v, "triangles": t, "tri_component": comp, "component_role": np.array([0], np.int16),
            "view": (0.0, -1.0, 0.0)}
    args[broken] = {"vertices": v[:, :2], "triangles": t + 100, "tri_component": comp[:-1],
                    "component_role": np.array([9], np.int16), "view": (0.0, 0.0, 0.0)}[broken]
    with pytest.raises(pm.PhotoMatchError):
        pm.role_stats(args["vertices"], args["triangles"], args["tri_component"], args["component_role"], CHAIR,
                      args["view"])


def test_the_aligned_views_votes_swap_roles_that_area_and_layout_cannot_tell_apart():
    # a POANG-style chair: frame and cushion of one area and one layout; the outline says which is which
    stats = [stat("frame", 0.5, 0.5, 0.0, 1.0), stat("cushion", 0.5, 0.5, 0.0, 1.0)]
    photo = [part(0.5, 0.5, 0.0, 1.0), part(0.5, 0.5, 0.0, 1.0)]
    plain = pm.match_photo_parts(photo, stats)
    # Without votes the two assignments tie, and the match says it cannot tell them apart.
    assert plain.alternatives == 2 and plain.confidence == pytest.approx(0.5)
    votes = {"frame": [10, 900], "cushion": [800, 30]}  # pixels of each role over photo parts 0 and 1
    voted = pm.match_photo_parts(photo, stats, votes=votes)
    assert as_map(voted) == {"frame": 1, "cushion": 0} and voted.confidence > 0.99
    swapped = as_map(pm.match_photo_parts(photo, stats, votes={"frame": [900, 10], "cushion": [30, 800]}))
    assert swapped == {"frame": 0, "cushion": 1}


def test_per_role_overlap_counts_a_small_role_as_much_as_a_large_one():
    labels = np.array([[0, 0], [0, 1]])  # alternatives: handle with the body's part, or in part 1
    order = np.array([0, 1])
    votes = {"body": [1000, 0], "handle": [2, 18]}
    area = pm.overlap_terms(labels, ("body", "handle"), order, votes, "area")
    role = pm.overlap_terms(labels, ("body", "handle"), order, votes, "role")
    assert area[0] - area[1] == pytest.approx(16 / 1020)
    assert role[0] - role[1] == pytest.approx(0.8 / 2)
    with pytest.raises(ColorizerError):
        pm.overlap_terms(labels, ("body", "handle"), order, votes, "pixels")


def test_vote_stats_take_the_aligned_views_areas_and_keep_the_layouts():
    stats = [stat("body", 0.2, 0.5, 0.0, 1.0), stat("top", 0.5, 0.95, 0.9, 1.0), stat("handle", 0.3, 0.4, 0.3, 0.5)]
    # seen from the photo's angle the top is a sliver and the handle hidden
    voted = pm.vote_stats(stats, {"body": [700, 200], "top": [0, 100], "handle": [0, 0]})
    assert [s.role for s in voted] == ["body", "top", "handle"]
    assert [s.area for s in voted] == pytest.approx([0.9, 0.1, 0.0])
    assert [(s.centroid_y, s.y_range) for s in voted] == [(s.centroid_y, s.y_range) for s in stats]
    assert pm.vote_stats(stats, {"body": [0, 0]}) == stats  # the view shows none of them: nothing to go by


def test_with_votes_the_views_areas_decide_where_the_default_views_mislead():
    # the default views see a lot of the top, the photo's view little: one layout, so only areas can tell
    stats = [stat("body", 0.2, 0.5, 0.0, 1.0), stat("top", 0.8, 0.5, 0.0, 1.0)]
    photo = [part(0.8, 0.5, 0.0, 1.0), part(0.2, 0.5, 0.0, 1.0)]
    assert as_map(pm.match_photo_parts(photo, stats)) == {"body": 1, "top": 0}
    # each role's pixels split evenly over both parts: the overlap is the same either way, the areas are not
    votes = {"body": [400, 400], "top": [100, 100]}
    match = pm.match_photo_parts(photo, stats, votes=votes)
    assert as_map(match) == {"body": 0, "top": 1}
    # the cost is the documented one: ALIGNED_WEIGHTS on the view's areas plus W_OVERLAP times the overlap
    order, roles, labels, terms, _ = pm.assignment_terms(photo, pm.vote_stats(stats, votes))
    costs = terms @ np.array([pm.ALIGNED_WEIGHTS[k] for k in pm.TERMS]) \
        + pm.W_OVERLAP * pm.overlap_terms(labels, roles, order, votes)
    assert match.cost == pytest.approx(costs.min())
    assert match.alternatives == len(costs)


def test_aligned_weights_differ_from_the_default_views_only_in_layout():
    assert set(pm.ALIGNED_WEIGHTS) == set(pm.WEIGHTS)
    assert {k: v for k, v in pm.ALIGNED_WEIGHTS.items() if k not in ("centroid", "range")} == \
        {k: v for k, v in pm.WEIGHTS.items() if k not in ("centroid", "range")}
    assert pm.W_OVERLAP > 0 and pm.OVERLAP_NORM in pm.OVERLAP_NORMS


def test_the_model_side_is_remembered_and_each_photo_matches_as_on_its_own():
    """A recommendation matches hundreds of photo image objects to one mesh: the labellings of its roles
    are computed once per (parts, stats), and every photo's match is what a first match gives it."""
    photos = [CHAIR_PHOTO, [part(0.7, 0.5, 0.0, 1.0), part(0.3, 0.2, 0.0, 0.42)],
              [part(0.2, 0.8, 0.6, 1.0), part(0.5, 0.45, 0.4, 0.5), part(0.3, 0.2, 0.0, 0.42)]]
    first = []
    for photo in photos:
        pm._ROLE_GROUPS.clear()
        first.append(pm.match_photo_parts(photo, CHAIR_STATS))
    pm._ROLE_GROUPS.clear()
    again = [pm.match_photo_parts(photo, CHAIR_STATS) for photo in photos]
    assert again == first
    assert len(pm._ROLE_GROUPS) == 2  # two and three parts
    labels = pm.assignment_terms(CHAIR_PHOTO, CHAIR_STATS)[2]
    assert labels is pm.assignment_terms(photos[1], CHAIR_STATS)[2]
    assert not labels.flags.writeable
