"""The material writer: swatch materials, slot and per-part assignment, and restore.

Every swatch becomes one material, found again by its id, so repeating an
action reuses datablocks instead of piling them up. Before the first change to
an object its slots and polygon material indices are remembered, so "Restore
original materials" puts back exactly what it had.
"""

import bpy
import numpy as np

from ..core import materials as core_materials
from . import uv

MATERIAL_KEY = "fcol_material"  # unique per swatch and tint: finds the material again
SWATCH_ID = "fcol_swatch"  # the library swatch a material shows; absent on flat colours
ORIGINAL_INDEX_ATTRIBUTE = "fcol_original_material_index"


def enable_nodes(mat):
    # Blender 5 always shades with nodes and deprecates the switch; 4.2 needs it.
    if bpy.app.version < (5, 0, 0):
        mat.use_nodes = True


def node_tree(mat):
    """The material's shader nodes when they are what renders it, else None."""
    if mat is None or mat.node_tree is None:
        return None
    if bpy.app.version < (5, 0, 0) and not mat.use_nodes:
        return None
    return mat.node_tree


def _find_material(key):
    for mat in bpy.data.materials:
        if mat.get(MATERIAL_KEY) == key and mat.library is None:
            return mat
    return None


def _load_image(path):
    image = bpy.data.images.load(str(path), check_existing=True)
    return image


def swatch_material(swatch, tint=None):
    """The material of a swatch: its image tiled at real-world size on a Principled BSDF.

    With a tint (sRGB), the surface takes the tint's colour and keeps the
    texture's light and dark detail.
    """
    from ..core.palette import to_hex

    key = swatch.id if tint is None else f"{swatch.id}@{to_hex(tint)[1:]}"
    mat = _find_material(key)
    if mat is not None:
        return mat
    params = core_materials.category(swatch.category)
    mat = bpy.data.materials.new(f"FCOL {key}")
    mat[MATERIAL_KEY] = key
    mat[SWATCH_ID] = swatch.id
    enable_nodes(mat)
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = next(n for n in nodes if n.type == "BSDF_PRINCIPLED")
    coords = nodes.new("ShaderNodeUVMap")
    coords.uv_map = uv.UV_LAYER
    coords.location = (-900, 300)
    scale = nodes.new("ShaderNodeVectorMath")
    scale.operation = "SCALE"
    scale.inputs["Scale"].default_value = 1.0 / max(swatch.tile_size_m, 1e-3)
    scale.location = (-700, 300)
    tex = nodes.new("ShaderNodeTexImage")
    tex.image = _load_image(swatch.image_path)
    # Swatches are crops of material previews, not always seamless: mirrored
    # repeats leave no visible seam at tile borders.
    tex.extension = "MIRROR"
    tex.location = (-500, 300)
    links.new(coords.outputs["UV"], scale.inputs[0])
    links.new(scale.outputs["Vector"], tex.inputs["Vector"])
    color_out = tex.outputs["Color"]
    if tint is not None:
        color_out = _tint(nodes, links, color_out, swatch, tint)
    links.new(color_out, bsdf.inputs["Base Color"])
    _set_physical(bsdf, params)
    # What the solid viewport shows; material colours are linear.
    shown = swatch.palette.colors[0] if tint is None else tint
    mat.diffuse_color = (*[_srgb_to_linear(c) for c in shown], 1.0)
    return mat


def flat_material(category, color):
    """A plain material of a category in one colour, for categories without swatches."""
    from ..core.palette import to_hex

    key = f"flat-{category}-{to_hex(color)[1:]}"
    mat = _find_material(key)
    if mat is not None:
        return mat
    params = core_materials.category(category)
    mat = bpy.data.materials.new(f"FCOL {key}")
    mat[MATERIAL_KEY] = key
    enable_nodes(mat)
    bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    _set_physical(bsdf, params)
    linear = [_srgb_to_linear(c) for c in color]
    bsdf.inputs["Base Color"].default_value = (*linear, 1.0)
    mat.diffuse_color = (*linear, 1.0)
    return mat


