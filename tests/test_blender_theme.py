"""Theme-adapted Recommend Scheme on the real sample bedroom: locks, the strength control, bad themes,
a missing swatch image, and the recoloured parts' rendered colour."""

import shutil
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from furniture_colorizer import app  # noqa: E402
from furniture_colorizer.app import recommend as app_recommend  # noqa: E402
from furniture_colorizer.bridge import colorization, library, materials, recommend, scene_builder, uv  # noqa: E402
from furniture_colorizer.core import materials as core_materials  # noqa: E402
from furniture_colorizer.core import mrf, recolour, theme_adapt  # noqa: E402
from furniture_colorizer.core import scheme_model as sm  # noqa: E402
from furniture_colorizer.core.errors import ColorizerError  # noqa: E402
from furniture_colorizer.core.palette import parse_hex, parse_theme, srgb_to_lab, to_hex  # noqa: E402
from furniture_colorizer.core.textures import in_natural_gamut  # noqa: E402

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[1]
BEDROOM = ROOT / "samples" / "scenes" / "bedroom" / "scene.json"
COOL = "#1B3A4B #3E7CB1 #81A4CD #DBE4EE #2A9D8F"  # blues and teal: nothing in the database is this colour
TOLERANCE = 3.0  # CIELAB units between a written material's rendered mean and its target's


@pytest.fixture
def bedroom(empty_scene):
    objects = scene_builder.build_room(BEDROOM)
    for obj in objects:
        obj.fcol.category = obj["fcol_category"]
    for obj in bpy.context.view_layer.objects:
        obj.select_set(False)  # nothing selected: the whole scene
    assert bpy.ops.fcol.theme_from_hex(codes=COOL) == {"FINISHED"}
    return {obj.name: obj for obj in objects}


def _slot_state(objects):
    state = {}
    for obj in objects:
        indices = np.empty(len(obj.data.polygons), dtype=np.int32)
        obj.data.polygons.foreach_get("material_index", indices)
        state[obj.name] = ([s.material.name if s.material else None for s in obj.material_slots],
                           indices.tolist())
    return state


def _recolourable_tints(obj):
    """The written colours (CIELAB) of the object's recoloured swatch slots."""
    out = []
    for slot in obj.material_slots:
        mat = slot.material
        if mat is None or not mat.get(materials.TINT):
            continue
        swatch = library.get_library().by_id.get(mat.get(materials.SWATCH_ID, ""))
        if swatch is not None and core_materials.category(swatch.category).recolourable:
            out.append(srgb_to_lab(parse_hex(mat[materials.TINT])))
    return out


def _theme_gap(objects, theme):
    """Mean CIELAB distance from each recoloured slot's colour to its nearest theme colour."""
    tl = srgb_to_lab(np.asarray(theme))
    gaps = [np.linalg.norm(tl - t, axis=1).min() for obj in objects for t in _recolourable_tints(obj)]
    assert gaps, "no recoloured slot"
    return float(np.mean(gaps))


def _recommend(strength):
    bpy.context.scene.fcol.theme_strength = strength
    assert bpy.ops.fcol.recommend_scheme() == {"FINISHED"}


# --- locks ---------------------------------------------------------------------------------------------

def test_a_locked_object_keeps_its_materials_and_the_rest_adapts(bedroom):
    theme = parse_theme(COOL)
    _recommend(0.0)
    furniture = [o for o in bedroom.values() if o.fcol.category not in ("wall", "floor")]
    retrieved = _theme_gap(furniture, theme)
    wardrobe = bedroom["Wardrobe"]
    wardrobe.fcol.scheme_lock = True
    kept = _slot_state([wardrobe])

    _recommend(1.0)
    assert _slot_state([wardrobe]) == kept  # locked: not rewritten, not adapted
    choice = recommend.decode_choice(bpy.context.scene.fcol.scheme_samples[0].choice)
    assert choice["Wardrobe"] in (recommend.CURRENT, wardrobe.fcol.colorized_by)
    others = [o for o in furniture if o is not wardrobe]
    assert all(o.fcol.colorization_active() for o in others)
    # The rest moved onto the theme: its recoloured parts are far nearer the theme colours.
    adapted = _theme_gap(others, theme)
    assert adapted < 0.5 * retrieved, (adapted, retrieved)


