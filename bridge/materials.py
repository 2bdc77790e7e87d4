"""The material writer: swatch materials, slot and per-part assignment, and restore.

Every swatch becomes one material, found again by its id, so repeating an
action reuses datablocks instead of piling them up. Before the first change to
an object (prepare_for_write) its slots and polygon material indices are
remembered, and a mesh that other objects share is copied, so only the object
acted on changes; "Restore original materials" puts back exactly what it had,
its shared mesh included. check_swatches loads every image a plan needs before
anything is written.

A swatch material found again is checked before it is reused: one whose image
the user deleted or pointed elsewhere, or whose file changed since, is made
anew (the stale one keeps its wearers and is purged once nobody wears it).
"""

import json
import zlib
from contextlib import contextmanager
from pathlib import Path

import bpy
import numpy as np

from ..core import materials as core_materials
from ..core import recolour
from ..core.errors import ColorizerError
from . import mesh as bridge_mesh
from . import modes, uv

MATERIAL_KEY = "fcol_material"  # unique per swatch and tint: finds the material again
SWATCH_ID = "fcol_swatch"  # the library swatch a material shows; absent on flat colours
TINT = "fcol_tint"  # the colour a swatch material is written in (hex); absent when written as it is
# Per face: its slot before the object's first change, as RECORD_STRIDE * the record's token + slot + 1. A face
# joined in later holds 0 (a join fills a face attribute its object lacked with 0) or another record's token
# (an object colorized on its own); either wears what it had, as its own object's record went with the join.
ORIGINAL_INDEX_ATTRIBUTE = "fcol_original_slot"
LEGACY_INDEX_ATTRIBUTE = "fcol_original_material_index"  # older files: the slot as it is, every face recorded
RECORD_TOKEN = "fcol_record_token"  # on obj.fcol: the token of the record its faces carry
RECORD_STRIDE = 1 << 15  # above Blender's 32,767 slots per object
# Per face: which material it wore before the first change, by name (name_code), so that the faces of an
# object colorized on its own and then joined in get their own materials back while these still exist.
ORIGINAL_MATERIAL_ATTRIBUTE = "fcol_original_material"
ORIGINAL_MESH = "fcol_original_mesh"  # on obj.fcol: the shared mesh the object had before its own copy
IMAGE_STAMP = "fcol_image_stamp"  # on a swatch material and its image: the file's size and time when read
BOX_SUFFIX = "#box"  # the key of a material's box-mapped variant (bridge/uv.BOX)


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


def _file_stamp(path) -> str:
    """The file's size and modification time: what tells a changed swatch file from the one read before."""
    try:
        st = Path(path).stat()
    except OSError:
        return ""
    return f"{st.st_size}:{st.st_mtime_ns}"


_checked: dict | None = None  # inside swatch_files_checked_once: swatch file path -> its checked image


@contextmanager
def swatch_files_checked_once():
    """Inside the `with` (one action's check and write of its swatches), each swatch file is checked once:
    check_swatches stats and loads it, and the materials written after it reuse that image and its stamp
    instead of stating, loading and resolving the file again for every object. Nothing else changes the
    images meanwhile, so what they find is what checking again would find."""
    global _checked
    if _checked is not None:  # already inside one
        yield
        return
    _checked = {}
    try:
        yield
    finally:
        _checked = None


def _load_image(path):
    """The image datablock of a swatch file, loaded once (again when the file changed since); ColorizerError
    when it is missing, unreadable or damaged (what the decoder says is named)."""
    found = _checked.get(str(path)) if _checked is not None else None
    if found is not None:
        return found
    image = _read_image(Path(path))
    if _checked is not None:
        _checked[str(path)] = image
    return image


