"""fcol_recommend: recommend colour schemes for a scene from a five-colour theme (the paper's MRF).

    blender -b -c fcol_recommend SCENE --theme THEME [options]            (the installed extension)
    python cli/run.py fcol_recommend SCENE --theme THEME [options]        (a git checkout, the bpy module)

SCENE: a .blend or a scene description (samples/scenes/*/scene.json).
THEME: five hex codes ("#264653 #2A9D8F #E9C46A #F4A261 #E76F51", commas or
semicolons work too) or a preset id (ncp-001 ... ncp-100). The app's action
keeps --samples ranked schemes and applies the best; --apply K applies the
K-th instead (1 the best). --save writes the .blend, --render a still.
--json prints the app's result (every sample's energy and choice, per object
and part the swatch) with the scene and output paths. Exit status: 0 done,
2 a request that cannot be served (one "error:" line).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from . import args as cli_args
from .output import run_command


def theme_strength(value: str) -> float:
    """A theme strength: a number from 0 (the paper's pure retrieval) to 1 (parts on the theme colours)."""
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{value!r} is not a number from 0 to 1") from None
    if not math.isfinite(number) or not 0.0 <= number <= 1.0:
        raise argparse.ArgumentTypeError(f"{value} is not from 0 to 1")
    return number


def add_theme_strength(p) -> None:
    from ..core.theme_adapt import DEFAULT_STRENGTH

    p.add_argument("--theme-strength", type=theme_strength, default=DEFAULT_STRENGTH, metavar="FLOAT",
                   help="how far recolourable parts, walls and floors move toward the theme, 0-1 (0: the "
                        f"paper's retrieval; default {DEFAULT_STRENGTH:g})")


def parser():
    p = cli_args.Parser(prog="fcol_recommend", description=__doc__.split("\n\n")[0])
    p.add_argument("scene", type=Path, help="a .blend or a scene.json")
    p.add_argument("--theme", required=True, help="five hex codes or a preset id")
    p.add_argument("--samples", type=cli_args.positive, default=10, help="ranked schemes kept")
    p.add_argument("--apply", type=cli_args.positive, default=1, help="which ranked scheme to apply (1 the best)")
    p.add_argument("--beta", type=float, default=1.0, help="weight of the pairwise term E_S")
    p.add_argument("--gamma", type=float, default=10.0, help="weight of the theme term E_C")
    add_theme_strength(p)
    p.add_argument("--save", type=Path)
    p.add_argument("--render", type=Path)
    cli_args.add_render_options(p, resolution=(480, 320))
    cli_args.add_choice_options(p)
    p.add_argument("--json", action="store_true")
    return p


def run(args) -> dict:
    import bpy

    from ..app import recommend
    from .colorize import render
    from . import scene, writable
    from .theme import theme_colors

    writable.check_output_options(args)  # before any work
    theme, given = theme_colors(args.theme)
    options = cli_args.options_from(args, scheme_beta=args.beta, scheme_gamma=args.gamma, scheme_count=args.samples,
                                   theme_strength=args.theme_strength)
    loaded = scene.load(args.scene)
    result = recommend.recommend(loaded.objects, theme, options, scene=bpy.context.scene)
    out = {**result.as_json(), "scene": loaded.as_json(), "theme": given}
    if args.apply > 1:
        applied = recommend.apply_sample(bpy.context.scene, args.apply - 1, options)
        out.update(changed=applied.changed, reports=applied.reports, message=result.message + "; " + applied.message)
        out["data"] = {**out["data"], "applied": args.apply - 1}
    if args.save:
        writable.save_blend(args.save)
        out["saved"] = str(args.save)
    if args.render:
        out["render"] = render(args, scene.categorised(loaded.objects), args.render)
    return out


def print_text(out: dict) -> None:
    print(out["message"])
    for i, sample in enumerate(out["data"]["samples"], 1):
        mark = "*" if i - 1 == out["data"]["applied"] else " "
        terms = "  ".join(f"{k} {v:.1f}" for k, v in sample["terms"].items())
        print(f"{mark} {i:2d}  E {sample['energy']:.1f}  {terms}")
    for notice in out["notices"]:
        print(f"note: {notice['text']}")
    for key in ("saved", "render"):
        if key in out:
            print(f"{key}: {out[key]}")


def main(argv) -> int:
    """The command: argv is what follows `fcol_recommend` on the command line."""
    return run_command(parser().parse_args, run, print_text, argv)
