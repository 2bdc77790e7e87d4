"""The extension's own UV layer: metre-scaled, from the existing map or from xatlas; or none, box-mapped.

Materials sample textures through FCOL_UV, where one UV unit is one metre of
surface, so a swatch's real-world tile size gives world-scale tiling on any
object. The object's own maps stay untouched for its original materials.
A layer made once is remembered in memory and kept on disk beside the
feature cache (bridge/kept.py), by what it is made from.

Two kinds of mesh get no FCOL_UV: one that already has Blender's maximum of
UV maps (a new one cannot be added, and the user's own are not ours to
overwrite), and one without a usable map that is too large to unwrap quickly.
Their swatches are box-projected in object space instead (the materials'
"box" variant, bridge/materials.py), which tileable swatches suit.
"""

import functools
import hashlib
import importlib.metadata
import sys
from collections import OrderedDict

import numpy as np

from ..core import components
from ..core import uv as core_uv
from ..core.array_store import code_digest
from . import kept
from .mesh import positions_and_corners, read_mesh, world_area_scale

UV_LAYER = "FCOL_UV"
# The layers made, by what they are made from: Restore removes the layer (and gives back a shared mesh, so
# the next write works on a new copy), and the next write, a new recommendation on the restored scene, made
# it again from scratch (components, metre scaling, xatlas where the mesh has no usable map): on the meeting
# room most of that write's quarter second.
MADE_BYTES = 256 * 2**20  # at most this much of them kept (the oldest go first)
_made: OrderedDict = OrderedDict()  # digest of the geometry, scale and maps -> (how, float32 uvs)

MAX_UV_LAYERS = 8  # Blender's limit: uv_layers.new gives None beyond it
# Above this many triangles xatlas takes more than about 2 s (measured on library models: a 20k-triangle
# crib 0.3 s, a 38.6k-triangle sofa 2.2 s; a 110k-face model 29.5 s): such meshes are box-mapped instead.
UNWRAP_MAX_TRIANGLES = 30_000
BOX = "box"  # how: no FCOL_UV layer, the swatches box-projected in object space


def _layer_uvs(layer, n_loops):
    uvs = np.empty(n_loops * 2, dtype=np.float32)
    layer.data.foreach_get("uv", uvs)
    return uvs.reshape(-1, 2).astype(np.float64)


def ensure_uv_layer(obj) -> str:
    """Make sure the object has a metre-scaled FCOL_UV layer; returns how it was made ("kept", "existing",
    "xatlas"), or BOX when the mesh gets none (no room for another map, or too large to unwrap)."""
    mesh = obj.data
    if UV_LAYER in mesh.uv_layers:
        return "kept"
    if len(mesh.uv_layers) >= MAX_UV_LAYERS:
        return BOX
    scale = world_area_scale(obj)
    layers = [_layer_uvs(layer, len(mesh.loops)) for layer in mesh.uv_layers]
    digest = _inputs_digest(mesh, scale, layers)
    found = _made.get(digest)
    if found is not None:
        _made.move_to_end(digest)
        how, uvs = found
    else:
        how, uvs = _kept_or_made(digest, mesh, scale, layers)
        _made[digest] = (how, uvs)  # a box-mapped mesh too (uvs None): not looked at again per slot
        while len(_made) > 1 and sum(0 if u is None else u.nbytes for _, u in _made.values()) > MADE_BYTES:
            _made.popitem(last=False)
    if uvs is None:
        return how
    active = mesh.uv_layers.active_index if mesh.uv_layers else -1
    render = next((i for i, l in enumerate(mesh.uv_layers) if l.active_render), -1)
    layer = mesh.uv_layers.new(name=UV_LAYER, do_init=False)
    layer.data.foreach_set("uv", uvs)
    # A new layer must not take over the user's active or render map.
    if active >= 0:
        mesh.uv_layers.active_index = active
    if render >= 0:
        mesh.uv_layers[render].active_render = True
    return how


