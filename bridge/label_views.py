"""The model's role-label pass from the views a product photo is usually taken from.

    views = label_views(vertices, triangles, tri_role, n_roles)   # (V, S, S) int8, -1 background

Every triangle is drawn in its role's flat colour (core.silhouette.LABEL_COLOURS)
by Workbench with flat light and no anti-aliasing, on a transparent film and
the Standard view transform, so each pixel decodes to exactly one role: the
same label pass dev/build/render_objects.py renders for the database. The
renders happen in a scene of their own, with a temporary copy of the mesh, so
the user's scene, its camera and its render settings are never touched.

The candidate views (core.silhouette.CANDIDATE_VIEWS) are azimuths round the
front, elevations from eye level to well above, and two fields of view (a
wide product shot close up, a long lens far away). The renders are kept per
mesh and labelling (a hash of the arrays), in memory, so a second photo of the
same model costs only the search, and on disk beside the feature cache
(bridge/kept.py, keyed also by this module's code and Blender's version), so
a later session does not render them again.
"""

from __future__ import annotations

import hashlib
import math
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import bpy
import numpy as np

from ..core import silhouette
from ..core.array_store import code_digest
from . import kept

SIZE = 96  # pixels of the square label renders: enough for a silhouette's IoU, cheap to render
FILL = 0.92  # share of the frame the projected bounding box may fill
SCENE = "FCOL label views"
MEMO_LIMIT = 16
RESEGMENT = True

_memo: dict = {}
last_seconds = {"render": 0.0, "cached": False}


def mesh_hash(vertices, triangles, tri_role, views=silhouette.CANDIDATE_VIEWS, size: int = SIZE) -> str:
    digest = hashlib.blake2b(digest_size=16)
    digest.update(repr((tuple(views), size, silhouette.LABEL_COLOURS.tolist())).encode())
    for a, kind in ((vertices, np.float32), (triangles, np.int32), (tri_role, np.int16)):
        arr = np.ascontiguousarray(a, dtype=kind)
        digest.update(str(arr.shape).encode())
        digest.update(arr.tobytes())
    return digest.hexdigest()


def label_views(vertices, triangles, tri_role, n_roles: int, views=silhouette.CANDIDATE_VIEWS,
                size: int = SIZE) -> np.ndarray:
    """(V, size, size) int8 role index per pixel (-1 background) of each view, cached per mesh and labelling."""
    key = mesh_hash(vertices, triangles, tri_role, views, size)
    if key in _memo:
        last_seconds.update(render=0.0, cached=True)
        return _memo[key]
    start = time.perf_counter()
    # Kept on disk too, beside the feature cache (bridge/kept.py): what this Blender rendered of this mesh.
    disk_key = (f"{key}-{n_roles}-{code_digest(sys.modules[__name__], silhouette)}-"
                f"{bpy.app.version_string.replace(' ', '_')}")
    found = kept.store(kept.LABEL_VIEWS).get(disk_key)
    out = found.get("views") if found is not None else None
    read = out is not None and out.dtype == np.int8 and out.shape == (len(views), size, size)
    if not read:
        out = render_label_views(vertices, triangles, tri_role, n_roles, views, size)
        kept.store(kept.LABEL_VIEWS).put(disk_key, {"views": out})
    last_seconds.update(render=time.perf_counter() - start, cached=read)
    if len(_memo) >= MEMO_LIMIT:
        _memo.pop(next(iter(_memo)))
    _memo[key] = out
    return out


def view_basis(azimuth: float, elevation: float) -> tuple:
    """(towards the camera, right, up) unit vectors of a view; the model faces -Y, Z is up."""
    a, e = math.radians(azimuth), math.radians(elevation)
    back = np.array([math.sin(a) * math.cos(e), -math.cos(a) * math.cos(e), math.sin(e)])
    right = np.cross(-back, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return back, right, np.cross(right, -back)


def place_camera(camera, vertices: np.ndarray, azimuth: float, elevation: float, fov: float) -> None:
    """Aim at the bounding box from the view's direction, at the distance a `fov` lens frames it from."""
    from mathutils import Matrix

    lo, hi = vertices.min(axis=0).astype(np.float64), vertices.max(axis=0).astype(np.float64)
    centre = (lo + hi) / 2
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]) - centre
    back, right, up = view_basis(azimuth, elevation)
    x, y, z = corners @ right, corners @ up, corners @ back
    tan_half = math.tan(math.radians(fov) / 2)
    distance = float(np.max(z + np.maximum(np.abs(x), np.abs(y)) / tan_half)) + 1e-3
    sx, sy = x / (distance - z), y / (distance - z)
    half = max(max(sx.max() - sx.min(), sy.max() - sy.min()) / 2 / FILL, 1e-4)
    cam = camera.data
    cam.sensor_fit = "HORIZONTAL"
    cam.lens = cam.sensor_width / 2 / half
    cam.shift_x = (sx.max() + sx.min()) / 2 / (2 * half)
    cam.shift_y = (sy.max() + sy.min()) / 2 / (2 * half)
    cam.clip_start = max(distance / 1000, 1e-5)
    cam.clip_end = distance * 4
    location = centre + back * distance
    rotation = Matrix(np.stack([right, up, back], axis=1).tolist()).to_4x4()
    camera.matrix_world = Matrix.Translation(location.tolist()) @ rotation