# --- the strength control -----------------------------------------------------------------------------

def test_strength_zero_is_the_papers_retrieval(bedroom):
    db, model = colorization.get_database(), recommend.get_model()
    nodes, _ = recommend.scene_nodes(list(bedroom.values()), db)
    theme = parse_theme(COOL)
    ours = recommend.recommend(nodes, theme, db=db, model=model, seed=0, theme_strength=0.0)
    # The paper's MRF as the core builds it, with no adaptation at all.
    sp = sm.build_problem(model, db, [n.category for n in nodes], theme)
    paper = mrf.sample(sp.problem, seed=0, top_k=10)
    assert [s["energy"] for s in ours["samples"]] == pytest.approx(list(paper.energies), abs=1e-6)
    for sample, config in zip(ours["samples"], paper.configs):
        assert sample["choice"] == {n.name: ident for n, (_, ident) in zip(nodes, sp.describe(config))}
    # Written as stored: the image objects are not adapted, the walls and floor not planned.
    for ident in ours["samples"][0]["choice"].values():
        io = db.image_objects[ident]
        assert recommend.adapted_image_object(io, db, theme, 0.0) is io
    assert recommend.plan_surfaces(list(bedroom.values()), theme, 0.0, library.get_library()) == []
    # Above 0 the ranking sees the adapted palettes: the best E_C is lower.
    adapted = recommend.recommend(nodes, theme, db=db, model=model, seed=0, theme_strength=1.0)
    assert adapted["samples"][0]["terms"]["E_C"] < ours["samples"][0]["terms"]["E_C"] - 1.0


def test_the_panel_property_clamps_and_options_refuse_outside_0_1(empty_scene):
    settings = bpy.context.scene.fcol
    assert settings.theme_strength == pytest.approx(theme_adapt.DEFAULT_STRENGTH)
    settings.theme_strength = 1.7
    assert settings.theme_strength == 1.0
    settings.theme_strength = -0.3
    assert settings.theme_strength == 0.0
    settings.theme_strength = 0.4
    assert app.Options.from_settings(settings).theme_strength == pytest.approx(0.4)
    for bad in (1.01, -0.01, float("nan"), float("inf"), "0.5", True, None):
        with pytest.raises(ColorizerError, match=r"theme strength must be a number from 0 to 1"):
            app.Options(theme_strength=bad)
    assert app.Options(theme_strength=0).theme_strength == 0 and app.Options(theme_strength=1).theme_strength == 1


# --- bad themes ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("codes", ["#4F7A6A " * 5, "#000000 " * 5, "#FFFFFF " * 5],
                         ids=["identical", "black", "white"])
def test_degenerate_themes_give_a_sensible_room(bedroom, codes):
    assert bpy.ops.fcol.theme_from_hex(codes=codes.strip()) == {"FINISHED"}
    theme = parse_theme(codes)
    _recommend(theme_adapt.DEFAULT_STRENGTH)
    lib = library.get_library()
    furniture = [o for o in bedroom.values() if o.fcol.category not in ("wall", "floor")]
    assert all(o.fcol.colorization_active() for o in furniture)
    written, natural = [], 0
    for obj in bedroom.values():
        for slot in obj.material_slots:
            mat = slot.material
            swatch = lib.by_id.get(mat.get(materials.SWATCH_ID, "")) if mat is not None else None
            if swatch is None:
                continue
            colour = (parse_hex(mat[materials.TINT]) if mat.get(materials.TINT)
                      else recolour.palette_mean(swatch.palette.colors, swatch.palette.weights))
            assert np.all(np.isfinite(colour)) and np.all((colour >= 0) & (colour <= 1))
            written.append(srgb_to_lab(colour))
            if not core_materials.category(swatch.category).recolourable:
                natural += 1
                assert in_natural_gamut(swatch.category, colour, lib), (obj.name, swatch.id)
    # Wood and metal keep their own colours, so the room is not one flat colour.
    assert natural >= 1
    written = np.array(written)
    assert np.ptp(written[:, 0]) > 10.0
    # The recoloured parts went toward the one theme colour.
    assert _theme_gap(furniture, theme) < 15.0


# --- a missing swatch image ----------------------------------------------------------------------------

