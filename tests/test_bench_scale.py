"""dev/bench_scale.py: the scenes it times have the sizes it says, and its fit and sub-problems are right."""

import numpy as np
import pytest

from dev import bench_scale
from furniture_colorizer.core import mrf


@pytest.mark.parametrize("objects", bench_scale.SIZES)
def test_each_size_is_that_many_objects_of_rooms_of_the_apartment_then_its_copies(objects):
    described = bench_scale.scaled_description(objects)
    rooms = described["rooms"]
    assert sum(4 + len(room["objects"]) for room in rooms) == objects
    assert all(room["objects"] for room in rooms)
    names = [item["name"] for room in rooms for item in room["objects"]] + [room["name"] for room in rooms]
    assert len(names) == len(set(names))
    # Rooms of different copies do not overlap: each copy lies COPY_STEP further along y.
    spans = [(r["origin"][1], r["origin"][1] + r["room"]["depth"], r["origin"][0], r["origin"][0] + r["room"]["width"])
             for r in rooms]
    for i, (y0, y1, x0, x1) in enumerate(spans):
        for b0, b1, a0, a1 in spans[i + 1:]:
            assert y1 <= b0 or b1 <= y0 or x1 <= a0 or a1 <= x0
    if objects > 145:
        assert any(room["name"].endswith("(2)") for room in rooms)


def test_the_growth_exponent_is_the_slope_of_a_power_law():
    n = np.array([10, 25, 50, 100, 300])
    assert bench_scale.fitted_exponent(n, 0.01 * n ** 1.3) == pytest.approx(1.3)


def test_a_restricted_problem_is_the_same_energies_on_fewer_states():
    rng = np.random.default_rng(0)
    unary = [rng.normal(size=s) for s in (30, 30, 12, 5)]
    edges = [(0, 2, rng.normal(size=(30, 12))), (1, 3, rng.normal(size=(30, 5))), (0, 1, rng.normal(size=(30, 30)))]
    problem = mrf.Problem(unary, edges, ties=[[0, 1]])
    small = bench_scale.restricted(problem, 10)
    assert list(small.sizes) == [10, 10, 10, 5] and small.ties == [[0, 1]]
    config = np.array([[3, 7, 9, 4]])
    keep = {s: np.sort(np.random.default_rng([0, s]).choice(s, min(10, s), replace=False)) for s in (30, 12, 5)}
    full = np.array([[keep[30][3], keep[30][7], keep[12][9], keep[5][4]]])
    assert small.energies(config)[0] == pytest.approx(problem.energies(full)[0])


@pytest.mark.blender
def test_esc_during_a_recommendation_keeps_the_best_sample_and_progress_is_reported(addon, empty_scene):
    """What the bench times on the apartment, on the living room: the sampler reports its progress, and a
    stop at its first report (the panel's Esc) ends it with its best sample applied."""
    import bpy  # noqa: F401

    from dev import paths
    from furniture_colorizer.cli import scene

    loaded = scene.load(paths.SCENES / "living_room" / "scene.json")
    found = bench_scale.responsiveness(loaded.objects, bench_scale.THEMES[0])
    assert found["progress_reports"] >= 1 and found["cancel_s"] is not None
    assert found["cancel_kept_best"]
