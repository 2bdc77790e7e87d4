"""fcol_batch: colorize many scenes headless, resumable, one JSON line per scene and scheme.

    blender -b -c fcol_batch INPUT... --out DIR [options]        (the installed extension)
    python cli/run.py fcol_batch INPUT... --out DIR [options]    (a git checkout, the bpy module)

INPUT: a folder (every *.blend and scene.json below it), a glob, a .blend or
scene.json, or a .jsonl job list, one JSON object per line with any of
"scene", "mode", "theme", "record", "photo", "box", "confirm", "seed", "samples",
"randomize", "color_space" (missing ones take the command line's values; a
line that is broken or holds a bad value is a failed job naming its line).

Modes, each one app action: recommend (--theme: five hex codes or a preset
id; --samples K writes the top K schemes), example (--record: a scene record
id), photo (--photo: every categorised object after the photo's object; --box X Y
W H or "box": [X, Y, W, H] says where it is in the photo, and --confirm or
"confirm": true colorizes under the outline-fit threshold, as fcol_colorize's).
--seed, --random and --color-space are the actions' options.

Per scene and scheme it writes DIR/<scene>-<mode>-<key>.blend (and .png with
--render), each written in a temporary folder then moved, and one line of
DIR/results.jsonl. A rerun skips every key with an "ok" line (with --render,
one with a render: a key done without one is done again, with its render); a
key is recorded "ok" at most once (and once more with its render), whatever
runs at the same time. --jobs N runs N worker processes, which end when this
process ends, however it ends. Every run ends with one summary line on stderr
(done, skipped as already done, failed, rendered); --json prints the summary
as JSON on stdout too.
Exit status: 0 every job ok, 1 some failed, 2 bad arguments or an unusable
output folder.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
import traceback
from pathlib import Path

from . import args as cli_args
from . import jobs as batch_jobs
from .jobs import JobError, MODES
from .output import error, print_json, refuse, refused_arguments, results_to_stdout, stdout_to_stderr
from .process import end_with_parent, peak_rss_mb
from .recommend import add_theme_strength
from .results import ResultsFile
from .writable import save_blend, write_whole

COMMAND = "fcol_batch"


def parser():
    from ..app.options import SPACES
    from ..core.palette import DEFAULT_SPACE

    p = cli_args.Parser(prog=COMMAND, description=__doc__.split("\n\n")[0])
    p.add_argument("inputs", nargs="+", help="folders, globs, scene files or .jsonl job lists")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--mode", choices=MODES, default="recommend")
    p.add_argument("--theme", help="five hex codes or a preset id (recommend)")
    p.add_argument("--record", help="a scene record id (example)")
    p.add_argument("--photo", help="a photo (photo)")
    cli_args.add_photo_options(p)
    p.add_argument("--seed", type=cli_args.non_negative, default=0)
    p.add_argument("--samples", type=cli_args.positive, default=1, help="recommend: write the top K schemes")
    add_theme_strength(p)
    p.add_argument("--random", action="store_true", help="a seeded random swatch among the top 10 per part")
    p.add_argument("--color-space", choices=SPACES, default=DEFAULT_SPACE)
    p.add_argument("--render", action="store_true")
    cli_args.add_render_options(p, resolution=(320, 240))
    p.add_argument("--jobs", type=cli_args.positive, default=1, help="worker processes")
    p.add_argument("--json", action="store_true", help="a summary as JSON on stdout")
    p.add_argument("--worker", help=argparse.SUPPRESS)         # "I/N": this process's slice of --job-file
    p.add_argument("--job-file", type=Path, help=argparse.SUPPRESS)
    p.add_argument("--parent-pipe", action="store_true", help=argparse.SUPPRESS)  # end when stdin closes
    return p


def defaults(args) -> dict:
    return {"mode": args.mode, "theme": args.theme, "record": args.record, "photo": args.photo,
            "box": args.box, "confirm": args.confirm, "seed": args.seed, "samples": args.samples,
            "randomize": args.random, "color_space": args.color_space,
            "theme_strength": args.theme_strength}


def collect_jobs(args) -> list:
    return batch_jobs.collect(args.inputs, defaults(args))


def check_photo_options(args, jobs) -> None:
    """--box and --confirm are the photo's: JobError when no job is in photo mode (rather than ignore them)."""
    given = [name for name, value in (("--box", args.box), ("--confirm", args.confirm)) if value]
    if given and not any(job.get("mode") == "photo" for job in jobs):
        raise JobError(f"{' and '.join(given)} apply only with photos (--mode photo, or a job list's "
                       f"\"mode\": \"photo\" lines), and no job here is in photo mode")


