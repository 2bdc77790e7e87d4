"""Material slots as the user sees them: their category, guessed once, then the user's."""

import os

from ..core import materials as core_materials


def _principled(mat):
    if not (mat and mat.use_nodes and mat.node_tree):
        return None
    return next((n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED"), None)


def _texture_names(mat):
    if not (mat and mat.use_nodes and mat.node_tree):
        return []
    names = []
    for node in mat.node_tree.nodes:
        if node.type == "TEX_IMAGE" and node.image:
            names.append(os.path.basename(node.image.filepath) or node.image.name)
    return names


def guess_slot_category(obj, slot) -> str:
    """A slot's material category from its texture, material and object names, then its shading."""
    mat = slot.material
    bsdf = _principled(mat)
    color = metallic = transmission = None
    alpha = 1.0
    if bsdf is not None:
        color = tuple(bsdf.inputs["Base Color"].default_value)
        metallic = bsdf.inputs["Metallic"].default_value
        transmission = bsdf.inputs["Transmission Weight"].default_value
        alpha = bsdf.inputs["Alpha"].default_value
    elif mat is not None:
        color = tuple(mat.diffuse_color)
        metallic = mat.metallic
        alpha = mat.diffuse_color[3]
    names = [*_texture_names(mat), mat.name if mat else "", obj.name]
    category = obj.get("fcol_category")
    if category in ("floor", "wall"):
        names.append("wall" if category == "wall" else "wood floor")
    return core_materials.guess_category(
        *names, color=color, metallic=metallic or 0.0, transmission=transmission or 0.0, alpha=alpha
    )


def sync_slots(obj):
    """Give every material slot an entry with a guessed category, keeping the user's edits."""
    state = obj.fcol
    n = max(len(obj.material_slots), 1)
    while len(state.slots) > n:
        state.slots.remove(len(state.slots) - 1)
    while len(state.slots) < n:
        item = state.slots.add()
        index = len(state.slots) - 1
        if index < len(obj.material_slots):
            item.category = guess_slot_category(obj, obj.material_slots[index])
        else:
            item.category = core_materials.guess_category(obj.name)
    return state.slots
