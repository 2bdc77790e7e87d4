"""Build a small furnished room in the current Blender scene from a JSON description.

The description (see ``samples/room/room.json``)::

    {
      "room": {"width": 4.0, "depth": 3.5, "height": 2.6},      # metres
      "objects": [
        {"name": "Sofa", "category": "sofa",
         "model": "models/sofa2/sofa2.obj",                      # relative to the JSON
         "size": [1.669, 0.747, 0.848],                          # optional: width, depth, height (m)
         "location": [1.9, 3.06, 0.0],                           # bottom centre of the object (m)
         "rotation_z_deg": 0}
      ]
    }

The floor spans x in [0, width], y in [0, depth]; walls stand at the back
(y = depth), left (x = 0) and right (x = width); the camera looks in
through the open front. Models face -Y (towards the camera) at rotation 0,
as Sweet Home 3D models do once their Y-up axes are converted.

A home of several rooms (``samples/scenes/apartment/scene.json``) gives
``"rooms"`` instead, each a room as above with its name and the world
position of its corner (x = 0, y = 0)::

    {"rooms": [{"name": "Kitchen", "origin": [7.3, 0.0],
                "room": {"width": 6.0, ...}, "objects": [...]}, ...]}

Each room becomes a collection of that name holding its floor, walls and
furniture, whose names begin with the room's and which carry the room's name
as ``obj["fcol_room"]``; one camera looks at the whole.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import bpy
import numpy as np
from mathutils import Matrix, Vector

from .mesh import positions_and_corners

FURNITURE_CATEGORIES = (
    "chair", "armchair", "sofa", "dining_table", "side_table", "coffee_table", "desk", "bed",
    "nightstand", "cabinet", "wardrobe", "bookcase", "tv_stand", "lamp", "curtain", "rug",
)
CATEGORY_KEY = "fcol_category"
ROOM_KEY = "fcol_room"  # the room of a home an object stands in (bridge/recommend.room_of reads it)
UV_MAP_NAME = "UVMap"  # the name the OBJ importer gives its UV map, so joined pieces share one

# A catalog size that differs from the OBJ by less than this is just rounding.
SIZE_TOLERANCE = 0.02
# Faces meeting at a sharper angle keep a hard edge; the rest is shaded smooth
# (the Sweet Home 3D OBJs carry no normals, so they would look faceted).
SMOOTH_ANGLE = math.radians(35)

FLOOR_COLOR = (0.30, 0.18, 0.09)
WALL_COLOR = (0.62, 0.58, 0.52)
WORLD_COLOR = (0.70, 0.75, 0.82)


def build_room(description_path) -> list[bpy.types.Object]:
    """Add the room described by the JSON file to the current scene.

    Returns the objects that can be retextured (furniture, floor and walls),
    each tagged with ``obj["fcol_category"]``; the camera and lights are
    added too but not returned.
    """
    path = Path(description_path)
    description = load_description(path)
    if "rooms" in description:
        return build_rooms(description["rooms"], path.parent)
    width, depth, height = (description["room"][k] for k in ("width", "depth", "height"))

    objects = build_surfaces(width, depth, height)
    for item in description["objects"]:
        objects.append(add_furniture(item, path.parent))
    add_camera(width, depth, height)
    add_lights(width, depth, height)
    # Refresh matrix_world, which callers (and tests) read right after building.
    bpy.context.view_layer.update()
    return objects


def build_rooms(rooms: list, base_dir: Path) -> list[bpy.types.Object]:
    """Every room of a home, each in its own collection, moved to its origin; a camera over them all."""
    scene = bpy.context.scene
    objects = []
    for room in rooms:
        collection = bpy.data.collections.new(room["name"])
        scene.collection.children.link(collection)
        size = room["room"]
        surfaces = build_surfaces(size["width"], size["depth"], size["height"])
        for obj in surfaces:
            obj.name = f"{room['name']} {obj.name}"  # "Kitchen Floor", "Kitchen Wall Back"
        own = surfaces + [add_furniture(item, base_dir) for item in room["objects"]]
        x, y = room["origin"]
        for obj in own:
            obj[ROOM_KEY] = room["name"]
            obj.location = (obj.location.x + x, obj.location.y + y, obj.location.z)
            for owner in list(obj.users_collection):
                owner.objects.unlink(obj)
            collection.objects.link(obj)
        objects += own
    low = np.min([r["origin"] for r in rooms], axis=0)
    high = np.max([np.add(r["origin"], (r["room"]["width"], r["room"]["depth"])) for r in rooms], axis=0)
    height = max(r["room"]["height"] for r in rooms)
    add_camera(*(high - low), height)
    scene.camera.location.x += low[0]
    scene.camera.location.y += low[1]
    add_lights(*(high - low), height)
    # Refresh matrix_world, which callers (and tests) read right after building.
    bpy.context.view_layer.update()
    return objects


# --- description ----------------------------------------------------------

def load_description(path: Path) -> dict:
    """Read and check the description, so a bad file fails before the scene is touched."""
    if not path.is_file():
        raise FileNotFoundError(f"room description not found: {path}")
    try:
        description = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"room description {path} is not valid JSON: {error}") from error
    if not isinstance(description, dict):
        raise ValueError(f"room description {path} must be a JSON object")

    if "rooms" in description:
        rooms = description["rooms"]
        if not isinstance(rooms, list) or not rooms:
            raise ValueError(f"{path}: 'rooms' must be a non-empty list")
        names = set()
        for index, room in enumerate(rooms):
            where = f"{path}: rooms[{index}]"
            if not isinstance(room, dict) or not isinstance(room.get("name"), str) or not room["name"]:
                raise ValueError(f"{where} must be an object with a non-empty 'name'")
            if room["name"] in names:
                raise ValueError(f"{where}: a second room named {room['name']!r}")
            names.add(room["name"])
            if not _is_vector(room.get("origin"), 2):
                raise ValueError(f"{where}: 'origin' must be [x, y] in metres")
            _check_room(room, path, where)
        return description
    _check_room(description, path, str(path))
    return description


def _check_room(description: dict, path: Path, where: str) -> None:
    """One room's size and furniture, its models found beside `path`."""
    room = description.get("room")
    if not isinstance(room, dict):
        raise ValueError(f"{path}: missing 'room' with width, depth and height")
    for key in ("width", "depth", "height"):
        if not _is_number(room.get(key)) or room[key] <= 0:
            raise ValueError(f"{path}: room {key} must be a positive number of metres")

    items = description.get("objects")
    if not isinstance(items, list) or not items:
        raise ValueError(f"{path}: 'objects' must be a non-empty list")
    for index, item in enumerate(items):
        _check_item(item, f"{path}: objects[{index}]")
        model = path.parent / item["model"]
        if not model.is_file():
            raise FileNotFoundError(f"{path}: model of {item['name']!r} not found: {model}")
    return description


