"""Rooms that follow the user's theme, measured on rendered pixels: `make eval-theme`.

    .venv/bin/python -m dev.eval.theme [--themes 20] [--scenes living_room,...] [--strengths 0.5,0.75]
        [--strength-every 2] [--pick 0,4,8] [--theme-weight 4]
        [--report reports/theme.json] [--sheet reports/theme_sheet.png]

Test set: the five sample scenes (samples/scenes/*/scene.json, built with
bridge.scene_builder.build_room) x 20 themes of adobe_color_themes.json in
the shared data (never database/themes/presets.json, which come from
nice_color_palettes): the first themes in file order (each one once: the
file holds some themes twice) that are saturated
cool (mean chroma >= 30, mean hue 120-320 degrees: teal, green, blue,
violet), pastel (mean L >= 75, chroma 10-35), dark (mean L <= 35), then any
others, COOL / PASTEL / DARK / OTHER of each.

Methods, each applied to the whole scene from its original materials:
  no_theme            Recommend with gamma 0 (E_D + beta E_S): the theme plays no part (one per scene)
  paper               Recommend as the paper does: gamma 10, theme strength 0 (pure retrieval)
  retexture_by_theme  app.retexture.retexture over the scene (every slot the swatch nearest a theme colour)
  adapted             Recommend with gamma 10 and the default theme strength (core/theme_adapt.py)
and --strengths: adapted at other strengths, the measurement behind the default, on every
--strength-every-th theme (2: ten of the twenty), beside the others on the same themes.

Each result is rendered with Cycles (RENDER size, SAMPLES samples) with the
furniture only (walls and floor hidden, transparent film), calibrated so
that a rendered colour is the written one: the scene's lamps off, a uniform
white world of strength 1, the Standard view transform at exposure 0 (the
scene's own lights over-expose: a rug written #A7A17C rendered #EBE3B3).
The palette of the rendered furniture pixels (alpha > 0) is
core.palette.extract_palette's. Renders are cached (.cache/theme_eval,
keyed by the render settings, the code and swatches they are rendered with,
and every furniture material, material index and UV as written), so a state
met again, or a second run, is not rendered again. The report records digests
of what decides the figures (`inputs`: the code, the segmentation classifiers,
the scheme model, the database) and, in `reproducible`, whether this run's
inputs, figures and renders equal those of the report it replaced.
Figures per method, means over scenes x themes:
  own           equation 7 without 1/Z, CIELAB: sum_k min_j ||theme_k - render_j||
  other         the same render's mean distance to the other themes of the test set
  specificity   own / other (the ratio of the means; per render beside it)
  plausibility  mean log-likelihood of each object's written palette under its category's data
                GMMs (-E_D per object); a written palette is the five heaviest colours of the
                object's materials as written (recoloured swatches' written colours, by area)
  natural_ok    share of natural slots (not recolourable: wood, stone, metal, ...) whose written
                colour lies in its category's gamut (core.textures.in_natural_gamut)
  time          adapted: recommend + plan + write per scene (app.recommend.recommend), warm,
                median of WARM_RUNS themes after a warm-up run
The paper's palette is one K-means run (seed 0); `seed_spread` gives own and
specificity of the main methods with the same renders' palettes from four
other K-means starts (SPREAD_SEEDS), and at how many of the five seeds each
check holds: a figure that moves by more than a difference between methods
between seeds does not tell them apart.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from dev import files, paths
from dev.args import Parser

COMMAND = "make eval-theme"
REPORT = paths.REPORTS / "theme.json"
SHEET = paths.REPORTS / "theme_sheet.png"
RENDERS = paths.CACHE / "theme_eval"
SCENES = ("living_room", "bedroom", "dining_room", "office", "meeting_room")
THEME_FILE = "adobe_color_themes.json"
COOL, PASTEL, DARK, OTHER = 8, 4, 4, 4
TUNING = {"cool": COOL, "pastel": PASTEL, "dark": DARK, "other": OTHER}
RENDER = (80, 60)
SAMPLES = 8
# Cycles' settings of every measuring render besides its size and samples (the denoiser is used where
# this Blender has it, which the render key records).
CYCLES = {"device": "CPU", "use_adaptive_sampling": False, "max_bounces": 4, "diffuse_bounces": 2,
          "glossy_bounces": 1, "transmission_bounces": 4}
WORLD_STRENGTH = 1.0
WARM_RUNS = 3
METHODS = ("no_theme", "paper", "retexture_by_theme", "adapted")
SHEET_THEMES = 4
# K-means seeds of the render palette besides the paper's single run (seed 0): the same pixels give another
# palette with another start, and the figures of every seed show how far that alone moves them.
SPREAD_SEEDS = (1, 2, 3, 4)
TARGETS = "specificity <= 0.5; own <= retexture_by_theme's, <= 0.5 x no_theme's, < paper's; " \
          "plausibility > retexture_by_theme's; natural_ok = 1.0; time < 0.3 s per scene"


# --- themes ---------------------------------------------------------------------------------------------

def theme_kind(rgb: np.ndarray) -> str:
    from furniture_colorizer.core.palette import srgb_to_lab

    lab = srgb_to_lab(rgb)
    chroma = np.hypot(lab[:, 1], lab[:, 2])
    mean_l, mean_c = float(lab[:, 0].mean()), float(chroma.mean())
    hue = float(np.degrees(np.arctan2(lab[:, 2].mean(), lab[:, 1].mean())) % 360)
    if mean_c >= 30 and 120 <= hue <= 320:
        return "cool"
    if mean_l >= 75 and 10 <= mean_c <= 35:
        return "pastel"
    if mean_l <= 35:
        return "dark"
    return "other"


def pick_themes(folder: Path = paths.PALETTES, want=None, skip=()) -> list:
    """[(label, kind, (5, 3) sRGB)]: the test themes (see the module docstring); with `want` ({kind: count})
    and `skip` (labels), that many others of each kind."""
    from furniture_colorizer.core.palette import parse_hex

    entries = json.loads((folder / THEME_FILE).read_text(encoding="utf-8"))
    want = want or {"cool": COOL, "pastel": PASTEL, "dark": DARK, "other": OTHER}
    got = {k: [] for k in want}
    colours_of = [tuple(c.upper() for c in (e["colors"] if isinstance(e, dict) else e)) for e in entries]
    # The file holds some themes twice under two entries: a copy would count one theme twice, and a
    # skipped theme's copy would let a test theme into the tuning set.
    seen = {colours_of[i] for i in range(len(entries)) if f"{THEME_FILE}[{i}]" in skip}
    for i, e in enumerate(entries):
        if f"{THEME_FILE}[{i}]" in skip or colours_of[i] in seen:
            continue
        colors = e["colors"] if isinstance(e, dict) else e
        if len(colors) != 5:
            continue
        rgb = np.array([parse_hex(c) for c in colors])
        if len({tuple(np.round(c, 3)) for c in rgb}) < 5:
            continue  # the bad-input tests cover themes of repeated colours
        seen.add(colours_of[i])
        kind = theme_kind(rgb)
        if len(got[kind]) < want[kind]:
            got[kind].append((f"{THEME_FILE}[{i}]", kind, rgb))
        if all(len(got[k]) == want[k] for k in want):
            break
    return [t for k in ("cool", "pastel", "dark", "other") for t in got[k]]


def tuning_themes() -> list:
    """As many themes of each kind as the test set has, from the same file, none of them a test theme:
    what a constant of the adaptation is chosen on, so the test themes only ever measure."""
    return pick_themes(want=TUNING, skip={label for label, _, _ in pick_themes()})


def theme_distance(theme: np.ndarray, palette: np.ndarray) -> float:
    from furniture_colorizer.core.palette import palette_distances

    return float(palette_distances(np.asarray(theme), np.asarray(palette)[None], "lab")[0])


# --- the scene ------------------------------------------------------------------------------------------

def build_scene(scene: str):
    import bpy

    from furniture_colorizer.bridge import scene_builder

    bpy.ops.wm.read_factory_settings(use_empty=True)
    objects = scene_builder.build_room(paths.SCENES / scene / "scene.json")
    for obj in objects:
        obj.fcol.category = obj["fcol_category"]
    sc = bpy.context.scene
    calibrate(sc)
    furniture = [o for o in objects if o.fcol.category not in ("wall", "floor")]
    for o in objects:
        o.hide_render = o not in furniture
    return objects, furniture


def calibrate(scene) -> None:
    """Light the measuring render so that a rendered colour is the written one: no lamps, a uniform
    white world of strength WORLD_STRENGTH (a diffuse surface of albedo c then renders c, less its
    own occlusion), the Standard view transform at exposure 0 (linear to sRGB, no tone curve)."""
    import bpy

    for obj in scene.objects:
        if obj.type == "LIGHT":
            obj.hide_render = True
    world = bpy.data.worlds.new("uniform white")
    if bpy.app.version < (5, 0, 0):
        world.use_nodes = True
    background = world.node_tree.nodes["Background"]
    background.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    background.inputs["Strength"].default_value = WORLD_STRENGTH
    scene.world = world
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    scene.render.film_transparent = True


def render_palette(path: Path) -> tuple:
    """Render the scene camera to `path` (RGBA PNG); (palette colours (5, 3), weights, visible pixels)."""
    import bpy

    from furniture_colorizer.bridge import render as bridge_render
    from furniture_colorizer.core.palette import extract_palette

    scene = bpy.context.scene
    r = scene.render
    r.engine = "CYCLES"
    r.resolution_x, r.resolution_y = RENDER
    r.resolution_percentage = 100
    r.image_settings.file_format = "PNG"
    r.image_settings.color_mode = "RGBA"
    r.filepath = str(path)
    r.use_file_extension = False
    cycles = scene.cycles
    cycles.samples = SAMPLES
    cycles.use_denoising = bridge_render._has_oidn()
    for name, value in CYCLES.items():
        setattr(cycles, name, value)
    path.parent.mkdir(parents=True, exist_ok=True)
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(str(path), check_existing=False)
    try:
        px = np.empty(len(image.pixels), dtype=np.float32)
        image.pixels.foreach_get(px)
        px = px.reshape(-1, 4).astype(np.float64)
    finally:
        bpy.data.images.remove(image)
    visible = px[px[:, 3] > 0, :3]
    pal = extract_palette(visible, seed=0)
    return pal.colors, pal.weights, int(len(visible))


def seed_palettes(path: Path) -> list:
    """The render's palette with each of SPREAD_SEEDS' K-means starts, [(5, 3)]."""
    import bpy

    from furniture_colorizer.core.palette import extract_palette

    image = bpy.data.images.load(str(path), check_existing=False)
    try:
        px = np.empty(len(image.pixels), dtype=np.float32)
        image.pixels.foreach_get(px)
    finally:
        bpy.data.images.remove(image)
    px = px.reshape(-1, 4).astype(np.float64)
    visible = px[px[:, 3] > 0, :3]
    return [extract_palette(visible, seed=seed).colors.tolist() for seed in SPREAD_SEEDS]


def written_slots(obj, lib):
    """[(category, area, colours (n, 3), weights (n,))] of the object's material slots as written."""
    from furniture_colorizer.bridge import materials, mesh, slots
    from furniture_colorizer.core import recolour
    from furniture_colorizer.core.palette import parse_hex

    entries = slots.sync_slots(obj)
    areas = mesh.slot_areas(obj)
    tint_key = getattr(materials, "TINT", "fcol_tint")
    out = []
    for s, slot in enumerate(obj.material_slots):
        mat = slot.material
        category = entries[s].category if s < len(entries) else "paint"
        swatch = lib.by_id.get(mat.get(materials.SWATCH_ID, "")) if mat is not None else None
        if swatch is not None:
            category = swatch.category
            tint = mat.get(tint_key)
            colours = (recolour.recolour_palette(swatch.palette, parse_hex(tint), category) if tint
                       else np.asarray(swatch.palette.colors))
            # The written colour: the tint (the texture's mean albedo as written), else the swatch's mean.
            written = parse_hex(tint) if tint else recolour.palette_mean(swatch.palette.colors, swatch.palette.weights)
            out.append((category, float(areas[s]), np.asarray(colours), np.asarray(swatch.palette.weights), written))
        else:
            colour = slots.slot_color(mat)
            colour = np.full(3, 0.5) if colour is None else np.clip(np.asarray(colour)[:3], 0, 1)
            out.append((category, float(areas[s]), colour[None], np.ones(1), colour))
    return out


