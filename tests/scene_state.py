"""What a scene and a folder hold, as comparable values: the before/after checks of the Blender tests.

object_state: what a write may touch on one object (its mesh, slots and links, every face's slot, the UV
layers and attribute names); object_hashes adds digests of the geometry, every UV layer's and attribute's
data and the shape keys; scene_state: every datablock kind an action may add to, every mesh object's
hashes and the theme; files_state: every file below a folder with a digest of its bytes.
"""

import hashlib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ROOM = ROOT / "samples" / "room" / "room.json"
SOFA_OBJ = ROOT / "samples" / "room" / "models" / "sofa2" / "sofa2.obj"
PHOTOS = ROOT.parent / "shared" / "data" / "photos" / "coco_indoor" / "images"
THEME = "#2F3E46 #CAD2C5 #84A98C #52796F #E9C46A"

# The value property of each attribute data type, for reading its data.
_VALUE = {"FLOAT": "value", "INT": "value", "BOOLEAN": "value", "INT8": "value", "FLOAT_VECTOR": "vector",
          "FLOAT2": "vector", "FLOAT_COLOR": "color", "BYTE_COLOR": "color", "INT32_2D": "value",
          "QUATERNION": "value", "FLOAT4X4": "value"}


def _digest(*arrays) -> str:
    h = hashlib.blake2b(digest_size=12)
    for array in arrays:
        h.update(np.ascontiguousarray(array).tobytes())
        h.update(b"|")
    return h.hexdigest()


def _read(collection, prop, dtype, width) -> np.ndarray:
    out = np.empty(len(collection) * width, dtype=dtype)
    collection.foreach_get(prop, out)
    return out


def only(*objects):
    """Select exactly these objects, the first one active; returns it."""
    import bpy

    for other in bpy.context.view_layer.objects:
        other.select_set(other in objects)
    bpy.context.view_layer.objects.active = objects[0]
    return objects[0]


def object_state(obj) -> dict:
    """Everything a write may touch: the mesh, its slots and links, every face's slot, the UV layers."""
    mesh = obj.data
    indices = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("material_index", indices)
    return {
        "mesh": mesh.name,
        "slots": [s.material.name if s.material else None for s in obj.material_slots],
        "links": [s.link for s in obj.material_slots],
        "data_materials": [m.name if m else None for m in mesh.materials],
        "indices": indices.tolist(),
        "uv_layers": [layer.name for layer in mesh.uv_layers],
        "active_uv": mesh.uv_layers.active_index,
        "attributes": sorted(a.name for a in mesh.attributes if not a.name.startswith(".")),  # not internal ones
    }


def object_hashes(obj) -> dict:
    """object_state and digests of the geometry, each UV layer's and attribute's data, the shape keys and
    the modifiers."""
    mesh = obj.data
    state = object_state(obj)
    state["geometry"] = _digest(_read(mesh.vertices, "co", np.float32, 3),
                                _read(mesh.loops, "vertex_index", np.int32, 1),
                                _read(mesh.polygons, "loop_total", np.int32, 1))
    state["uv_data"] = {layer.name: _digest(_read(layer.data, "uv", np.float32, 2)) for layer in mesh.uv_layers}
    attributes = {}
    for attr in mesh.attributes:
        if attr.name.startswith(".") or attr.data_type not in _VALUE:
            continue
        prop = _VALUE[attr.data_type]
        width = len(getattr(attr.data[0], prop)) if len(attr.data) and not isinstance(
            getattr(attr.data[0], prop), (int, float, bool)) else 1
        dtype = np.float32 if attr.data_type.startswith(("FLOAT", "BYTE", "QUAT")) else np.int32
        if attr.data_type == "BOOLEAN":
            dtype = bool
        attributes[attr.name] = (attr.domain, attr.data_type, _digest(_read(attr.data, prop, dtype, width)))
    state["attribute_data"] = attributes
    keys = mesh.shape_keys
    state["shape_keys"] = [(k.name, k.value, _digest(_read(k.data, "co", np.float32, 3)))
                           for k in keys.key_blocks] if keys else []
    state["modifiers"] = [(m.name, m.type, m.show_viewport) for m in obj.modifiers]
    state["has_originals"] = bool(obj.fcol.has_originals)
    return state


