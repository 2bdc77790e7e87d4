"""The extension's own UV layer: metre-scaled, from the existing map or from xatlas.

Materials sample textures through FCOL_UV, where one UV unit is one metre of
surface, so a swatch's real-world tile size gives world-scale tiling on any
object. The object's own maps stay untouched for its original materials.
"""

import numpy as np

from ..core import components
from ..core import uv as core_uv
from .mesh import read_mesh, world_area_scale

UV_LAYER = "FCOL_UV"


def _layer_uvs(layer, n_loops):
    uvs = np.empty(n_loops * 2, dtype=np.float32)
    layer.data.foreach_get("uv", uvs)
    return uvs.reshape(-1, 2).astype(np.float64)


def ensure_uv_layer(obj) -> str:
    """Make sure the object has a metre-scaled FCOL_UV layer; returns how it was made."""
    mesh = obj.data
    if UV_LAYER in mesh.uv_layers:
        return "kept"
    arrays = read_mesh(mesh)
    areas_m2 = arrays.polygon_areas * world_area_scale(obj)
    source = None
    for layer in mesh.uv_layers:
        uvs = _layer_uvs(layer, len(mesh.loops))
        if core_uv.is_usable(uvs, arrays.loop_starts, arrays.loop_totals, arrays.polygon_areas):
            source = ("existing", uvs)
            break
    if source is None:
        uvs = core_uv.generate_uvs(arrays.vertices, arrays.loop_vertices, arrays.loop_starts, arrays.loop_totals)
        source = ("xatlas", uvs)
    how, uvs = source
    pieces = components.polygon_components(arrays.vertices, arrays.loop_vertices, arrays.loop_starts,
                                           arrays.loop_totals)
    uvs = core_uv.scale_to_metres(uvs, arrays.loop_starts, arrays.loop_totals, areas_m2, pieces)
    active = mesh.uv_layers.active_index if mesh.uv_layers else -1
    render = next((i for i, l in enumerate(mesh.uv_layers) if l.active_render), -1)
    layer = mesh.uv_layers.new(name=UV_LAYER, do_init=False)
    layer.data.foreach_set("uv", uvs.astype(np.float32).reshape(-1))
    # A new layer must not take over the user's active or render map.
    if active >= 0:
        mesh.uv_layers.active_index = active
    if render >= 0:
        mesh.uv_layers[render].active_render = True
    return how


def remove_uv_layer(obj):
    layer = obj.data.uv_layers.get(UV_LAYER)
    if layer is not None:
        obj.data.uv_layers.remove(layer)
