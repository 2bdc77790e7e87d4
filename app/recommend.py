"""Recommend a scheme from a colour theme (the paper's MRF), and apply another of its ranked samples.

The objects taking part are the ones given (the selection, or the scene's
objects when nothing is selected), plus every locked object of the scene:
locked objects stay as they are and the rest re-optimises around them.
The samples are stored on the scene (Scene.fcol.scheme_samples) with the
scene's other writes, so "Apply Sample" can put on another one later.

Theme strength (Options.theme_strength, core/theme_adapt.py): the chosen
image objects' recolourable parts are adapted toward the theme before they
are written, and E_D and E_C rank the samples on those adapted palettes; the walls
and floors among the objects take theme colours by lightness, as Retexture
by Theme gives them. 0 is the paper's pure retrieval (walls and floors keep
their materials). Locked objects keep their materials.
"""

from __future__ import annotations

import time

from ..bridge import colorization, library, materials, recommend as scheme
from ..core.errors import ColorizerError
from ..core.palette import parse_theme, to_hex
from . import result
from . import writing
from ..core.blas import one_thread_while
from .colorize import plan_notices
from .options import Options, theme_rgb
from .result import Notice, Result


def candidates(objects, scene) -> list:
    """The given meshes (none given: the scene's), plus the scene's locked meshes.

    Raises when objects were given but none is a mesh: a selected camera must not recolour the whole room.
    """
    objects = [o for o in objects if o is not None] or list(scene.objects)
    meshes = [o for o in objects if o.type == "MESH"]
    if objects and not meshes:
        raise ColorizerError("No mesh among the selected objects: select furniture, or nothing for the whole scene")
    names = {o.name for o in meshes}
    locked = [o for o in scene.objects if o.type == "MESH" and o.fcol.scheme_lock and o.name not in names]
    return meshes + locked


class Job:
    """One recommendation in three steps, so a modal operator can sample off the main thread.

        job = start(objects, theme, options, scene=scene)   # reads the scene, checks; raises, changes nothing
        job.sample()                                          # numpy only: safe in a worker thread
        result = finish(job)                                  # plans and writes the best sample
    """

    def __init__(self, scene, options, db, lib, nodes, objects, locks, left_out, problem, surfaces=()):
        self.scene, self.options, self.db, self.lib = scene, options, db, lib
        self.surfaces = list(surfaces)
        self.nodes, self.objects, self.locks, self.left_out, self.problem = nodes, objects, locks, left_out, problem
        self.fraction = 0.0
        self.stop_requested = False
        self.found = None
        self.error = None
        self.started = time.perf_counter()

    def stop(self) -> None:
        """Ask the sampler to stop at its next sweep; the best sample so far is kept."""
        self.stop_requested = True

    @one_thread_while
    def sample(self, progress=None) -> None:
        def tick(fraction):
            self.fraction = float(fraction)
            if progress is not None and progress(fraction) is False:
                self.stop_requested = True
            return not self.stop_requested

        o = self.options
        try:
            self.found = self.problem.sample(seed=o.scheme_seed, top_k=o.scheme_count, progress=tick,
                                             max_sweeps=o.scheme_max_sweeps, max_seconds=o.scheme_max_seconds)
        except Exception as exc:  # noqa: BLE001 - handed to the main thread, which reports it
            self.error = exc


@one_thread_while
def start(objects, theme, options: Options, *, scene) -> Job:
    """Check the request and build the scene's MRF; raises ColorizerError and changes nothing."""
    theme = theme_rgb(theme)
    db = colorization.get_database(options)
    chosen = candidates(objects, scene)
    if not chosen:
        raise ColorizerError("The scene has no mesh objects to recommend a scheme for")
    nodes, left_out = scheme.scene_nodes(chosen, db)
    if not nodes:
        raise ColorizerError("No object to recommend a scheme for: no mesh object has a furniture category with "
                             "image objects in the database (guess or set the categories first)"
                             + ("; " + "; ".join(left_out) if left_out else ""))
    by_name = {o.name: o for o in chosen}
    objects_of = {n.name: by_name[n.name] for n in nodes}
    locks = {n.name: scheme.lock_of(objects_of[n.name], db) for n in nodes if objects_of[n.name].fcol.scheme_lock}
    lib = library.get_library(options)
    problem = scheme.build_problem(nodes, theme, db=db, model=scheme.get_model(options), objects=objects_of,
                                   library=lib, beta=options.scheme_beta, gamma=options.scheme_gamma, locks=locks,
                                   theme_strength=options.theme_strength)
    surfaces = scheme.surface_objects(chosen) if options.theme_strength > 0 else []
    return Job(scene, options, db, lib, nodes, objects_of, locks, left_out, problem, surfaces)