def _setup(scene, size: int) -> None:
    render = scene.render
    render.engine = "BLENDER_WORKBENCH"
    render.resolution_x = render.resolution_y = size
    render.resolution_percentage = 100
    render.film_transparent = True
    render.dither_intensity = 0.0
    render.filter_size = 0.0
    render.image_settings.file_format = "PNG"
    render.image_settings.color_mode = "RGBA"
    render.image_settings.color_depth = "8"
    render.use_file_extension = False
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    scene.display.render_aa = "OFF"
    shading = scene.display.shading
    shading.light = "FLAT"
    shading.color_type = "MATERIAL"
    for flag in ("show_object_outline", "show_cavity", "show_shadows", "show_xray", "show_backface_culling",
                 "show_specular_highlight"):
        setattr(shading, flag, False)


def _srgb_to_linear(c: np.ndarray) -> np.ndarray:
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def render_label_views(vertices, triangles, tri_role, n_roles: int, views=silhouette.CANDIDATE_VIEWS,
                       size: int = SIZE) -> np.ndarray:
    """Render the label pass from every view (no cache); see the module docstring."""
    vertices = np.asarray(vertices, dtype=np.float64)
    triangles = np.asarray(triangles, dtype=np.int64)
    tri_role = np.asarray(tri_role, dtype=np.int64)
    if n_roles > len(silhouette.LABEL_COLOURS):
        raise ValueError(f"{n_roles} roles, but only {len(silhouette.LABEL_COLOURS)} label colours")
    drawn = vertices[np.unique(triangles)]
    scene = bpy.data.scenes.new(SCENE)
    mesh = bpy.data.meshes.new(SCENE)
    made_materials = []
    camera = None
    try:
        mesh.from_pydata(vertices.tolist(), [], triangles.tolist())
        mesh.update()
        for k in range(n_roles):
            material = bpy.data.materials.new(f"{SCENE} {k}")
            material.diffuse_color = (*_srgb_to_linear(silhouette.LABEL_COLOURS[k] / 255.0).tolist(), 1.0)
            mesh.materials.append(material)
            made_materials.append(material)
        mesh.polygons.foreach_set("material_index", tri_role.astype(np.int32))
        obj = bpy.data.objects.new(SCENE, mesh)
        scene.collection.objects.link(obj)
        camera = bpy.data.objects.new(f"{SCENE} camera", bpy.data.cameras.new(f"{SCENE} camera"))
        scene.collection.objects.link(camera)
        scene.camera = camera
        _setup(scene, size)
        out = np.full((len(views), size, size), -1, dtype=np.int8)
        with tempfile.TemporaryDirectory(prefix="fcol-label-views-") as tmp:
            path = Path(tmp) / "labels.png"
            scene.render.filepath = str(path)
            for i, (azimuth, elevation, fov) in enumerate(views):
                place_camera(camera, drawn, azimuth, elevation, fov)
                # saved after the render rather than by it: Blender then prints no "Saved:" line per view
                bpy.ops.render.render(write_still=False, scene=scene.name)
                bpy.data.images["Render Result"].save_render(str(path), scene=scene)
                out[i] = silhouette.decode_labels(_read_png(path), n_roles)
        return out
    finally:
        camera_data = camera.data if camera is not None else None
        for o in list(scene.objects):
            bpy.data.objects.remove(o)
        bpy.data.scenes.remove(scene)
        bpy.data.meshes.remove(mesh)
        for material in made_materials:
            bpy.data.materials.remove(material)
        if camera_data is not None:
            bpy.data.cameras.remove(camera_data)


def _read_png(path: Path) -> np.ndarray:
    """RGBA uint8 pixels of a PNG, rows top first."""
    image = bpy.data.images.load(str(path), check_existing=False)
    try:
        w, h = image.size
        pixels = np.empty(w * h * 4, dtype=np.float32)
        image.pixels.foreach_get(pixels)
    finally:
        bpy.data.images.remove(image)
    rgba = np.round(pixels.reshape(h, w, 4) * 255).astype(np.uint8)
    return rgba[::-1]  # Blender's rows start at the bottom