def check_out(out: Path) -> None:
    """The output folder takes new files and has room, and results.jsonl is not read-only; JobError if not."""
    from ..core.errors import ColorizerError
    from .writable import check_folder, check_writable

    try:
        out.mkdir(parents=True, exist_ok=True)
        check_folder(out, f"the output folder {out}")
        check_writable(ResultsFile(out).path, "the results file")
    except OSError as exc:
        raise JobError(f"the output folder {out} is not writable: {exc.strerror or exc}") from None
    except ColorizerError as exc:
        raise JobError(str(exc)) from None


# --- one job ---------------------------------------------------------------------------------------

def options_of(job):
    from ..app.options import Options
    from ..core.theme_adapt import DEFAULT_STRENGTH

    return Options(randomize=job["randomize"], seed=job["seed"], color_space=job["color_space"],
                   scheme_seed=job["seed"], scheme_count=job["samples"],
                   theme_strength=job.get("theme_strength", DEFAULT_STRENGTH))


def choices_of(result) -> tuple[dict, float | None]:
    """Per object its image object and part swatches, and the mean palette distance of the parts."""
    choices, distances = {}, []
    for name, report in result.reports.items():
        parts = report.get("parts", [])
        choices[name] = {"image_object": report.get("image_object"), "parts": [p.get("swatch") for p in parts]}
        distances += [p["distance"] for p in parts if p.get("swatch") and p.get("distance") is not None]
    return choices, (round(sum(distances) / len(distances), 5) if distances else None)


def summary_of(result) -> dict:
    """The app Result as JSON, its per-part reports (large) replaced by choices."""
    out = result.as_json()
    out.pop("reports")
    out["data"] = {k: v for k, v in out["data"].items() if k != "samples"}
    return out


def save_outputs(args, stem: str, objects) -> tuple[dict, dict]:
    """The .blend (and the render), each written in a temporary folder and moved."""
    import bpy

    from ..bridge import render

    outputs, timings = {}, {}
    start = time.perf_counter()
    # Whole or not at all: a write that fails (a full disk) leaves no partial file.
    outputs["blend"] = str(save_blend(args.out / f"{stem}.blend"))
    timings["save"] = round(time.perf_counter() - start, 3)
    if args.render:
        start = time.perf_counter()
        if bpy.context.scene.camera is None:
            render.frame_objects(objects)
        outputs["render"] = str(write_whole(args.out / f"{stem}.png", lambda partial: render.render_still(
            partial, engine=args.engine, resolution=tuple(args.resolution), samples=args.render_samples, quiet=True)))
        timings["render"] = round(time.perf_counter() - start, 3)
    return outputs, timings


def scene_name(path: str) -> str:
    p = Path(path)
    return p.parent.name if p.name == "scene.json" else p.stem


def run_job(args, job, todo) -> list:
    """Do one job's schemes in `todo`; one result per scheme, failed ones with their error."""
    import bpy

    from ..app import colorize, recommend
    from ..app.options import box_corners
    from ..core.errors import ColorizerError
    from . import scene

    base = {k: job.get(k) for k in ("scene", "mode", "theme", "record", "photo", "box", "confirm", "seed", "randomize",
                                    "color_space")}
    if job.get("line") is not None:
        base["job_line"] = job["line"]
    if job.get("error"):
        return [{**base, "scheme": i, "key": job["keys"][i], "status": "failed", "error": job["error"]} for i in todo]
    results, timings = [], {}
    try:
        start = time.perf_counter()
        loaded = scene.load(job["scene"])
        objects = loaded.objects
        if not scene.categorised(objects):
            raise ColorizerError(f"{Path(job['scene']).name} has no categorised mesh object "
                                 "(set obj.fcol.category or obj['fcol_category'])")
        timings["load"] = round(time.perf_counter() - start, 3)
        options = options_of(job)
        stem = f"{scene_name(job['scene'])}-{job['mode']}"
        start = time.perf_counter()
        if job["mode"] == "recommend":
            from .theme import theme_colors

            first = recommend.recommend(objects, theme_colors(job["theme"])[0], options, scene=bpy.context.scene)
            samples = first.data["samples"]
            for i in todo:
                entry = {**base, "scheme": i, "key": job["keys"][i]}
                if i >= len(samples):
                    results.append({**entry, "status": "failed", "timings": dict(timings),
                                    "error": f"only {len(samples)} distinct scheme(s) for this scene"})
                    continue
                result = first if i == 0 else recommend.apply_sample(bpy.context.scene, i, options)
                results.append(finish(args, entry, result, objects, f"{stem}-{entry['key']}", timings, start,
                                      energy=samples[i]["energy"], energies=samples[i]["terms"]))
                start = time.perf_counter()
            return results
        if job["mode"] == "example":
            result = colorize.scene_by_example(objects, job["record"], options)
        else:
            result = colorize.from_photo(objects, job["photo"], options, box=box_corners(job.get("box")),
                                         confirm=bool(job.get("confirm")))
        entry = {**base, "scheme": 0, "key": job["keys"][0]}
        return [finish(args, entry, result, objects, f"{stem}-{entry['key']}", timings, start)]
    except (JobError, ColorizerError) as exc:
        message = str(exc)
    except Exception as exc:  # noqa: BLE001 - one scene's crash must not stop the batch
        message = f"{type(exc).__name__}: {exc}"
        traceback.print_exc(file=sys.stderr)
    done = {r["scheme"] for r in results}
    return results + [{**base, "scheme": i, "key": job["keys"][i], "status": "failed", "error": message,
                       "timings": dict(timings)} for i in todo if i not in done]


