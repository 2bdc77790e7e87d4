"""How Recommend grows with the scene: `python -m dev.bench --scale` (scale.*, apartment.*).

Scenes of 10, 25, 50, 100, 150 and 300 objects (SIZES), objects counted as
build_room returns them (furniture, and each room's floor and three walls):
the rooms of the sample apartment (samples/scenes/apartment) in its order, the
last room cut to its first pieces, then copies of the whole apartment set
beside it (COPY_STEP further along y each) for 150 and 300.

Each size runs in a fresh process, which builds the scene, then times
Recommend as the panel runs it (app.recommend.recommend: build the MRF, sample,
plan and write every object and surface):

- cold_s: the first Recommend in that process (the database, the scheme model
  and the size's states loaded for it), as a user's first click;
- seconds: the median of the WARM_RUNS Recommends after it, each with the next
  preset theme;
- peak_mb: the process's peak resident memory after them (cli/process.peak_rss_mb:
  Blender, the scene and the recommendation).

The same for the sample apartment itself (145 objects) gives apartment.*.

Then, in the same process, the sampler's optimality on the MRF it samples
(copies that must match as one node, core/mrf.contract), with the shipped
settings and seed 0: the exact optimum (core.mrf.enumerate_exact) where the
problem has at most mrf.EXACT_LIMIT configurations, else the best energy of a
run 10 times longer (patience and sweeps x10, the same seed: it continues the
same chain, so it can only be better). optimum_gap is the shipped best energy
minus that reference (0: reached it). No size's whole problem is small enough
to enumerate; where at most a few nodes are sampled (the smallest size), the same problem on
RESTRICTED_STATES seeded states per node (restricted) is enumerated as
dev/eval/recommend's optimality cases are, and the sampler checked against its exact optimum.

exponent: the slope of log(seconds) over log(objects), least squares.
The disk caches (features, layouts, segmentations) are filled once by an
untimed run of the apartment first, in a temporary folder of this bench's,
as an earlier session of the user's would have filled them.
"""

from __future__ import annotations

import json
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dev import paths
from dev.bench_cold import child_environment, last_json, timed_process

APARTMENT = paths.SCENES / paths.APARTMENT / "scene.json"
SIZES = (10, 25, 50, 100, 150, 300)
COPY_STEP = 12.0   # metres along y between copies of the apartment (it is 10.3 deep)
WARM_RUNS = 3
THEMES = ("ncp-001", "ncp-002", "ncp-003", "ncp-004")
LONGER = 10        # the reference run: this many times the patience and sweeps
RESTRICTED_STATES = 10  # states per node of the enumerable sub-problem


def scaled_description(objects: int) -> dict:
    """The apartment's rooms, then copies of it, up to `objects` objects (4 surfaces per room)."""
    home = json.loads(APARTMENT.read_text(encoding="utf-8"))
    rooms, count, copy = [], 0, 0
    while count < objects:
        for room in home["rooms"]:
            left = objects - count
            if left <= 0:
                break
            if left < 5:
                raise ValueError(f"{objects} objects leave a room with no furniture")
            suffix = f" ({copy + 1})" if copy else ""
            items = [dict(item, name=item["name"] + suffix,
                          model=str((APARTMENT.parent / item["model"]).resolve()))
                     for item in room["objects"][:left - 4]]
            x, y = room["origin"]
            rooms.append({"name": room["name"] + suffix, "origin": [x, y + copy * COPY_STEP],
                          "room": room["room"], "objects": items})
            count += 4 + len(items)
        copy += 1
    return {"name": f"{objects} objects of the sample apartment", "scene_type": "apartment", "rooms": rooms}


def fitted_exponent(objects, seconds) -> float:
    """The slope of log(seconds) over log(objects), least squares."""
    slope, _ = np.polyfit(np.log(np.asarray(objects, float)), np.log(np.asarray(seconds, float)), 1)
    return float(slope)


# --- inside the fresh process ---------------------------------------------------------------------------