# --- a photo read with the aligned view ------------------------------------------------------------------

@dataclass
class PhotoReading:
    image_object: object      # one part per role of the model, palettes read under the aligned view
    photo_object: object      # the photo's roleless colour parts (what the matching by area and layout uses)
    reading: object           # core.silhouette.RoleReading
    segmentation: object      # core.photo_parts.Segmentation of the photo (its first mask)
    how: dict                 # role -> "read" or "matched" (too few pixels: the matching's part)
    seconds: dict
    views: np.ndarray         # the model's label views the search compared

    def data(self) -> dict:
        """Plain data for a Result or a report: view, IoU, role pixels, which roles were read."""
        from ..core import photo_parts

        seg = self.segmentation
        return {**self.reading.data(), "roles": dict(self.how),
                "touches_edges": list(photo_parts.edges_touched(self.reading.mask, seg.source_box, seg.source_shape)),
                "label_views": {"views": len(silhouette.CANDIDATE_VIEWS), "size": SIZE},
                "seconds": {k: round(v, 3) for k, v in self.seconds.items()}}

    def write_mask(self, path) -> Path:
        """The mask and the pixels read per role over the photo, as a PNG at `path`."""
        return silhouette.write_mask_png(path, self.segmentation.image, self.reading)


def read_photo(obj, category: str, pixels, *, box=None, seed: int = 0, classifiers=None, confirm: bool = False,
               name: str = "photo", segmentation=None, library=None) -> PhotoReading:
    """Read a photo's colours role by role for `obj` (core/silhouette.py); changes nothing in the scene.

    Raises PhotoObjectError when no object is found in the photo (or in
    `box`, (x0, y0, x1, y1) pixels), and AlignmentError when the best view's
    IoU is under silhouette.MIN_IOU, unless `confirm`. With the texture
    `library`, a role whose natural material cannot come in the colour read
    is planned as paint (silhouette.reachable_material).
    """
    from ..core import photo_match, photo_parts
    from . import segment

    times = {}
    t = time.perf_counter()
    if segmentation is None:
        segmentation = photo_parts.segment_object(pixels, box=box, seed=seed)
    photo_object = photo_parts.image_object_from_segmentation(segmentation, category, name=name, seed=seed)
    times["photo"] = time.perf_counter() - t
    t = time.perf_counter()
    seg, _ = segment.segment_object(obj, category, classifiers=classifiers)
    vertices, triangles, _ = segment.triangles_of(obj)
    tri_role = np.asarray(seg.component_role, dtype=np.int64)[np.asarray(seg.tri_component)]
    times["segment"] = time.perf_counter() - t
    t = time.perf_counter()
    views = label_views(vertices, triangles, tri_role, len(seg.roles))
    times["label_views"] = time.perf_counter() - t
    t = time.perf_counter()
    reading = silhouette.read_roles(segmentation.image, segmentation.mask, views, seg.roles, seed=seed,
                                    refine=lambda image, mask, sil: photo_parts.refine_mask(image, mask, sil, seed))
    times["search_and_read"] = time.perf_counter() - t
    if RESEGMENT and not np.array_equal(reading.mask, segmentation.mask):
        # the object is what the refined mask holds: its parts by colour are found again inside it
        t = time.perf_counter()
        segmentation = photo_parts.with_mask(segmentation, reading.mask, seed=seed)
        photo_object = photo_parts.image_object_from_segmentation(segmentation, category, name=name, seed=seed)
        times["photo"] += time.perf_counter() - t
    if not confirm:
        silhouette.check_confidence(reading)
    stats = photo_match.role_stats(vertices, triangles, seg.tri_component, seg.component_role, seg.roles)
    # the roles the view reads too little of take the part this matching gives them: area and layout,
    # and where each role's outline lies over the photo's parts (photo_match.W_OVERLAP)
    labels = np.asarray(segmentation.labels)
    n_parts = len(photo_object.parts)
    votes = {role: np.bincount(labels[(reading.aligned == r) & (labels >= 0)], minlength=n_parts)[:n_parts]
             for r, role in enumerate(seg.roles)}
    match = photo_match.match_photo_parts(
        [{"area": p.area, "centroid_y": p.centroid_y, "extent_y": p.extent_y,
          "material_category": p.material_category} for p in photo_object.parts], stats, votes=votes)
    image_object, how = silhouette.aligned_image_object(photo_object, reading, seg.roles, match.parts,
                                                        present={s.role for s in stats}, library=library)
    return PhotoReading(image_object, photo_object, reading, segmentation, how, times, views)