def _check_item(item, where: str) -> None:
    if not isinstance(item, dict):
        raise ValueError(f"{where} must be an object")
    for key in ("name", "category", "model"):
        if not isinstance(item.get(key), str) or not item[key]:
            raise ValueError(f"{where}: '{key}' must be a non-empty string")
    if item["category"] not in FURNITURE_CATEGORIES:
        raise ValueError(f"{where}: unknown category {item['category']!r}, "
                         f"expected one of {', '.join(FURNITURE_CATEGORIES)}")
    if not _is_vector(item.get("location"), 3):
        raise ValueError(f"{where}: 'location' must be [x, y, z] in metres")
    if not _is_number(item.get("rotation_z_deg", 0)):
        raise ValueError(f"{where}: 'rotation_z_deg' must be a number")
    size = item.get("size")
    if size is not None and not (_is_vector(size, 3) and all(v > 0 for v in size)):
        raise ValueError(f"{where}: 'size' must be [width, depth, height], positive metres")


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _is_vector(value, length: int) -> bool:
    return isinstance(value, list) and len(value) == length and all(_is_number(v) for v in value)


# --- furniture --------------------------------------------------------------

def add_furniture(item: dict, base_dir: Path) -> bpy.types.Object:
    """Import one model as a single object standing at its place in the room."""
    obj = import_obj_as_one(base_dir / item["model"], item["name"])
    stand_on_origin(obj)
    if "size" in item:
        fit_to_size(obj, item["size"])
    obj.location = item["location"]
    obj.rotation_euler = (0.0, 0.0, math.radians(item.get("rotation_z_deg", 0)))
    obj[CATEGORY_KEY] = item["category"]
    return obj