def written_palette(entries) -> np.ndarray:
    colours, weights = [], []
    for _, area, cs, ws, _ in entries:
        total = max(float(np.sum(ws)), 1e-9)
        for c, w in zip(cs, ws):
            colours.append(np.asarray(c, dtype=np.float64))
            weights.append(area * float(w) / total)
    order = np.argsort(-np.asarray(weights), kind="stable")[:5]
    picked = [colours[i] for i in order]
    return np.stack([picked[k % len(picked)] for k in range(5)])


def measure_written(furniture, lib, model) -> dict:
    """Plausibility (-E_D per object of its written palette) and the natural slots' gamut check."""
    from furniture_colorizer.core import materials as core_materials
    from furniture_colorizer.core import textures
    from furniture_colorizer.core.palette import srgb_to_lab

    lls, natural, inside = [], 0, 0
    for obj in furniture:
        entries = written_slots(obj, lib)
        cat = obj.fcol.category
        if cat in model.data:
            pal = written_palette(entries)
            lls.append(-float(model.data_energy(cat, srgb_to_lab(pal)[None])[0]))
        for category, area, _, _, written in entries:
            if area <= 0 or core_materials.category(category).recolourable:
                continue
            natural += 1
            inside += bool(textures.in_natural_gamut(category, written, lib))
    return {"plausibility": float(np.mean(lls)) if lls else None, "natural_slots": natural, "natural_inside": inside}


