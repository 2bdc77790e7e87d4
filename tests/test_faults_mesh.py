"""Mesh limits, through the panel's operators on the sample room's sofa: UV map count, size, vertex values,
topology, modifiers, shape keys, mirroring, instancing.

Each situation either works, leaves a consistent scene and restores exactly (every hash of the sofa as it
was, the rest of the room untouched throughout), or is refused with one message and changes nothing.
"""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from furniture_colorizer.bridge import materials, uv  # noqa: E402
from scene_state import ACTIONS, build_room, consistent, object_hashes, only, scene_state  # noqa: E402

pytestmark = pytest.mark.blender


@pytest.fixture
def room(empty_scene):
    return build_room()


def _fill_uv_maps(mesh):
    while len(mesh.uv_layers) < uv.MAX_UV_LAYERS:
        layer = mesh.uv_layers.new(name=f"Bake {len(mesh.uv_layers)}")
        layer.data.foreach_set("uv", np.random.default_rng(len(mesh.uv_layers)).random(len(mesh.loops) * 2))


def _subdivided_without_uvs(sofa):
    """The sofa's mesh subdivided once (applied) past what is unwrapped quickly, its UV maps removed."""
    modifier = sofa.modifiers.new("Subdivision", "SUBSURF")
    modifier.levels = 1
    bpy.ops.object.modifier_apply(modifier=modifier.name)
    while sofa.data.uv_layers:
        sofa.data.uv_layers.remove(sofa.data.uv_layers[0])


def _subdivided(sofa):
    modifier = sofa.modifiers.new("Subdivision", "SUBSURF")
    modifier.levels = 1
    bpy.ops.object.modifier_apply(modifier=modifier.name)


def _modifier_stack(sofa):
    sofa.modifiers.new("Subdivision", "SUBSURF").levels = 1
    array = sofa.modifiers.new("Array", "ARRAY")
    array.count = 2


def _shape_keys(sofa):
    sofa.shape_key_add(name="Basis")
    key = sofa.shape_key_add(name="Sagging")
    co = np.empty(len(key.data) * 3, dtype=np.float32)
    key.data.foreach_get("co", co)
    key.data.foreach_set("co", co * np.float32(0.9))
    key.value = 0.7


def _loose_geometry(sofa):
    import bmesh

    bm = bmesh.new()
    bm.from_mesh(sofa.data)
    a, b = bm.verts.new((0.0, 0.0, 3.0)), bm.verts.new((0.1, 0.0, 3.0))
    bm.edges.new((a, b))
    bm.verts.new((0.5, 0.5, 3.0))
    bm.to_mesh(sofa.data)
    bm.free()


def _degenerate_faces(sofa):
    """The first 50 faces collapsed onto a point each (zero area), as broken exports have them."""
    mesh = sofa.data
    co = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3)
    for poly in list(mesh.polygons)[:50]:
        co[list(poly.vertices)] = co[poly.vertices[0]]
    mesh.vertices.foreach_set("co", co.ravel())
    mesh.update()


def _far_vertex(sofa):
    sofa.data.vertices[0].co.x = 1e6  # far, but still a number an area can be computed from


def _mirrored(sofa):
    sofa.scale = (-1.0, 1.0, 1.0)
    bpy.context.view_layer.update()


WORKS = {
    "eight UV maps": lambda sofa: _fill_uv_maps(sofa.data),
    "high poly without UVs": _subdivided_without_uvs,
    "high poly with its UVs": _subdivided,
    "unapplied modifiers": _modifier_stack,
    "shape keys": _shape_keys,
    "loose vertices and edges": _loose_geometry,
    "zero-area faces": _degenerate_faces,
    "a vertex 1e6 away": _far_vertex,
    "mirrored by a negative scale": _mirrored,
}
BOX_MAPPED = {"eight UV maps", "high poly without UVs"}