def import_obj_as_one(filepath: Path, name: str) -> bpy.types.Object:
    """Import an OBJ (Y-up, centimetres) and join its pieces into one mesh object."""
    return _import_as_one(lambda: import_obj_pieces(filepath), filepath, name)


def import_obj_pieces(filepath: Path) -> None:
    """Blender's OBJ importer with the Sweet Home 3D conventions: its pieces as the file gives them."""
    options = dict(
        filepath=str(filepath),
        forward_axis="NEGATIVE_Z", up_axis="Y",  # Sweet Home 3D's front (+Z) ends up facing -Y
        global_scale=0.01,
    )
    if "mtl_name_collision_mode" in bpy.ops.wm.obj_import.get_rna_type().properties:
        # Two models may both call a material "Material"; sharing it would
        # retexture both at once. (The option is newer than Blender 4.2.)
        options["mtl_name_collision_mode"] = "MAKE_UNIQUE"
    bpy.ops.wm.obj_import(**options)


# The model formats other than OBJ that one model file may come in, and their importers
# (each turns the file into Blender's Z-up metres by its own declared axes and unit).
MODEL_IMPORTERS = {
    ".glb": lambda path: bpy.ops.import_scene.gltf(filepath=str(path)),
    ".gltf": lambda path: bpy.ops.import_scene.gltf(filepath=str(path)),
    ".fbx": lambda path: bpy.ops.import_scene.fbx(filepath=str(path)),
}


def import_model_as_one(filepath: Path, name: str) -> bpy.types.Object:
    """Import a glTF or FBX model with Blender's importer and join its meshes into one object."""
    importer = MODEL_IMPORTERS[Path(filepath).suffix.lower()]
    return _import_as_one(lambda: importer(filepath), filepath, name)


def _import_as_one(run_importer, filepath: Path, name: str) -> bpy.types.Object:
    before = set(bpy.data.objects)
    run_importer()
    pieces = [o for o in bpy.data.objects if o not in before]
    meshes = [o for o in pieces if o.type == "MESH"]
    if not meshes:
        for stray in pieces:
            bpy.data.objects.remove(stray)
        raise ValueError(f"{filepath} holds no mesh")

    # Bake every importer transform (axis conversion, scale, parent empties) into the
    # meshes so the joined mesh is in metres; instanced meshes get their own copy first,
    # or the shared data would be transformed once per instance.
    worlds = {piece: piece.matrix_world.copy() for piece in meshes}
    for piece in meshes:
        if piece.data.users > 1:
            piece.data = piece.data.copy()
        piece.parent = None
        piece.data.transform(worlds[piece])
        piece.matrix_world = Matrix.Identity(4)
        if not piece.data.uv_layers:
            add_box_uvs(piece.data)
    for stray in (o for o in pieces if o.type != "MESH"):
        bpy.data.objects.remove(stray)

    obj = meshes[0]
    if len(meshes) > 1:
        old_meshes = [o.data for o in meshes[1:]]
        with bpy.context.temp_override(active_object=obj, object=obj,
                                       selected_objects=meshes, selected_editable_objects=meshes):
            bpy.ops.object.join()
        for mesh in old_meshes:
            if mesh.users == 0:
                bpy.data.meshes.remove(mesh)

    obj.name = name
    obj.data.name = name
    remove_coincident_faces(obj.data)
    if not obj.data.has_custom_normals:
        obj.data.shade_smooth()
        obj.data.set_sharp_from_angle(angle=SMOOTH_ANGLE)
    return obj


# Corners nearer than this (metres) are one point when faces are compared.
COINCIDENT_TOLERANCE = 1e-5


