"""What eval-theme's measure lets a room reach: every furniture slot painted flat in a theme colour.

    .venv/bin/python -m dev.eval.theme_bound [--tuning] [--rank view|area] [--report reports/theme_bound.json]

No material is kept: each slot of every furniture object (walls and floor
hidden, as in make eval-theme) becomes a flat, matte theme colour, natural
ones included, so this is no method a user would want, but a bound on what
make eval-theme's `own` and specificity allow in the sample scenes. The five
slots ranked first take distinct theme colours in their own lightness order
(the lighter slot the lighter colour), every other slot a colour fixed by its
name. --rank view ranks the slots by how much of the camera's frame they
cover (rays through an 80 x 60 grid, the measuring render's size); --rank
area by their surface. Renders, palettes and figures as dev/eval/theme.py's.
"""

from __future__ import annotations

import sys
import zlib
from collections import Counter
from pathlib import Path

import numpy as np

from dev import files, paths
from dev.args import Parser
from dev.eval import theme as eval_theme

RENDERS = paths.CACHE / "theme_bound"


def slot_coverage(scene, furniture) -> Counter:
    """{(object name, slot index): camera rays of the measuring render's grid that first meet that slot}."""
    import bpy

    camera = scene.camera
    depsgraph = bpy.context.evaluated_depsgraph_get()
    top_right, bottom_right, bottom_left, top_left = (camera.matrix_world @ v
                                                      for v in camera.data.view_frame(scene=scene))
    origin = camera.matrix_world.translation
    names = {o.name for o in furniture}
    width, height = eval_theme.RENDER
    hits = Counter()
    for j in range(height):
        v = (j + 0.5) / height
        left, right = bottom_left.lerp(top_left, v), bottom_right.lerp(top_right, v)
        for i in range(width):
            direction = (left.lerp(right, (i + 0.5) / width) - origin).normalized()
            hit, _, _, index, obj, _ = scene.ray_cast(depsgraph, origin, direction)
            if hit and obj.original.name in names:
                hits[(obj.original.name, obj.original.data.polygons[index].material_index)] += 1
    return hits


def base_colour(mat) -> np.ndarray:
    try:
        return np.asarray(mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value)[:3]
    except (AttributeError, KeyError):
        return np.full(3, 0.5)


def flat_material(rgb, made: dict):
    import bpy

    from furniture_colorizer.core import recolour

    key = tuple(np.round(rgb, 4))
    if key not in made:
        mat = bpy.data.materials.new("theme bound")
        if bpy.app.version < (5, 0, 0):
            mat.use_nodes = True
        bsdf = mat.node_tree.nodes["Principled BSDF"]
        bsdf.inputs["Base Color"].default_value = (*recolour.srgb_to_linear(np.asarray(rgb)), 1.0)
        bsdf.inputs["Roughness"].default_value = 0.7
        made[key] = mat
    return made[key]


def run(themes, rank: str) -> dict:
    import bpy

    import furniture_colorizer
    from furniture_colorizer.bridge import mesh
    from furniture_colorizer.core import recolour
    from furniture_colorizer.core.palette import srgb_to_lab

    furniture_colorizer.register()
    theme_rgb = [t[2] for t in themes]
    per_scene = {}
    for scene_name in eval_theme.SCENES:
        objects, furniture = eval_theme.build_scene(scene_name)
        scene = bpy.context.scene
        if rank == "view":
            for obj in objects:
                obj.hide_viewport = obj.hide_render  # walls and floor: no occluders, as in the render
            coverage = slot_coverage(scene, furniture)
        else:
            coverage = {(o.name, s): a for o in furniture for s, a in enumerate(mesh.slot_areas(o))}
        own_colours = {(o.name, s): base_colour(slot.material) for o in furniture
                       for s, slot in enumerate(o.material_slots)}
        ranked = sorted(own_colours, key=lambda k: (-coverage.get(k, 0), k))[:5]
        made: dict = {}
        rows = []
        for t, theme in enumerate(theme_rgb):
            by_l = np.argsort(srgb_to_lab(theme)[:, 0], kind="stable")
            own_l = [float(own_colours[k] @ recolour.LUMINANCE) for k in ranked]
            first = {k: by_l[r] for k, r in zip(ranked, np.argsort(np.argsort(own_l, kind="stable")))}
            for (name, s) in own_colours:
                k = first.get((name, s), by_l[zlib.crc32(f"{name}/{s}".encode()) % 5])
                slot = bpy.data.objects[name].material_slots[s]
                slot.link = "OBJECT"
                slot.material = flat_material(theme[k], made)
            pal, _, _ = eval_theme.render_palette(RENDERS / rank / scene_name / f"{t}.png")
            own = eval_theme.theme_distance(theme, pal)
            other = float(np.mean([eval_theme.theme_distance(u, pal) for j, u in enumerate(theme_rgb) if j != t]))
            rows.append((own, other))
        per_scene[scene_name] = rows
        print(f"{scene_name}: own {np.mean([r[0] for r in rows]):.1f}", file=sys.stderr, flush=True)
    every = np.array([r for rows in per_scene.values() for r in rows])
    return {"rank": rank, "own": round(float(every[:, 0].mean()), 2),
            "specificity": round(float(every[:, 0].mean() / every[:, 1].mean()), 4),
            "own_per_scene": {s: round(float(np.mean([r[0] for r in rows])), 2) for s, rows in per_scene.items()},
            "themes": [label for label, _, _ in themes]}


def main(argv=None) -> int:
    parser = Parser(prog="python -m dev.eval.theme_bound", description=__doc__.split("\n")[0])
    parser.add_argument("--tuning", action="store_true", help="the tuning themes instead of the test themes")
    parser.add_argument("--rank", choices=("view", "area"), default="view")
    parser.add_argument("--report", type=Path, default=paths.REPORTS / "theme_bound.json")
    args = parser.parse_args(argv)
    themes = eval_theme.tuning_themes() if args.tuning else eval_theme.pick_themes()
    report = run(themes, args.rank)
    files.write_json(args.report, report)
    print(f"flat bound, slots ranked by {args.rank}: own {report['own']}, specificity {report['specificity']}; "
          f"per scene {report['own_per_scene']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