def _kept_or_made(digest: bytes, mesh, scale, layers) -> tuple:
    """(how, uvs) as an earlier session made them for the same inputs (kept on disk beside the feature
    cache, bridge/kept.py), else made now and kept; (BOX, None), never kept, for a mesh to box-map."""
    key = f"{digest.hex()}-{_code_digest()}"
    found = kept.store(kept.UV_LAYERS).get(key)
    if found is not None and found.get("uvs") is not None and found["uvs"].dtype == np.float32 \
            and found["uvs"].shape == (2 * len(mesh.loops),) and found.get("how") is not None:
        uvs = found["uvs"]
        uvs.setflags(write=False)
        return str(found["how"]), uvs
    arrays = read_mesh(mesh)
    how, uvs = _make_uvs(arrays, arrays.polygon_areas * scale, layers)
    if uvs is not None:
        kept.store(kept.UV_LAYERS).put(key, {"how": np.array(how), "uvs": uvs})
    return how, uvs


@functools.lru_cache(maxsize=1)
def _code_digest() -> str:
    """This module's and core/uv.py's code and xatlas's version: what else decides the layer."""
    try:
        xatlas = importlib.metadata.version("xatlas")
    except importlib.metadata.PackageNotFoundError:
        xatlas = "none"
    return f"{code_digest(sys.modules[__name__], core_uv, components)}-{xatlas}"


def _inputs_digest(mesh, scale, layers) -> bytes:
    """What the layer is made from: the geometry (positions, corners, polygons), the object's scale and the
    mesh's own maps."""
    positions, corners = positions_and_corners(mesh)
    starts = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_start", starts)
    h = hashlib.blake2b(digest_size=16)
    for array in (positions, corners, starts, np.asarray(scale, dtype=np.float64), *layers):
        h.update(np.ascontiguousarray(array).tobytes())
        h.update(b"|")
    return h.digest()


def _make_uvs(arrays, areas_m2, layers) -> tuple:
    """(how, metre-scaled corner UVs): the first usable map of the mesh, else xatlas's; (BOX, None) for a mesh
    without a usable map that is too large to unwrap quickly."""
    source = None
    for uvs in layers:
        if core_uv.is_usable(uvs, arrays.loop_starts, arrays.loop_totals, arrays.polygon_areas):
            source = ("existing", uvs)
            break
    if source is None:
        if _triangle_count(arrays.loop_totals) > UNWRAP_MAX_TRIANGLES:
            return BOX, None
        uvs = core_uv.generate_uvs(arrays.vertices, arrays.loop_vertices, arrays.loop_starts, arrays.loop_totals)
        source = ("xatlas", uvs)
    how, uvs = source
    pieces = components.polygon_components(arrays.vertices, arrays.loop_vertices, arrays.loop_starts,
                                           arrays.loop_totals)
    uvs = core_uv.scale_to_metres(uvs, arrays.loop_starts, arrays.loop_totals, areas_m2, pieces)
    uvs = np.ascontiguousarray(uvs, dtype=np.float32).reshape(-1)
    uvs.setflags(write=False)
    return how, uvs


def box_reason(obj) -> str:
    """Why ensure_uv_layer gives the object no FCOL_UV layer (for a box-mapped one)."""
    if len(obj.data.uv_layers) >= MAX_UV_LAYERS:
        return f"it has Blender's maximum of {MAX_UV_LAYERS} UV maps already"
    totals = np.empty(len(obj.data.polygons), dtype=np.int32)
    obj.data.polygons.foreach_get("loop_total", totals)
    triangles = _triangle_count(totals)
    return (f"{triangles:,} triangles without a usable UV map, more than the {UNWRAP_MAX_TRIANGLES:,} "
            "unwrapped quickly")


def _triangle_count(loop_totals) -> int:
    return int(np.maximum(np.asarray(loop_totals, dtype=np.int64) - 2, 0).sum())


def remove_uv_layer(obj):
    layer = obj.data.uv_layers.get(UV_LAYER)
    if layer is not None:
        obj.data.uv_layers.remove(layer)
