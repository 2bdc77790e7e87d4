"""Render the labelled model library into image objects (the paper's image database, from 3D).

    .venv/bin/python -m dev.build.render_objects [--models .cache/fcol-database/models]
        [--sh3d .cache/sh3d] [--out .cache/fcol-database/renders] [--quick] [--limit N]
        [--outside .cache/fcol-database/outside]

Every labelled model of dev/build/model_library.py (train and test), and the
carpets of OUTSIDE_RUGS from dev/build/outside_models.py (--outside), is
built in an empty Blender scene with its designer's materials (Kd colour, or
the texture the Sweet Home 3D cache holds, opacity as alpha), one face of each
pair given twice on the same corners, and rendered from four viewpoints twice:

  beauty  Cycles, small and denoised, neutral studio light, transparent film
  labels  Workbench, flat colour per role, no anti-aliasing: exact role masks

Each view becomes an image object whose parts are groups of roles: roles
whose components share a designer material are one part, as the paper's
annotators split an object by material and colour. What comes out, under --out:

  image_objects.json   schema, records, summary (counts, skips by reason)
  thumbs/<id>.jpg      the beauty render on white, for the UI gallery
  views/<id>.png       beauty render (RGBA) and <id>-labels.png (0 = background,
                       k + 1 = role k of the category): for evaluation, not shipped
  cache/<model>.json   one per model, keyed by its NPZ, index entry and this code
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
from PIL import Image

from dev.args import Parser
from dev.blender_output import quiet_stdout
from dev.files import replacing, write_json
from dev.paths import DATABASE_CACHE, MODELS, OUTSIDE_MODELS, ROOT, SH3D
from furniture_colorizer.core import obj as objreader
from furniture_colorizer.core import roles
from furniture_colorizer.core.palette import PALETTE_SIZE, extract_palette

SCHEMA = "furniture_colorizer.render_objects"
SCHEMA_VERSION = 1
# Bump when what a model's renders or records hold changes (core/palette.py's
# bytes and the settings below are part of the cache key already).
RENDER_VERSION = "3"  # 2: parts by each role's main material; 3: a face given twice is drawn once
SEED = 0

RESOLUTION = 160  # square renders; about 60 x 60 object pixels at the least
SAMPLES = 16  # Cycles samples of the beauty pass, denoised
THUMB_SIZE = 96
THUMB_QUALITY = 85
MIN_PART_SHARE = 0.01  # parts with fewer of the object's pixels are hidden
FILL = 0.92  # share of the frame the bounding box may fill: bridge/label_views.FILL, kept here for the cache key
# (name, camera azimuth from the front in degrees (negative: to the viewer's left, -x), elevation)
VIEWS = (("front-left", -35.0, 18.0), ("front-right", 35.0, 18.0), ("high-three-quarter", -55.0, 40.0),
         ("front", 0.0, 25.0))
QUICK_IDS = ("sh3d-blendswap-cc0-oakChair", "sh3d-blendswap-cc0-oakTable", "sh3d-blendswap-cc0-bed1")
# Carpets from outside Sweet Home 3D (dev/build/outside_models.py, CC0): the library's one rug is a
# tatami mat of one colour, these have a field and a border, so rugs can take two colours of a theme.
# Their image objects have no split: no classifier or evaluation is trained or scored on them.
OUTSIDE_RUGS = {"kenney_furniture_kit": ("Kenney", ("kenney-rugRectangle", "kenney-rugRound"))}
DEFAULT_MTL = "jar/default_materials.mtl"  # the default catalog's built-in materials (model_library.py)

# Label colours as 8-bit sRGB, far apart (>= 100 in some channel) so a pixel
# that is off by a rounding step still decodes, and nothing blended does.
LABEL_COLOURS = np.array([
    (255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 0), (255, 0, 255), (0, 255, 255),
    (128, 0, 0), (0, 128, 0), (0, 0, 128), (128, 128, 0), (128, 0, 128), (0, 128, 128),
], dtype=np.int16)
LABEL_TOLERANCE = 3


class SkipModel(Exception):
    def __init__(self, reason: str, detail: str = ""):
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason, self.detail = reason, detail


# --- inputs ----------------------------------------------------------------------------------------


def load_arrays(path: Path, record: dict) -> dict:
    """The model's NPZ arrays, checked for shape and index range (a bad file is a skip, not a crash)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in ("vertices", "triangles", "tri_component", "tri_material", "component_role")}
    except (OSError, KeyError, ValueError) as error:
        raise SkipModel("bad arrays", f"{type(error).__name__}: {error}") from error
    v, t = arrays["vertices"], arrays["triangles"]
    n_roles = len(roles.category(record["category"]).roles)
    problems = [
        v.ndim != 2 or v.shape[1:] != (3,) or len(v) == 0 or not np.all(np.isfinite(v)),
        t.ndim != 2 or t.shape[1:] != (3,) or len(t) == 0,
        len(t) and (t.min() < 0 or t.max() >= len(v)),
        arrays["tri_component"].shape != (len(t),) or arrays["tri_material"].shape != (len(t),),
        arrays["tri_component"].min(initial=0) < 0
        or arrays["tri_component"].max(initial=0) >= len(arrays["component_role"]),
        arrays["tri_material"].min(initial=0) < 0
        or arrays["tri_material"].max(initial=0) >= max(len(record["materials"]), 1),
        arrays["component_role"].min(initial=0) < 0 or arrays["component_role"].max(initial=0) >= n_roles,
        len(arrays["component_role"]) != len(record["components"]),
    ]
    if any(problems):
        raise SkipModel("bad arrays", f"check {[i for i, p in enumerate(problems) if p]} failed")
    return arrays


