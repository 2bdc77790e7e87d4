"""Cold start: what the first Recommend costs a fresh Blender process (`python -m dev.bench --cold`).

Every number is a median over `runs` fresh processes (at least 5), the kinds
run in turn so that a busy moment of the shared machine falls on all alike:

- blender_start_s: wall time of a process that imports bpy (Blender's start),
  reads the factory-empty scene and exits as cli/run.py exits;
- first_recommend_s: wall time of the headless command
  `python cli/run.py fcol_recommend samples/scenes/living_room/scene.json
  --theme ncp-001 --samples 1`: Blender's start, the extension's enable, the
  room's import, the recommendation with its write, and the exit;
- enable_s: the extension's register() in a fresh Blender;
- database_load_s: loading the bundled database (bridge/database.py) in a
  fresh process;
- first_click_s and second_recommend_s: in a fresh Blender with the room
  loaded, the first Recommend as the panel runs it (app.recommend.recommend,
  all samples) and the second one right after it, with the next preset theme.

Each process gets the CPU time it used beside its wall time (*_cpu_s): on a
machine whose two cores other work shares, wall times of one kind spread by
2-3x, CPU times hardly move; the load average before and after the runs is
recorded with them. The disk caches (segment features, role
statistics, layouts, swatch statistics) are those of an earlier session: one
untimed run fills them in a temporary folder this bench owns, as the
extension's user folder holds them for a user. Compiled bytecode is written
as Blender writes it (this repository's shells set PYTHONDONTWRITEBYTECODE,
which Blender ignores), into that folder too.
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from dev import paths

ROOM = paths.SCENES / "living_room" / "scene.json"
THEMES = ("ncp-001", "ncp-002")
RECOMMEND_COMMAND = [str(paths.ROOT / "cli" / "run.py"), "fcol_recommend", str(ROOM), "--theme", THEMES[0],
                     "--samples", "1"]
BLENDER_START = ("import os, sys, bpy\n"
                 "bpy.ops.wm.read_factory_settings(use_empty=True)\n"
                 "sys.stdout.flush()\n"
                 "import atexit; atexit._run_exitfuncs(); os._exit(0)\n")


def child_environment(folder: Path) -> dict:
    env = dict(os.environ, TMPDIR=str(folder), PYTHONPYCACHEPREFIX=str(folder / "pycache"))
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def timed_process(command: list, env: dict) -> tuple[float, float, str]:
    """(wall seconds, CPU seconds, stdout) of one process, which must succeed."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run(command, capture_output=True, text=True, cwd=paths.ROOT, env=env)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(command[:4])} ... failed ({proc.returncode}): {proc.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, proc.stdout


def last_json(stdout: str) -> dict:
    return json.loads(stdout.strip().splitlines()[-1])


# --- what runs inside the fresh processes -------------------------------------------------------------

def measure_database() -> dict:
    import dev  # noqa: F401  (the repository as furniture_colorizer)
    from furniture_colorizer.bridge import database

    start = time.perf_counter()
    db = database.get_database()
    return {"database_load_s": time.perf_counter() - start, "image_objects": len(db.image_objects)}


def measure_session() -> dict:
    """Enable, load the room, Recommend twice, as a user's first clicks in a fresh Blender."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    import dev

    addon = dev.load_extension()
    start = time.perf_counter()
    addon.register()
    enable = time.perf_counter() - start
    from furniture_colorizer import app
    from furniture_colorizer.app import recommend
    from furniture_colorizer.core import theme_presets
    from furniture_colorizer.cli import scene

    loaded = scene.load(ROOM)
    out = {"enable_s": enable}
    for key, theme in zip(("first_click_s", "second_recommend_s"), THEMES):
        rgb = [tuple(c) for c in theme_presets.preset_theme(theme)["rgb"]]
        start = time.perf_counter()
        result = recommend.recommend(loaded.objects, rgb, app.Options(), scene=bpy.context.scene)
        out[key] = time.perf_counter() - start
        out[key.replace("_s", "_changed")] = len(result.changed)
    return out


def child_main(kind: str) -> None:
    out = {"database": measure_database, "session": measure_session}[kind]()
    print(json.dumps(out), flush=True)
    sys.stdout.flush()
    os._exit(0)  # as cli/run.py leaves under the bpy module: no C++ exit handlers


# --- the bench ------------------------------------------------------------------------------------------

def bench_cold(runs: int = 5) -> dict:
    runs = max(5, runs)
    python = sys.executable
    kinds = {
        "blender_start": [python, "-c", BLENDER_START],
        "first_recommend": [python, *RECOMMEND_COMMAND],
        "database": [python, "-m", "dev.bench_cold", "database"],
        "session": [python, "-m", "dev.bench_cold", "session"],
    }
    samples: dict = {}
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="fcol-bench-cold-") as folder:
        env = child_environment(Path(folder))
        for command in kinds.values():  # an earlier session: disk caches and bytecode written
            timed_process(command, env)
        for _ in range(runs):
            for kind, command in kinds.items():
                wall, cpu, stdout = timed_process(command, env)
                row = {f"{kind}_s": wall, f"{kind}_cpu_s": cpu}
                if kind in ("database", "session"):
                    row.update({k: v for k, v in last_json(stdout).items() if k.endswith("_s")})
                for key, value in row.items():
                    samples.setdefault(key, []).append(value)
    medians = {k: round(statistics.median(v), 4) for k, v in samples.items()}
    cold = {
        "blender_start_s": medians["blender_start_s"],
        "blender_start_cpu_s": medians["blender_start_cpu_s"],
        "enable_s": medians["enable_s"],
        "database_load_s": medians["database_load_s"],
        "first_recommend_s": medians["first_recommend_s"],
        "first_recommend_cpu_s": medians["first_recommend_cpu_s"],
        "first_click_s": medians["first_click_s"],
        "second_recommend_s": medians["second_recommend_s"],
        "runs": runs,
        # the machine's 1-minute load average before and after: on 2 cores, above 2 the wall times stretch
        "load_average": [round(load_before, 2), round(os.getloadavg()[0], 2)],
    }
    cold["first_recommend_over_blender_start_s"] = round(cold["first_recommend_s"] - cold["blender_start_s"], 4)
    cold["first_recommend_over_blender_start_cpu_s"] = round(
        cold["first_recommend_cpu_s"] - cold["blender_start_cpu_s"], 4)
    return {"cold": cold}


if __name__ == "__main__":
    child_main(sys.argv[1])