@one_thread_while
def finish(job: Job) -> Result:
    """Plan the best sample, check it, write it and store the ranked samples."""
    if job.error is not None:
        if isinstance(job.error, ColorizerError):
            raise job.error
        raise ColorizerError(f"The sampler failed: {type(job.error).__name__}: {job.error}")
    found = job.found
    if found is None or not found["samples"]:
        raise ColorizerError("The sampler was stopped before it found a sample: nothing changed")
    samples = found["samples"]
    best = samples[0]
    plan_start = time.perf_counter()
    pairs = scheme.plan_sample(best, job.nodes, job.objects, job.db, job.lib, job.options, keep=set(job.locks))
    surface_plans = scheme.plan_surfaces(job.surfaces, best["theme"], best["theme_strength"], job.lib, job.options)
    timings = {"sample": found["seconds"], "plan": time.perf_counter() - plan_start}

    cancelled = job.stop_requested and found["stopped"] == "cancelled"
    notices = plan_notices([p for _, p in pairs])
    if cancelled:
        notices.append(Notice(result.CANCELLED, f"stopped after {found['sweeps']} sweep(s): applied the best "
                                                "sample found so far"))
    elif found["stopped"] in ("max_sweeps", "max_seconds"):
        notices.append(Notice(result.SAMPLER_CAP, f"the sampler stopped at its {found['stopped'].replace('_', ' ')} "
                                                  "cap before the energy was stable"))
    if found["all_locked"]:
        notices.append(Notice(result.ALL_LOCKED, "every object is locked: nothing to re-optimise, kept the locked "
                                                 "configuration"))
    if job.left_out:
        notices.append(Notice(result.NOT_A_NODE, _left_out_text(job.left_out, surface_plans)))
    terms = best["terms"]
    summary = (f"{len(job.nodes)} object(s), {len(job.locks)} locked; {len(samples)} sample(s) in "
               f"{found['sweeps']} sweep(s) ({found['stopped']}, {found['seconds']:.1f} s); best E "
               f"{best['energy']:.1f} (E_D {terms['E_D']:.1f}, E_S {terms['E_S']:.1f}, E_C {terms['E_C']:.1f})")

    write_start = time.perf_counter()
    reports = _write(pairs, surface_plans)
    notices += writing.mapping_notices([obj for obj, _ in pairs])
    _store(job.scene.fcol, samples, summary, best["theme"], best["theme_strength"])
    timings["write"] = time.perf_counter() - write_start
    data = {"samples": samples, "applied": 0, "sweeps": found["sweeps"], "stopped": found["stopped"],
            "cancelled": cancelled, "locked": found["locked"], "nodes": [n.name for n in job.nodes],
            "matched": found["matched"],
            "theme_strength": best["theme_strength"],
            "surfaces": sorted({obj.name for p in surface_plans for obj, _ in p.slots})}
    return Result("recommend", "Recommended a scheme: " + summary, list(reports), notices, timings, reports, data)


def recommend(objects, theme, options: Options, *, scene, progress=None) -> Result:
    """Sample the scheme MRF for `objects` under `theme`, store the ranked samples, apply the best.

    progress(fraction) may return False to stop: the best sample so far is applied (a CANCELLED notice).
    """
    job = start(objects, theme, options, scene=scene)
    job.sample(progress)
    return finish(job)


def _left_out_text(left_out, surface_plans) -> str:
    themed = {obj.name for p in surface_plans for obj, _ in p.slots}
    kept = [t for t in left_out if t.split(" (")[0] not in themed]
    parts = []
    if themed:
        parts.append("walls and floors take theme colours by lightness: " + ", ".join(sorted(themed)))
    if kept:
        parts.append("left out (materials kept): " + "; ".join(kept))
    return "; ".join(parts)