def corner_uvs(sh3d: Path, record: dict, triangles: np.ndarray) -> np.ndarray | None:
    """(F, 3, 2) texture coordinates per triangle corner, from the OBJ the library read; None if unusable.

    The library's NPZ keeps no texture coordinates; reading the OBJ again with
    the same reader yields the same triangles in the same order.
    """
    path = sh3d / record["source"]
    extra = [sh3d / DEFAULT_MTL] if record["catalog"] == "Default" and (sh3d / DEFAULT_MTL).is_file() else []
    mesh = objreader.read_obj(path, extra_mtl=extra)
    if mesh.triangles.shape != triangles.shape or not np.array_equal(mesh.triangles, triangles):
        return None
    uv = np.zeros((len(triangles), 3, 2), dtype=np.float32)
    ok = mesh.tri_texcoords >= 0
    uv[ok] = mesh.texcoords[mesh.tri_texcoords[ok]]
    return uv


def model_parts(record: dict) -> list:
    """Groups of roles by material: each role goes with the designer material covering most of it.

    The paper's annotators split an image object into parts by material and
    colour, so a part is one material and the roles it is the main material
    of. Grouping by any shared material instead would let a sliver of wood on
    an upholstered back merge the whole chair into one part.
    """
    role_areas = defaultdict(Counter)
    for comp in record["components"]:
        role_areas[comp["role"]][comp["material"]] += comp["area"]
    main_material = {role: areas.most_common(1)[0][0] for role, areas in role_areas.items()}
    vocabulary = roles.category(record["category"]).roles
    by_material = defaultdict(list)
    for role, material in main_material.items():
        by_material[material].append(role)
    parts = []
    for material, part_roles in by_material.items():
        materials = sorted({m for r in part_roles for m in role_areas[r]})
        parts.append({
            "roles": sorted(part_roles, key=vocabulary.index),
            "materials": materials,  # indices; view_object names them
            "material_category": record["materials"][material].get("material_category"),
        })
    return sorted(parts, key=lambda p: vocabulary.index(p["roles"][0]))


# --- the Blender scene -----------------------------------------------------------------------------