@pytest.mark.parametrize("action", sorted(ACTIONS))
@pytest.mark.parametrize("situation", list(WORKS))
def test_the_action_works_leaves_a_consistent_scene_and_restores_exactly(room, situation, action):
    sofa = room["Sofa"]
    WORKS[situation](sofa)
    only(sofa)
    before = object_hashes(sofa)
    others = {name: object_hashes(o) for name, o in room.items() if o is not sofa}
    assert ACTIONS[action]() == {"FINISHED"}
    assert consistent(sofa) == []
    assert {name: object_hashes(o) for name, o in room.items() if o is not sofa} == others
    boxed = situation in BOX_MAPPED
    assert materials.wears_box_mapped(sofa) == boxed
    assert (uv.UV_LAYER in sofa.data.uv_layers) != boxed
    assert before["uv_data"].items() <= object_hashes(sofa)["uv_data"].items()  # the user's maps untouched
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert object_hashes(sofa) == before
    assert not [m for m in bpy.data.materials if materials.MATERIAL_KEY in m]


def test_a_box_mapped_sofa_says_so_and_picks_alternatives_box_mapped(room):
    from furniture_colorizer.app import colorize
    from furniture_colorizer.app.options import Options
    from scene_state import sofa_image

    sofa = room["Sofa"]
    _fill_uv_maps(sofa.data)
    done = colorize.by_image([sofa], sofa_image().id, Options())
    assert done.reports["Sofa"]["uv_mapping"] == uv.BOX
    (notice,) = [n for n in done.notices if n.kind == "box_mapped"]
    assert "Sofa" in notice.text and "maximum of 8 UV maps" in notice.text and notice in done.warnings
    tex = next(n for n in sofa.material_slots[0].material.node_tree.nodes if n.type == "TEX_IMAGE")
    assert tex.projection == "BOX" and tex.inputs["Vector"].is_linked
    assert bpy.ops.fcol.pick_part_swatch(part=0) == {"FINISHED"}
    assert materials.wears_box_mapped(sofa) and consistent(sofa) == []


def _ramp_swatch(folder, tile_size_m):
    """A library swatch shown as a left-to-right ramp from black to white, tiled every `tile_size_m`."""
    import dataclasses

    from furniture_colorizer.bridge import library
    from furniture_colorizer.core import silhouette

    ramp = np.repeat(np.linspace(0, 255, 64).round().astype(np.uint8)[None, :, None], 8, axis=0)
    path = silhouette.write_png(folder / "ramp.png", np.repeat(ramp, 3, axis=2))
    swatch = library.get_library().swatches[0]
    return dataclasses.replace(swatch, id="test-ramp", image_path=path, tile_size_m=tile_size_m, tint=None)


