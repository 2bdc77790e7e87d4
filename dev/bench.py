"""Benchmarks that print numbers and write reports/bench.json (not timed tests).

    .venv/bin/python -m dev.bench [--out reports/bench.json] [--repeats 30] [--only palette,segment]
    .venv/bin/python -m dev.bench --cold [--runs 5]     (cold.*: dev/bench_cold.py)
    .venv/bin/python -m dev.bench --scale               (scale.*, apartment.*: dev/bench_scale.py)

palette_512_ms: median time of one palette of a 512x512 region of a real room
photo (COCO), the shipped extraction (K-means K=50 over a seeded pixel sample).
Beside it, in the same process, the baseline of K-means over every pixel, the
ratio between the two, and how far the sampled palette lies from the full one.

segment_cold_s / segment_cached_s, keyed by face count: segmenting a real
model of the library (the one nearest 2,000 and 20,000 triangles; 200,000 is
the largest models side by side) with the shipped classifiers: cold extracts
the features, cached finds them by the mesh's hash. Beside them, the exact
cost the sampling avoids: the local features of every face of the 20k model.

segment_evidence_20000_cold_s: `fcol_segment --json` of a real textured
Sweet Home 3D OBJ of about 20,000 faces, in process: the OBJ, its MTL and
its textures read as evidence, then segmented with no feature cache.
"""

import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from dev import files, paths
from dev.args import Parser
from furniture_colorizer.core import palette

PHOTOS = paths.PHOTOS / "coco_indoor" / "images"
BATCH_RUNNER = paths.ROOT / "cli" / "run.py"  # the shipped headless commands, run from the checkout


def _regions(count=5):
    """512x512 centre crops of real room photos, as float RGB."""
    from PIL import Image

    regions = []
    for path in sorted(PHOTOS.glob("*.jpg"))[:count]:
        image = Image.open(path).convert("RGB")
        scale = 512 / min(image.size)
        image = image.resize((max(512, round(image.width * scale)), max(512, round(image.height * scale))))
        left, top = (image.width - 512) // 2, (image.height - 512) // 2
        regions.append(np.asarray(image.crop((left, top, left + 512, top + 512)), dtype=np.float64) / 255.0)
    if not regions:
        raise SystemExit(f"no photos found in {PHOTOS}")
    return regions


def _median_ms(fn, regions, repeats):
    times = []
    for i in range(repeats):
        region = regions[i % len(regions)]
        start = time.perf_counter()
        fn(region)
        times.append((time.perf_counter() - start) * 1000)
    return statistics.median(times)