def _write(pairs, surface_plans) -> dict:
    """Check every swatch of the furniture and the surfaces, then write them all.

    One write phase for both (app/colorize.write_plans' for the furniture, with the surfaces), so the
    unused swatch materials are purged once, after everything is written.
    """
    with materials.swatch_files_checked_once():  # checked here, not again for every object written
        writing.check_swatches([p.swatch for p in surface_plans if p.swatch is not None]
                               + writing.swatches_of([plan for _, plan in pairs]))
        furniture = [obj for obj, _ in pairs]
        surfaces = sorted({obj for p in surface_plans for obj, _ in p.slots}, key=lambda o: o.name)
        with writing.writing(furniture + [obj for obj in surfaces if obj not in furniture]):
            reports = {obj.name: colorization.write_plan(obj, plan) for obj, plan in pairs}
            if surface_plans:
                scheme.write_surfaces(surface_plans)
    return reports


def _store(settings, samples, summary, theme, strength) -> None:
    settings.scheme_samples.clear()
    for sample in samples:
        item = settings.scheme_samples.add()
        item.energy = sample["energy"]
        item.e_d = sample["terms"]["E_D"]
        item.e_s = sample["terms"]["E_S"]
        item.e_c = sample["terms"]["E_C"]
        item.choice = scheme.encode_choice(sample["choice"])
    settings.scheme_applied = 0
    settings.scheme_summary = summary
    settings.scheme_samples_theme = " ".join(to_hex(c) for c in theme)
    settings.scheme_samples_strength = float(strength)


def stored_samples(settings) -> list:
    """The scene's stored samples as plain data, best first, with the theme they were recommended for."""
    theme, strength = _stored_theme(settings)
    return [{"energy": s.energy, "terms": {"E_D": s.e_d, "E_S": s.e_s, "E_C": s.e_c},
             "choice": scheme.decode_choice(s.choice), "theme": theme, "theme_strength": strength}
            for s in settings.scheme_samples]


def _stored_theme(settings) -> tuple:
    """(theme as five [r, g, b], strength) of the stored samples; (None, 0) when none is stored."""
    text = settings.scheme_samples_theme
    if not text:
        return None, 0.0
    try:
        theme = [list(map(float, c)) for c in parse_theme(text)]
    except Exception:  # noqa: BLE001 - a hand-edited property: apply the stored choice as retrieved
        return None, 0.0
    return theme, float(settings.scheme_samples_strength)


@one_thread_while
def apply_sample(scene, index: int, options: Options) -> Result:
    """Colorize the scene by stored sample `index` (0 the best) of the last recommendation."""
    start = time.perf_counter()
    settings = scene.fcol
    samples = settings.scheme_samples
    if not samples:
        raise ColorizerError("No stored samples: recommend a scheme first")
    if not 0 <= index < len(samples):
        raise ColorizerError(f"There are samples 1-{len(samples)}, not {index + 1}")
    item = samples[index]
    choice = scheme.decode_choice(item.choice)
    db = colorization.get_database(options)
    objects, nodes = {}, []
    for name in sorted(choice):
        obj = scene.objects.get(name)
        if obj is None or obj.type != "MESH":
            raise ColorizerError(f"{name} is no longer a mesh of the scene: recommend again")
        category = colorization.object_category(obj)
        if category is None:
            raise ColorizerError(f"{name} has no furniture category any more: recommend again")
        objects[name] = obj
        nodes.append(scheme.Node(name, category))
    theme, strength = _stored_theme(settings)
    lib = library.get_library(options)
    locked = {name for name, obj in objects.items() if obj.fcol.scheme_lock}
    sample = {"choice": choice, "theme": theme, "theme_strength": strength}
    pairs = scheme.plan_sample(sample, nodes, objects, db, lib, options, keep=locked)
    surface_plans = []
    if theme is not None and strength > 0:
        surface_plans = scheme.plan_surfaces(scheme.surface_objects(scene.objects), theme, strength, lib, options)
    timings = {"plan": time.perf_counter() - start}
    reports = _write(pairs, surface_plans)
    settings.scheme_applied = index
    timings["write"] = time.perf_counter() - start - timings["plan"]
    message = (f"Applied sample {index + 1} of {len(samples)} (E {item.energy:.1f}, E_C {item.e_c:.1f}) "
               f"to {len(pairs)} object(s)")
    notices = plan_notices([p for _, p in pairs]) + writing.mapping_notices([obj for obj, _ in pairs])
    return Result("apply_sample", message, list(reports), notices, timings, reports,
                  {"index": index, "choice": choice})

