"""What is kept on disk between sessions changes nothing: cached and uncached runs write the same materials.

The headless Recommend of the living room runs twice in fresh processes with
one user folder: first with it empty (segment features, segmentations,
role statistics, photo matches, layouts and UV layers all computed, then
kept), then again (all read back). Both save the scene; every material they wrote is compared bit for
bit: each node's inputs, the images it reads, which slot each face takes, and
the UV coordinates and the colorization record on each object.
"""

import os
import struct
import subprocess
import sys
from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[1]
ROOM = ROOT / "samples" / "scenes" / "living_room" / "scene.json"
KEPT = ("features", "segmentations", "role_stats", "photo_matches", "layouts", "uv_layers")


def _recommend(user: Path, blend: Path):
    env = dict(os.environ, TMPDIR=str(user))
    proc = subprocess.run([sys.executable, str(ROOT / "cli" / "run.py"), "fcol_recommend", str(ROOM),
                           "--theme", "ncp-001", "--save", str(blend)],
                          capture_output=True, text=True, cwd=ROOT, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]


def _bits(value):
    """A value as exact bytes: floats by their IEEE bits, sequences element by element."""
    if isinstance(value, float):
        return struct.pack("<d", value)
    if isinstance(value, (int, bool, str)) or value is None:
        return value
    try:
        return tuple(_bits(v) for v in value)
    except TypeError:
        return repr(value)


def _node_tree(material):
    if material.node_tree is None:
        return None
    out = []
    for node in sorted(material.node_tree.nodes, key=lambda n: n.name):
        inputs = tuple((i.identifier, _bits(getattr(i, "default_value", None))) for i in node.inputs)
        image = getattr(node, "image", None)
        out.append((node.name, node.bl_idname, getattr(node, "operation", None), inputs,
                    (image.name, image.filepath, image.colorspace_settings.name) if image else None))
    links = sorted((l.from_node.name, l.from_socket.identifier, l.to_node.name, l.to_socket.identifier)
                   for l in material.node_tree.links)
    return tuple(out), tuple(links)


def _written(blend: Path) -> dict:
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    out = {}
    for obj in bpy.data.objects:
        if obj.type != "MESH":
            continue
        faces = [0] * len(obj.data.polygons)
        obj.data.polygons.foreach_get("material_index", faces)
        slots = tuple((s.material.name, _bits(tuple(s.material.diffuse_color)), _node_tree(s.material))
                      if s.material else None for s in obj.material_slots)
        record = tuple((s.category, s.roles, s.reference, s.chosen, s.swatch_id, _bits(s.distance))
                       for s in obj.fcol.slots)
        uv = obj.data.uv_layers.active
        uvs = [0.0] * (2 * len(obj.data.loops))
        if uv is not None:
            uv.data.foreach_get("uv", uvs)
        out[obj.name] = (slots, tuple(faces), _bits(uvs), obj.fcol.colorized_by, record)
    return out


def test_kept_results_write_the_same_materials_bit_for_bit(empty_scene, tmp_path):
    user = tmp_path / "user"
    user.mkdir()
    _recommend(user, tmp_path / "uncached.blend")
    kept = user / "furniture_colorizer"
    entries = {kind: sorted(p.name for p in (kept / kind).glob("*.npz")) for kind in KEPT}
    assert all(entries.values()), entries  # every kind was computed and kept
    stamps = {p: p.stat().st_mtime_ns for kind in KEPT for p in (kept / kind).glob("*.npz")}

    _recommend(user, tmp_path / "cached.blend")
    # Read back, not computed again: no entry rewritten, none added.
    assert {kind: sorted(p.name for p in (kept / kind).glob("*.npz")) for kind in KEPT} == entries
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps

    uncached, cached = _written(tmp_path / "uncached.blend"), _written(tmp_path / "cached.blend")
    assert sum(1 for *_, ident, _ in uncached.values() if ident) >= 9  # the room's furniture was colorized
    assert cached == uncached