def srgb_to_linear(c):
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def reset_scene(bpy) -> None:
    """An empty factory scene, the last model's data gone, so memory stays flat over 250 models."""
    for collection in (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.images,
                       bpy.data.cameras, bpy.data.lights, bpy.data.worlds):
        for item in list(collection):
            collection.remove(item)
    bpy.ops.wm.read_factory_settings(use_empty=True)


def add_mesh(bpy, arrays: dict, uv: np.ndarray | None):
    mesh = bpy.data.meshes.new("model")
    v, t = arrays["vertices"], arrays["triangles"]
    n = len(t)
    mesh.vertices.add(len(v))
    mesh.vertices.foreach_set("co", v.astype(np.float32).reshape(-1))
    mesh.loops.add(3 * n)
    mesh.loops.foreach_set("vertex_index", t.astype(np.int32).reshape(-1))
    mesh.polygons.add(n)
    mesh.polygons.foreach_set("loop_start", np.arange(n, dtype=np.int32) * 3)
    mesh.polygons.foreach_set("loop_total", np.full(n, 3, dtype=np.int32))
    if uv is not None:
        mesh.uv_layers.new(name="UVMap").data.foreach_set("uv", uv.reshape(-1))
    mesh.update()
    obj = bpy.data.objects.new("model", mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def without_repeated_faces(bpy, model, arrays: dict, uv: np.ndarray | None) -> tuple:
    """(arrays, uv, count) without the faces that repeat another on the same corners; `model` goes if any did.

    Cycles renders such a pair (both sides of a thin panel) in black shards, which would end up in
    the palettes; the room builder keeps one face of each pair too (bridge/scene_builder).
    """
    from furniture_colorizer.bridge import scene_builder

    repeats = scene_builder.coincident_faces(model.data)
    if len(repeats) == 0:
        return arrays, uv, 0
    keep = np.ones(len(arrays["triangles"]), dtype=bool)
    keep[repeats] = False
    arrays = {**arrays, **{k: arrays[k][keep] for k in ("triangles", "tri_component", "tri_material")}}
    mesh = model.data
    bpy.data.objects.remove(model)
    bpy.data.meshes.remove(mesh)
    return arrays, (uv[keep] if uv is not None else None), int(len(repeats))


def designer_material(bpy, sh3d: Path, m: dict, has_uv: bool, notes: list):
    """Principled BSDF of one designer material: its texture where found and mapped, else Kd; opacity as alpha."""
    material = bpy.data.materials.new(m["name"][:60] or "material")
    _use_nodes(bpy, material)
    bsdf = material.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*srgb_to_linear(m["kd"]).tolist(), 1.0)
    bsdf.inputs["Roughness"].default_value = 0.6
    opacity = float(np.clip(m.get("opacity", 1.0), 0.0, 1.0))
    bsdf.inputs["Alpha"].default_value = opacity
    if m.get("material_category") == "glass":
        bsdf.inputs["Roughness"].default_value = 0.1
    texture = m.get("texture")
    if texture and m.get("texture_found") and has_uv:
        image = load_image(bpy, sh3d / texture)
        if image is None:
            notes.append(f"texture unreadable: {texture}")
        else:
            # Sweet Home 3D shows a textured material's texture as it is, without Kd.
            node = material.node_tree.nodes.new("ShaderNodeTexImage")
            node.image = image
            links = material.node_tree.links
            links.new(node.outputs["Color"], bsdf.inputs["Base Color"])
            if image.channels == 4 and image.depth in (32, 64, 128):  # a cut-out (cane, lace) texture
                mix = material.node_tree.nodes.new("ShaderNodeMath")
                mix.operation = "MULTIPLY"
                mix.inputs[1].default_value = opacity
                links.new(node.outputs["Alpha"], mix.inputs[0])
                links.new(mix.outputs["Value"], bsdf.inputs["Alpha"])
    elif texture and m.get("texture_found") is False:
        notes.append(f"texture missing, Kd used: {texture}")
    elif texture and m.get("texture_found") and not has_uv:
        notes.append(f"no texture coordinates, Kd used: {texture}")
    return material