# --- the render cache ----------------------------------------------------------------------------------

# What a render shows besides the written materials' names: the shader's nodes, the UV projection, the
# recolouring formulas and the swatch images (named by the library's index). A cached render made under
# other code or swatches is another state: without them in the key, a run after a change to any of these
# read renders of the old code and its figures differed from those of a fresh run.
RENDER_INPUTS = ("bridge/materials.py", "bridge/uv.py", "core/recolour.py", "core/materials.py", "core/palette.py",
                 "database/textures/library.json")
# What decides what is written (the code, the classifiers that say what a part is, the scheme model, the
# database), recorded in the report: two reports of equal inputs have equal figures, and two reports whose
# figures differ show which of these changed between them.
DECISION_INPUTS = ("core", "bridge", "app", "database/segmentation", "database/face_labels", "database/scheme_model",
                   "database/image_objects.json", "database/overrides")


def files_digest(names) -> str:
    """A digest of the files (a folder: every file in it, by name) under the repository root."""
    h = hashlib.sha1()
    for name in names:
        path = paths.ROOT / name
        found = (sorted(p for p in path.rglob("*") if p.is_file() and "__pycache__" not in p.parts
                        and p.suffix != ".pyc") if path.is_dir() else [path])
        for p in found:
            h.update(str(p.relative_to(paths.ROOT)).encode() + b"\0")
            h.update(p.read_bytes() if p.is_file() else b"missing")
    return h.hexdigest()[:16]