def _tiles_across(obj, folder) -> int:
    """How many ramp tiles a top-down render shows across the object's middle, along the way the ramp runs
    (box projection turns it): the times the ramp crosses mid grey. The object's material is shown as it is
    (its base colour emitted, no light)."""
    scene = bpy.context.scene
    material = obj.material_slots[0].material
    nodes, links = material.node_tree.nodes, material.node_tree.links
    bsdf = next(n for n in nodes if n.type == "BSDF_PRINCIPLED")
    emission = nodes.new("ShaderNodeEmission")
    links.new(bsdf.inputs["Base Color"].links[0].from_socket, emission.inputs["Color"])
    links.new(emission.outputs["Emission"], next(n for n in nodes if n.type == "OUTPUT_MATERIAL").inputs["Surface"])
    corners = np.array([obj.matrix_world @ v.co for v in obj.data.vertices])
    (x0, y0, _), (x1, y1, _) = corners.min(axis=0), corners.max(axis=0)
    camera = bpy.data.objects.new("Top", bpy.data.cameras.new("Top"))
    scene.collection.objects.link(camera)
    camera.data.type, camera.data.ortho_scale = "ORTHO", (x1 - x0) * 0.9  # the middle 90 %
    camera.location = ((x0 + x1) / 2, (y0 + y1) / 2, 5.0)
    scene.camera = camera
    scene.render.engine = "CYCLES"
    scene.cycles.samples, scene.cycles.use_denoising = 1, False
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 200, 200, 100
    scene.view_settings.view_transform = "Standard"
    scene.render.filepath = str(folder / f"{obj.name}.png")
    for other in scene.objects:
        other.hide_render = other not in (obj, camera)
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(scene.render.filepath)
    pixels = np.empty(len(image.pixels), dtype=np.float32)
    image.pixels.foreach_get(pixels)
    red = pixels.reshape(image.size[1], image.size[0], -1)[..., 0]
    line = max((red[len(red) // 2, :], red[:, len(red) // 2]), key=np.ptp)  # the one the ramp runs along
    above = line > (line.min() + line.max()) / 2
    return int(np.count_nonzero(above[1:] != above[:-1]))


@pytest.mark.parametrize("scaled", ["parent", "object"])
def test_box_mapped_tiles_are_as_large_in_the_world_as_uv_mapped_ones(empty_scene, tmp_path, scaled):
    """Two 1 x 1 planes scaled 2x, by their parent (an empty) or themselves, so 2 m across in the world, one
    UV-mapped, one box-mapped (8 UV maps): a 0.25 m swatch shows 2 m / 0.25 m = 8 tiles across both (7.2 in
    the middle 90 % a render shows: 7 or 8 crossings of mid grey, by where the tiles begin)."""
    from furniture_colorizer.bridge import materials

    parent = bpy.data.objects.new("Parent", None)
    bpy.context.scene.collection.objects.link(parent)
    if scaled == "parent":
        parent.scale = (2.0, 2.0, 2.0)
    tiles = {}
    for name in ("UV-mapped", "Box-mapped"):
        bpy.ops.mesh.primitive_plane_add(size=1.0)
        plane = bpy.context.active_object
        plane.name, plane.parent = name, parent
        if scaled == "object":
            plane.scale = (2.0, 2.0, 2.0)
        if name == "Box-mapped":
            _fill_uv_maps(plane.data)
        bpy.context.view_layer.update()
        how = materials.assign_slot(plane, 0, materials.swatch_material(_ramp_swatch(tmp_path, 0.25)))
        assert (how == uv.BOX) == (name == "Box-mapped")
        tiles[name] = _tiles_across(plane, tmp_path)
    assert all(7 <= n <= 8 for n in tiles.values()), tiles


def test_a_sofa_already_colorized_keeps_its_own_map_when_the_others_fill_up(room):
    sofa = room["Sofa"]
    ACTIONS["colorize"]()
    _fill_uv_maps(sofa.data)  # the user bakes into every free map afterwards
    maps = object_hashes(sofa)["uv_data"]
    assert ACTIONS["colorize"]() == {"FINISHED"}
    assert object_hashes(sofa)["uv_data"] == maps  # FCOL_UV reused, no map rewritten
    assert not materials.wears_box_mapped(sofa) and consistent(sofa) == []


def _nan_vertex(sofa):
    sofa.data.vertices[0].co.x = float("nan")


def _huge_coordinates(sofa):
    from mathutils import Matrix

    sofa.data.transform(Matrix.Scale(1e25, 4))  # unwrapping such a mesh never returns


def _instance_only(room):
    """The sofa in a collection of its own, shown only through an instancing empty, which is selected."""
    sofa = room["Sofa"]
    collection = bpy.data.collections.new("Sofa set")
    collection.objects.link(sofa)
    empty = bpy.data.objects.new("Sofa instance", None)
    empty.instance_type = "COLLECTION"
    empty.instance_collection = collection
    bpy.context.collection.objects.link(empty)
    return empty


REFUSED = {
    "a NaN vertex": (_nan_vertex, "infinite or undefined"),
    "coordinates of 1e25": (_huge_coordinates, "farther than 1e\\+09"),
}


@pytest.mark.parametrize("action", sorted(ACTIONS))
@pytest.mark.parametrize("situation", list(REFUSED))
def test_unusable_vertices_are_refused_and_change_nothing(room, situation, action):
    spoil, message = REFUSED[situation]
    spoil(room["Sofa"])
    only(room["Sofa"])
    before = scene_state()
    with pytest.raises(RuntimeError, match=message):
        ACTIONS[action]()
    assert scene_state() == before


@pytest.mark.parametrize("action", sorted(ACTIONS))
def test_an_instancing_empty_alone_is_refused_and_changes_nothing(room, action):
    only(_instance_only(room))
    before = scene_state()
    with pytest.raises(RuntimeError, match="not a mesh"):
        ACTIONS[action]()
    assert scene_state() == before