def _use_nodes(bpy, datablock) -> None:
    # Blender 5 gives every new material and world a node tree (and deprecates use_nodes).
    if bpy.app.version < (5, 0, 0):
        datablock.use_nodes = True


def load_image(bpy, path: Path):
    try:
        image = bpy.data.images.load(str(path), check_existing=True)
    except RuntimeError:
        return None
    if image.size[0] == 0 or image.size[1] == 0:  # unreadable data loads as an empty image
        bpy.data.images.remove(image)
        return None
    return image


def label_material(bpy, k: int):
    material = bpy.data.materials.new(f"role{k}")
    material.diffuse_color = (*srgb_to_linear(LABEL_COLOURS[k] / 255.0).tolist(), 1.0)
    return material


def add_studio(bpy) -> None:
    """Neutral light: a uniform grey world (a white diffuse face reads about its albedo) plus a soft key sun."""
    world = bpy.data.worlds.new("studio")
    _use_nodes(bpy, world)
    background = world.node_tree.nodes["Background"]
    background.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    background.inputs["Strength"].default_value = 0.55
    bpy.context.scene.world = world
    sun = bpy.data.lights.new("key", "SUN")
    sun.energy = 1.5  # up to ~0.48 x albedo more on faces turned to it
    sun.angle = np.radians(20.0)
    obj = bpy.data.objects.new("key", sun)
    bpy.context.scene.collection.objects.link(obj)


def place_camera(bpy, camera, key, vertices: np.ndarray, azimuth: float, elevation: float) -> None:
    """The extension's label-view framing (bridge/label_views.place_camera) at a 40 degree field of view,
    so perspective looks the same on every model, and the key light from the camera's upper left."""
    from mathutils import Vector

    from furniture_colorizer.bridge import label_views

    label_views.place_camera(camera, vertices, azimuth, elevation, 40.0)
    back, right, _ = label_views.view_basis(azimuth, elevation)
    a, e = np.radians(-40.0), np.radians(45.0)
    to_light = np.cos(e) * (np.cos(a) * back + np.sin(a) * right) + np.sin(e) * np.array([0.0, 0.0, 1.0])
    to_light /= np.linalg.norm(to_light)
    key.rotation_euler = Vector(to_light.tolist()).to_track_quat("Z", "Y").to_euler()


def setup_render(bpy, scene) -> None:
    render = scene.render
    render.resolution_x = render.resolution_y = RESOLUTION
    render.resolution_percentage = 100
    render.film_transparent = True
    render.dither_intensity = 0.0  # dithering would make label pixels noisy
    render.image_settings.file_format = "PNG"
    render.image_settings.color_mode = "RGBA"
    render.image_settings.color_depth = "8"
    render.use_file_extension = False
    # Standard, not AgX/Filmic: a Kd of 0.5 should come out as 0.5 on a face lit like the world.
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0


def setup_cycles(scene) -> None:
    from furniture_colorizer.bridge import render as bridge_render

    bridge_render._setup_cycles(scene, SAMPLES)  # the settings that are fast on these CPUs
    scene.render.engine = "CYCLES"
    scene.cycles.use_adaptive_sampling = False  # 16 samples are few already; keep time per view steady
    # OIDN at its default quality costs ~1.5 s a view here, five times the path tracing; at
    # FAST it is ~0.2 s and a 160 px render of flat furniture materials looks the same.
    scene.cycles.denoising_quality = "FAST"
    scene.cycles.denoising_prefilter = "FAST"
    scene.cycles.transparent_max_bounces = 16


def setup_workbench(scene) -> None:
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.display.render_aa = "OFF"
    shading = scene.display.shading
    shading.light = "FLAT"
    shading.color_type = "MATERIAL"
    shading.show_object_outline = False
    shading.show_cavity = False
    shading.show_shadows = False
    shading.show_xray = False
    shading.show_backface_culling = False
    shading.show_specular_highlight = False


