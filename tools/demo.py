"""The demo: the sample room retextured to a colour theme and rendered with Cycles.

    .venv/bin/python tools/demo.py [--theme "#hex x5"] [--out out/demo.png] [--before]
    blender -b --python-exit-code 1 --python tools/demo.py -- [same options]

Builds the sample living room (CC0 Sweet Home 3D models, samples/room), runs
"Retexture by Theme" on every object through the extension's own operator,
renders the result and prints where the image is.
"""

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import package  # noqa: E402

ROOT = package.ROOT
DEFAULT_THEME = "#264653 #2A9D8F #E9C46A #F4A261 #E76F51"


def script_args(argv):
    """Arguments after `--` when run inside Blender, else all of them."""
    return argv[argv.index("--") + 1:] if "--" in argv else argv[1:]


def main(argv=None):
    parser = argparse.ArgumentParser(description="Retexture the sample room to a theme and render it")
    parser.add_argument("--theme", default=DEFAULT_THEME, help="five hex colours")
    parser.add_argument("--out", default=str(ROOT / "out" / "demo.png"))
    parser.add_argument("--room", default=str(ROOT / "samples" / "room" / "room.json"))
    parser.add_argument("--resolution", type=int, nargs=2, default=(480, 320))
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--library", default="", help="a texture library folder (default: the bundled one)")
    parser.add_argument("--before", action="store_true", help="also render the room before retexturing")
    args = parser.parse_args(script_args(sys.argv if argv is None else argv))

    import bpy

    addon = package.load()
    addon.register()
    try:
        from furniture_colorizer.bridge import render, scene_builder

        start = time.perf_counter()
        bpy.ops.wm.read_factory_settings(use_empty=True)
        objects = scene_builder.build_room(args.room)
        out = Path(args.out)
        if args.before:
            before = out.with_name(out.stem + "_before" + out.suffix)
            render.render_still(before, resolution=tuple(args.resolution), samples=args.samples)
            print(f"before: {before}")
        settings = bpy.context.scene.fcol
        settings.seed = args.seed
        settings.library_path = args.library
        bpy.ops.fcol.theme_from_hex(codes=args.theme)
        for obj in bpy.context.view_layer.objects:
            obj.select_set(obj in objects)
        bpy.context.view_layer.objects.active = objects[0]
        bpy.ops.fcol.retexture_by_theme()
        for obj in objects:
            for entry, slot in zip(obj.fcol.slots, obj.material_slots):
                print(f"  {obj.name:16s} {entry.category:10s} {slot.material.name}")
        prepared = time.perf_counter() - start
        render.render_still(out, resolution=tuple(args.resolution), samples=args.samples)
        total = time.perf_counter() - start
        print(f"room built and retextured in {prepared:.1f} s, rendered in {total - prepared:.1f} s")
        print(f"rendered room: {out.resolve()}")
    finally:
        addon.unregister()


if __name__ == "__main__":
    try:
        main()
    except Exception:
        import traceback

        traceback.print_exc()
        sys.exit(1)