def test_a_missing_swatch_image_is_refused_before_anything_is_written(bedroom, tmp_path):
    copy = tmp_path / "textures"
    shutil.copytree(Path(library.get_library().root), copy)
    settings = bpy.context.scene.fcol
    settings.library_path = str(copy)
    settings.theme_strength = 1.0
    options = app.Options.from_settings(settings)
    # What the recommendation will write: plan it once, then take away one of its swatch images.
    job = app_recommend.start([], settings.theme(), options, scene=bpy.context.scene)
    job.sample()
    pairs = recommend.plan_sample(job.found["samples"][0], job.nodes, job.objects, job.db, job.lib, options,
                                  keep=set(job.locks))
    swatch = next(p.match.swatch for _, plan in pairs for p in plan.plans if p.match is not None)
    image = Path(swatch.image_path)
    assert image.is_relative_to(copy)
    image.unlink()
    before = _slot_state(bedroom.values())
    materials_before = {m.name for m in bpy.data.materials}
    with pytest.raises(ColorizerError, match=image.name):
        app_recommend.recommend([], settings.theme(), options, scene=bpy.context.scene)
    assert _slot_state(bedroom.values()) == before
    assert {m.name for m in bpy.data.materials} == materials_before
    assert len(settings.scheme_samples) == 0
    assert not any(o.fcol.colorization_active() for o in bedroom.values())
    # The operator reports it (an error, which scripts see raised) and changes nothing either.
    with pytest.raises(RuntimeError, match=image.name):
        bpy.ops.fcol.recommend_scheme()
    assert _slot_state(bedroom.values()) == before


# --- the rendered colour -------------------------------------------------------------------------------

def _render_setup(scene):
    """Cycles, 8 samples, a uniform white world, a small orthographic frame, linear EXR (as test_blender_recolour)."""
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 8
    scene.cycles.use_denoising = False
    scene.cycles.seed = 0
    scene.render.resolution_x = scene.render.resolution_y = 48
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    world = bpy.data.worlds.new("flat white")
    if bpy.app.version < (5, 0, 0):
        world.use_nodes = True
    background = world.node_tree.nodes["Background"]
    background.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    background.inputs["Strength"].default_value = 1.0
    scene.world = world
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    camera.data.type = "ORTHO"
    camera.location = (0.0, 0.0, 50.0)
    scene.collection.objects.link(camera)
    scene.camera = camera
    half = 0.5
    mesh = bpy.data.meshes.new("plane")
    mesh.from_pydata([(-half, -half, 49), (half, -half, 49), (half, half, 49), (-half, half, 49)], [], [(0, 1, 2, 3)])
    mesh.uv_layers.new(name=uv.UV_LAYER)
    mesh.materials.append(None)
    plane = bpy.data.objects.new("plane", mesh)
    scene.collection.objects.link(plane)
    return plane


def _render_mean(scene, plane, material, size_m, path):
    half = size_m / 2
    plane.data.vertices.foreach_set("co", [-half, -half, 49, half, -half, 49, half, half, 49, -half, half, 49])
    plane.data.uv_layers[uv.UV_LAYER].data.foreach_set("uv", [0, 0, size_m, 0, size_m, size_m, 0, size_m])
    plane.data.update()
    plane.data.materials[0] = material
    scene.camera.data.ortho_scale = size_m * 0.98
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(str(path))
    pixels = np.empty(len(image.pixels), dtype=np.float32)
    image.pixels.foreach_get(pixels)
    bpy.data.images.remove(image)
    return pixels.reshape(-1, 4)[:, :3].astype(np.float64).mean(axis=0)


def _lab_of_linear(mean):
    return srgb_to_lab(recolour.linear_to_srgb(mean))