def coincident_faces(mesh: bpy.types.Mesh) -> np.ndarray:
    """Indices of the faces that repeat an earlier face of the mesh: the same corners, in either winding.

    Sweet Home 3D and other makers give a thin panel both its sides as two faces on the same corners.
    Cycles cannot tell such a pair apart: its rays hit one or the other, and the panel renders in black
    and white shards (a wardrobe's sliding doors). One face of the pair shows both sides alike.
    """
    n = len(mesh.polygons)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    positions, loop_vertices = positions_and_corners(mesh)
    cells = np.round(positions.reshape(-1, 3).astype(np.float64) / COINCIDENT_TOLERANCE).astype(np.int64)
    starts = np.empty(n, dtype=np.int64)
    mesh.polygons.foreach_get("loop_start", starts)
    totals = np.empty(n, dtype=np.int64)
    mesh.polygons.foreach_get("loop_total", totals)
    seen, repeats = set(), []
    for f in range(n):
        corners = cells[loop_vertices[starts[f]:starts[f] + totals[f]]]
        key = tuple(sorted(map(tuple, corners.tolist())))
        if key in seen:
            repeats.append(f)
        else:
            seen.add(key)
    return np.asarray(repeats, dtype=np.int64)


def remove_coincident_faces(mesh: bpy.types.Mesh) -> int:
    """Delete coincident_faces (and the corners only they used); returns how many faces went."""
    import bmesh

    repeats = coincident_faces(mesh)
    if len(repeats) == 0:
        return 0
    bm = bmesh.new()
    try:
        bm.from_mesh(mesh)
        bm.faces.ensure_lookup_table()
        bmesh.ops.delete(bm, geom=[bm.faces[int(f)] for f in repeats], context="FACES")
        bm.to_mesh(mesh)
    finally:
        bm.free()
    mesh.update()
    return int(len(repeats))


def add_box_uvs(mesh: bpy.types.Mesh) -> None:
    """Give a mesh without UVs a box projection in metres, so textures have something to follow.

    Each face is projected along the axis its normal points most along.
    """
    co = np.empty(len(mesh.vertices) * 3)
    mesh.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3)
    normals = np.empty(len(mesh.polygons) * 3)
    mesh.polygons.foreach_get("normal", normals)
    totals = np.empty(len(mesh.polygons), dtype=np.int64)
    mesh.polygons.foreach_get("loop_total", totals)
    loop_vertices = np.empty(len(mesh.loops), dtype=np.int64)
    mesh.loops.foreach_get("vertex_index", loop_vertices)

    axis = np.abs(normals.reshape(-1, 3)).argmax(axis=1)
    loop_axis = np.repeat(axis, totals)
    points = co[loop_vertices]
    # Drop the projection axis: x-facing faces use (y, z), y-facing (x, z), z-facing (x, y).
    u = np.where(loop_axis == 0, points[:, 1], points[:, 0])
    v = np.where(loop_axis == 2, points[:, 1], points[:, 2])
    uv_layer = mesh.uv_layers.new(name=UV_MAP_NAME)
    uv_layer.data.foreach_set("uv", np.column_stack([u, v]).ravel())


def stand_on_origin(obj: bpy.types.Object) -> None:
    """Move the mesh so the object's origin is the centre of its bottom face."""
    low, high = mesh_bounds(obj.data)
    centre = (low + high) / 2
    obj.data.transform(Matrix.Translation(Vector((-centre[0], -centre[1], -low[2]))))


def fit_to_size(obj: bpy.types.Object, size) -> None:
    """Scale the mesh to the catalog's width/depth/height where the OBJ disagrees."""
    low, high = mesh_bounds(obj.data)
    actual = high - low
    target = np.asarray(size, dtype=float)
    if np.all(np.abs(actual - target) <= SIZE_TOLERANCE * target):
        return
    factors = np.where(actual > 1e-6, target / np.maximum(actual, 1e-6), 1.0)
    obj.data.transform(Matrix.Diagonal(Vector((*factors, 1.0))))


def mesh_bounds(mesh: bpy.types.Mesh) -> tuple[np.ndarray, np.ndarray]:
    co = np.empty(len(mesh.vertices) * 3)
    mesh.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3)
    return co.min(axis=0), co.max(axis=0)


# --- room shell, camera, lights ---------------------------------------------------