def _read_image(path: Path):
    from .images import decoder_complaints

    if not path.is_file():
        raise ColorizerError(f"The texture library is missing the swatch image {path.name} (in {path.parent})")
    count = len(bpy.data.images)  # load() gives the image already loaded, else one more: was it made here
    stamp = _file_stamp(path)
    with decoder_complaints() as said:
        try:
            image = _read_since_changed(path, stamp) or bpy.data.images.load(str(path), check_existing=True)
            if image.get(IMAGE_STAMP, stamp) != stamp:
                # The file changed since this image was read. Reloading it would change what its wearers show
                # before the command can still be refused: the file is read anew beside it instead (its
                # wearers' materials are made anew when written, the stale image purged once unused).
                image = bpy.data.images.load(str(path), check_existing=False)
        except RuntimeError:
            raise ColorizerError(f"The swatch image {path.name} of the texture library cannot be read") from None
        width, height = image.size  # reading the size loads the pixels
    if not (width and height) or said:
        if len(bpy.data.images) > count and image.users == 0:
            bpy.data.images.remove(image)
        why = f": {said[0]}" if said else ""
        raise ColorizerError(f"The swatch image {path.name} of the texture library cannot be read "
                             f"(in {path.parent}){why}")
    image[IMAGE_STAMP] = stamp
    return image


def _read_since_changed(path, stamp):
    """The image of the swatch file read since the file last changed, else None."""
    if not stamp:
        return None
    for image in bpy.data.images:
        if image.get(IMAGE_STAMP) == stamp and image.library is None and _same_file(image, path):
            return image
    return None


def _same_file(image, path) -> bool:
    try:
        return Path(bpy.path.abspath(image.filepath)).resolve() == Path(path).resolve()
    except (OSError, ValueError):
        return False


def _still_shows(mat, path) -> bool:
    """Whether a swatch material found again still shows its swatch file as it is now: its one image node
    has the file's image, loaded, read since the file last changed."""
    tree = node_tree(mat)
    nodes = [n for n in tree.nodes if n.type == "TEX_IMAGE"] if tree else []
    if len(nodes) != 1 or nodes[0].image is None or not nodes[0].outputs["Color"].is_linked:
        return False
    checked = _checked.get(str(path)) if _checked is not None else None
    if checked is not None and nodes[0].image == checked:
        # The image check_swatches loaded from this very file and stamped just now (and found loaded).
        return bool(checked[IMAGE_STAMP]) and mat.get(IMAGE_STAMP) == checked[IMAGE_STAMP]
    image, stamp = nodes[0].image, _file_stamp(path)
    return (_same_file(image, path) and bool(stamp) and mat.get(IMAGE_STAMP) == stamp
            and image.get(IMAGE_STAMP) == stamp and image.size[0] > 0)  # reading the size loads the pixels (a reopened file's are not yet)


def _retire(mat) -> None:
    """Stop finding a stale swatch material by its key; its wearers keep it, the purge removes it when unused."""
    mat[MATERIAL_KEY] = f"{mat[MATERIAL_KEY]}~stale"


def check_swatches(swatches) -> list:
    """Load and check every swatch image a plan needs, before anything is written.

    `swatches`: core.textures.Swatch objects (None entries are skipped). Raises
    ColorizerError naming the first missing or unreadable file, and then leaves
    no image it loaded behind. Returns the images, in order, one per swatch id.
    """
    known = {image.as_pointer() for image in bpy.data.images}
    images, seen = [], set()
    try:
        for swatch in swatches:
            if swatch is None or swatch.id in seen:
                continue
            seen.add(swatch.id)
            images.append(_load_image(swatch.image_path))
    except ColorizerError:
        if _checked is not None:
            _checked.clear()  # what it holds may be removed below
        for image in images:
            if image.as_pointer() not in known and image.users == 0:
                bpy.data.images.remove(image)
        raise
    return images