def test_the_recoloured_parts_render_in_their_adapted_colour(bedroom, tmp_path, capsys):
    theme = parse_theme(COOL)
    settings = bpy.context.scene.fcol
    settings.theme_strength = 1.0
    options = app.Options.from_settings(settings)
    job = app_recommend.start([], settings.theme(), options, scene=bpy.context.scene)
    job.sample()
    best = job.found["samples"][0]
    pairs = recommend.plan_sample(best, job.nodes, job.objects, job.db, job.lib, options)
    # The object with the most recoloured parts.
    obj, plan = max(pairs, key=lambda pair: sum(p.match is not None and p.tint is not None and
                                                core_materials.category(p.material_category).recolourable
                                                for p in pair[1].plans))
    parts = [p for p in plan.plans if p.match is not None and p.tint is not None
             and core_materials.category(p.material_category).recolourable]
    assert parts, obj.name
    stored = job.db.image_objects[best["choice"][obj.name]]
    # The room's objects are adapted together (theme_adapt.assign_room): the plan writes that adaptation.
    adapted = recommend.room_adapted(best, job.nodes, job.objects, job.db, keep=set(job.locks))[obj.name]
    assert plan.image_object.id == stored.id
    tl = srgb_to_lab(theme)
    for p in parts:
        # The target is the adapted part's colour, at strength 1 on a theme colour.
        np.testing.assert_allclose(p.target, recolour.target_colour(adapted.parts[p.index].palette.colors))
        assert np.linalg.norm(tl - srgb_to_lab(p.target), axis=1).min() < 8.0, p
    for o in bpy.context.scene.objects:
        o.hide_render = True
    scene = bpy.context.scene
    plane = _render_setup(scene)
    errors = []
    for k, p in enumerate(parts):
        size = 2 * p.match.swatch.tile_size_m
        written = _render_mean(scene, plane, colorization.part_material(p), size, tmp_path / f"w{k}.exr")
        flat = _render_mean(scene, plane, materials.flat_material(p.material_category, p.target), size,
                            tmp_path / f"f{k}.exr")
        errors.append(float(np.linalg.norm(_lab_of_linear(written) - _lab_of_linear(flat))))
        with capsys.disabled():
            print(f"\n{obj.name} part {p.index} {p.material_category:9s} target {to_hex(p.target)} "
                  f"{p.match.swatch.id:36s} rendered dE {errors[-1]:.2f}")
    assert max(errors) < TOLERANCE


# --- photo image objects ---------------------------------------------------------------------------

LIVING_ROOM = ROOT / "samples" / "scenes" / "living_room" / "scene.json"


def test_a_photo_image_object_follows_the_theme_once_its_parts_are_matched_to_the_mesh(empty_scene):
    """A photo image object's parts have no roles, so no material, until they are matched to the mesh's
    roles: the room's adaptation and the MRF must see them matched, or a photo sofa stays as stored."""
    objects = {o.name: o for o in scene_builder.build_room(LIVING_ROOM)}
    for obj in objects.values():
        obj.fcol.category = obj["fcol_category"]
    db = colorization.get_database()
    lib = library.get_library()
    nodes, _ = recommend.scene_nodes(list(objects.values()), db)
    node = next(n for n in nodes if n.category == "sofa")
    obj = objects[node.name]
    theme = parse_theme(COOL)
    tl = srgb_to_lab(theme)

    def recolourable(o):
        return [k for k, p in enumerate(o.parts) if theme_adapt.is_recolourable(theme_adapt.part_category(p))]

    photos = [o for o in sorted(db.of_category("sofa"), key=lambda o: o.id) if not o.parts[0].roles]
    resolved = colorization.resolve_parts(obj, "sofa", photos)
    # Far from the theme as stored, with a part the match makes recolourable.
    photo, on_mesh = next((p, r) for p, r in zip(photos, resolved) if recolourable(r)
                          and min(np.linalg.norm(tl - srgb_to_lab(p.parts[k].palette.colors[0]), axis=1).min()
                                  for k in recolourable(r)) > 20)
    assert not recolourable(photo)  # as stored, nothing of it is adapted
    assert all(p.roles for p in on_mesh.parts)

    sample = {"choice": {n.name: (photo.id if n is node else recommend.CURRENT) for n in nodes},
              "theme": theme.tolist(), "theme_strength": 1.0, "locked": []}
    ((planned, plan),) = recommend.plan_sample(sample, nodes, objects, db, lib)
    assert planned is obj and plan.image_object.id == photo.id
    for k in recolourable(on_mesh):
        part = next(p for p in plan.plans if p.index == k)
        assert np.linalg.norm(tl - srgb_to_lab(part.target), axis=1).min() < 8.0, part

    # The MRF ranks the state on the same adaptation: matched on the node's mesh.
    problem = recommend.build_problem(nodes, theme, db=db, model=recommend.get_model(), objects=objects,
                                      library=lib, theme_strength=1.0)
    i = nodes.index(node)
    assert problem.state_object(i, photo.id).parts == on_mesh.parts