def render_to(bpy, path: Path) -> np.ndarray:
    """Render the scene camera to `path` (written atomically) and return the RGBA uint8 pixels."""
    with replacing(path) as tmp:
        bpy.context.scene.render.filepath = str(tmp)
        with quiet_stdout():
            bpy.ops.render.render(write_still=True)
        with Image.open(tmp) as im:
            pixels = np.asarray(im.convert("RGBA"))
    return pixels


# --- decoding and image objects ----------------------------------------------------------------------


def decode_labels(rgba: np.ndarray, n_roles: int) -> tuple:
    """(role index per pixel, -1 = background; count of object pixels that decode to no role)."""
    alpha = rgba[..., 3]
    rgb = rgba[..., :3].astype(np.int16)
    labels = np.full(alpha.shape, -1, dtype=np.int16)
    diff = np.abs(rgb[..., None, :] - LABEL_COLOURS[None, None, :n_roles]).max(axis=-1)
    nearest = diff.argmin(axis=-1)
    close = diff.min(axis=-1) <= LABEL_TOLERANCE
    solid = alpha == 255
    labels[solid & close] = nearest[solid & close]
    # A pixel that is partly covered (0 < alpha < 255) or of an unknown colour is a blended one.
    invalid = int(np.count_nonzero((alpha > 0) & ~(solid & close)))
    return labels, invalid


def layout(rows: np.ndarray, top: int, bottom: int) -> dict:
    """Vertical layout of rows of an object spanning rows [top, bottom): 0 = bottom, 1 = top.

    The same measure as core/photo_parts.py's, so render and photo parts compare.
    """
    height = bottom - top
    return {
        "centroid_y": round(float((bottom - (rows.mean() + 0.5)) / height), 4),
        "extent_y": round(float((rows.max() - rows.min() + 1) / height), 4),
        "y_range": [round(float((bottom - rows.max() - 1) / height), 4), round(float((bottom - rows.min()) / height), 4)],
    }


def view_object(record: dict, parts: list, k: int, beauty: np.ndarray, labels: np.ndarray, paths: dict) -> dict:
    """The image object of one view: parts as groups of roles with area, layout and palette."""
    vocabulary = roles.category(record["category"]).roles
    mask = labels >= 0
    n = int(mask.sum())
    rows_any, cols_any = np.nonzero(mask.any(axis=1))[0], np.nonzero(mask.any(axis=0))[0]
    top, bottom = int(rows_any.min()), int(rows_any.max()) + 1
    left, right = int(cols_any.min()), int(cols_any.max()) + 1
    rgb = beauty[..., :3].astype(np.float64) / 255.0
    role_pixels = np.bincount(labels[mask], minlength=len(vocabulary))
    shown, hidden = [], []
    for part in parts:
        part_mask = np.isin(labels, [vocabulary.index(r) for r in part["roles"]])
        count = int(part_mask.sum())
        if count < MIN_PART_SHARE * n or count == 0:
            hidden += part["roles"]
            continue
        shown.append({
            "roles": part["roles"],
            "materials": [record["materials"][i]["name"] for i in part["materials"]],
            "material_category": part["material_category"],
            "area": round(count / n, 4),
            **layout(np.nonzero(part_mask)[0], top, bottom),
            "palette": extract_palette(rgb[part_mask], seed=SEED).to_json(),
        })
    h, w = mask.shape
    view_name, azimuth, elevation = VIEWS[k]
    return {
        "id": f"render-{record['id']}-v{k}",
        "source": "render",
        "category": record["category"],
        "model": record["id"],
        "split": record["split"],
        "view": k,
        "view_name": view_name,
        "camera": {"azimuth": azimuth, "elevation": elevation},
        "catalog": record["catalog"],
        "licence": record["licence"],
        "creator": record["creator"],
        "image": paths,
        "mask": {"pixels": n, "area_fraction": round(n / mask.size, 4),
                 "bbox": [round(left / w, 4), round(top / h, 4), round(right / w, 4), round(bottom / h, 4)],
                 "work_size": [w, h]},
        "role_areas": {vocabulary[i]: round(int(c) / n, 4) for i, c in enumerate(role_pixels) if c},
        "parts": shown,
        "hidden_roles": sorted(set(hidden), key=vocabulary.index),
        "palette": extract_palette(rgb[mask], seed=SEED).to_json(),
        "thumbnail": paths["thumbnail"],
    }