_render_inputs: list = []


def state_key(scene: str, furniture) -> str:
    """A digest of what the measuring render sees: the render settings, the code and swatches it renders
    with (RENDER_INPUTS), the scene, and every furniture object's materials as written (names carry the
    swatch and its tint), polygons' material indices and UV coordinates."""
    import bpy

    from furniture_colorizer.bridge import render as bridge_render

    if not _render_inputs:
        _render_inputs.append(files_digest(RENDER_INPUTS))
    h = hashlib.sha1(json.dumps([scene, RENDER, SAMPLES, CYCLES, bridge_render._has_oidn(), WORLD_STRENGTH,
                                 bpy.app.version_string, _render_inputs[0]]).encode())
    for obj in sorted(furniture, key=lambda o: o.name):
        h.update(obj.name.encode())
        for slot in obj.material_slots:
            h.update(b"|" + (slot.material.name.encode() if slot.material else b"-"))
        indices = np.empty(len(obj.data.polygons), dtype=np.int32)
        obj.data.polygons.foreach_get("material_index", indices)
        h.update(indices.tobytes())
        for layer in obj.data.uv_layers:
            uv = np.empty(len(layer.data) * 2, dtype=np.float32)
            layer.data.foreach_get("uv", uv)
            h.update(layer.name.encode() + uv.tobytes())
    return h.hexdigest()[:16]