def swatch_material(swatch, tint=None):
    """The material of a swatch: its image tiled at real-world size on a Principled BSDF.

    With a tint (sRGB; by default the swatch's own, which a plan's swatches
    carry) the swatch is written in that colour as core/recolour.py says: a
    recolourable category's texture keeps its light and dark detail around the
    tint, a natural one's colours are scaled so that they average to it. Either
    way the texture's mean albedo in linear light is the tint.
    """
    from ..core.palette import parse_hex, to_hex

    if tint is None:
        tint = swatch.tint
    if tint is not None:
        tint = parse_hex(to_hex(tint))  # the colour the key names, so a reused material is the same
    key = swatch.id if tint is None else f"{swatch.id}@{to_hex(tint)[1:]}"
    found = _find_material(key)
    if found is not None and _still_shows(found, swatch.image_path):
        return found
    image = _load_image(swatch.image_path)  # first: a missing file leaves no half-made material
    if found is not None:  # stale: it and its box-mapped variant, made from it, are found no more
        for mat in (found, _find_material(key + BOX_SUFFIX)):
            if mat is not None:
                _retire(mat)
    params = core_materials.category(swatch.category)
    mat = bpy.data.materials.new(f"FCOL {key}")
    mat[MATERIAL_KEY] = key
    mat[SWATCH_ID] = swatch.id
    mat[IMAGE_STAMP] = image[IMAGE_STAMP]
    if tint is not None:
        mat[TINT] = to_hex(tint)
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
    tex.image = image
    # Swatches are crops of material previews, not always seamless: mirrored
    # repeats leave no visible seam at tile borders.
    tex.extension = "MIRROR"
    tex.location = (-500, 300)
    links.new(coords.outputs["UV"], scale.inputs[0])
    links.new(scale.outputs["Vector"], tex.inputs["Vector"])
    color_out = tex.outputs["Color"]
    if tint is not None:
        stats = image_stats(image)
        if params.recolourable:
            color_out = _recolour(nodes, links, color_out, tint, stats)
        else:
            color_out = _shift(nodes, links, color_out, tint, stats)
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


def mapped(material, how):
    """The material as an object mapped `how` (bridge/uv.ensure_uv_layer) wears it: itself, or for a
    box-mapped object its variant that projects the texture from the object's coordinates (times the
    object's world scale along each of its axes, its parents' included, so one unit is one metre of the
    world, as on FCOL_UV) instead of reading FCOL_UV. Flat colours need no variant."""
    tree = node_tree(material)
    coords = [n for n in tree.nodes if n.type == "UVMAP" and n.uv_map == uv.UV_LAYER] if tree else []
    if how != uv.BOX or material is None or MATERIAL_KEY not in material or not coords:
        return material
    key = material[MATERIAL_KEY] + BOX_SUFFIX
    box = _find_material(key)
    if box is not None and _images_of(box) == _images_of(material) and not _reads_own_scale(box):
        return box
    if box is not None:  # its image deleted or replaced since, or made by an older version: made again
        _retire(box)
    box = material.copy()
    box.name = f"{material.name} (box)"
    box[MATERIAL_KEY] = key
    nodes, links = box.node_tree.nodes, box.node_tree.links
    for old in [n for n in nodes if n.type == "UVMAP" and n.uv_map == uv.UV_LAYER]:
        targets = [link.to_socket for link in old.outputs["UV"].links]
        position = nodes.new("ShaderNodeTexCoord")
        metres = nodes.new("ShaderNodeVectorMath")
        metres.operation = "MULTIPLY"
        position.location, metres.location = (-1300, 350), (-1100, 300)
        links.new(position.outputs["Object"], metres.inputs[0])
        links.new(_world_scale(nodes, links), metres.inputs[1])
        for socket in targets:
            links.new(metres.outputs["Vector"], socket)
        nodes.remove(old)
    for tex in (n for n in nodes if n.type == "TEX_IMAGE"):
        tex.projection = "BOX"
        tex.projection_blend = 0.2  # softens the seams where the projection turns
    return box