def finish(args, entry, result, objects, stem, timings, start, **more) -> dict:
    colorize_s = round(time.perf_counter() - start, 3)
    outputs, saved = save_outputs(args, stem, objects)
    choices, distance = choices_of(result)
    return {**entry, "status": "ok", "choices": choices, "palette_distance": distance, **more,
            "result": summary_of(result), "outputs": outputs,
            "timings": {**timings, "colorize": colorize_s, **saved}}


# --- the batch -------------------------------------------------------------------------------------

def job_label(job) -> str:
    """The job as the user gave it: its scene and mode, or where its broken line is."""
    if job.get("scene"):
        return f"{job['scene']} {job.get('mode')}"
    return f"{Path(job.get('source') or 'job list').name} line {job.get('line')}"


def done_keys(args, results) -> set:
    """The keys a run need not do again: done, and rendered when --render asks for a render."""
    return results.ok_keys(rendered=args.render)


def run_worker(args, jobs, label="") -> bool:
    """Run the jobs not done yet in this process; True when every one is ok."""
    results = ResultsFile(args.out)
    done = done_keys(args, results)
    pending = [(job, [i for i, k in enumerate(job["keys"]) if k not in done]) for job in jobs]
    pending = [(job, todo) for job, todo in pending if todo]
    if len(jobs) - len(pending):
        print(f"[batch{label}] {len(jobs) - len(pending)} of {len(jobs)} jobs already done: skipped",
              file=sys.stderr, flush=True)
    unrendered = results.ok_keys()
    redo = sum(any(job["keys"][i] in unrendered for i in todo) for job, todo in pending)
    if redo:
        print(f"[batch{label}] {redo} job(s) done before without a render: done again, with the render",
              file=sys.stderr, flush=True)
    all_ok, begin, worked = True, time.perf_counter(), 0
    for n, (job, todo) in enumerate(pending, 1):
        done = done_keys(args, results)  # another process may have done some since
        todo = [i for i in todo if job["keys"][i] not in done]
        status = "done elsewhere"
        if todo:
            with stdout_to_stderr():
                records = run_job(args, job, todo)
            for record in records:
                record["peak_rss_mb"] = peak_rss_mb()
                record["worker"] = os.getpid()
                try:
                    results.append(record)
                except OSError as exc:  # a disk that filled up: stop, every job not recorded is redone next run
                    raise JobError(f"cannot record a result in {results.path}: {exc.strerror or exc}") from None
                all_ok &= record["status"] == "ok"
                status = record["status"] + ("" if record["status"] == "ok" else f": {record.get('error')}")
            worked += any(r["status"] == "ok" for r in records)
        elapsed = time.perf_counter() - begin
        # The rate counts the scenes this run colorized: failed lines and skips take no time and say nothing.
        pace = (f" | {worked / elapsed * 60:.1f} scenes/min, ~{(len(pending) - n) * elapsed / n:.0f} s left"
                if worked and elapsed > 0 else "")
        print(f"[batch{label}] {n}/{len(pending)} {job_label(job)}: {status}{pace}", file=sys.stderr, flush=True)
    return all_ok


def forward_args(args) -> list:
    """The options a worker needs besides its slice (the jobs carry everything else)."""
    out = ["--out", str(args.out), "--engine", args.engine, "--resolution", *map(str, args.resolution),
           "--render-samples", str(args.render_samples)]
    return out + (["--render"] if args.render else [])