def load_cache() -> dict:
    try:
        return json.loads((RENDERS / "cache.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def save_cache(cache: dict) -> None:
    files.write_json(RENDERS / "cache.json", cache)


def cached_render(cache: dict, scene: str, furniture) -> tuple:
    """(palette (5, 3), weights, visible pixels, path) of the furniture as written: rendered once per state."""
    key = state_key(scene, furniture)
    path = RENDERS / scene / f"{key}.png"
    found = cache.get(key)
    if found is None or not path.is_file():
        pal, weights, visible = render_palette(path)
        found = {"palette": np.asarray(pal).tolist(), "weights": np.asarray(weights).tolist(), "visible": visible}
        cache[key] = found
    if found.get("seeds") != list(SPREAD_SEEDS):
        found["seed_palettes"], found["seeds"] = seed_palettes(path), list(SPREAD_SEEDS)
    return np.asarray(found["palette"]), np.asarray(found["weights"]), int(found["visible"]), path


def cached_seed_palettes(cache: dict, path: Path) -> list:
    """SPREAD_SEEDS' palettes of a render cached_render returned (its file is named by its state)."""
    return [np.asarray(p) for p in cache[path.stem]["seed_palettes"]]


# --- one method ---------------------------------------------------------------------------------------

def restore(objects) -> None:
    from furniture_colorizer.app import retexture as app_retexture

    app_retexture.restore(objects)


def apply_method(method: str, objects, theme, strength: float) -> tuple:
    """Apply a method to the scene from its original materials: (seconds, the action's timings by stage)."""
    import bpy

    from furniture_colorizer import app
    from furniture_colorizer.app import recommend as app_recommend
    from furniture_colorizer.app import retexture as app_retexture

    restore(objects)
    theme = [tuple(float(v) for v in c) for c in theme]
    clock = time.perf_counter()
    if method == "retexture_by_theme":
        result = app_retexture.retexture(objects, theme, app.Options())
    else:
        options = {"no_theme": app.Options(scheme_gamma=0.0, theme_strength=0.0),
                   "paper": app.Options(theme_strength=0.0)}.get(method, app.Options(theme_strength=strength))
        result = app_recommend.recommend([], theme, options, scene=bpy.context.scene)
    return time.perf_counter() - clock, dict(getattr(result, "timings", {}) or {})


def summarise(rows: list, themes: list) -> dict:
    own = [r["own"] for r in rows]
    other = [r["other"] for r in rows]
    plaus = [r["plausibility"] for r in rows if r["plausibility"] is not None]
    natural = sum(r["natural_slots"] for r in rows)
    inside = sum(r["natural_inside"] for r in rows)
    return {"own": round(float(np.mean(own)), 2), "other": round(float(np.mean(other)), 2),
            "specificity": round(float(np.mean(own) / np.mean(other)), 4),
            "specificity_per_render": round(float(np.mean([a / b for a, b in zip(own, other)])), 4),
            "plausibility": round(float(np.mean(plaus)), 2) if plaus else None,
            "natural_ok": round(inside / natural, 4) if natural else 1.0, "natural_slots": natural,
            "cases": len(rows)}


def run(themes: list, scenes: list, strengths: list, report_path: Path, sheet_path: Path,
        strength_every: int = 2) -> dict:
    import bpy  # noqa: F401

    import furniture_colorizer
    from furniture_colorizer.bridge import library, recommend as scheme
    from furniture_colorizer.core.theme_adapt import DEFAULT_STRENGTH

    # The inputs as this run reads them: digested at its start, and again at its end, since
    # the code or classifiers may change under a run that takes minutes.
    inputs = {"render": files_digest(RENDER_INPUTS), "decisions": files_digest(DECISION_INPUTS)}
    furniture_colorizer.register()
    start = time.perf_counter()
    lib = library.get_library()
    model = scheme.get_model()
    theme_rgb = [t[2] for t in themes]
    methods = list(METHODS) + [f"adapted_{s:g}" for s in strengths if s != DEFAULT_STRENGTH]
    rows = {m: [] for m in methods}
    renders = []
    times, time_stages = {}, {}
    cache = load_cache()
    sheet = {}
    for scene in scenes:
        objects, furniture = build_scene(scene)
        # Warm-up (features, energies), then the timed runs of the adapted method on other themes.
        apply_method("adapted", objects, theme_rgb[-1], DEFAULT_STRENGTH)
        runs, stages = [], []
        for k in range(WARM_RUNS):
            seconds, timings = apply_method("adapted", objects, theme_rgb[(-2 - k) % len(theme_rgb)], DEFAULT_STRENGTH)
            runs.append(seconds)
            stages.append({**timings, "start": seconds - sum(timings.values())})  # start: the MRF built
        times[scene] = round(statistics.median(runs), 4)
        time_stages[scene] = {k: round(statistics.median(t.get(k, 0.0) for t in stages), 4)
                              for k in ("start", "sample", "plan", "write")}
        no_theme = None
        for t, (label, kind, theme) in enumerate(themes):
            for method in methods:
                if method.startswith("adapted_") and t % strength_every:
                    continue  # the other strengths: on every strength_every-th theme
                strength = float(method.split("_")[1]) if method.startswith("adapted_") else DEFAULT_STRENGTH
                if method == "no_theme" and no_theme is not None:
                    pal, weights, visible, written, path = no_theme
                else:
                    apply_method("adapted" if method.startswith("adapted_") else method, objects, theme, strength)
                    pal, weights, visible, path = cached_render(cache, scene, furniture)
                    written = measure_written(furniture, lib, model)
                    if method == "no_theme":
                        no_theme = (pal, weights, visible, written, path)
                own = theme_distance(theme, pal)
                other = [theme_distance(u, pal) for j, u in enumerate(theme_rgb) if j != t]
                seeds = [(theme_distance(theme, p), float(np.mean([theme_distance(u, p) for j, u in enumerate(theme_rgb)
                                                                  if j != t])))
                         for p in cached_seed_palettes(cache, path)]
                rows[method].append({"scene": scene, "theme": t, "own": own, "other": float(np.mean(other)),
                                     "seeds": seeds, **written})
                renders.append({"scene": scene, "theme": t, "method": method,
                                "path": str(path.relative_to(paths.ROOT)), "visible_pixels": visible,
                                "palette": [to_hex(c) for c in pal], "own": round(own, 2),
                                "own_other_seeds": [round(o, 2) for o, _ in seeds]})
                if t < SHEET_THEMES and method in METHODS:
                    sheet[(scene, t, method)] = path
        save_cache(cache)
        print(f"{scene}: {time.perf_counter() - start:.0f} s", file=sys.stderr, flush=True)
    summary = {m: summarise(rows[m], themes) for m in METHODS}
    # The strengths compared on the same themes: the default's rows on those themes beside the others'.
    compared = {f"{DEFAULT_STRENGTH:g}": summarise([r for r in rows["adapted"] if r["theme"] % strength_every == 0],
                                                  themes)}
    compared.update({m.split("_")[1]: summarise(rows[m], themes) for m in methods if m.startswith("adapted_")})
    subset = {m: summarise([r for r in rows[m] if r["theme"] % strength_every == 0], themes)
              for m in ("no_theme", "paper", "retexture_by_theme")}
    report = {
        "command": COMMAND,
        "targets": TARGETS,
        "default_strength": DEFAULT_STRENGTH,
        "theme_weight": theme_weight(),
        "methods": summary,
        "natural_ok": summary["adapted"]["natural_ok"],
        "strengths": {"themes": [t for t in range(len(themes)) if t % strength_every == 0],
                      "adapted": dict(sorted(compared.items())), "baselines": subset} if strengths else None,
        "time_per_scene_s": times,
        "time_per_scene_stages_s": time_stages,
        "themes": [{"source": label, "kind": kind, "colors": [to_hex(c) for c in rgb]} for label, kind, rgb in themes],
        "scenes": list(scenes),
        "inputs": inputs,
        "inputs_changed_during_run": inputs != {"render": files_digest(RENDER_INPUTS),
                                                "decisions": files_digest(DECISION_INPUTS)},
        "render": {"size": list(RENDER), "samples": SAMPLES, "engine": "CYCLES", "view_transform": "Standard",
                   "furniture_only": True},
        "checks": checks(summary, times),
        "seed_spread": seed_spread(rows, summary, times),
        "seconds": round(time.perf_counter() - start, 1),
        "renders": renders,
        "contact_sheet": str(sheet_path.relative_to(paths.ROOT)) if sheet_path.is_relative_to(paths.ROOT)
        else str(sheet_path),
    }
    report["reproducible"] = compare_previous(report, report_path)
    write_sheet(sheet, scenes, themes, sheet_path)
    files.write_json(report_path, report)
    return report


def compare_previous(report: dict, path: Path) -> dict | None:
    """This run against the report it replaces: same inputs, same test set, and then the same figures?

    None when there is no earlier report of the same themes and scenes. The
    render cache does not hide a difference: a state met again is the same key
    only if everything written is the same, so equal figures mean equal decisions.
    """
    try:
        before = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if before.get("themes") != report["themes"] or before.get("scenes") != report["scenes"]:
        return None
    pairs = list(zip(before.get("renders", []), report["renders"]))
    same = sum(a.get("palette") == b["palette"] and a.get("path") == b["path"] for a, b in pairs)
    return {"inputs_equal": before.get("inputs") == report["inputs"] and not before.get("inputs_changed_during_run")
            and not report["inputs_changed_during_run"],
            "figures_equal": before.get("methods") == report["methods"]
            and before.get("strengths") == report["strengths"],
            "renders_equal": f"{same} of {len(report['renders'])}",
            "previous_inputs": before.get("inputs")}


# The third run of --check-reproducible computes as another machine would: OpenBLAS's kernels
# for an older CPU (no FMA), numpy without its AVX-512 loops, one thread for BLAS and OpenMP. Their
# float results differ from this machine's in the last bits (a Gram matrix's sum: ...129061360 25 against
# ...129061360 26), which shows whether such differences move a decision.
OTHER_MACHINE = {"OPENBLAS_CORETYPE": "Sandybridge", "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
                 "NPY_DISABLE_CPU_FEATURES": "AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX "
                                             "AVX512_CNL AVX512_ICL"}
FRESH = paths.CACHE / "theme_eval_fresh"


def fresh_run(child_argv: list, folder: Path, env: dict) -> tuple:
    """(report, wall seconds) of the evaluation in a fresh process whose caches start empty in `folder`: the
    renders', and the extension's own (features, which live in the temp folder outside an installed copy)."""
    (folder / "tmp").mkdir(parents=True)
    env = {**env, "TMPDIR": str(folder / "tmp")}
    command = [sys.executable, "-m", "dev.eval.theme", *child_argv, "--renders", str(folder / "renders"),
               "--report", str(folder / "theme.json"), "--sheet", str(folder / "sheet.png")]
    start = time.perf_counter()
    subprocess.run(command, env={**os.environ, **env}, cwd=paths.ROOT, check=True, stdout=sys.stderr)
    return json.loads((folder / "theme.json").read_text(encoding="utf-8")), round(time.perf_counter() - start, 1)


def figures(report: dict) -> dict:
    """What the evaluation measures, without its timings."""
    return {"methods": report["methods"], "strengths": report["strengths"],
            "seed_spread": report["seed_spread"]["methods"]}


def largest_difference(a, b) -> float:
    """The largest absolute difference between the numbers of two reports' figures of the same shape."""
    if isinstance(a, dict):
        return max((largest_difference(a[k], b.get(k)) for k in a), default=0.0)
    if isinstance(a, list):
        return max((largest_difference(x, y) for x, y in zip(a, b)), default=0.0)
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return abs(float(a) - float(b))
    return 0.0 if a == b else float("inf")


def compare_runs(a: dict, b: dict) -> dict:
    states = [[Path(r["path"]).stem for r in report["renders"]] for report in (a, b)]
    same = sum(x["palette"] == y["palette"] for x, y in zip(a["renders"], b["renders"]))
    return {"inputs_equal": a["inputs"] == b["inputs"],
            "decisions_equal": states[0] == states[1],  # every written state (materials, indices, UVs), by its key
            "figures_equal": figures(a) == figures(b),
            "largest_figure_difference": round(largest_difference(figures(a), figures(b)), 4),
            "renders_equal": f"{same} of {len(a['renders'])}"}


def reproduce(child_argv: list, report_path: Path, sheet_path: Path) -> dict:
    """The evaluation three times, each in a fresh process with an empty render cache: twice as this
    machine computes (`reproducible`), once as another machine would (`other_machine`, OTHER_MACHINE).
    Returns the first run's report with both comparisons."""
    shutil.rmtree(FRESH, ignore_errors=True)
    runs = [fresh_run(child_argv, FRESH / f"run{k}", env) for k, env in enumerate(({}, {}, OTHER_MACHINE))]
    (first, first_s), (again, again_s), (other, other_s) = runs
    first["reproducible"] = {"how": "two runs, each in a fresh process with an empty render cache",
                             **compare_runs(first, again), "wall_s": [first_s, again_s]}
    first["other_machine"] = {"how": "a third fresh run with another machine's float arithmetic (env)",
                              "env": OTHER_MACHINE, **compare_runs(first, other), "wall_s": other_s}
    shutil.copyfile(FRESH / "run0" / "sheet.png", sheet_path)
    first["contact_sheet"] = str(sheet_path.relative_to(paths.ROOT)) if sheet_path.is_relative_to(paths.ROOT) \
        else str(sheet_path)
    files.write_json(report_path, first)
    return first


def theme_weight() -> float:
    from furniture_colorizer.core import theme_adapt

    return theme_adapt.THEME_WEIGHT


def checks(summary: dict, times: dict) -> dict:
    a, p, r, n = (summary[k] for k in ("adapted", "paper", "retexture_by_theme", "no_theme"))
    worst = max(times.values())
    out = {
        "specificity <= 0.5": [a["specificity"] <= 0.5, a["specificity"]],
        "own <= retexture_by_theme": [a["own"] <= r["own"], round(a["own"] - r["own"], 2)],
        "own <= 0.5 x no_theme": [a["own"] <= 0.5 * n["own"], round(a["own"] / n["own"], 4)],
        "own < paper": [a["own"] < p["own"], round(a["own"] - p["own"], 2)],
        "plausibility > retexture_by_theme": [(a["plausibility"] or -1e9) > (r["plausibility"] or -1e9),
                                              round((a["plausibility"] or 0) - (r["plausibility"] or 0), 2)],
        "natural_ok = 1": [a["natural_ok"] == 1.0, a["natural_ok"]],
        "time < 0.3 s per scene": [worst < 0.3, worst],
    }
    return {k: {"met": bool(v[0]), "value": v[1]} for k, v in out.items()}


def seed_spread(rows: dict, summary: dict, times: dict) -> dict:
    """own and specificity of the main methods with each K-means seed of the render palettes (0, the
    figures above, then SPREAD_SEEDS), and at how many of those seeds each check holds."""
    per_seed = []
    for s in range(len(SPREAD_SEEDS)):
        figures = {}
        for m in METHODS:
            own = [r["seeds"][s][0] for r in rows[m]]
            other = [r["seeds"][s][1] for r in rows[m]]
            figures[m] = {**summary[m], "own": round(float(np.mean(own)), 2),
                          "specificity": round(float(np.mean(own) / np.mean(other)), 4)}
        per_seed.append(figures)
    every = [summary] + per_seed
    met = {name: sum(checks(f, times)[name]["met"] for f in every) for name in checks(summary, times)}
    def render_std(m):  # a render's own over the seeds (standard deviation), mean over the renders
        return round(float(np.mean([np.std([r["own"]] + [o for o, _ in r["seeds"]]) for r in rows[m]])), 2)

    return {"seeds": [0, *SPREAD_SEEDS],
            "methods": {m: {"own": [f[m]["own"] for f in every], "specificity": [f[m]["specificity"] for f in every],
                            "render_own_std": render_std(m)}
                        for m in METHODS},
            "checks_met_at_seeds": met}


def to_hex(c) -> str:
    from furniture_colorizer.core.palette import to_hex as hx

    return hx(c)


def write_sheet(sheet: dict, scenes, themes, path: Path) -> None:
    """Rows: scene x the first themes; columns: the theme, then the four methods' renders over grey."""
    import bpy

    w, h = RENDER
    strip = 16
    cols = 1 + len(METHODS)
    rows = [(s, t) for s in scenes for t in range(min(SHEET_THEMES, len(themes)))]
    canvas = np.full((len(rows) * h, cols * w, 4), 1.0)
    canvas[..., :3] = 0.82
    for r, (scene, t) in enumerate(rows):
        y0 = (len(rows) - 1 - r) * h  # Blender images start at the bottom row
        for k, c in enumerate(themes[t][2]):
            canvas[y0:y0 + h, k * (w // 5):(k + 1) * (w // 5), :3] = c
        canvas[y0:y0 + strip // 4, :w, :3] = 0.82
        for m, method in enumerate(METHODS):
            p = sheet.get((scene, t, method))
            if p is None or not p.is_file():
                continue
            image = bpy.data.images.load(str(p), check_existing=False)
            px = np.empty(len(image.pixels), dtype=np.float32)
            image.pixels.foreach_get(px)
            iw, ih = image.size
            bpy.data.images.remove(image)
            px = px.reshape(ih, iw, 4)[:h, :w]
            a = px[..., 3:4]
            x0 = (m + 1) * w
            canvas[y0:y0 + px.shape[0], x0:x0 + px.shape[1], :3] = px[..., :3] * a + 0.82 * (1 - a)
    image = bpy.data.images.new("theme_sheet", cols * w, len(rows) * h, alpha=False)
    image.pixels.foreach_set(canvas.astype(np.float32).ravel())
    with files.replacing(path) as tmp:
        image.filepath_raw = str(tmp)
        image.file_format = "PNG"
        image.save()
    bpy.data.images.remove(image)


def main(argv=None) -> int:
    global RENDERS
    parser = Parser(prog="python -m dev.eval.theme", description=__doc__.split("\n")[0])
    parser.add_argument("--themes", type=int, default=COOL + PASTEL + DARK + OTHER)
    parser.add_argument("--scenes", default=",".join(SCENES))
    parser.add_argument("--strengths", default="", help="other theme strengths to measure, comma separated")
    parser.add_argument("--strength-every", type=int, default=2,
                        help="the other strengths on every N-th test theme (fewer renders)")
    parser.add_argument("--pick", default="", help="only these test themes, by index (comma separated), "
                        "for quick comparisons; the report's themes say which")
    parser.add_argument("--tuning", action="store_true",
                        help="the tuning themes (tuning_themes: none of the test set) instead of the test themes")
    parser.add_argument("--theme-weight", type=float, default=None,
                        help="core.theme_adapt.THEME_WEIGHT for this run (how much more E_C weighs at strength 1)")
    parser.add_argument("--report", type=Path, default=REPORT)
    parser.add_argument("--sheet", type=Path, default=SHEET)
    parser.add_argument("--renders", type=Path, default=RENDERS, help="the render cache's folder")
    parser.add_argument("--check-reproducible", action="store_true",
                        help="run three times, in fresh processes with empty render caches, the third as another "
                             "machine computes; report the first with `reproducible` and `other_machine`")
    args = parser.parse_args(argv)
    if args.check_reproducible:
        child = [a for a in (argv if argv is not None else sys.argv[1:]) if a != "--check-reproducible"]
        for option in ("--report", "--sheet", "--renders"):
            if option in child:
                at = child.index(option)
                del child[at:at + 2]
        report = reproduce(child, args.report.resolve(), args.sheet.resolve())
        for key in ("reproducible", "other_machine"):
            print(f"{key}: {json.dumps({k: v for k, v in report[key].items() if k not in ('how', 'env')})}")
        return 0
    RENDERS = args.renders.resolve()
    themes = tuning_themes() if args.tuning else pick_themes()[:args.themes]
    if args.pick:
        themes = [themes[int(i)] for i in args.pick.split(",") if i]
    if args.theme_weight is not None:
        from furniture_colorizer.core import theme_adapt

        if not args.theme_weight >= 1:
            parser.error("--theme-weight must be at least 1")
        theme_adapt.THEME_WEIGHT = args.theme_weight
    scenes = [s for s in args.scenes.split(",") if s]
    strengths = [float(s) for s in args.strengths.split(",") if s]
    report = run(themes, scenes, strengths, args.report.resolve(), args.sheet.resolve(), args.strength_every)
    for method, figures in report["methods"].items():
        print(f"{method:20s} own {figures['own']:7.1f}  other {figures['other']:7.1f}  specificity "
              f"{figures['specificity']:.3f}  plausibility {figures['plausibility']}  natural_ok "
              f"{figures['natural_ok']}")
    for name, check in report["checks"].items():
        print(f"{'met ' if check['met'] else 'MISS'} {name}: {check['value']}")
    if report["strengths"]:
        print(f"theme strengths on themes {report['strengths']['themes']}:")
        for name, figures in list(report["strengths"]["baselines"].items()) + list(report["strengths"]["adapted"].items()):
            print(f"  {name:20s} own {figures['own']:7.1f}  specificity {figures['specificity']:.3f}  "
                  f"plausibility {figures['plausibility']}")
    spread = report["seed_spread"]
    print(f"with K-means seeds {spread['seeds']} of the render palettes:")
    for method, figures in spread["methods"].items():
        print(f"  {method:20s} own {figures['own']}  specificity {figures['specificity']}  "
              f"one render's own over the seeds: std {figures['render_own_std']}")
    print(f"  checks met at how many of the {len(spread['seeds'])} seeds: {spread['checks_met_at_seeds']}")
    print(f"time per scene (s): {report['time_per_scene_s']}; {report['seconds']} s in all")
    print(f"  by stage (s): {report['time_per_scene_stages_s']}")
    if report["reproducible"]:
        r = report["reproducible"]
        print(f"against the report it replaced: inputs equal {r['inputs_equal']}, figures equal {r['figures_equal']}, "
              f"renders equal {r['renders_equal']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
