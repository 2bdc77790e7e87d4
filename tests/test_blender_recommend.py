"""Recommend Scheme (paper section 5.2) on the real sample bedroom: sampling, storing, applying, locks, presets."""

import json
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from furniture_colorizer.bridge import colorization, library, materials, recommend, scene_builder, slots  # noqa: E402
from furniture_colorizer.core import theme_adapt, theme_presets  # noqa: E402
from furniture_colorizer.core.palette import parse_hex, srgb_to_lab  # noqa: E402
from furniture_colorizer.app.colorize import write_plans  # noqa: E402
from furniture_colorizer.core.errors import ColorizerError  # noqa: E402

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[1]
BEDROOM = ROOT / "samples" / "scenes" / "bedroom" / "scene.json"
THEME = "#264653 #2A9D8F #E9C46A #F4A261 #E76F51"


@pytest.fixture
def bedroom(empty_scene):
    objects = scene_builder.build_room(BEDROOM)
    for obj in bpy.context.view_layer.objects:
        obj.select_set(obj in objects)
    bpy.context.view_layer.objects.active = objects[0]
    assert bpy.ops.fcol.guess_object_categories() == {"FINISHED"}
    for obj in bpy.context.view_layer.objects:
        obj.select_set(False)  # nothing selected: the whole scene
    assert bpy.ops.fcol.theme_from_hex(codes=THEME) == {"FINISHED"}
    return {obj.name: obj for obj in objects}


def _nodes(objects):
    return recommend.scene_nodes(list(objects.values()), colorization.get_database())


def _slot_state(objects):
    state = {}
    for obj in objects:
        indices = np.empty(len(obj.data.polygons), dtype=np.int32)
        obj.data.polygons.foreach_get("material_index", indices)
        state[obj.name] = ([s.material.name if s.material else None for s in obj.material_slots],
                           [s.link for s in obj.material_slots], indices.tolist())
    return state


def _stored():
    return [(s.energy, s.e_d, s.e_s, s.e_c, json.loads(s.choice)) for s in bpy.context.scene.fcol.scheme_samples]


def _check_written(obj, ident):
    db = colorization.get_database()
    state = obj.fcol
    assert state.colorization_active() and state.colorized_by == ident, obj.name
    parts = db.image_objects[ident].parts
    # One slot per part that some face falls in: a part without faces gets no slot.
    assert 1 <= len(obj.material_slots) == len(state.slots) <= len(parts), obj.name
    assert all(s.material is not None for s in obj.material_slots), obj.name
    indices = np.empty(len(obj.data.polygons), dtype=np.int32)
    obj.data.polygons.foreach_get("material_index", indices)
    assert set(np.unique(indices)) == set(range(len(obj.material_slots))), obj.name