def _world_scale(nodes, links):
    """A socket that gives, at render time, the object's world scale along each of its own axes: the length
    of each axis carried to world space, which takes in its parents' scale (and an instancer's), where the
    object's own scale would not."""
    scale = nodes.new("ShaderNodeCombineXYZ")
    scale.location = (-1300, 100)
    for i, name in enumerate("XYZ"):
        axis = nodes.new("ShaderNodeVectorTransform")
        axis.vector_type, axis.convert_from, axis.convert_to = "VECTOR", "OBJECT", "WORLD"
        axis.inputs["Vector"].default_value = [float(i == k) for k in range(3)]
        length = nodes.new("ShaderNodeVectorMath")
        length.operation = "LENGTH"
        axis.location, length.location = (-1700, 100 - 150 * i), (-1500, 100 - 150 * i)
        links.new(axis.outputs["Vector"], length.inputs[0])
        links.new(length.outputs["Value"], scale.inputs[name])
    return scale.outputs["Vector"]


def _reads_own_scale(box) -> bool:
    """Whether a box-mapped variant scales by the object's own scale (as older versions made it)."""
    tree = node_tree(box)
    return tree is not None and any(n.type == "ATTRIBUTE" and n.attribute_type == "OBJECT"
                                    and n.attribute_name == "scale" for n in tree.nodes)


def _images_of(mat) -> list:
    tree = node_tree(mat)
    return [n.image for n in tree.nodes if n.type == "TEX_IMAGE"] if tree else []


def wears_box_mapped(obj) -> bool:
    """Whether a slot of the object wears a box-mapped swatch material."""
    return any(s.material is not None and str(s.material.get(MATERIAL_KEY, "")).endswith(BOX_SUFFIX)
               for s in obj.material_slots)


_stats_memo: dict = {}
# What image_stats computed, kept across sessions beside the feature cache: one JSON line per image file
# (its path, modification time, size, dimensions and Blender's version name it), appended as images are
# first seen. A recommendation meets some ten new swatch images per theme, 2-3 ms of pixels each.
STATS_FILE = "swatch_stats.jsonl"
# Past this many lines the file is rewritten with the newest entries whose files are still as they were, so it
# does not grow with every swatch file that was ever changed or moved.
STATS_CAPACITY = 4096
_stats_disk: dict | None = None


def _stats_path() -> Path:
    from .segment import feature_folder

    return feature_folder().parent / STATS_FILE


def _stats_file_key(image) -> str | None:
    """The image's file as image_stats reads it; None for an image without one (packed, generated)."""
    if image.packed_file is not None or image.source != "FILE":
        return None
    try:
        path = Path(bpy.path.abspath(image.filepath)).resolve()  # one key for the file however it is reached
        st = path.stat()
    except (OSError, RuntimeError):
        return None
    return "|".join(str(v) for v in (path, st.st_mtime_ns, st.st_size, tuple(image.size), image.channels,
                                     image.is_float, image.colorspace_settings.name, bpy.app.version_string))


def _still_there(key: str) -> bool:
    """Whether the file a key was made from still has the time and size it had."""
    try:
        path, mtime, size = key.rsplit("|", 7)[0:3]  # a path may hold "|"; the seven fields after it cannot
        st = Path(path).stat()
    except (OSError, ValueError):
        return False
    return str(st.st_mtime_ns) == mtime and str(st.st_size) == size


def _stats_on_disk() -> dict:
    global _stats_disk
    if _stats_disk is None:
        _stats_disk = {}
        path = _stats_path()
        try:
            lines = path.read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError):
            lines = []
        for line in lines:
            try:
                key, mean, y_mean, y_std = json.loads(line)
                _stats_disk[key] = recolour.TextureStats(np.array(mean, dtype=np.float64), float(y_mean),
                                                         float(y_std))
            except (ValueError, TypeError):
                continue  # a damaged line is computed again, never trusted
        if len(lines) > STATS_CAPACITY:
            _compact(path)
    return _stats_disk


def _stats_line(key: str, stats) -> str:
    return json.dumps([key, [float(v) for v in stats.mean], stats.luminance_mean, stats.luminance_std])