def scene_state() -> dict:
    """Every datablock name an action may add to or remove from, every mesh object's hashes, the theme."""
    import bpy

    return {
        "materials": sorted(m.name for m in bpy.data.materials),
        "images": sorted(i.name for i in bpy.data.images),
        "meshes": sorted(m.name for m in bpy.data.meshes),
        "objects": {o.name: object_hashes(o) for o in bpy.data.objects if o.type == "MESH"},
        "theme": tuple(tuple(round(c, 6) for c in colour) for colour in bpy.context.scene.fcol.theme()),
    }


def files_state(folder) -> dict:
    """Every file below `folder` (hidden ones too) by its path relative to it, with a digest of its bytes."""
    folder = Path(folder)
    if not folder.exists():
        return {}
    return {str(p.relative_to(folder)): hashlib.blake2b(p.read_bytes(), digest_size=12).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def consistent(obj) -> list:
    """What is wrong with an object as a user would find it after an action: faces pointing past the last
    slot, swatch materials without their image or reading a UV map the mesh lacks, a record without its
    original indices, an FCOL_UV layer without originals to restore. Empty when fine."""
    from furniture_colorizer.bridge import materials, uv

    problems = []
    mesh = obj.data
    indices = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("material_index", indices)
    if len(indices) and (indices.min() < 0 or indices.max() >= max(len(obj.material_slots), 1)):
        problems.append(f"{obj.name}: material indices {indices.min()}..{indices.max()} for "
                        f"{len(obj.material_slots)} slot(s)")
    for k, slot in enumerate(obj.material_slots):
        tree = materials.node_tree(slot.material)
        if tree is None or materials.MATERIAL_KEY not in slot.material:
            continue
        if any(n.image is None or not n.image.size[0] for n in tree.nodes if n.type == "TEX_IMAGE"):
            problems.append(f"{obj.name} slot {k}: {slot.material.name} shows no image")
        if any(n.type == "UVMAP" for n in tree.nodes) and uv.UV_LAYER not in mesh.uv_layers:
            problems.append(f"{obj.name} slot {k}: {slot.material.name} reads {uv.UV_LAYER}, which the mesh lacks")
    if obj.fcol.has_originals and materials.ORIGINAL_INDEX_ATTRIBUTE not in mesh.attributes:
        problems.append(f"{obj.name}: has originals but no {materials.ORIGINAL_INDEX_ATTRIBUTE}")
    if not obj.fcol.has_originals and uv.UV_LAYER in mesh.uv_layers:
        problems.append(f"{obj.name}: an {uv.UV_LAYER} layer without originals to restore")
    return problems


# --- the sample room, as the panel's user has it ------------------------------------------------------

def build_room() -> dict:
    """The sample room in an empty scene, categories guessed, the theme set, the sofa selected and active;
    by name."""
    import bpy

    from furniture_colorizer.bridge import scene_builder

    objects = scene_builder.build_room(ROOM)
    only(*objects)
    assert bpy.ops.fcol.guess_object_categories() == {"FINISHED"}
    assert bpy.ops.fcol.theme_from_hex(codes=THEME) == {"FINISHED"}
    room = {obj.name: obj for obj in objects}
    only(room["Sofa"])
    return room


def sofa_image():
    """A render sofa image object with two or more parts, all of categories the library has swatches of."""
    from furniture_colorizer.bridge import colorization, library
    from furniture_colorizer.core import part_swatches

    have = library.get_library().categories()
    for io in sorted(colorization.get_database().of_category("sofa", "render"), key=lambda o: o.id):
        if len(io.parts) >= 2 and all(part_swatches.part_material(p) in have for p in io.parts):
            return io
    raise AssertionError("the database has no render sofa with two or more parts")


def colorize_sofa():
    import bpy

    return bpy.ops.fcol.colorize_by_image(image_object=sofa_image().id)


def retexture_selected():
    import bpy

    return bpy.ops.fcol.retexture_by_theme()


ACTIONS = {"colorize": colorize_sofa, "retexture": retexture_selected}