def test_recommend_colorizes_every_node_and_stores_ranked_distinct_samples(bedroom):
    nodes, skipped = _nodes(bedroom)
    names = {n.name for n in nodes}
    assert names == {"Bed", "Nightstand left", "Nightstand right", "Lamp left", "Lamp right", "Wardrobe", "Cabinet",
                     "Rug"}
    # The database has no image objects of walls and floors: they are no nodes of the MRF.
    left_out = [o for o in bedroom.values() if o.name not in names]
    assert {o.fcol.category for o in left_out} == {"wall", "floor"} and len(skipped) == len(left_out)
    before = _slot_state(left_out)
    settings = bpy.context.scene.fcol

    # Theme strength 0, the paper's pure retrieval: the walls and floor keep their materials.
    settings.theme_strength = 0.0
    assert bpy.ops.fcol.recommend_scheme() == {"FINISHED"}
    assert _slot_state(left_out) == before
    retrieved = _stored()

    settings.theme_strength = theme_adapt.DEFAULT_STRENGTH
    assert bpy.ops.fcol.recommend_scheme() == {"FINISHED"}
    stored = _stored()
    assert 2 <= len(stored) <= settings.scheme_count and settings.scheme_applied == 0
    energies = [s[0] for s in stored]
    assert energies == sorted(energies)
    choices = [s[4] for s in stored]
    assert len({json.dumps(c, sort_keys=True) for c in choices}) == len(choices)  # distinct
    for e, e_d, e_s, e_c, choice in stored:
        assert set(choice) == names
        gamma = theme_adapt.theme_gamma(settings.scheme_gamma, settings.theme_strength)
        assert gamma > settings.scheme_gamma
        assert e == pytest.approx(e_d + settings.scheme_beta * e_s + gamma * e_c, rel=1e-4, abs=0.05)
    for name in names:
        _check_written(bedroom[name], choices[0][name])
    # E_C is measured on the adapted palettes: the best room is nearer the theme than the retrieved one.
    assert stored[0][3] < retrieved[0][3]

    # The walls and floor took their theme colours: every slot wears its plan's material, and a
    # paint wall is written in its target, nearer its theme colour than it was.
    theme = settings.theme()
    plans = recommend.plan_surfaces(left_out, theme, settings.theme_strength, library.get_library())
    assert {obj.name for p in plans for obj, _ in p.slots} == {o.name for o in left_out}
    walls = 0
    for plan in plans:
        for obj, index in plan.slots:
            mat = obj.material_slots[index].material
            assert mat.name != before[obj.name][0][index], obj.name
            if plan.swatch is not None:
                assert mat[materials.SWATCH_ID] == plan.swatch.id, obj.name
            if plan.category == "paint":
                walls += 1
                own = srgb_to_lab(np.asarray(slots.slot_color(bpy.data.materials[before[obj.name][0][index]]))[:3])
                written = srgb_to_lab(parse_hex(mat[materials.TINT]))
                goal = srgb_to_lab(np.asarray(theme[plan.theme_index]))
                assert np.linalg.norm(written - srgb_to_lab(plan.color)) < 1.0, obj.name
                assert np.linalg.norm(written - goal) < np.linalg.norm(own - goal), obj.name
    assert walls >= 1

    # Deterministic under the seed.
    assert bpy.ops.fcol.recommend_scheme() == {"FINISHED"}
    assert _stored() == stored


def test_theme_term_pulls_the_best_sample_to_the_theme(bedroom):
    nodes, _ = _nodes(bedroom)
    db, model = colorization.get_database(), recommend.get_model()
    theme = bpy.context.scene.fcol.theme()
    with_theme = recommend.recommend(nodes, theme, db=db, model=model, gamma=10, seed=0)
    without = recommend.recommend(nodes, theme, db=db, model=model, gamma=0, seed=0)
    assert with_theme["samples"][0]["terms"]["E_C"] <= without["samples"][0]["terms"]["E_C"] + 1e-9
    assert without["samples"][0]["terms"]["E_D"] <= with_theme["samples"][0]["terms"]["E_D"] + 1e-6


def test_locked_object_keeps_its_choice_and_the_others_reoptimise(bedroom):
    assert bpy.ops.fcol.recommend_scheme() == {"FINISHED"}
    first = _stored()
    bed = bedroom["Bed"]
    # Lock the bed on an image object that is not the first recommendation's (the paper's refinement).
    db = colorization.get_database()
    other = sorted(i for i in (o.id for o in db.of_category("bed")) if i != first[0][4]["Bed"])[0]
    bed.select_set(True)
    bpy.context.view_layer.objects.active = bed
    assert bpy.ops.fcol.colorize_by_image(image_object=other) == {"FINISHED"}
    bed.select_set(False)
    bed.fcol.scheme_lock = True
    bed_state = _slot_state([bed])

    assert bpy.ops.fcol.recommend_scheme() == {"FINISHED"}
    second = _stored()
    assert all(s[4]["Bed"] == other for s in second)
    assert _slot_state([bed]) == bed_state  # locked: not rewritten
    unlocked = [n for n in first[0][4] if n != "Bed"]
    assert len({tuple(s[4][n] for n in unlocked) for s in second}) == len(second)  # the others vary
    for name in unlocked:
        _check_written(bedroom[name], second[0][4][name])

    # Locked to its current materials ("CURRENT"): the object keeps exactly what it has.
    wardrobe = bedroom["Wardrobe"]
    nodes, _ = _nodes(bedroom)
    result = recommend.recommend(nodes, bpy.context.scene.fcol.theme(), db=db, model=recommend.get_model(),
                                 objects=bedroom, library=library.get_library(), locks={"Wardrobe": "CURRENT"})
    assert all(s["choice"]["Wardrobe"] == recommend.CURRENT for s in result["samples"])
    before = _slot_state([wardrobe])
    pairs = recommend.plan_sample(result["samples"][0], nodes, bedroom, db, library.get_library())
    write_plans(pairs)
    assert "Wardrobe" not in {p.object_name for _, p in pairs} and _slot_state([wardrobe]) == before