def bench_palette(repeats):
    regions = _regions()
    palette.extract_palette(regions[0])  # warm-up: imports and thread pools
    shipped = _median_ms(lambda r: palette.extract_palette(r, seed=0), regions, repeats)
    full = _median_ms(lambda r: palette.extract_palette(r, seed=0, max_samples=512 * 512), regions,
                      max(3, repeats // 10))
    gaps = []
    for region in regions:
        a = palette.extract_palette(region, seed=0)
        b = palette.extract_palette(region, seed=0, max_samples=512 * 512)
        gaps.append(palette.palette_distance(a.colors, b.colors, "lab") / palette.PALETTE_SIZE)
    return {
        "palette_512_ms": round(shipped, 2),
        "palette_512_all_pixels_ms": round(full, 2),
        "palette_512_speedup_vs_all_pixels": round(full / shipped, 2),
        "palette_512_sampled_vs_all_pixels_mean_lab_gap": round(float(np.mean(gaps)), 2),
    }


def _library_meshes():
    """(vertices, triangles, tri_component) of real models of about 2k, 20k and 200k triangles."""
    folder = paths.MODELS
    index = json.loads((folder / "index.json").read_text())["models"]
    sizes = {m["id"]: m["n_triangles"] for m in index}

    def load(model_id):
        with np.load(folder / f"{model_id}.npz", allow_pickle=False) as a:
            return a["vertices"].astype(np.float64), a["triangles"].astype(np.int64), a["tri_component"]

    out = {}
    for target in (2000, 20000):
        out[str(target)] = load(min(sizes, key=lambda i: abs(sizes[i] - target)))
    parts, total = [], 0
    for model_id in sorted(sizes, key=sizes.get, reverse=True):
        if total >= 200000:
            break
        parts.append(load(model_id))
        total += sizes[model_id]
    vertices, triangles, components, offset, shift = [], [], [], 0, 0
    for k, (v, t, c) in enumerate(parts):
        vertices.append(v + [3.0 * k, 0, 0])
        triangles.append(t + offset)
        components.append(c + shift)
        offset += len(v)
        shift += int(c.max()) + 1
    out["200000"] = (np.vstack(vertices), np.vstack(triangles), np.concatenate(components))
    return out


def bench_segment(repeats):
    from furniture_colorizer.core import mesh_features, segmentation

    classifiers = segmentation.ClassifierSet.load(paths.DATABASE / "segmentation")
    cold, cached, sizes = {}, {}, {}
    for key, (vertices, triangles, components) in _library_meshes().items():
        sizes[key] = len(triangles)
        runs = []
        for _ in range(3):
            cache = segmentation.FeatureCache(capacity=4)
            start = time.perf_counter()
            segmentation.segment(vertices, triangles, "chair", classifiers, cache=cache)
            runs.append(time.perf_counter() - start)
        cold[key] = round(statistics.median(runs), 4)
        runs = []
        for _ in range(repeats):
            start = time.perf_counter()
            segmentation.segment(vertices, triangles, "chair", classifiers, cache=cache)
            runs.append(time.perf_counter() - start)
        cached[key] = round(statistics.median(runs), 4)
    vertices, triangles, components = _library_meshes()["20000"]
    n = len(triangles)
    single = _single_piece(vertices, triangles, classifiers)
    every = mesh_features.FaceSample(np.arange(n), np.ones(n), components.astype(np.int64))
    start = time.perf_counter()
    mesh_features.local_features(vertices, triangles, every)
    exact = time.perf_counter() - start
    return {
        "segment_cold_s": cold,
        "segment_cached_s": cached,
        "segment_triangles": sizes,
        "segment_every_face_20000_s": round(exact, 4),
        "segment_every_face_vs_cold_20000": round(exact / cold["20000"], 2),
        **single,
    }


EVIDENCE_MODEL = Path("catalogs/Scopia/scopia/beige_sofa_2seats/beige_sofa_2seats.obj")  # 19,186 faces, 7 materials


def bench_segment_evidence(repeats):
    from furniture_colorizer.cli import segment as segment_command

    model = paths.SH3D / EVIDENCE_MODEL
    args = segment_command.parser().parse_args([str(model), "--category", "sofa", "--json"])
    runs, out = [], None
    for _ in range(3):
        start = time.perf_counter()
        out = segment_command.run(args)
        runs.append(time.perf_counter() - start)
    return {"segment_evidence_20000_cold_s": round(statistics.median(runs), 4),
            "segment_evidence_20000_faces": len(out["faces"]),
            "segment_evidence_20000_used": out["evidence"]["used"]}


def _single_piece(vertices, triangles, classifiers) -> dict:
    """The 20k model read as one connected piece (a merged export): its faces labelled by the per-face path."""
    from furniture_colorizer.core import roles, segmentation, single_piece

    faces = single_piece.FaceClassifierSet.load(paths.DATABASE / "face_labels", segmentation.feature_digest(),
                                                lambda c: roles.category(c).roles)
    one_piece = np.zeros(len(triangles), dtype=np.int64)
    runs, labels = [], 0
    for _ in range(3):
        cache = segmentation.FeatureCache(capacity=4)
        start = time.perf_counter()
        result = segmentation.segment(vertices, triangles, "chair", classifiers, tri_component=one_piece,
                                      cache=cache, face_classifiers=faces)
        runs.append(time.perf_counter() - start)
        labels = len(set(result.component_labels()))
    return {"segment_single_piece_20000_cold_s": round(statistics.median(runs), 4),
            "segment_single_piece_20000_labels": labels}


def bench_colorize(repeats):
    """Colorize by image on the sample room in the real Blender, features cached, no render.

    colorize_object_s: the sofa after a sofa image object. scene_by_example_s:
    14 objects, copies of the room's objects whose category the scene record
    sharing most of the room's categories shows, after that record. Each is the median of the
    runs after the first (which fills the feature cache); the first is beside it.
    """
    import bpy

    import furniture_colorizer as addon

    addon.register()
    from furniture_colorizer.bridge import database, scene_builder

    db = database.get_database()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    objects = scene_builder.build_room(paths.ROOT / "samples" / "room" / "room.json")
    for obj in objects:
        obj.fcol.category = obj.get("fcol_category", "NONE")
    categories = {o.fcol.category for o in objects}
    record = max(db.scene_records.values(),
                 key=lambda r: len(categories & {db.image_objects[i].category for i in r.objects}))
    shown = {db.image_objects[i].category for i in record.objects}
    # Every object of the benchmark scene has a counterpart: copies of the room's objects the record shows.
    followers = [o for o in objects if o.fcol.category in shown]
    for obj in [o for o in objects if o.fcol.category not in shown]:
        bpy.data.objects.remove(obj)
    objects = list(followers)
    bpy.context.view_layer.update()
    k = 0
    while len(objects) < 14:
        copy = followers[k % len(followers)].copy()
        copy.data = copy.data.copy()
        copy.location.x += 4.5 * (1 + k // len(followers))
        bpy.context.scene.collection.objects.link(copy)
        objects.append(copy)
        k += 1
    sofa = next((o for o in objects if o.fcol.category == "sofa"), objects[0])
    image = next(o for o in db.image_objects.values() if o.category == sofa.fcol.category and len(o.parts) >= 2)

    def timed(action, runs):
        times = []
        for _ in range(runs):
            start = time.perf_counter()
            assert action() == {"FINISHED"}
            times.append(time.perf_counter() - start)
        return round(times[0], 4), round(statistics.median(times[1:]), 4)

    def colorize_sofa():
        for obj in bpy.context.scene.objects:
            obj.select_set(obj == sofa)
        bpy.context.view_layer.objects.active = sofa
        return bpy.ops.fcol.colorize_by_image(image_object=image.id)

    first_object, one = timed(colorize_sofa, max(4, repeats // 5))
    first_scene, scene = timed(lambda: bpy.ops.fcol.scene_by_example(record=record.id), 4)
    followed = sum(1 for o in objects if o.fcol.colorized_by)
    addon.unregister()
    return {
        "colorize_object_s": one,
        "colorize_object_first_s": first_object,
        "scene_by_example_s": scene,
        "scene_by_example_first_s": first_scene,
        "scene_by_example_objects": len(objects),
        "scene_by_example_followed": followed,
    }


def _midpoint_subdivided(vertices, triangles, at_least):
    """Every triangle split into four at its edge midpoints, again until there are `at_least` of them."""
    while len(triangles) < at_least:
        edges = np.sort(np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]]), axis=1)
        unique, inverse = np.unique(edges, axis=0, return_inverse=True)
        ab, bc, ca = (len(vertices) + inverse.reshape(3, -1)).astype(np.int64)
        vertices = np.vstack([vertices, vertices[unique].mean(axis=1)])
        a, b, c = triangles.T
        triangles = np.vstack([np.stack(t, axis=1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
    return vertices, triangles


def bench_colorize_500k(repeats):
    """colorize_500k_s: Colorize by image of the sample sofa (samples/room, read as fcol_colorize reads it)
    midpoint-subdivided to 500k+ triangles, without UV maps, in the real Blender: app.colorize.by_image once
    (repeats unused), the mesh's features never seen (a cold feature cache), the database, classifiers and
    texture library loaded before as after any first action of a session. Beside it the mapping the result
    names and the face count."""
    import tempfile

    import bpy

    import furniture_colorizer as addon

    addon.register()
    from furniture_colorizer.app import colorize
    from furniture_colorizer.app.options import Options
    from furniture_colorizer.bridge import database, library, segment
    from furniture_colorizer.cli import scene
    from furniture_colorizer.core import segmentation

    sofa = scene.load(paths.ROOT / "samples" / "room" / "models" / "sofa2" / "sofa2.obj", category="sofa").objects[0]
    sofa.data.calc_loop_triangles()
    co = np.empty(len(sofa.data.vertices) * 3)
    sofa.data.vertices.foreach_get("co", co)
    tris = np.empty(len(sofa.data.loop_triangles) * 3, dtype=np.int64)
    sofa.data.loop_triangles.foreach_get("vertices", tris)
    vertices, triangles = _midpoint_subdivided(co.reshape(-1, 3), tris.reshape(-1, 3), 500_000)
    mesh = bpy.data.meshes.new("sofa 500k")
    mesh.vertices.add(len(vertices))
    mesh.vertices.foreach_set("co", vertices.astype(np.float32).ravel())
    mesh.loops.add(triangles.size)
    mesh.loops.foreach_set("vertex_index", triangles.astype(np.int32).ravel())
    mesh.polygons.add(len(triangles))
    mesh.polygons.foreach_set("loop_start", np.arange(0, triangles.size, 3, dtype=np.int32))
    mesh.polygons.foreach_set("loop_total", np.full(len(triangles), 3, dtype=np.int32))
    mesh.update()
    sofa.data = mesh
    image = next(o for o in sorted(database.get_database().image_objects.values(), key=lambda o: o.id)
                 if o.category == "sofa" and o.source == "render" and len(o.parts) >= 2)
    segment.get_classifiers(), library.get_library()
    with tempfile.TemporaryDirectory() as features:
        segment._cache = segmentation.FeatureCache(Path(features))  # cold: this mesh's features never seen
        start = time.perf_counter()
        result = colorize.by_image([sofa], image.id, Options())
        seconds = time.perf_counter() - start
        segment._cache = None
    addon.unregister()
    return {"colorize_500k_s": round(seconds, 3), "colorize_500k_faces": len(mesh.polygons),
            "colorize_500k_uv_mapping": result.reports[sofa.name]["uv_mapping"]}


def bench_recommend(repeats):
    """Recommend scheme's MRF on the sample scenes (samples/scenes), warm, no Blender.

    recommend_scene_s: per scene, the median of build_problem + sample (the
    shipped sampler, seed 0) for the scene's furniture nodes (every image
    object of the node's category is a state) and one theme, after a first
    run that fills the model's energy cache; the first run is beside it.
    """
    from furniture_colorizer.core import mrf
    from furniture_colorizer.core import scheme_model as sm
    from furniture_colorizer.core.database import Database

    db = Database.load(paths.DATABASE)
    model = sm.SchemeModel.load(paths.DATABASE / "scheme_model")
    have = {o.category for o in db.image_objects.values()}
    theme = np.array([[0.15, 0.27, 0.33], [0.16, 0.62, 0.56], [0.91, 0.77, 0.42], [0.96, 0.64, 0.38],
                      [0.91, 0.44, 0.32]])
    warm, first, nodes, states = {}, {}, {}, {}
    for path in paths.sample_rooms():
        scene = path.parent.name
        cats = [o["category"] for o in json.loads(path.read_text())["objects"] if o["category"] in have]

        def once():
            start = time.perf_counter()
            sp = sm.build_problem(model, db, cats, theme)
            mrf.sample(sp.problem, seed=0, top_k=10)
            return time.perf_counter() - start, sp

        model.clear_cache()
        first[scene], sp = once()
        warm[scene] = round(statistics.median(once()[0] for _ in range(max(1, repeats))), 4)
        first[scene] = round(first[scene], 4)
        nodes[scene] = len(cats)
        states[scene] = int(sum(len(s) for s in sp.states))
    return {
        "recommend_scene_s": warm,
        "recommend_scene_first_s": first,
        "recommend_scene_nodes": nodes,
        "recommend_scene_states": states,
    }


def bench_recommend_write(repeats):
    """Recommend Scheme as the panel runs it (app.recommend.recommend), in the real Blender, warm.

    recommend_write_scene_s: per sample scene (samples/scenes), the median over
    themes of the whole action at the default theme strength: build the MRF,
    sample it, plan every object (segmentation by the image object, swatches
    recoloured toward the adapted palettes), the walls and floor, and write it
    all; after a first run (feature cache, energies), which is beside it.
    Segment features and swatch image statistics are kept on disk across
    sessions (bridge/segment.py, bridge/materials.py): what an earlier
    session computed is not computed again.
    Themes: the first five presets after ncp-001, a new one each run so no
    plan is reused. recommend_write_scene_cpu_s: the same runs' median CPU
    time of this process; on a machine whose cores other work shares, the
    wall time of a run is up to 2-3 times that, the CPU time hardly moves.
    """
    import bpy

    import furniture_colorizer as addon

    addon.register()
    from furniture_colorizer import app
    from furniture_colorizer.app import recommend as app_recommend
    from furniture_colorizer.core import theme_presets
    from furniture_colorizer.bridge import scene_builder

    themes = [theme_presets.preset_theme(t["id"])["rgb"] for t in theme_presets.preset_themes()[:6]]
    warm, first, parts, cpu = {}, {}, {}, {}
    runs = max(3, min(repeats, len(themes) - 1))
    for path in paths.sample_rooms():
        scene = path.parent.name
        bpy.ops.wm.read_factory_settings(use_empty=True)
        objects = scene_builder.build_room(path)
        for obj in objects:
            obj.fcol.category = obj.get("fcol_category", "NONE")
        options = app.Options()

        def once(theme):
            start, start_cpu = time.perf_counter(), time.process_time()
            result = app_recommend.recommend([], [tuple(c) for c in theme], options, scene=bpy.context.scene)
            return time.perf_counter() - start, time.process_time() - start_cpu, result

        first[scene] = round(once(themes[0])[0], 4)
        times, cpu_times, timings = [], [], []
        for k in range(runs):
            seconds, cpu_seconds, result = once(themes[1 + k % (len(themes) - 1)])
            times.append(seconds)
            cpu_times.append(cpu_seconds)
            timings.append(result.timings)
        warm[scene] = round(statistics.median(times), 4)
        cpu[scene] = round(statistics.median(cpu_times), 4)
        parts[scene] = {k: round(statistics.median(t.get(k, 0.0) for t in timings), 4) for k in ("sample", "plan", "write")}
    addon.unregister()
    return {"recommend_write_scene_s": warm, "recommend_write_scene_first_s": first,
            "recommend_write_scene_parts_s": parts, "recommend_write_scene_cpu_s": cpu}


def bench_batch(repeats):
    """The batch command (`python cli/run.py fcol_batch`) on the five sample scenes (samples/scenes/*/scene.json), recommend mode, preset ncp-001.

    batch_scenes_per_min: scenes per minute of wall time of the whole command
    (Python + bpy start-up included), with --jobs 1 and --jobs 2, without
    renders and with 64x64 Cycles renders of 4 samples. batch_peak_rss_mb:
    the largest peak RSS any worker recorded. One run each (repeats unused).
    """
    import subprocess
    import tempfile

    scenes = [str(p) for p in paths.sample_rooms()]
    rates, peak = {}, 0.0
    for name, extra in (("jobs1", ["--jobs", "1"]), ("jobs2", ["--jobs", "2"]),
                        ("jobs1_render", ["--jobs", "1", "--render"]), ("jobs2_render", ["--jobs", "2", "--render"])):
        with tempfile.TemporaryDirectory() as out:
            command = [sys.executable, str(BATCH_RUNNER), "fcol_batch", *scenes, "--mode", "recommend",
                       "--theme", "ncp-001", "--out", out, "--resolution", "64", "64", "--render-samples", "4",
                       *extra]
            start = time.perf_counter()
            proc = subprocess.run(command, capture_output=True, text=True)
            wall = time.perf_counter() - start
            if proc.returncode != 0:
                raise SystemExit(f"batch {name} failed: {proc.stderr[-2000:]}")
            lines = [json.loads(x) for x in (Path(out) / "results.jsonl").read_text().splitlines() if x.strip()]
            peak = max([peak] + [r["peak_rss_mb"] for r in lines])
            rates[name] = round(len(scenes) / wall * 60, 1)
    return {"batch_scenes_per_min": rates, "batch_peak_rss_mb": peak}


BENCHES = {"palette": bench_palette, "segment": bench_segment, "colorize": bench_colorize,
           "recommend": bench_recommend, "recommend_write": bench_recommend_write, "batch": bench_batch,
           "colorize_500k": bench_colorize_500k, "segment_evidence": bench_segment_evidence}


def main(argv=None):
    parser = Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(paths.REPORTS / "bench.json"))
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--only", default=",".join(BENCHES), help="comma-separated: " + ", ".join(BENCHES))
    parser.add_argument("--cold", action="store_true", help="only the cold start, in fresh processes")
    parser.add_argument("--runs", type=int, default=5, help="fresh processes per --cold measurement (at least 5)")
    parser.add_argument("--scale", action="store_true", help="only how Recommend grows to 300 objects, fresh processes")
    args = parser.parse_args(argv)
    out = Path(args.out)
    report = json.loads(out.read_text()) if out.is_file() else {}
    results = {}
    if args.cold:
        from dev.bench_cold import bench_cold

        results.update(bench_cold(args.runs))
    if args.scale:
        from dev.bench_scale import bench_scale

        results.update(bench_scale())
    for name in [] if args.cold or args.scale else args.only.split(","):
        results.update(BENCHES[name](args.repeats))
    report.update(results)
    files.write_json(out, report, indent=2, sort_keys=True)
    for key, value in results.items():
        print(f"{key:50s} {value}")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