def worker_argv(args, job_file: Path, index: int, count: int, *, parent_pipe: bool = True) -> list:
    return ["-", *forward_args(args), "--job-file", str(job_file), "--worker", f"{index}/{count}"] + (
        ["--parent-pipe"] if parent_pipe else [])


def write_job_file(path: Path, jobs) -> None:
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(jobs))
    os.replace(tmp, path)


def run_parallel(args, jobs) -> bool:
    from . import launch

    job_file = args.out / f".batch-jobs-{os.getpid()}.json"
    write_job_file(job_file, jobs)
    count = min(args.jobs, len(jobs))
    # Each worker's stdin is a pipe this process never writes: when this process ends, however,
    # the pipe closes and the worker ends too (cli/process.end_with_parent).
    procs = [subprocess.Popen(launch.command(COMMAND, worker_argv(args, job_file, w, count)), stdin=subprocess.PIPE)
             for w in range(count)]
    try:
        codes = [p.wait() for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
        job_file.unlink(missing_ok=True)
    crashed = [c for c in codes if c not in (0, 1)]
    if crashed:
        error(f"{len(crashed)} worker(s) crashed (exit {crashed})")
    ok = done_keys(args, ResultsFile(args.out))
    return not crashed and all(k in ok for job in jobs for k in job["keys"])


def summary(args, jobs, ok_before: set, rendered_before: set, seconds) -> dict:
    """What the run did, by scheme key, from the keys done (and rendered) before it and the results file now."""
    now = ResultsFile(args.out)
    keys = {k for job in jobs for k in job["keys"]}  # a job listed twice is one job
    wanted_before, wanted = (rendered_before if args.render else ok_before), done_keys(args, now)
    new = (wanted - wanted_before) & keys
    rendered = (now.ok_keys(rendered=True) - rendered_before) & keys
    scenes = sum(any(k in new for k in job["keys"]) for job in jobs)
    return {"jobs": len(jobs), "schemes": len(keys), "skipped": len(keys & wanted_before), "done": len(new),
            "redone_for_render": len(new & ok_before), "failed": len(keys - wanted), "rendered": len(rendered),
            "results": str(now.path), "seconds": round(seconds, 2),
            "scenes_per_min": round(scenes / seconds * 60, 1) if scenes and seconds > 0 else None}


def summary_line(out: dict) -> str:
    redone = f" ({out['redone_for_render']} done before without a render)" if out["redone_for_render"] else ""
    pace = f", {out['scenes_per_min']} scenes/min" if out["scenes_per_min"] else ""
    return (f"[batch] {out['schemes']} scheme(s) of {out['jobs']} job(s): done {out['done']}{redone}, "
            f"skipped {out['skipped']} as already done, failed {out['failed']}, rendered {out['rendered']} "
            f"in {out['seconds']} s{pace}; results in {out['results']}")


def main(argv) -> int:
    """The command: argv is what follows `fcol_batch` on the command line."""
    try:
        with results_to_stdout():  # --help
            p = parser()
            args = p.parse_args(argv)
            cli_args.check_box_size(p, args)
    except SystemExit as exc:
        return refused_arguments(exc, argv)
    args.out = args.out.resolve()
    try:
        if args.job_file:  # a worker of a --jobs N batch
            check_out(args.out)
            if args.parent_pipe:
                end_with_parent()
            w, n = (int(x) for x in args.worker.split("/"))
            return cli_args.OK if run_worker(args, json.loads(args.job_file.read_text())[w::n],
                                             label=f" w{w}") else cli_args.FAILED
        jobs = collect_jobs(args)
        check_photo_options(args, jobs)  # before the output folder is made: a refusal leaves nothing
        check_out(args.out)
    except JobError as exc:
        return refuse(exc, args.json)
    if not jobs:
        return refuse("no scenes found in the inputs", args.json)
    begin = time.perf_counter()
    before = ResultsFile(args.out)
    ok_before, rendered_before = before.ok_keys(), before.ok_keys(rendered=True)
    try:
        ok = run_parallel(args, jobs) if args.jobs > 1 else run_worker(args, jobs)
    except JobError as exc:
        return refuse(exc, args.json)
    out = summary(args, jobs, ok_before, rendered_before, time.perf_counter() - begin)
    print(summary_line(out), file=sys.stderr, flush=True)
    if args.json:
        print_json({"ok": ok, **out})
    return cli_args.OK if ok else cli_args.FAILED
