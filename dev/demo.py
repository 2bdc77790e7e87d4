"""The demo: the sample room retextured to a colour theme and rendered with Cycles.

    .venv/bin/python -m dev.demo [--theme "#hex x5"] [--out out/demo.png] [--before]

Builds the sample living room (CC0 Sweet Home 3D models, samples/room), runs
"Retexture by Theme" on every object through the extension's own operator,
renders the result and prints where the image is. Then (--no-recommend to
skip) it builds the sample scene sharing the most categories with a database
scene record twice: once with "Recommend Scheme" from the theme
(out/demo_recommend.png), once colorized by that record with "Scene by
Example" (out/demo_by_example.png), both at --resolution and --samples; the
recommended room is also written beside the theme's swatches
(out/demo_recommend_theme.jpg).

    .venv/bin/python -m dev.demo --gallery [--out-dir docs/images]

renders the README's gallery instead: the five sample scenes recommended
from four themes (warm, saturated cool, pastel, dark) at the default theme
strength, 640x480, AgX, each with its theme's swatches along the bottom, as
JPEG (gallery_<scene>_<theme>.jpg).
"""

import sys
import time
from pathlib import Path

from dev import paths
from dev.args import Parser

ROOT = paths.ROOT
DEFAULT_THEME = "#264653 #2A9D8F #E9C46A #F4A261 #E76F51"
GALLERY_THEMES = {
    "warm": "#5E2C1E #A4502A #D98E4C #EBC592 #F4E6D0",
    "cool": "#03256C #1768AC #06BEE1 #2A9D8F #DDF3F5",
    "pastel": "#F7D6E0 #F2B5D4 #EFF7F6 #B2F7EF #7BDFF2",
    "dark": "#141414 #2B2D42 #4A4E69 #6D3B47 #9A8C98",
}
GALLERY_SIZE = (640, 480)
GALLERY_SAMPLES = 16
JPEG_QUALITY = 85
STRIP = 0.1  # the swatch strip's height, a share of the image


def main(argv=None):
    parser = Parser(description="Retexture the sample room to a theme and render it")
    parser.add_argument("--theme", default=DEFAULT_THEME, help="five hex colours")
    parser.add_argument("--out", default=str(ROOT / "out" / "demo.png"))
    parser.add_argument("--room", default=str(ROOT / "samples" / "room" / "room.json"))
    parser.add_argument("--resolution", type=int, nargs=2, default=(480, 320))
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--library", default="", help="a texture library folder (default: the bundled one)")
    parser.add_argument("--before", action="store_true", help="also render the room before retexturing")
    parser.add_argument("--no-recommend", action="store_true",
                        help="skip the recommended scheme / scene by example renders")
    parser.add_argument("--gallery", action="store_true",
                        help="render the README's gallery (five scenes x four themes) instead")
    parser.add_argument("--out-dir", default=str(ROOT / "docs" / "images"), help="where --gallery writes")
    parser.add_argument("--scenes", default="", help="--gallery: these sample scenes only (comma separated)")
    args = parser.parse_args(argv)
    if args.gallery:
        return gallery(Path(args.out_dir), [s for s in args.scenes.split(",") if s], args.seed)

    import bpy

    import furniture_colorizer as addon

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
        if not args.no_recommend:
            recommend_and_by_example(args, out.parent)
    finally:
        addon.unregister()


def _pick_scene_and_record():
    """(sample scene path, scene record id): the pair sharing the most categories (ties: the first by name)."""
    import json

    from furniture_colorizer.bridge import colorization

    db = colorization.get_database()
    best = None
    for path in paths.sample_rooms():
        cats = {o["category"] for o in json.loads(path.read_text())["objects"]}
        for record in sorted(db.scene_records.values(), key=lambda r: r.id):
            shared = len({db.image_objects[i].category for i in record.objects} & cats)
            if best is None or shared > best[0]:
                best = (shared, len(cats), path, record.id)
    return best


def _build(scene_path):
    import bpy

    from furniture_colorizer.bridge import scene_builder

    bpy.ops.wm.read_factory_settings(use_empty=True)
    objects = scene_builder.build_room(scene_path)
    for obj in bpy.context.view_layer.objects:
        obj.select_set(obj in objects)
    bpy.context.view_layer.objects.active = objects[0]
    bpy.ops.fcol.guess_object_categories()
    for obj in bpy.context.view_layer.objects:
        obj.select_set(False)  # nothing selected: the operators work on the whole scene
    return objects