def _tint(nodes, links, color_out, swatch, tint):
    """Tint colour times the texture's luminance relative to its mean.

    Only luminance carries over: scaling colour channels instead would amplify
    the noise of a nearly empty channel into visible blotches.
    """
    linear = [[_srgb_to_linear(c) for c in color] for color in swatch.palette.colors]
    luminance = [0.2126 * r + 0.7152 * g + 0.0722 * b for r, g, b in linear]
    weights = swatch.palette.weights
    mean = sum(w * y for w, y in zip(weights, luminance)) / max(sum(weights), 1e-9)
    gray = nodes.new("ShaderNodeRGBToBW")
    gray.location = (-250, 150)
    relative = nodes.new("ShaderNodeMath")
    relative.operation = "MULTIPLY"
    relative.inputs[1].default_value = 1.0 / max(mean, 1e-3)
    relative.location = (-100, 150)
    mix = nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    mix.blend_type = "MULTIPLY"
    mix.inputs["Factor"].default_value = 1.0
    _socket(mix.inputs, "A_Color").default_value = (*[_srgb_to_linear(c) for c in tint], 1.0)
    mix.location = (50, 300)
    links.new(color_out, gray.inputs["Color"])
    links.new(gray.outputs["Val"], relative.inputs[0])
    links.new(relative.outputs["Value"], _socket(mix.inputs, "B_Color"))
    return _socket(mix.outputs, "Result_Color")


def _socket(sockets, identifier):
    # The Mix node has a float, vector and colour socket under each name.
    return next(s for s in sockets if s.identifier == identifier)


def _srgb_to_linear(c):
    c = float(c)
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def _set_physical(bsdf, params):
    bsdf.inputs["Roughness"].default_value = params.roughness
    bsdf.inputs["Metallic"].default_value = params.metallic
    bsdf.inputs["Sheen Weight"].default_value = params.sheen
    bsdf.inputs["Transmission Weight"].default_value = params.transmission
    bsdf.inputs["Coat Weight"].default_value = params.coat


def remember_originals(obj):
    """Record the object's slots and polygon indices once, before its first change."""
    state = obj.fcol
    if state.has_originals:
        return
    state.originals.clear()
    for slot, data_material in zip(obj.material_slots, obj.data.materials):
        item = state.originals.add()
        item.material = slot.material
        item.data_material = data_material
        item.link = slot.link
    mesh = obj.data
    indices = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("material_index", indices)
    attr = mesh.attributes.get(ORIGINAL_INDEX_ATTRIBUTE) or mesh.attributes.new(
        ORIGINAL_INDEX_ATTRIBUTE, "INT", "FACE"
    )
    attr.data.foreach_set("value", indices)
    state.has_originals = True


def assign_slot(obj, slot_index, material):
    """Put a material on one material slot of the object, keeping the slot's link."""
    remember_originals(obj)
    uv.ensure_uv_layer(obj)
    if not obj.material_slots:
        obj.data.materials.append(None)
    obj.material_slots[slot_index].material = material


def assign_parts(obj, polygon_part, part_materials):
    """One slot per part: polygon i gets the material of part `polygon_part[i]`."""
    remember_originals(obj)
    uv.ensure_uv_layer(obj)
    mesh = obj.data
    mesh.materials.clear()
    for mat in part_materials:
        mesh.materials.append(mat)
    for slot in obj.material_slots:
        slot.link = "DATA"
    mesh.polygons.foreach_set("material_index", np.asarray(polygon_part, dtype=np.int32))
    mesh.update()


def restore_originals(obj) -> bool:
    """Put back the slots and polygon indices recorded before the first change."""
    state = obj.fcol
    if not state.has_originals:
        return False
    mesh = obj.data
    mesh.materials.clear()
    for item in state.originals:
        mesh.materials.append(item.data_material)
    for slot, item in zip(obj.material_slots, state.originals):
        if item.link == "OBJECT":
            slot.link = "OBJECT"
            slot.material = item.material
        else:
            slot.link = "DATA"
    attr = mesh.attributes.get(ORIGINAL_INDEX_ATTRIBUTE)
    if attr is not None:
        indices = np.empty(len(mesh.polygons), dtype=np.int32)
        attr.data.foreach_get("value", indices)
        mesh.attributes.remove(attr)
        mesh.polygons.foreach_set("material_index", indices)
    uv.remove_uv_layer(obj)
    state.originals.clear()
    state.slots.clear()
    state.has_originals = False
    mesh.update()
    return True


def purge_unused_swatch_materials():
    """Remove swatch materials (and their images) that nothing uses any more."""
    for mat in [m for m in bpy.data.materials if MATERIAL_KEY in m and m.users == 0]:
        tree = node_tree(mat)
        images = [n.image for n in tree.nodes if n.type == "TEX_IMAGE" and n.image] if tree else []
        bpy.data.materials.remove(mat)
        for image in images:
            if image.users == 0:
                bpy.data.images.remove(image)