def _compact(path: Path) -> None:
    """Keep the newest half of STATS_CAPACITY entries whose files are unchanged, in memory and in the file."""
    global _stats_disk
    live = [(k, v) for k, v in _stats_disk.items() if _still_there(k)][-(STATS_CAPACITY // 2):]
    _stats_disk = dict(live)
    try:
        part = path.with_name(path.name + ".part")
        part.write_text("".join(_stats_line(k, v) + "\n" for k, v in live), encoding="utf-8")
        part.replace(path)
    except OSError:
        pass  # a read-only folder: the file stays as it was


def _remember_on_disk(key: str, stats) -> None:
    _stats_on_disk()[key] = stats
    line = _stats_line(key, stats)
    try:
        path = _stats_path()
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "a", encoding="utf-8") as out:
            out.write(line + "\n")
    except OSError:
        pass  # the file is an optimisation: a read-only folder only costs time


def image_stats(image) -> recolour.TextureStats:
    """Mean colour and luminance spread of an image's pixels in linear light, as its texture node reads them."""
    file_key = _stats_file_key(image)
    key = file_key or (bpy.path.abspath(image.filepath), tuple(image.size))  # a changed file is read again
    if key not in _stats_memo:
        found = _stats_on_disk().get(file_key) if file_key else None
        if found is None:
            pixels = np.empty(len(image.pixels), dtype=np.float32)
            image.pixels.foreach_get(pixels)
            rgb = pixels.reshape(-1, image.channels)[:, :3].astype(np.float64)
            # Byte images hold their file's sRGB codes; float images are linear already.
            linear = rgb if image.is_float else recolour.srgb_to_linear(rgb)
            found = recolour.TextureStats.of_linear_pixels(linear)
            if file_key:
                _remember_on_disk(file_key, found)
        _stats_memo[key] = found
    return _stats_memo[key]


def _recolour(nodes, links, color_out, tint, stats):
    """tint * (1 + s (Y / mean Y - 1)): the texture's luminance detail around the tint.

    Only luminance carries over: scaling colour channels instead would amplify
    the noise of a nearly empty channel into visible blotches. s (at most 1)
    limits the detail of very contrasted swatches; the mean stays the tint.
    """
    s = stats.contrast_scale()
    gray = nodes.new("ShaderNodeRGBToBW")
    gray.location = (-250, 150)
    relative = nodes.new("ShaderNodeMath")
    relative.operation = "MULTIPLY_ADD"
    relative.use_clamp = False
    relative.inputs[1].default_value = s / max(stats.luminance_mean, 1e-4)
    relative.inputs[2].default_value = 1.0 - s
    relative.location = (-100, 150)
    scaled = nodes.new("ShaderNodeVectorMath")
    scaled.operation = "SCALE"
    scaled.inputs[0].default_value = [_srgb_to_linear(c) for c in tint]
    scaled.location = (50, 300)
    links.new(color_out, gray.inputs["Color"])
    links.new(gray.outputs["Val"], relative.inputs[0])
    links.new(relative.outputs["Value"], scaled.inputs["Scale"])
    return scaled.outputs["Vector"]


def _shift(nodes, links, color_out, tint, stats):
    """The texture's colours times per-channel gains that move its mean to the tint (a natural swatch's shift)."""
    gains = nodes.new("ShaderNodeVectorMath")
    gains.operation = "MULTIPLY"
    gains.inputs[1].default_value = [float(g) for g in stats.gains(tint)]
    gains.location = (50, 300)
    links.new(color_out, gains.inputs[0])
    return gains.outputs["Vector"]


def _srgb_to_linear(c):
    c = float(c)
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def _set_physical(bsdf, params):
    bsdf.inputs["Roughness"].default_value = params.roughness
    bsdf.inputs["Metallic"].default_value = params.metallic
    bsdf.inputs["Sheen Weight"].default_value = params.sheen
    bsdf.inputs["Transmission Weight"].default_value = params.transmission
    bsdf.inputs["Coat Weight"].default_value = params.coat


def prepare_for_write(obj):
    """Make the object ready for its first change; call it (in Object Mode) before writing to it.

    An object whose mesh has other users (another object, a fake user, a
    previous copy's record) first gets its own copy of the mesh, so nothing
    else changes; the shared mesh is remembered for Restore. Then its slots
    and polygon material indices are recorded. Does nothing the second time.
    """
    state = obj.fcol
    if state.has_originals:
        return
    with modes.object_mode([obj]):
        if obj.data.users > 1:
            shared = obj.data
            obj.data = shared.copy()  # slots keep their links and object-level materials
            state[ORIGINAL_MESH] = shared
        state.originals.clear()
        for slot, data_material in zip(obj.material_slots, obj.data.materials):
            item = state.originals.add()
            item.material = slot.material
            item.data_material = data_material
            item.link = slot.link
        mesh = obj.data
        indices = np.empty(len(mesh.polygons), dtype=np.int32)
        mesh.polygons.foreach_get("material_index", indices)
        legacy = mesh.attributes.get(LEGACY_INDEX_ATTRIBUTE)
        if legacy is not None:
            mesh.attributes.remove(legacy)
        attr = mesh.attributes.get(ORIGINAL_INDEX_ATTRIBUTE) or mesh.attributes.new(
            ORIGINAL_INDEX_ATTRIBUTE, "INT", "FACE"
        )
        token = _record_token(obj)
        state[RECORD_TOKEN] = token
        attr.data.foreach_set("value", token * RECORD_STRIDE + indices + 1)
        codes = np.array([name_code(slot.material) for slot in obj.material_slots] or [0], dtype=np.int32)
        worn = mesh.attributes.get(ORIGINAL_MATERIAL_ATTRIBUTE) or mesh.attributes.new(
            ORIGINAL_MATERIAL_ATTRIBUTE, "INT", "FACE"
        )
        worn.data.foreach_set("value", codes[np.clip(indices, 0, len(codes) - 1)])
        state.has_originals = True


def name_code(material) -> int:
    """A material's name as a positive int32 (0 for an empty slot)."""
    return 0 if material is None else zlib.crc32(material.name.encode("utf-8")) % (2**31 - 1) + 1


def _record_token(obj) -> int:
    """A token for the object's record, the same for the same object and mesh names (so two runs write the
    same file), different between objects that may be joined later."""
    return zlib.crc32(f"{obj.name}\x00{obj.data.name}".encode("utf-8")) % (2**31 // RECORD_STRIDE - 2) + 1


def original_slots(obj) -> tuple[list, np.ndarray] | None:
    """What the object wore before its first change: ([(data material, object material, link)] per slot,
    slot per polygon), or None where it has no record.

    Faces joined in since the record are given slots after the recorded
    ones: the material they wore before their own object was first changed,
    where that object had a record and the material still exists, else
    what they wear now.
    """
    state = obj.fcol
    mesh = obj.data
    if not state.has_originals:
        return None
    slots = [(item.data_material, item.material, item.link) for item in state.originals]
    n = len(mesh.polygons)
    values = np.empty(n, dtype=np.int64)
    legacy = mesh.attributes.get(LEGACY_INDEX_ATTRIBUTE)
    attr = mesh.attributes.get(ORIGINAL_INDEX_ATTRIBUTE)
    if attr is None and legacy is None:
        return None
    if attr is None:
        legacy.data.foreach_get("value", values)
        return slots, np.clip(values, 0, max(len(slots) - 1, 0)).astype(np.int32)
    attr.data.foreach_get("value", values)
    token = int(state.get(RECORD_TOKEN, 0))
    ours = (values // RECORD_STRIDE == token) & (values % RECORD_STRIDE >= 1)
    indices = np.clip(values % RECORD_STRIDE - 1, 0, max(len(slots) - 1, 0)).astype(np.int32)
    if not ours.all():
        now = np.empty(n, dtype=np.int32)
        mesh.polygons.foreach_get("material_index", now)
        worn = [slot.material for slot in obj.material_slots] or [None]
        codes = np.zeros(n, dtype=np.int32)
        if ORIGINAL_MATERIAL_ATTRIBUTE in mesh.attributes:
            mesh.attributes[ORIGINAL_MATERIAL_ATTRIBUTE].data.foreach_get("value", codes)
        by_code = {name_code(m): m for m in bpy.data.materials}
        foreign = np.flatnonzero(~ours)
        recorded = np.where(values[foreign] != 0, codes[foreign], 0)  # 0: its object had no record
        worn_slot = np.clip(now[foreign], 0, len(worn) - 1)
        # one lookup per (material code, slot worn) pair, not per face: a joined mesh may bring many faces
        pairs, which = np.unique(np.stack([recorded, worn_slot], axis=1), axis=0, return_inverse=True)
        kept, slot_of_pair = {}, []
        for code, slot in pairs:
            had = by_code.get(int(code)) if code else None
            material = had if had is not None else worn[int(slot)]
            if material not in kept:
                same = next((i for i, s in enumerate(slots) if s[0] == material and s[2] == "DATA"), None)
                if same is None:
                    slots.append((material, None, "DATA"))
                    same = len(slots) - 1
                kept[material] = same
            slot_of_pair.append(kept[material])
        indices[foreign] = np.asarray(slot_of_pair, dtype=np.int32)[which.reshape(-1)]
    return slots, indices


remember_originals = prepare_for_write  # the older name


def assign_slot(obj, slot_index, material) -> str:
    """Put a material on one material slot of the object, keeping the slot's link. Returns how the object's
    swatches are mapped (bridge/uv.ensure_uv_layer)."""
    with modes.object_mode([obj]):
        prepare_for_write(obj)
        how = uv.ensure_uv_layer(obj)
        if not obj.material_slots:
            obj.data.materials.append(None)
        obj.material_slots[slot_index].material = mapped(material, how)
    return how


def assign_parts(obj, polygon_part, part_materials) -> str:
    """One slot per part: polygon i gets the material of part `polygon_part[i]`. Returns how the object's
    swatches are mapped (bridge/uv.ensure_uv_layer)."""
    polygon_part = np.asarray(polygon_part, dtype=np.int32)
    with modes.object_mode([obj]):
        prepare_for_write(obj)
        mesh = obj.data
        if len(polygon_part) != len(mesh.polygons):
            raise ColorizerError(f"{obj.name}'s mesh has {len(mesh.polygons)} faces, the plan {len(polygon_part)}: "
                                 f"colorize it again")
        how = uv.ensure_uv_layer(obj)
        _drop_object_materials(obj)
        mesh.materials.clear()
        for mat in part_materials:
            mesh.materials.append(mapped(mat, how))
        for slot in obj.material_slots:
            slot.link = "DATA"
        bridge_mesh.set_material_indices(mesh, polygon_part)
        mesh.update()
    return how


def restore_originals(obj) -> bool:
    """Put back exactly what the object had before its first change; False when it has nothing to restore.

    Slots (materials and links), every polygon's material index and the UV
    layers come back; an object that got its own copy of a shared mesh gets
    the shared mesh back and the copy is removed (kept, with its materials
    restored, when its geometry was edited since). Objects that came to share
    the written mesh since (a linked duplicate made afterwards) are restored
    with it, their object-linked slots too.
    """
    state = obj.fcol
    if not state.has_originals:
        return False
    with modes.object_mode([obj]):
        sharing = [o for o in bpy.data.objects if o.data == obj.data and o != obj and o.fcol.has_originals]
        _restore_in_place(obj)
        for restored in [obj] + sharing:
            if restored != obj:
                _restore_links(restored)
            _forget_originals(restored)
    return True


def _forget_originals(obj) -> None:
    """After its mesh was restored: the shared mesh it had back (unless edited since), its record cleared."""
    state = obj.fcol
    shared = state.get(ORIGINAL_MESH)
    if shared is not None and _same_geometry(obj.data, shared):
        _swap_back(obj, shared)
    for key in (ORIGINAL_MESH, RECORD_TOKEN):
        if key in state:
            del state[key]
    state.originals.clear()
    state.slots.clear()
    state.has_originals = False


def _restore_in_place(obj):
    """The recorded slots, links and polygon indices on the object's own mesh; the FCOL UV layer removed."""
    mesh = obj.data
    recorded = original_slots(obj)
    slots = recorded[0] if recorded else [(item.data_material, item.material, item.link) for item in obj.fcol.originals]
    _drop_object_materials(obj)
    mesh.materials.clear()
    for data_material, _, _ in slots:
        mesh.materials.append(data_material)
    _restore_links(obj)
    for name in (ORIGINAL_INDEX_ATTRIBUTE, ORIGINAL_MATERIAL_ATTRIBUTE, LEGACY_INDEX_ATTRIBUTE):
        attr = mesh.attributes.get(name)
        if attr is not None:
            mesh.attributes.remove(attr)
    if recorded:
        mesh.polygons.foreach_set("material_index", recorded[1])
    bridge_mesh.remove_colorized_components(mesh)
    uv.remove_uv_layer(obj)
    mesh.update()


def _drop_object_materials(obj):
    """Empty the object's own material of every slot, so clearing the mesh's slots leaves no stale user.

    (Clearing a mesh's materials shrinks its objects' slot arrays without
    releasing their object-linked materials, which then can never be purged.)
    """
    for slot in obj.material_slots:
        link = slot.link
        slot.link = "OBJECT"
        slot.material = None
        slot.link = link


def _restore_links(obj):
    for slot, item in zip(obj.material_slots, obj.fcol.originals):
        if item.link == "OBJECT":
            slot.link = "OBJECT"
            slot.material = item.material
        else:
            slot.link = "DATA"


def _swap_back(obj, shared):
    """Give the object its shared mesh again and drop the copy it had."""
    copy = obj.data
    obj.data = shared
    _restore_links(obj)
    if copy.users == 0:
        bpy.data.meshes.remove(copy)


def _arrays(mesh, collection, prop, dtype, width=1):
    out = np.empty(len(getattr(mesh, collection)) * width, dtype=dtype)
    getattr(mesh, collection).foreach_get(prop, out)
    return out


def _same_geometry(a, b) -> bool:
    """Whether two meshes have the same vertices, faces and corners (their materials aside)."""
    if (len(a.vertices), len(a.loops), len(a.polygons)) != (len(b.vertices), len(b.loops), len(b.polygons)):
        return False
    return (np.array_equal(_arrays(a, "vertices", "co", np.float32, 3), _arrays(b, "vertices", "co", np.float32, 3))
            and np.array_equal(_arrays(a, "loops", "vertex_index", np.int32),
                               _arrays(b, "loops", "vertex_index", np.int32))
            and np.array_equal(_arrays(a, "polygons", "loop_total", np.int32),
                               _arrays(b, "polygons", "loop_total", np.int32)))


def purge_unused_swatch_materials():
    """Remove swatch materials (and their images) that nothing uses any more.

    All at once (bpy.data.batch_remove): removing datablocks one by one looks
    through the whole file for their users each time, some 2 ms a material.
    """
    if _checked is not None:
        _checked.clear()  # it may remove checked images
    unused = [m for m in bpy.data.materials if MATERIAL_KEY in m and m.users == 0]
    if not unused:
        return
    images = list({image.as_pointer(): image for mat in unused for image in _images_of(mat) if image}.values())
    bpy.data.batch_remove(unused)
    orphans = [image for image in images if image.users == 0]
    if orphans:
        bpy.data.batch_remove(orphans)
