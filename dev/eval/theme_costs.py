"""What each thing an adapted room keeps costs make eval-theme's `own`: textures, shading, natural materials.

    .venv/bin/python -m dev.eval.theme_costs [--tuning] [--report reports/theme_costs.json]

Each recommendation at the default strength is rendered as make eval-theme
renders it, then again with its written materials replaced, step by step:

- `flat_recolourable`: every recolourable slot a flat colour, its written
  one (the tint), with its category's shading (roughness, sheen, coat): what
  the swatches' texture detail costs;
- `flat_recolourable_matte`: the same, matte (roughness 0.7, nothing else):
  what the shading costs besides;
- `flat_all`: every slot flat and matte in its written colour, natural ones
  too: what the natural swatches' grain costs;
- `flat_all_natural_on_theme`: as flat_all, each natural slot in the theme
  colour nearest its written one: what keeping natural parts in their
  categories' colours costs. No user would want the last three; they say
  where the distance to dev.eval.theme_bound's flat bound comes from.

Renders, palettes and figures as dev/eval/theme.py's.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from dev import files, paths
from dev.args import Parser
from dev.eval import theme as eval_theme

RENDERS = paths.CACHE / "theme_costs"
STEPS = ("flat_recolourable", "flat_recolourable_matte", "flat_all", "flat_all_natural_on_theme")
MATTE = 0.7


def flat_material(rgb, category: str | None, made: dict):
    """A flat material of sRGB `rgb`, with `category`'s shading (None: matte)."""
    import bpy

    from furniture_colorizer.bridge import materials as bridge_materials
    from furniture_colorizer.core import materials as core_materials
    from furniture_colorizer.core import recolour

    key = (tuple(np.round(rgb, 4)), category)
    if key not in made:
        mat = bpy.data.materials.new(f"flat {category or 'matte'}")
        if bpy.app.version < (5, 0, 0):
            mat.use_nodes = True
        bsdf = mat.node_tree.nodes["Principled BSDF"]
        bsdf.inputs["Base Color"].default_value = (*recolour.srgb_to_linear(np.asarray(rgb)), 1.0)
        if category is None:
            bsdf.inputs["Roughness"].default_value = MATTE
        else:
            bridge_materials._set_physical(bsdf, core_materials.category(category))
        made[key] = mat
    return made[key]


def step_slots(step: str, written: list, theme) -> list:
    """[(object, slot index, sRGB, category for the shading or None)] of the slots a step replaces."""
    from furniture_colorizer.core import materials as core_materials
    from furniture_colorizer.core.palette import srgb_to_lab

    theme_lab = srgb_to_lab(np.asarray(theme))
    out = []
    for obj, s, category, colour in written:
        recolourable = core_materials.category(category).recolourable
        colour = np.clip(np.asarray(colour, dtype=np.float64)[:3], 0.0, 1.0)
        if step == "flat_recolourable" and recolourable:
            out.append((obj, s, colour, category))
        elif step == "flat_recolourable_matte" and recolourable:
            out.append((obj, s, colour, None))
        elif step == "flat_all":
            out.append((obj, s, colour, None))
        elif step == "flat_all_natural_on_theme":
            if not recolourable:
                colour = np.asarray(theme)[int(np.linalg.norm(theme_lab - srgb_to_lab(colour), axis=1).argmin())]
            out.append((obj, s, colour, None))
    return out


def render_replaced(replaced: list, made: dict, path: Path) -> np.ndarray:
    """The render palette with the slots' materials replaced (object-level links), then put back."""
    kept = []
    for obj, s, colour, category in replaced:
        slot = obj.material_slots[s]
        link = slot.link
        slot.link = "OBJECT"
        kept.append((slot, link, slot.material))
        slot.material = flat_material(colour, category, made)
    try:
        pal, _, _ = eval_theme.render_palette(path)
    finally:
        for slot, link, material in reversed(kept):
            slot.material = material  # the object-level material it had (None unless written so)
            slot.link = link
    return pal


def run(themes) -> dict:
    import furniture_colorizer
    from furniture_colorizer.bridge import library
    from furniture_colorizer.core.theme_adapt import DEFAULT_STRENGTH

    furniture_colorizer.register()
    lib = library.get_library()
    theme_rgb = [t[2] for t in themes]
    cache = eval_theme.load_cache()
    own = {step: [] for step in ("adapted",) + STEPS}
    per_scene = {}
    for scene in eval_theme.SCENES:
        objects, furniture = eval_theme.build_scene(scene)
        made: dict = {}
        rows = {step: [] for step in own}
        for t, theme in enumerate(theme_rgb):
            eval_theme.apply_method("adapted", objects, theme, DEFAULT_STRENGTH)
            pal, _, _, _ = eval_theme.cached_render(cache, scene, furniture)
            rows["adapted"].append(eval_theme.theme_distance(theme, pal))
            written = [(obj, s, entry[0], entry[4]) for obj in furniture
                       for s, entry in enumerate(eval_theme.written_slots(obj, lib))]
            for step in STEPS:
                pal = render_replaced(step_slots(step, written, theme), made, RENDERS / step / scene / f"{t}.png")
                rows[step].append(eval_theme.theme_distance(theme, pal))
        eval_theme.save_cache(cache)
        for step, values in rows.items():
            own[step] += values
        per_scene[scene] = {step: round(float(np.mean(v)), 2) for step, v in rows.items()}
        print(f"{scene}: {per_scene[scene]}", file=sys.stderr, flush=True)
    return {"own": {step: round(float(np.mean(v)), 2) for step, v in own.items()},
            "own_per_scene": per_scene, "themes": [label for label, _, _ in themes]}


def main(argv=None) -> int:
    parser = Parser(prog="python -m dev.eval.theme_costs", description=__doc__.split("\n")[0])
    parser.add_argument("--tuning", action="store_true", help="the tuning themes instead of the test themes")
    parser.add_argument("--report", type=Path, default=paths.REPORTS / "theme_costs.json")
    args = parser.parse_args(argv)
    themes = eval_theme.tuning_themes() if args.tuning else eval_theme.pick_themes()
    report = run(themes)
    files.write_json(args.report, report)
    print(f"own: {report['own']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