def write_thumbnail(beauty: np.ndarray, path: Path) -> None:
    image = Image.fromarray(beauty, "RGBA")
    white = Image.new("RGBA", image.size, (255, 255, 255, 255))
    flat = Image.alpha_composite(white, image).convert("RGB").resize((THUMB_SIZE, THUMB_SIZE), Image.LANCZOS)
    with replacing(path) as tmp:
        flat.save(tmp, "JPEG", quality=THUMB_QUALITY)


def write_labels(labels: np.ndarray, path: Path) -> None:
    with replacing(path) as tmp:
        Image.fromarray((labels + 1).astype(np.uint8), "L").save(tmp)


# --- one model ---------------------------------------------------------------------------------------


def render_model(bpy, record: dict, models: Path, sh3d: Path, out: Path) -> dict:
    """Image objects, skips and notes of one model; raises SkipModel."""
    arrays = load_arrays(models / f"{record['id']}.npz", record)
    n_roles = len(roles.category(record["category"]).roles)
    notes: list = []
    textured = any(m.get("texture") and m.get("texture_found") for m in record["materials"])
    uv = None
    if textured:
        try:
            uv = corner_uvs(sh3d, record, arrays["triangles"])
        except (OSError, ValueError, IndexError) as error:
            notes.append(f"OBJ unreadable for texture coordinates ({type(error).__name__}), Kd used")
        if uv is None and not notes:
            notes.append("OBJ triangles differ from the library's, Kd used")

    reset_scene(bpy)
    scene = bpy.context.scene
    setup_render(bpy, scene)
    model = add_mesh(bpy, arrays, uv)
    arrays, uv, repeats = without_repeated_faces(bpy, model, arrays, uv)
    if repeats:
        model = add_mesh(bpy, arrays, uv)
        notes.append(f"{repeats} faces given twice, drawn once")
    mesh = model.data
    for m in record["materials"] or [{"name": "default", "kd": [0.8, 0.8, 0.8]}]:
        mesh.materials.append(designer_material(bpy, sh3d, m, uv is not None, notes))
    n_designer = len(mesh.materials)
    for k in range(n_roles):
        mesh.materials.append(label_material(bpy, k))
    beauty_index = arrays["tri_material"].astype(np.int32)
    label_index = (n_designer + arrays["component_role"][arrays["tri_component"]]).astype(np.int32)
    add_studio(bpy)
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    scene.collection.objects.link(camera)
    scene.camera = camera
    key = bpy.data.objects["key"]

    # Frame what is drawn: some OBJ files carry unreferenced vertices far from the model.
    drawn = arrays["vertices"][np.unique(arrays["triangles"])]
    parts = model_parts(record)
    objects, skips = [], []
    for k, (view_name, azimuth, elevation) in enumerate(VIEWS):
        oid = f"render-{record['id']}-v{k}"
        place_camera(bpy, camera, key, drawn, azimuth, elevation)
        paths = {"beauty": f"views/{oid}.png", "labels": f"views/{oid}-labels.png", "thumbnail": f"thumbs/{oid}.jpg"}
        mesh.polygons.foreach_set("material_index", beauty_index)
        mesh.update()
        setup_cycles(scene)
        beauty = render_to(bpy, out / paths["beauty"])
        mesh.polygons.foreach_set("material_index", label_index)
        mesh.update()
        setup_workbench(scene)
        label_tmp = out / "views" / f".{oid}-labelpass.png"
        label_rgba = render_to(bpy, label_tmp)
        label_tmp.unlink()
        labels, invalid = decode_labels(label_rgba, n_roles)
        if invalid:
            skips.append({"id": oid, "reason": "label pixels not decodable", "detail": f"{invalid} pixels"})
            continue
        if not (labels >= 0).any():
            skips.append({"id": oid, "reason": "empty view", "detail": view_name})
            continue
        write_labels(labels, out / paths["labels"])
        write_thumbnail(beauty, out / paths["thumbnail"])
        objects.append(view_object(record, parts, k, beauty, labels, paths))
    return {"objects": objects, "skips": skips, "notes": sorted(set(notes))}


