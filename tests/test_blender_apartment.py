"""Recommend Scheme across the sample apartment (samples/scenes/apartment): one theme over six rooms,
copies of one model in one room matching, locks holding, pair terms only inside a room."""

from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from furniture_colorizer import app  # noqa: E402
from furniture_colorizer.app import recommend as app_recommend  # noqa: E402
from furniture_colorizer.bridge import scene_builder  # noqa: E402
from furniture_colorizer.core import roles, theme_presets  # noqa: E402

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[1]
APARTMENT = ROOT / "samples" / "scenes" / "apartment" / "scene.json"
THEMES = ("ncp-003", "ncp-007")


@pytest.fixture
def apartment(empty_scene):
    objects = scene_builder.build_room(APARTMENT)
    for obj in objects:
        obj.fcol.category = obj[scene_builder.CATEGORY_KEY]
    return {obj.name: obj for obj in objects}


def _theme(preset):
    return [tuple(c) for c in theme_presets.preset_theme(preset)["rgb"]]


def _recommend(theme):
    job = app_recommend.start([], _theme(theme), app.Options(), scene=bpy.context.scene)
    job.sample()
    return job, app_recommend.finish(job)


def _slots(obj):
    indices = np.empty(len(obj.data.polygons), dtype=np.int32)
    obj.data.polygons.foreach_get("material_index", indices)
    return [s.material.name if s.material else None for s in obj.material_slots], indices.tolist()


def test_one_theme_colours_the_whole_apartment_and_copies_in_a_room_match(apartment):
    furniture = [o for o in apartment.values() if not roles.category(o.fcol.category).surface]
    job, result = _recommend(THEMES[0])
    assert sorted(result.data["nodes"]) == sorted(o.name for o in furniture)  # 121 objects, one MRF
    best = result.data["samples"][0]
    for obj in furniture:
        assert obj.fcol.colorized_by == best["choice"][obj.name], obj.name
    # Every room's floor and walls take the theme too, and every sample is of the one theme.
    assert len(result.data["surfaces"]) == 6 * 4
    assert all(s["theme"] == best["theme"] for s in result.data["samples"])
    # The copies of a model in a room are one group, and match in every sample.
    groups = {tuple(sorted(g)) for g in result.data["matched"]}
    dining = tuple(sorted(f"Kitchen Dining chair {k}" for k in range(1, 7)))
    assert dining in groups
    for bedroom in ("Bedroom 1", "Bedroom 2"):
        assert (f"{bedroom} Nightstand left", f"{bedroom} Nightstand right") in groups
    rooms = {name: apartment[name][scene_builder.ROOM_KEY] for group in groups for name in group}
    assert all(len({rooms[name] for name in group}) == 1 for group in groups)
    for sample in result.data["samples"]:
        for group in groups:
            assert len({sample["choice"][name] for name in group}) == 1, group
    # Pair terms join objects of one room only: the rooms share the theme, not E_S.
    nodes = job.nodes
    for i, j, _ in job.problem.scheme.problem.edges:
        assert apartment[nodes[i].name]["fcol_room"] == apartment[nodes[j].name]["fcol_room"]
    assert len(job.problem.scheme.problem.edges) > 0


def test_locks_hold_across_the_apartment_and_the_other_copies_still_match(apartment):
    _, first = _recommend(THEMES[0])
    locked = ["Kitchen Dining chair 1", "Living room Sofa", "Bedroom 2 Nightstand left"]
    before = {}
    for name in locked:
        apartment[name].fcol.scheme_lock = True
        before[name] = (_slots(apartment[name]), apartment[name].fcol.colorized_by)
    _, result = _recommend(THEMES[1])
    assert set(result.data["locked"]) == set(locked)
    best = result.data["samples"][0]
    for name in locked:
        assert _slots(apartment[name]) == before[name][0], f"{name} was rewritten"
        assert best["choice"][name] == before[name][1]
    # The locked copy leaves its group; the rest of the group is still one.
    groups = {tuple(sorted(g)) for g in result.data["matched"]}
    assert tuple(sorted(f"Kitchen Dining chair {k}" for k in range(2, 7))) in groups
    assert not any("Bedroom 2 Nightstand right" in g for g in groups)
    assert len({best["choice"][f"Kitchen Dining chair {k}"] for k in range(2, 7)}) == 1
    # The free objects re-optimised for the new theme, and were written so.
    free = [n for n in result.data["nodes"] if n not in locked]
    assert any(best["choice"][n] != first.data["samples"][0]["choice"][n] for n in free)
    assert all(apartment[n].fcol.colorized_by == best["choice"][n] for n in free)


@pytest.mark.parametrize("change, message", [
    (lambda rooms: rooms[1].update(name=rooms[0]["name"]), "a second room named"),
    (lambda rooms: rooms[2].pop("origin"), "'origin' must be"),
    (lambda rooms: rooms[3].update(objects=[]), "'objects' must be a non-empty list"),
    (lambda rooms: rooms[0]["room"].update(depth=-1), "room depth must be a positive number"),
])
def test_a_bad_home_is_refused_before_the_scene_is_touched(empty_scene, tmp_path, change, message):
    import json

    data = json.loads(APARTMENT.read_text(encoding="utf-8"))
    for room in data["rooms"]:
        for item in room["objects"]:
            item["model"] = str((APARTMENT.parent / item["model"]).resolve())
    change(data["rooms"])
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(ValueError, match=message):
        scene_builder.build_room(path)
    assert len(bpy.data.objects) == 0 and len(bpy.data.collections) == 0


def test_a_copy_whose_match_copies_is_off_is_chosen_on_its_own(apartment):
    apartment["Bedroom 1 Nightstand right"].fcol.match_copies = False
    apartment["Kitchen Dining chair 6"].fcol.match_copies = False
    job = app_recommend.start([], _theme(THEMES[0]), app.Options(), scene=bpy.context.scene)
    groups = {tuple(sorted(job.nodes[i].name for i in group)) for group in job.problem.matched}
    assert tuple(sorted(f"Kitchen Dining chair {k}" for k in range(1, 6))) in groups
    assert ("Bedroom 2 Nightstand left", "Bedroom 2 Nightstand right") in groups
    assert not any("Bedroom 1 Nightstand" in name for group in groups for name in group)


def test_one_room_alone_is_recommended_and_the_other_rooms_keep_their_materials(apartment):
    kitchen = [o for o in apartment.values() if o["fcol_room"] == "Kitchen"]
    others = {name: _slots(o) for name, o in apartment.items() if o["fcol_room"] != "Kitchen"}
    result = app_recommend.recommend(kitchen, _theme(THEMES[1]), app.Options(), scene=bpy.context.scene)
    assert set(result.data["nodes"]) == {o.name for o in kitchen if not roles.category(o.fcol.category).surface}
    assert set(result.data["surfaces"]) == {f"Kitchen {s}" for s in ("Floor", "Wall Back", "Wall Left", "Wall Right")}
    assert {name: _slots(apartment[name]) for name in others} == others
    chairs = {result.data["samples"][0]["choice"][f"Kitchen Dining chair {k}"] for k in range(1, 7)}
    assert len(chairs) == 1
