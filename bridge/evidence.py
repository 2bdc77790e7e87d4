"""The evidence of a Blender object's own materials (glTF, FBX, .blend, imported OBJ): core/evidence.py's.

Per material slot: its name, the Principled BSDF's base colour, alpha,
transmission and metallic, and the image texture that feeds the base colour
(its palette and kind, from its pixels). An object the colorizer has written
to is read from the materials it had before (the recorded originals), so its
own swatches are never taken for the designer's; and a slot that wears one of
the colorizer's materials all the same (objects colorized earlier, then joined
into one that was not) says nothing, as an empty slot.
"""

import numpy as np

from ..core import evidence as core_evidence
from ..core.errors import PaletteError
from ..core.recolour import linear_to_srgb
from .materials import MATERIAL_KEY, node_tree, original_slots

# Texture evidence per image, by what identifies its pixels: reading and clustering them costs ~50 ms.
_textures: dict = {}
TEXTURE_CAPACITY = 256


def _designer_materials(obj) -> tuple[list, np.ndarray]:
    """(material per slot, slot of each polygon) as the designer left them."""
    mesh = obj.data
    recorded = original_slots(obj) if getattr(obj, "fcol", None) is not None else None
    if recorded is not None:
        slots = [material if link == "OBJECT" else data_material for data_material, material, link in recorded[0]]
        indices = recorded[1]
    else:
        indices = np.empty(len(mesh.polygons), dtype=np.int32)
        mesh.polygons.foreach_get("material_index", indices)
        slots = [slot.material for slot in obj.material_slots]
    slots = [None if _ours(m) else m for m in slots]
    if not slots:
        slots = [None]
    return slots, np.clip(indices, 0, len(slots) - 1)


def _ours(material) -> bool:
    """Whether the colorizer made the material (a swatch, its box-mapped variant or a flat colour)."""
    return material is not None and MATERIAL_KEY in material


def _principled(material):
    tree = node_tree(material)
    if tree is None:
        return None
    output = next((n for n in tree.nodes if n.type == "OUTPUT_MATERIAL" and n.is_active_output), None)
    found = [n for n in tree.nodes if n.type == "BSDF_PRINCIPLED"]
    if output is not None and output.inputs["Surface"].is_linked:
        linked = output.inputs["Surface"].links[0].from_node
        if linked.type == "BSDF_PRINCIPLED":
            return linked
    return found[0] if found else None


def _base_color_image(material, bsdf):
    """The image feeding the base colour (through any colour nodes), else the material's first image."""
    if bsdf is not None:
        stack, seen = [bsdf.inputs["Base Color"]], set()
        while stack:
            socket = stack.pop()
            for link in socket.links if socket.is_linked else ():
                node = link.from_node
                if node.as_pointer() in seen:
                    continue
                seen.add(node.as_pointer())
                if node.type == "TEX_IMAGE" and node.image is not None:
                    return node.image
                stack.extend(i for i in node.inputs if i.is_linked)
    tree = node_tree(material)
    images = [n.image for n in tree.nodes if n.type == "TEX_IMAGE" and n.image is not None] if tree else []
    return images[0] if images else None


def _input(bsdf, name: str, default: float) -> float:
    socket = bsdf.inputs.get(name) if bsdf is not None else None
    return float(socket.default_value) if socket is not None and not socket.is_linked else default


def _texture(image) -> dict:
    """core.evidence.texture_evidence of an image's pixels; empty when it has none (a missing file)."""
    key = (image.as_pointer(), image.filepath, tuple(image.size), image.is_dirty)
    if key in _textures:
        return _textures[key]
    result = {}
    try:
        width, height = image.size
        if width * height > 0 and image.has_data:
            pixels = np.empty(width * height * image.channels, dtype=np.float32)
            image.pixels.foreach_get(pixels)
            pixels = pixels.reshape(height, width, image.channels)
            step = max(1, int(np.ceil(max(width, height) / core_evidence.KIND_SIDE)))
            pixels = pixels[::step, ::step]
            if image.channels >= 3:
                rgb = pixels[..., :3]
                if image.is_float:  # float buffers hold linear light
                    rgb = linear_to_srgb(rgb)
                result = core_evidence.texture_evidence(rgb)
    except (PaletteError, RuntimeError, ValueError):
        result = {}  # an image that does not load says nothing; the panel does not refuse for it
    if len(_textures) >= TEXTURE_CAPACITY:
        _textures.pop(next(iter(_textures)))
    _textures[key] = result
    return result


def material_evidence(material) -> core_evidence.MaterialEvidence:
    if material is None:
        return core_evidence.MaterialEvidence("")
    bsdf = _principled(material)
    if bsdf is not None and not bsdf.inputs["Base Color"].is_linked:
        color = tuple(float(c) for c in linear_to_srgb(np.array(bsdf.inputs["Base Color"].default_value[:3])))
    elif bsdf is None:
        color = tuple(float(c) for c in linear_to_srgb(np.array(material.diffuse_color[:3])))
    else:
        color = None
    alpha = _input(bsdf, "Alpha", float(material.diffuse_color[3]) if bsdf is None else 1.0)
    image = _base_color_image(material, bsdf)
    return core_evidence.MaterialEvidence(
        material.name, opacity=alpha, transmission=_input(bsdf, "Transmission Weight", 0.0),
        metallic=_input(bsdf, "Metallic", 0.0), color=color,
        texture=(image.filepath or image.name) if image is not None else None,
        **(_texture(image) if image is not None else {}))


def object_evidence(obj, tri_polygon) -> core_evidence.ModelEvidence:
    """The evidence of a mesh object; `tri_polygon`: the polygon of each loop triangle (bridge/segment.py)."""
    slots, polygon_slot = _designer_materials(obj)
    return core_evidence.ModelEvidence(tuple(material_evidence(m) for m in slots),
                                       polygon_slot[np.asarray(tri_polygon)].astype(np.int64),
                                       (obj.name,), None)