# --- cache and the build -------------------------------------------------------------------------------


def code_version() -> str:
    digest = hashlib.sha256(RENDER_VERSION.encode())
    digest.update((ROOT / "core" / "palette.py").read_bytes())
    digest.update(json.dumps([RESOLUTION, SAMPLES, THUMB_SIZE, THUMB_QUALITY, MIN_PART_SHARE, FILL, VIEWS,
                              LABEL_COLOURS.tolist(), SEED]).encode())
    return digest.hexdigest()[:16]


def cache_key(record: dict, models: Path, sh3d: Path, version: str) -> str:
    """What a model's renders depend on: its NPZ bytes, index entry, texture files and this code."""
    digest = hashlib.sha256(version.encode())
    npz = models / f"{record['id']}.npz"
    digest.update(npz.read_bytes() if npz.is_file() else b"-")
    digest.update(json.dumps(record, sort_keys=True).encode())
    for m in record["materials"]:
        texture = sh3d / m["texture"] if m.get("texture") and m.get("texture_found") else None
        digest.update(str(texture.stat().st_size if texture and texture.is_file() else -1).encode())
    return digest.hexdigest()[:24]


def _cached(path: Path, key: str, out: Path) -> dict | None:
    try:
        cached = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if cached.get("key") != key:
        return None
    files = [out / p for o in cached["result"]["objects"] for p in (o["image"]["beauty"], o["image"]["labels"],
                                                                      o["thumbnail"])]
    return cached["result"] if all(f.is_file() for f in files) else None


def run_model(bpy, record: dict, models: Path, sh3d: Path, out: Path, version: str) -> tuple:
    """(result, was cached) of one model; a failure becomes a skip record. Never raises."""
    cache_file = out / "cache" / f"{record['id']}.json"
    key = cache_key(record, models, sh3d, version)
    result = _cached(cache_file, key, out)
    if result is not None:
        return result, True
    t0 = time.time()
    try:
        result = render_model(bpy, record, models, sh3d, out)
    except SkipModel as skip:
        result = {"objects": [], "skips": [{"id": record["id"], "reason": skip.reason, "detail": skip.detail}],
                  "notes": []}
    except Exception as error:  # one broken model never stops the build
        result = {"objects": [], "skips": [{"id": record["id"], "reason": "render error",
                                            "detail": f"{type(error).__name__}: {error}"}], "notes": []}
    result["seconds"] = round(time.time() - t0, 2)
    write_json(cache_file, {"key": key, "result": result})
    return result, False


def summarise(objects: list, skips: list, models: list, seconds: float, cached: int, rendered_seconds: list) -> dict:
    by_category = defaultdict(Counter)
    for o in objects:
        by_category[o["category"]][o["split"]] += 1
    return {
        "models": len(models),
        "models_from_cache": cached,
        "image_objects": len(objects),
        "by_split": dict(sorted(Counter(o["split"] for o in objects).items())),
        "by_category": {c: dict(sorted(v.items())) for c, v in sorted(by_category.items())},
        "parts_per_object": {str(k): v for k, v in sorted(Counter(len(o["parts"]) for o in objects).items())},
        "skipped": dict(sorted(Counter(s["reason"] for s in skips).items())),
        "seconds": round(seconds, 1),
        "seconds_per_rendered_model": round(float(np.mean(rendered_seconds)), 2) if rendered_seconds else None,
    }


