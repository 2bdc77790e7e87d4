"""Material slots as the user sees them: their category, guessed once, then the user's."""

import os

import numpy as np

from ..core import materials as core_materials
from .materials import node_tree


def _principled(mat):
    tree = node_tree(mat)
    return next((n for n in tree.nodes if n.type == "BSDF_PRINCIPLED"), None) if tree else None


def _images(mat):
    tree = node_tree(mat)
    return [n.image for n in tree.nodes if n.type == "TEX_IMAGE" and n.image] if tree else []


def _texture_names(mat):
    return [os.path.basename(image.filepath) or image.name for image in _images(mat)]


def _linear_to_srgb(c):
    c = np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)


def _image_mean(image):
    """Mean colour of an image as stored, from a strided sample of its pixels."""
    width, height = image.size
    if not (width and height and image.has_data):
        return None
    pixels = np.empty(width * height * image.channels, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    pixels = pixels.reshape(-1, image.channels)[::7, :3]
    mean = pixels.mean(axis=0)
    return _linear_to_srgb(mean) if image.is_float else mean


def slot_color(mat):
    """What colour a material looks, sRGB: its texture's mean, else its base colour."""
    if mat is None:
        return None
    for image in _images(mat):
        try:
            mean = _image_mean(image)
        except (RuntimeError, ValueError):  # a missing image file
            mean = None
        if mean is not None:
            return np.asarray(mean, dtype=np.float64)
    bsdf = _principled(mat)
    linear = bsdf.inputs["Base Color"].default_value[:3] if bsdf is not None else mat.diffuse_color[:3]
    return _linear_to_srgb(linear)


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
    textured = bool(_images(mat))
    if textured:
        color = slot_color(mat)
    return core_materials.guess_category(
        *names, color=color, metallic=metallic or 0.0, transmission=transmission or 0.0, alpha=alpha,
        textured=textured,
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