def test_apply_scheme_sample_writes_that_sample(bedroom):
    assert bpy.ops.fcol.recommend_scheme() == {"FINISHED"}
    stored = _stored()
    assert bpy.ops.fcol.apply_scheme_sample(index=1) == {"FINISHED"}
    assert bpy.context.scene.fcol.scheme_applied == 1
    for name, ident in stored[1][4].items():
        _check_written(bedroom[name], ident)
    with pytest.raises(RuntimeError, match="There are samples 1-"):
        bpy.ops.fcol.apply_scheme_sample(index=len(stored))


def test_restore_after_recommend_gives_back_the_original_materials(bedroom):
    before = _slot_state(bedroom.values())
    materials_before = sorted(m.name for m in bpy.data.materials)
    assert bpy.ops.fcol.recommend_scheme() == {"FINISHED"}
    assert bpy.ops.fcol.apply_scheme_sample(index=1) == {"FINISHED"}
    assert _slot_state(bedroom.values()) != before
    for obj in bedroom.values():
        obj.select_set(True)
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert _slot_state(bedroom.values()) == before
    assert sorted(m.name for m in bpy.data.materials) == materials_before


def test_no_categorised_objects_is_refused_and_changes_nothing(empty_scene):
    bpy.ops.mesh.primitive_cube_add()
    cube = bpy.context.active_object
    state = (_slot_state([cube]), sorted(m.name for m in bpy.data.materials))
    with pytest.raises(RuntimeError, match="No object to recommend a scheme for"):
        bpy.ops.fcol.recommend_scheme()
    assert (_slot_state([cube]), sorted(m.name for m in bpy.data.materials)) == state
    assert len(bpy.context.scene.fcol.scheme_samples) == 0
    with pytest.raises(RuntimeError, match="No stored samples"):
        bpy.ops.fcol.apply_scheme_sample(index=0)


def test_preset_themes(empty_scene):
    settings = bpy.context.scene.fcol
    presets = theme_presets.preset_themes()
    assert 90 <= len(presets) <= 110 and len({p["id"] for p in presets}) == len(presets)
    before = settings.theme()
    with pytest.raises(RuntimeError, match="no preset theme 'no-such-theme'"):
        bpy.ops.fcol.theme_from_preset(preset="no-such-theme")
    assert settings.theme() == before
    assert bpy.ops.fcol.theme_from_preset(preset=presets[2]["id"]) == {"FINISHED"}
    expected = theme_presets.preset_theme(presets[2]["id"])["rgb"]
    assert np.allclose(settings.theme(), expected, atol=1e-6)
    settings.theme_preset = presets[5]["id"]  # the dropdown sets the colours too
    assert np.allclose(settings.theme(), theme_presets.preset_theme(presets[5]["id"])["rgb"], atol=1e-6)
    assert hasattr(bpy.types, "FCOL_PT_recommend") and bpy.types.FCOL_PT_recommend.bl_parent_id == "FCOL_PT_colorize"
    attribution = (ROOT / "database" / "themes" / "ATTRIBUTION.md").read_text()
    assert "MIT" in attribution and "Jam3" in attribution