def measure(objects: int | None) -> dict:
    """The numbers of one size (None: the sample apartment itself), in this fresh process."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    import dev

    addon = dev.load_extension()
    addon.register()
    from furniture_colorizer import app
    from furniture_colorizer.app import recommend
    from furniture_colorizer.core import theme_presets
    from furniture_colorizer.cli import process, scene

    home = objects is None
    if home:
        loaded = scene.load(APARTMENT)
        objects = len(loaded.objects)
    else:
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "scene.json"
            path.write_text(json.dumps(scaled_description(objects)), encoding="utf-8")
            loaded = scene.load(path)
    if len(loaded.objects) != objects:
        raise SystemExit(f"built {len(loaded.objects)} objects, not {objects}")

    def once(theme):
        rgb = [tuple(c) for c in theme_presets.preset_theme(theme)["rgb"]]
        start = time.perf_counter()
        result = recommend.recommend(loaded.objects, rgb, app.Options(), scene=bpy.context.scene)
        return time.perf_counter() - start, result

    cold, result = once(THEMES[0])
    warm = [once(theme)[0] for theme in THEMES[1:1 + WARM_RUNS]]
    out = {"objects": objects, "nodes": len(result.data["nodes"]), "cold_s": cold,
           "seconds": statistics.median(warm), "peak_mb": process.peak_rss_mb(),
           "matched_groups": len(result.data["matched"])}
    out.update(optimality(loaded.objects, THEMES[0]))
    if home:
        out.update(responsiveness(loaded.objects, THEMES[1]))
    return out


def responsiveness(objects, theme) -> dict:
    """What the panel's Recommend shows at this size (operators/recommend.py runs Job.sample in a thread):
    the build before sampling starts (the click's own wait), the longest gap between the sampler's
    progress reports, and how long after Esc (Job.stop, at the sampler's first report) it ends, with the
    best sample kept and applied."""
    import threading

    import bpy

    from furniture_colorizer import app
    from furniture_colorizer.app import recommend
    from furniture_colorizer.core import theme_presets

    rgb = [tuple(c) for c in theme_presets.preset_theme(theme)["rgb"]]

    def started():
        clock = time.perf_counter()
        return recommend.start(objects, rgb, app.Options(), scene=bpy.context.scene), time.perf_counter() - clock

    job, build_s = started()
    ticks = [time.perf_counter()]
    job.sample(progress=lambda fraction: ticks.append(time.perf_counter()))
    ticks.append(time.perf_counter())
    recommend.finish(job)
    job, _ = started()
    asked = []

    def at_first_report(fraction):
        if not asked:
            asked.append(time.perf_counter())
            job.stop()  # what Esc does
        return None

    thread = threading.Thread(target=job.sample, kwargs={"progress": at_first_report})
    thread.start()
    thread.join()
    ended = time.perf_counter()
    result = recommend.finish(job)
    return {"build_s": build_s, "progress_max_gap_s": float(np.max(np.diff(ticks))),
            "progress_reports": len(ticks) - 2, "cancel_s": ended - asked[0] if asked else None,
            "cancel_kept_best": bool(result.data["cancelled"]) and bool(result.changed)}


def optimality(objects, theme) -> dict:
    """The shipped sampler's best energy against the exact optimum, or against a run LONGER times as long."""
    import bpy

    from furniture_colorizer import app
    from furniture_colorizer.app import recommend
    from furniture_colorizer.core import theme_presets
    from furniture_colorizer.core import mrf

    rgb = [tuple(c) for c in theme_presets.preset_theme(theme)["rgb"]]
    job = recommend.start(objects, rgb, app.Options(), scene=bpy.context.scene)
    problem = mrf.contract(job.problem.scheme.problem, job.problem.matched).problem
    configurations = math.prod(int(s) for s in problem.sizes)
    shipped = mrf.sample(problem, seed=0, top_k=1)
    if configurations <= mrf.EXACT_LIMIT:
        reference, kind = mrf.enumerate_exact(problem, top_k=1), "exact"
    else:
        reference = mrf.sample(problem, seed=0, top_k=1, patience=mrf.PATIENCE * LONGER,
                               max_sweeps=mrf.MAX_SWEEPS * LONGER)
        kind = f"{LONGER}x longer run"
    gap = shipped.best_energy - reference.best_energy
    out = {"sampled_nodes": problem.n_nodes, "log10_configurations": round(math.log10(configurations), 1),
           "optimum_reference": kind, "optimum_gap": gap, "shipped_sweeps": shipped.sweeps,
           "reference_sweeps": reference.sweeps, "reached": _reached(gap, reference.best_energy)}
    # Where only a few nodes are sampled, the same problem on RESTRICTED_STATES states per node is small
    # enough to enumerate (as dev/eval/recommend does): the sampler against the exact optimum.
    small = restricted(problem, RESTRICTED_STATES)
    if math.prod(int(s) for s in small.sizes) <= mrf.EXACT_LIMIT:
        exact, got = mrf.enumerate_exact(small, top_k=1), mrf.sample(small, seed=0, top_k=1)
        out["restricted_exact_gap"] = got.best_energy - exact.best_energy
        out["restricted_exact_reached"] = _reached(out["restricted_exact_gap"], exact.best_energy)
    return out


def _reached(gap: float, reference: float) -> bool:
    return bool(gap <= 1e-9 * max(1.0, abs(reference)))


def restricted(problem, states: int, seed: int = 0):
    """The problem on `states` seeded states of each node (all where it has fewer): a sub-problem, the
    same energies. Nodes with one number of states keep the same ones, so tied nodes stay alike."""
    from furniture_colorizer.core import mrf

    keep = {}
    for size in sorted({int(s) for s in problem.sizes}):
        rng = np.random.default_rng([seed, size])
        keep[size] = np.sort(rng.choice(size, min(states, size), replace=False))
    chosen = [keep[int(s)] for s in problem.sizes]
    unary = [u[k] for u, k in zip(problem.unary, chosen)]
    edges = [(i, j, w[np.ix_(chosen[i], chosen[j])]) for i, j, w in problem.edges]
    return mrf.Problem(unary, edges, problem.ties)


def child_main(size: str) -> None:
    print(json.dumps(measure(None if size == "apartment" else int(size))), flush=True)
    sys.stdout.flush()
    os._exit(0)  # as cli/run.py leaves under the bpy module: no C++ exit handlers


# --- the bench ------------------------------------------------------------------------------------------

def bench_scale() -> dict:
    python = sys.executable
    rows = []
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="fcol-bench-scale-") as folder:
        env = child_environment(Path(folder))
        timed_process([python, "-m", "dev.bench_scale", "apartment"], env)  # an earlier session: caches written
        for size in (*SIZES, "apartment"):
            _, _, stdout = timed_process([python, "-m", "dev.bench_scale", str(size)], env)
            row = last_json(stdout)
            objects = row["objects"]
            print(f"{objects:4d} objects: {row['seconds']:.3f} s warm, {row['cold_s']:.3f} s cold, "
                  f"{row['peak_mb']:.0f} MB, gap {row['optimum_gap']:.3g} ({row['optimum_reference']})", flush=True)
            rows.append(row)
    home = rows.pop()
    scale = {
        "objects": [r["objects"] for r in rows],
        "nodes": [r["nodes"] for r in rows],
        "seconds": [round(r["seconds"], 4) for r in rows],
        "cold_s": [round(r["cold_s"], 4) for r in rows],
        "peak_mb": [r["peak_mb"] for r in rows],
        "optimum_gap": [round(r["optimum_gap"], 6) for r in rows],
        "optimum_reference": [r["optimum_reference"] for r in rows],
        "optimum_reached": [r["reached"] for r in rows],
        "sampled_nodes": [r["sampled_nodes"] for r in rows],
        "log10_configurations": [r["log10_configurations"] for r in rows],
        "restricted_exact_reached": {str(r["objects"]): r["restricted_exact_reached"] for r in rows
                                     if "restricted_exact_reached" in r},
        "exponent": round(fitted_exponent([r["objects"] for r in rows], [r["seconds"] for r in rows]), 3),
        "warm_runs": WARM_RUNS,
        "load_average": [round(load_before, 2), round(os.getloadavg()[0], 2)],
    }
    apartment = {"objects": home["objects"], "warm_s": round(home["seconds"], 4), "cold_s": round(home["cold_s"], 4),
                 **{k: (round(home[k], 4) if isinstance(home[k], float) else home[k])
                    for k in ("build_s", "progress_max_gap_s", "progress_reports", "cancel_s", "cancel_kept_best")},
                 "peak_mb": home["peak_mb"], "optimum_gap": round(home["optimum_gap"], 6),
                 "optimum_reference": home["optimum_reference"], "optimum_reached": home["reached"],
                 "log10_configurations": home["log10_configurations"]}
    return {"scale": scale, "apartment": apartment}


if __name__ == "__main__":
    child_main(sys.argv[1])
