"""The batch's jobs: expanded from folders, globs, scene files and JSONL job lists, each checked, each keyed.

A job is a dict: scene, mode, theme, record, photo, box, confirm, seed,
samples, randomize, color_space (a job list's line overrides the command
line's values), plus
keys, one per scheme it will write, and "error" when it cannot be run (a
broken line, a negative samples count, a seed that is not a number ...): such
a job is recorded as failed with that message, never skipped as done.
"""

from __future__ import annotations

import glob as globmod
import hashlib
import json
from pathlib import Path

from ..core.errors import ColorizerError

MODES = ("recommend", "example", "photo")
FIELDS = ("scene", "mode", "theme", "record", "photo", "box", "confirm", "seed", "samples", "randomize",
          "color_space", "theme_strength")
DEFAULT_SPACE = "lab"


class JobError(Exception):
    """A batch that cannot start (no such job list, an unusable output folder), with a clear message."""


def job_key(job: dict, scheme: int) -> str:
    """A job's scheme's identity in results.jsonl: the same for the same request, whatever the run."""
    scene = str(Path(job["scene"]).resolve()) if isinstance(job.get("scene"), str) else ""
    params = {k: job.get(k) for k in ("mode", "theme", "record", "photo", "seed")}
    # Only when not the default, so the keys of results written before these options existed still match.
    if job.get("randomize"):
        params["randomize"] = True
    if job.get("color_space", DEFAULT_SPACE) != DEFAULT_SPACE:
        params["color_space"] = job["color_space"]
    if job.get("mode") == "recommend" and job.get("theme_strength", _default_strength()) != _default_strength():
        params["theme_strength"] = job["theme_strength"]
    if job.get("mode") == "photo":  # where the object is, and a fit taken as confirmed, change the result
        if job.get("box") is not None:
            params["box"] = job["box"]
        if job.get("confirm"):
            params["confirm"] = True
    if job.get("error"):
        params["line"] = [job.get("source"), job.get("line")]
    text = json.dumps([scene, params, scheme], sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def _default_strength() -> float:
    from ..core.theme_adapt import DEFAULT_STRENGTH

    return DEFAULT_STRENGTH


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def problem(job: dict) -> str | None:
    """Why the job cannot be run, or None."""
    from ..app.options import SPACES

    if not isinstance(job.get("scene"), str) or not job["scene"]:
        return "no \"scene\" path"
    if job.get("mode") not in MODES:
        return f"unknown mode {job.get('mode')!r} (expected {', '.join(MODES)})"
    if not _is_int(job.get("seed")) or job["seed"] < 0:
        return f"the seed must be a whole number of at least 0, got {job.get('seed')!r}"
    if not _is_int(job.get("samples")) or job["samples"] < 1:
        return f"samples must be a whole number of at least 1, got {job.get('samples')!r}"
    if not isinstance(job.get("randomize"), bool):
        return f"randomize must be true or false, got {job.get('randomize')!r}"
    if not isinstance(job.get("confirm", False), bool):
        return f"confirm must be true or false, got {job.get('confirm')!r}"
    box = job.get("box")
    if box is not None and not (isinstance(box, (list, tuple)) and len(box) == 4 and all(map(_is_int, box))
                                and min(box[:2]) >= 0 and min(box[2:]) >= 1):
        return f"box must be [X, Y, W, H], whole numbers with a width and height of at least 1, got {box!r}"
    if job.get("color_space") not in SPACES:
        return f"unknown colour space {job.get('color_space')!r} (expected {' or '.join(SPACES)})"
    strength = job.get("theme_strength", _default_strength())
    if isinstance(strength, bool) or not isinstance(strength, (int, float)) or not 0.0 <= strength <= 1.0:
        return f"theme_strength must be a number from 0 to 1, got {strength!r}"
    if job["mode"] == "recommend":
        from .theme import theme_colors

        try:
            theme_colors(job.get("theme"))
        except ColorizerError as exc:
            return f"the theme {job.get('theme')!r} is not usable: {exc}"
    if job["mode"] == "example" and not job.get("record"):
        return "example mode needs a scene record id (\"record\", --record)"
    if job["mode"] == "photo" and not job.get("photo"):
        return "photo mode needs a photo (\"photo\", --photo)"
    return None


def _scene_files(folder: Path) -> list:
    return sorted(set(folder.rglob("*.blend")) | set(folder.rglob("scene.json")))


def _job_list_text(path: Path) -> str:
    """The job list's text; JobError for one that is empty or not text (a binary file named .jsonl)."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise JobError(f"the job list {path} cannot be read: {exc.strerror or exc}") from None
    if not data.strip():
        raise JobError(f"the job list {path} is empty ({len(data)} bytes): no jobs in it")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise JobError(f"the job list {path} is not text (byte {exc.start} of {len(data)} is not UTF-8): "
                       "one JSON object per line expected") from None


def _from_job_list(path: Path, defaults: dict) -> list:
    jobs = []
    for n, line in enumerate(_job_list_text(path).splitlines(), 1):
        if not line.strip():
            continue
        where = {"source": str(path), "line": n}
        try:
            entry = json.loads(line)
        except ValueError as exc:
            jobs.append({**defaults, **where, "scene": None, "error": f"{path.name} line {n}: broken job line ({exc})"})
            continue
        if not isinstance(entry, dict):
            jobs.append({**defaults, **where, "scene": None,
                         "error": f"{path.name} line {n}: broken job line (not a JSON object)"})
            continue
        unknown = sorted(set(entry) - set(FIELDS))
        job = {**defaults, **{k: v for k, v in entry.items() if k in FIELDS and v is not None}, **where}
        for name in ("scene", "photo"):  # relative to the job list where that is where they are
            if isinstance(entry.get(name), str) and not Path(entry[name]).is_absolute() and (
                    path.parent / entry[name]).exists():
                job[name] = str(path.parent / entry[name])
        if unknown:
            job["error"] = f"{path.name} line {n}: unknown field(s) {', '.join(unknown)} (known: {', '.join(FIELDS)})"
        jobs.append(job)
    return jobs


def collect(inputs, defaults: dict) -> list:
    """Every job of the inputs, checked and keyed."""
    jobs = []
    for item in inputs:
        path = Path(item)
        if path.suffix == ".jsonl":
            if not path.is_file():
                raise JobError(f"no such job list: {path}")
            jobs += _from_job_list(path, defaults)
        elif path.is_dir():
            jobs += [{**defaults, "scene": str(f)} for f in _scene_files(path)]
        elif any(c in item for c in "*?["):
            jobs += [{**defaults, "scene": f} for f in sorted(globmod.glob(item, recursive=True))]
        else:
            jobs.append({**defaults, "scene": item})
    for job in jobs:
        if not job.get("error"):
            why = problem(job)
            if why:
                where = f"{Path(job['source']).name} line {job['line']}: " if job.get("line") else ""
                job["error"] = where + why
        if job.get("error"):
            job["samples"] = 1
        elif job["mode"] != "recommend":
            job["samples"] = 1
        job["keys"] = [job_key(job, i) for i in range(job["samples"])]
    return jobs