def build_surfaces(width: float, depth: float, height: float) -> list[bpy.types.Object]:
    """A floor and three walls, as separate planes the colorizer can retexture."""
    floor_mat = simple_material("Floor", FLOOR_COLOR, roughness=0.6)
    wall_mat = simple_material("Wall", WALL_COLOR, roughness=0.9)
    w, d, h = width, depth, height
    # Corners wind so each normal points into the room.
    quads = [
        ("Floor", "floor", floor_mat, [(0, 0, 0), (w, 0, 0), (w, d, 0), (0, d, 0)]),
        ("Wall Back", "wall", wall_mat, [(0, d, 0), (w, d, 0), (w, d, h), (0, d, h)]),
        ("Wall Left", "wall", wall_mat, [(0, 0, 0), (0, d, 0), (0, d, h), (0, 0, h)]),
        ("Wall Right", "wall", wall_mat, [(w, d, 0), (w, 0, 0), (w, 0, h), (w, d, h)]),
    ]
    return [add_quad(name, category, material, corners) for name, category, material, corners in quads]


def add_quad(name, category, material, corners) -> bpy.types.Object:
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(corners, [], [(0, 1, 2, 3)])
    mesh.materials.append(material)
    # UVs in metres along the surface, like the box projection of the furniture.
    c = np.asarray(corners, dtype=float)
    along = np.linalg.norm(c[1] - c[0])
    up = c[3] - c[0]
    uvs = [(0, 0), (along, 0), (along, np.linalg.norm(up)), (0, np.linalg.norm(up))]
    uv_layer = mesh.uv_layers.new(name=UV_MAP_NAME)
    uv_layer.data.foreach_set("uv", np.asarray(uvs, dtype=float).ravel())
    obj = bpy.data.objects.new(name, mesh)
    obj[CATEGORY_KEY] = category
    bpy.context.scene.collection.objects.link(obj)
    return obj


def simple_material(name: str, color, roughness: float) -> bpy.types.Material:
    material = bpy.data.materials.new(name)
    if material.node_tree is None:  # Blender < 5.0 starts materials without nodes
        material.use_nodes = True
    bsdf = material.node_tree.nodes.get("Principled BSDF")
    bsdf.inputs["Base Color"].default_value = (*color, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    material.diffuse_color = (*color, 1.0)  # what the solid viewport shows
    return material


def add_camera(width: float, depth: float, height: float) -> bpy.types.Object:
    """A camera just outside the open front, a little above eye level, aimed at the room's middle."""
    data = bpy.data.cameras.new("Camera")
    data.lens = 30
    camera = bpy.data.objects.new("Camera", data)
    # Slightly off-centre, so the side walls and furniture fronts both show.
    camera.location = (width * 0.56, -1.6, min(1.8, 0.7 * height))
    target = Vector((width * 0.48, depth * 0.6, 0.75))
    camera.rotation_euler = (target - camera.location).to_track_quat("-Z", "Y").to_euler()
    bpy.context.scene.collection.objects.link(camera)
    bpy.context.scene.camera = camera
    return camera


def add_lights(width: float, depth: float, height: float) -> None:
    """A ceiling panel for soft light, a sun through the open front for shadows, and a sky colour."""
    scene = bpy.context.scene

    panel = bpy.data.lights.new("Ceiling Light", type="AREA")
    panel.shape = "RECTANGLE"
    panel.size, panel.size_y = width * 0.6, depth * 0.6
    panel.energy = 6 * width * depth
    panel_obj = bpy.data.objects.new("Ceiling Light", panel)
    panel_obj.location = (width / 2, depth / 2, height - 0.05)
    scene.collection.objects.link(panel_obj)

    sun = bpy.data.lights.new("Sun", type="SUN")
    sun.energy = 3.0
    sun.angle = math.radians(10)  # soft-edged shadows
    sun_obj = bpy.data.objects.new("Sun", sun)
    sun_obj.location = (width / 2, -1.0, height + 1.0)
    sun_obj.rotation_euler = (math.radians(45), 0.0, math.radians(-20))
    scene.collection.objects.link(sun_obj)

    world = scene.world or bpy.data.worlds.new("World")
    scene.world = world
    if world.node_tree is None:
        world.use_nodes = True
    background = world.node_tree.nodes.get("Background")
    background.inputs["Color"].default_value = (*WORLD_COLOR, 1.0)
    background.inputs["Strength"].default_value = 0.3
    world.color = WORLD_COLOR