def outside_rugs(outside: Path) -> list:
    """(folder, record) of the OUTSIDE_RUGS, from the outside libraries' indexes, with their creator."""
    found = []
    for source, (creator, ids) in OUTSIDE_RUGS.items():
        index = json.loads((outside / source / "index.json").read_text())
        by_id = {r["id"]: r for r in index["models"]}
        missing = [i for i in ids if i not in by_id]
        if missing:
            raise SystemExit(f"error: {outside / source / 'index.json'} has no {', '.join(missing)}: "
                             f"run python -m dev.build.outside_models first")
        found += [(outside / source, {**by_id[i], "creator": creator}) for i in ids]
    return found


def build(models: Path, sh3d: Path, out: Path, quick: bool, limit: int | None, log=print,
          outside: Path | None = None) -> dict:
    """Render the library's models, and the OUTSIDE_RUGS from `outside` when it is given."""
    import bpy

    start = time.time()
    index = json.loads((models / "index.json").read_text())
    records = index["models"]
    if quick:
        records = [r for r in records if r["id"] in QUICK_IDS] or records[:3]
    if limit is not None:
        records = records[:limit]
    jobs = [(models, r) for r in records] + (outside_rugs(outside) if outside is not None else [])
    for folder in ("views", "thumbs", "cache"):
        (out / folder).mkdir(parents=True, exist_ok=True)
    version = code_version()
    objects, skips, notes, rendered = [], [], {}, []
    cached = 0
    for n, (folder, record) in enumerate(jobs, 1):
        result, hit = run_model(bpy, record, folder, sh3d, out, version)
        cached += hit
        objects += result["objects"]
        skips += [{**s, "model": record["id"], "category": record["category"]} for s in result["skips"]]
        if result["notes"]:
            notes[record["id"]] = result["notes"]
        for s in result["skips"]:
            log(f"skip {s['id']} ({record['category']}): {s['reason']}: {s['detail']}")
        if not hit:
            rendered.append(result["seconds"])
        elapsed = time.time() - start
        left = (len(jobs) - n) * (np.mean(rendered) if rendered else 0.0)
        rate = n / elapsed * 60 if elapsed > 0 else 0.0
        took = "cache" if hit else f"{result['seconds']:.1f} s"
        log(f"[{n}/{len(jobs)}] {record['id']}: {len(result['objects'])} views ({took}); "
            f"{rate:.1f} models/min, ~{left / 60:.1f} min left")
    reset_scene(bpy)
    objects.sort(key=lambda o: o["id"])
    summary = summarise(objects, skips, jobs, time.time() - start, cached, rendered)
    write_json(out / "image_objects.json", {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "code_version": version,
        "built_by": "dev.build.render_objects",
        "model_library": {"schema": index.get("schema"), "version": index.get("version"),
                          "rules_version": index.get("rules_version")},
        "settings": {"resolution": RESOLUTION, "samples": SAMPLES, "views": [list(v) for v in VIEWS],
                     "min_part_share": MIN_PART_SHARE, "palette_size": PALETTE_SIZE},
        "paths": "image, thumbnail: relative to this file's folder",
        "roles": {c: list(roles.category(c).roles) for c in sorted({o["category"] for o in objects})},
        "summary": summary,
        "objects": objects,
        "skipped": sorted(skips, key=lambda s: s["id"]),
        "notes": dict(sorted(notes.items())),
    })
    return summary


def main(argv=None) -> int:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", type=Path, default=MODELS)
    parser.add_argument("--sh3d", type=Path, default=SH3D)
    parser.add_argument("--out", type=Path, default=DATABASE_CACHE / "renders")
    parser.add_argument("--quick", action="store_true", help="render three models only")
    parser.add_argument("--limit", type=int, default=None, help="render the first N models only")
    parser.add_argument("--outside", type=Path, default=OUTSIDE_MODELS,
                        help="the outside libraries the rugs of OUTSIDE_RUGS come from (not with --quick or --limit)")
    args = parser.parse_args(argv)
    outside = None if args.quick or args.limit is not None else args.outside.resolve()
    summary = build(args.models.resolve(), args.sh3d.resolve(), args.out.resolve(), args.quick, args.limit,
                    log=lambda line: print(line, flush=True), outside=outside)
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
