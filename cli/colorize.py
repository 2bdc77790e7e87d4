"""fcol_colorize: colorize a model, a .blend or a scene description after an image object, a photo or a scene record.

    blender -b -c fcol_colorize ARGS                     (the installed extension)
    python cli/run.py fcol_colorize ARGS                 (a git checkout, the bpy module)

    ARGS: (--model X.obj|.glb|.gltf|.fbx --category C [--unit U] [--up AXIS] [--front AXIS]
           | --blend F.blend | --room scene.json)
          (--image-object ID | --photo P.jpg | --scene-record ID) [--category C]
          [--confirm] [--box X Y W H]
          [--render out.png [--before]] [--save out.blend] [--seed N] [--random] [--color-space lab|rgb] [--json]

--model imports one model file (OBJ, glTF or FBX, its material slots kept) as
an object of category C; its unit (cm, m, mm,
inch) is guessed from the category's usual size, its up axis (+x .. -z) from
the shape and that size, and the axis its front faces along from the shape
(core/orientation.py), each unless given (--unit, --up, --front, the file's
own axes), and the output says what was assumed. --blend and --room colorize the mesh
objects of category C (the panel's, or the "fcol_category" property), or for
--scene-record every object with a counterpart in the record. The actions
are the app's (colorize by image, from photo, scene by example); --json
prints its result (per object and part the reference palette, the chosen
swatch, its distance and the alternatives) with the scene and output paths.
With --photo, --box X Y W H says where the object is (pixels of the photo,
from its top left corner), and --confirm (or --use-anyway) colorizes even
when the model's outline fits the photo's object under the threshold, as the
panel's Use Anyway does; the result then says so.

--save and --render are checked before any work (their folder must exist and
take a new file, the file must not be read-only) and written whole or not at all.
Exit status: 0 done, 2 a request that cannot be served (one "error:" line).
"""

from __future__ import annotations

import time
from pathlib import Path

from . import args as cli_args
from .output import run_command


def parser():
    p = cli_args.Parser(prog="fcol_colorize", description=__doc__.split("\n\n")[0])
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--model", type=Path, help="a model file: .obj, .glb, .gltf or .fbx (needs --category)")
    source.add_argument("--blend", type=Path)
    source.add_argument("--room", type=Path, help="a scene description such as samples/room/room.json")
    reference = p.add_mutually_exclusive_group(required=True)
    reference.add_argument("--image-object")
    reference.add_argument("--photo", type=Path)
    reference.add_argument("--scene-record")
    p.add_argument("--category", type=cli_args.furniture_category)
    cli_args.add_photo_options(p)
    p.add_argument("--unit", choices=("cm", "m", "mm", "inch"), help="the model file's unit (default: guessed)")
    cli_args.add_orientation_options(p)
    p.add_argument("--render", type=Path)
    p.add_argument("--before", action="store_true", help="with --render, also render <name>_before.png first")
    p.add_argument("--save", type=Path)
    cli_args.add_render_options(p)
    cli_args.add_choice_options(p)
    p.add_argument("--json", action="store_true")
    return p


def parse(argv):
    p = parser()
    args = p.parse_args(argv)
    if args.model and not args.category:
        p.error("--model needs --category")
    if not args.scene_record and not args.category:
        p.error("--image-object and --photo need --category")
    if args.before and not args.render:
        p.error("--before needs --render")
    if (args.confirm or args.box) and not args.photo:
        p.error(f"{'--confirm' if args.confirm else '--box'} needs --photo")
    cli_args.check_box_size(p, args)
    return args


def targets(args, loaded) -> list:
    from ..core.errors import ColorizerError
    from . import scene

    if args.scene_record:
        return loaded.objects
    found = scene.categorised(loaded.objects, args.category)
    if not found:
        raise ColorizerError(f"{Path(loaded.source).name} has no mesh object of category {args.category} "
                             "(set categories in the panel or obj['fcol_category'])")
    return found


def render(args, objects, path: Path) -> str:
    import bpy

    from ..bridge import render as bridge_render

    from .writable import write_whole

    if bpy.context.scene.camera is None:
        bridge_render.frame_objects(objects)
    write_whole(path, lambda partial: bridge_render.render_still(
        partial, engine=args.engine, resolution=tuple(args.resolution), samples=args.render_samples, quiet=True))
    return str(path)


def run(args) -> dict:
    import shutil
    import tempfile

    from ..app import colorize
    from ..app.options import box_corners
    from . import scene, writable

    writable.check_output_options(args)  # before any work: a result that cannot be written is not worth making
    before = args.render.with_name(args.render.stem + "_before" + args.render.suffix) if args.before else None
    if before is not None:
        writable.check_writable(before, "--before")
    start = time.perf_counter()
    options = cli_args.options_from(args)
    loaded = scene.load(args.model or args.blend or args.room, category=args.category, unit=args.unit, up=args.up,
                        front=args.front)
    objects = targets(args, loaded)
    extra = {"scene": loaded.as_json(), "load_s": round(time.perf_counter() - start, 3)}
    with tempfile.TemporaryDirectory(prefix="fcol-before-") as held:
        # The "before" image is rendered before the action, and put in place only after it: a refused
        # action writes nothing.
        held_before = render(args, objects, Path(held) / before.name) if before is not None else None
        if args.image_object:
            result = colorize.by_image(objects, args.image_object, options)
        elif args.photo:
            result = colorize.from_photo(objects, args.photo, options, box=box_corners(args.box),
                                         confirm=args.confirm)
        else:
            result = colorize.scene_by_example(objects, args.scene_record, options)
        if held_before is not None:
            extra["render_before"] = str(writable.write_whole(
                before, lambda partial: shutil.copyfile(held_before, partial)))
    if args.save:
        writable.save_blend(args.save)
        extra["saved"] = str(args.save)
    if args.render:
        extra["render"] = render(args, objects, args.render)
    return {**result.as_json(), **extra}


def print_text(out: dict) -> None:
    units = out["scene"].get("units")
    if units:
        print(f"model read as {units['reason']}")
    print(out["message"])
    for name, report in out["reports"].items():
        print(f"{name}: {report.get('image_object')}")
        for part in report.get("parts", []):
            print(f"  {'+'.join(part.get('roles', [])):32s} {part.get('swatch') or 'flat colour'}"
                  f"  distance {part.get('distance')}")
    for notice in out["notices"]:
        print(f"note: {notice['text']}")
    for key in ("render_before", "render", "saved"):
        if key in out:
            print(f"{key.replace('_', ' ')}: {out[key]}")


def main(argv) -> int:
    """The command: argv is what follows `fcol_colorize` on the command line."""
    return run_command(parse, run, print_text, argv)