def test_bridge_refuses_bad_input_clearly(bedroom):
    nodes, _ = _nodes(bedroom)
    db, model = colorization.get_database(), recommend.get_model()
    theme = bpy.context.scene.fcol.theme()
    with pytest.raises(ColorizerError, match="No object to recommend"):
        recommend.recommend([], theme, db=db, model=model)
    with pytest.raises(ColorizerError, match="not five valid colours"):
        recommend.recommend(nodes, theme[:4], db=db, model=model)
    with pytest.raises(ColorizerError, match="not five valid colours"):
        recommend.recommend(nodes, [(2.0, 0.0, 0.0)] * 5, db=db, model=model)
    with pytest.raises(ColorizerError, match="not an image object of the database"):
        recommend.recommend(nodes, theme, db=db, model=model, locks={"Bed": "no-such-image-object"})
    chair = sorted(o.id for o in db.of_category("chair"))[0]
    with pytest.raises(ColorizerError, match="but Bed is a bed"):
        recommend.recommend(nodes, theme, db=db, model=model, locks={"Bed": chair})
    with pytest.raises(ColorizerError, match="not an object of the recommendation"):
        recommend.recommend(nodes, theme, db=db, model=model, locks={"Floor": "CURRENT"})
    # Every object locked: the locked configuration comes back as the one sample.
    beds = {n.name: sorted(o.id for o in db.of_category(n.category))[0] for n in nodes}
    result = recommend.recommend(nodes, theme, db=db, model=model, locks=beds)
    assert result["all_locked"] and len(result["samples"]) == 1 and result["samples"][0]["choice"] == beds


def test_many_objects_stay_bounded_in_time(bedroom):
    nodes, _ = _nodes(bedroom)
    many = [recommend.Node(f"{n.name} {k}", n.category) for k in range(25) for n in nodes]  # 200 nodes
    result = recommend.recommend(many, bpy.context.scene.fcol.theme(), db=colorization.get_database(),
                                 model=recommend.get_model(), max_seconds=3.0, top_k=3)
    assert result["seconds"] < 10 and len(result["samples"]) >= 1


def test_lock_of_an_object_not_colorized_keeps_its_current_materials(bedroom):
    rug = bedroom["Rug"]
    rug.fcol.scheme_lock = True
    before = _slot_state([rug])
    assert bpy.ops.fcol.recommend_scheme() == {"FINISHED"}
    stored = _stored()
    assert all(s[4]["Rug"] == recommend.CURRENT for s in stored)
    assert _slot_state([rug]) == before and not rug.fcol.colorization_active()
    _check_written(bedroom["Bed"], stored[0][4]["Bed"])
    palette = recommend.current_palette(rug, library.get_library())
    assert palette.shape == (5, 3) and palette.min() >= 0 and palette.max() <= 1


def test_a_lock_after_picking_swatches_per_part_keeps_those_swatches(bedroom):
    bed = bedroom["Bed"]
    db = colorization.get_database()
    ident = sorted(o.id for o in db.of_category("bed") if len(o.parts) >= 2 and o.source == "render")[0]
    bed.select_set(True)
    bpy.context.view_layer.objects.active = bed
    assert bpy.ops.fcol.colorize_by_image(image_object=ident) == {"FINISHED"}
    assert recommend.lock_of(bed, db) == ident  # as colorized: locked to its image object
    assert bpy.ops.fcol.pick_part_swatch(part=0, choice=2) == {"FINISHED"}
    assert recommend.lock_of(bed, db) == recommend.CURRENT  # swatches picked by hand: locked to them
    bed.select_set(False)
    bed.fcol.scheme_lock = True
    before = _slot_state([bed])
    assert bpy.ops.fcol.recommend_scheme() == {"FINISHED"}
    assert all(s[4]["Bed"] == recommend.CURRENT for s in _stored())
    assert _slot_state([bed]) == before