def recommend_and_by_example(args, out_dir):
    """One sample scene recommended from the theme, and the same scene colorized by a scene record."""
    import bpy

    from furniture_colorizer.bridge import render

    start = time.perf_counter()
    shared, total, scene_path, record = _pick_scene_and_record()
    print(f"scheme demo: {scene_path.parent.name} ({total} categories), scene record {record} "
          f"({shared} shared)")
    _build(scene_path)
    settings = bpy.context.scene.fcol
    bpy.ops.fcol.theme_from_hex(codes=args.theme)
    settings.scheme_seed = args.seed
    bpy.ops.fcol.recommend_scheme()
    print(f"  recommended: {settings.scheme_summary}")
    recommended = render.render_still(out_dir / "demo_recommend.png", resolution=tuple(args.resolution),
                                      samples=args.samples)
    _build(scene_path)
    bpy.ops.fcol.scene_by_example(record=record)
    print(f"  by example: {bpy.context.scene.fcol.scene_summary}")
    by_example = render.render_still(out_dir / "demo_by_example.png", resolution=tuple(args.resolution),
                                      samples=args.samples)
    theme_strip = with_swatches(recommended, args.theme, out_dir / "demo_recommend_theme.jpg")
    print(f"recommended and by-example scenes in {time.perf_counter() - start:.1f} s")
    print(f"recommended beside the theme: {theme_strip.resolve()}")
    print(f"recommended scheme: {Path(recommended).resolve()}")
    print(f"colorized by example: {Path(by_example).resolve()}")


def with_swatches(render_path, theme: str, out: Path) -> Path:
    """The render with the theme's five colours as a strip along its bottom, as JPEG."""
    from PIL import Image, ImageDraw

    from furniture_colorizer.core.palette import parse_theme

    image = Image.open(render_path).convert("RGB")
    w, h = image.size
    strip = max(8, round(h * STRIP))
    canvas = Image.new("RGB", (w, h + strip), (255, 255, 255))
    canvas.paste(image, (0, 0))
    draw = ImageDraw.Draw(canvas)
    for k, colour in enumerate(parse_theme(theme)):
        rgb = tuple(int(round(float(c) * 255)) for c in colour)
        draw.rectangle([k * w // 5, h, (k + 1) * w // 5 - 1, h + strip - 1], fill=rgb)
    out.parent.mkdir(parents=True, exist_ok=True)
    canvas.save(out, "JPEG", quality=JPEG_QUALITY, optimize=True)
    return out


def look(scene) -> None:
    """What a designer would accept: AgX with a little less exposure, so the lit walls keep their colour."""
    scene.view_settings.view_transform = "AgX"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = -0.5


def gallery(out_dir: Path, scenes: list, seed: int = 0) -> int:
    """The five sample scenes x the four GALLERY_THEMES, recommended at the default strength and rendered."""
    import tempfile

    import bpy

    import furniture_colorizer as addon

    addon.register()
    try:
        from furniture_colorizer.bridge import render

        names = scenes or [p.parent.name for p in paths.sample_rooms()]
        with tempfile.TemporaryDirectory() as tmp:
            for scene_name in names:
                for kind, theme in GALLERY_THEMES.items():
                    start = time.perf_counter()
                    _build(paths.SCENES / scene_name / "scene.json")
                    settings = bpy.context.scene.fcol
                    assert bpy.ops.fcol.theme_from_hex(codes=theme) == {"FINISHED"}
                    settings.scheme_seed = seed
                    assert bpy.ops.fcol.recommend_scheme() == {"FINISHED"}
                    look(bpy.context.scene)
                    png = render.render_still(Path(tmp) / f"{scene_name}_{kind}.png", resolution=GALLERY_SIZE,
                                              samples=GALLERY_SAMPLES)
                    out = with_swatches(png, theme, out_dir / f"gallery_{scene_name}_{kind}.jpg")
                    print(f"{out} ({out.stat().st_size // 1024} KB, {time.perf_counter() - start:.0f} s)",
                          flush=True)
    finally:
        addon.unregister()
    return 0


if __name__ == "__main__":
    try:
        main()
    except Exception:
        import traceback

        traceback.print_exc()
        sys.exit(1)
