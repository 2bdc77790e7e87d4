"""Recommend a colour scheme for a whole scene (paper section 5.2): the MRF over the scene's objects.

    nodes, skipped = scene_nodes(objects, db)         # which objects take part, and why the others don't
    result = recommend(nodes, theme, db=db, model=model, locks={"Bed": "CURRENT"})
    pairs = plan_sample(result["samples"][1], nodes, objects, db, lib)  # plans all; app/ checks and writes

Every categorised, not ignored mesh object whose category has image objects
in the database is a node; its states are the database's image objects of
its category (core/scheme_model.build_problem), and core/mrf.sample returns
the distinct configurations of lowest E = E_D + beta E_S + gamma E_C.

The database has no image objects of some categories (wall, floor): such
objects are no node, keep their materials, and are reported as skipped.

Locks (the paper's interactive refinement): {object name: image object id}
keeps the object on that image object, {object name: "CURRENT"} keeps it on
the palette of its current look (current_palette below); the other objects
are re-optimised around the locked ones. A locked object keeps its
materials: applying a sample does not rewrite it.

Theme strength (core/theme_adapt.py): the MRF's E_D and E_C see every state's
image object adapted toward the theme on its own (its recolourable parts'
palettes moved to theme colours, lightness order kept; its natural parts
moved inside the texture library's gamuts), so a state is judged as it will
look; E_C weighs theme_adapt.theme_gamma(gamma, strength). The chosen
objects are then adapted together (room_adapted,
theme_adapt.room_assignment): the room's largest part groups take
distinct theme colours, as Retexture by Theme spreads them, and the final
samples are ranked on E_D and E_C of those palettes (SceneProblem.room_terms),
so they are ranked by how the room will look;
plan_sample hands the adapted image objects to colorization.plan_object.
A photo image object's parts have no roles, so no material, until they are
matched to a mesh's roles: every state, ranking and write sees them matched
on the node's own mesh first (resolved_states, colorization.resolve_parts).
Copies of one model in one room (the dining chairs, a bedroom's two
nightstands) take one image object: matching_groups finds them, and the
sampler sees each group as one node (core/mrf.contract), so they always
match. Copies in two rooms are free to differ; a locked copy keeps its lock,
and one whose match_copies is off is chosen on its own.
The pair terms E_S join objects of one room only (room_of): a home of
several rooms is one MRF, one theme, without terms across its walls.
Strength 0 is the paper's pure retrieval. Walls and floors are no nodes; plan_surfaces gives their slots a
theme colour by lightness, as Retexture by Theme does, mixed by the strength.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass

import numpy as np

from ..core import mrf
from ..core import retexture as core_retexture
from ..core import scheme_model as sm
from ..core import theme_adapt
from ..core.errors import ColorizerError, PaletteError
from ..core.palette import PALETTE_SIZE
from . import colorization, kept, segment

CURRENT = "CURRENT"
ROOM_KEY = "fcol_room"  # set by scene_builder.build_rooms on every object of a home's room
# Bounds of one recommendation: the sampler stops on its own when the best
# energy is stable (core/mrf.PATIENCE sweeps), else at these caps.
MAX_SWEEPS = 400
MAX_SECONDS = 20.0
DEFAULT_STRENGTH = theme_adapt.DEFAULT_STRENGTH


@dataclass(frozen=True)
class Node:
    name: str       # the Blender object's name
    category: str


_models: dict = {}


def get_model(settings=None) -> sm.SchemeModel:
    """The scheme model beside the database in use (database/scheme_model), loaded once per folder."""
    folder = colorization.database_root(settings) / "scheme_model"
    index = folder / sm.INDEX
    try:
        stamp = index.stat().st_mtime_ns
    except OSError:
        raise ColorizerError(f"The database has no scheme model ({folder}): run make scheme-model") from None
    cached = _models.get(str(folder))
    if cached is None or cached[0] != stamp:
        _models[str(folder)] = (stamp, sm.SchemeModel.load(folder))
    return _models[str(folder)][1]


# --- which objects take part ------------------------------------------------------------

def scene_nodes(objects, db) -> tuple[list[Node], list[str]]:
    """(nodes, skipped): the objects that are MRF nodes, by name, and why each other one is not."""
    with_objects = {o.category for o in db.image_objects.values()}
    nodes, skipped = [], []
    for obj in sorted(objects, key=lambda o: o.name):
        if obj.type != "MESH":
            continue
        if obj.fcol.ignore:
            skipped.append(f"{obj.name} (set to be ignored)")
            continue
        category = colorization.object_category(obj)
        if category is None:
            skipped.append(f"{obj.name} (no furniture category)")
            continue
        if category not in with_objects:
            skipped.append(f"{obj.name} (the database has no image objects of {category}: materials kept)")
            continue
        if len(obj.data.polygons) == 0:
            skipped.append(f"{obj.name} (mesh without faces)")
            continue
        if obj.library is not None or obj.data.library is not None:
            skipped.append(f"{obj.name} (linked from a library)")
            continue
        nodes.append(Node(obj.name, category))
    return nodes, skipped


def lock_of(obj, db) -> str:
    """What a locked object is kept on: the image object it is colorized by, else its current materials.

    Once a part wears another of its alternatives than the nearest, the user
    has chosen swatches per part: the lock keeps those (its current materials).
    """
    ident = obj.fcol.colorized_by
    found = db.image_objects.get(ident) if ident else None
    picked = any(slot.chosen != 0 for slot in obj.fcol.slots if hasattr(slot, "chosen"))
    if found is not None and found.category == colorization.object_category(obj) and not picked:
        return ident
    return CURRENT


def current_palette(obj, library=None) -> np.ndarray:
    """The (5, 3) sRGB palette of the object's current look.

    Every material slot contributes colours weighted by the area of its
    polygons: a slot showing a library swatch (recorded in obj.fcol.slots)
    its swatch palette (each colour by its share), any other slot the colour
    it looks (bridge.slots.slot_color: texture mean, else base colour). The
    five heaviest colours, largest first, are the palette; with fewer than
    five the heaviest repeat in order. No material at all: mid grey.
    """
    from . import slots as bridge_slots

    mesh = obj.data
    n = len(mesh.polygons)
    areas = np.empty(n, dtype=np.float64)
    mesh.polygons.foreach_get("area", areas)
    indices = np.empty(n, dtype=np.int32)
    mesh.polygons.foreach_get("material_index", indices)
    records = obj.fcol.slots
    colours, weights = [], []
    for s, slot in enumerate(obj.material_slots):
        area = float(areas[indices == s].sum())
        if area <= 0:
            continue
        swatch = None
        if library is not None and s < len(records) and records[s].swatch_id:
            swatch = library.by_id.get(records[s].swatch_id)
        if swatch is not None:
            for c, w in zip(swatch.palette.colors, swatch.palette.weights):
                colours.append(np.asarray(c, dtype=np.float64))
                weights.append(area * float(w))
            continue
        colour = bridge_slots.slot_color(slot.material)
        if colour is not None:
            colours.append(np.clip(np.asarray(colour, dtype=np.float64)[:3], 0, 1))
            weights.append(area)
    if not colours:
        return np.full((PALETTE_SIZE, 3), 0.5)
    order = np.argsort(-np.asarray(weights), kind="stable")[:PALETTE_SIZE]
    picked = [colours[i] for i in order]
    return np.stack([picked[k % len(picked)] for k in range(PALETTE_SIZE)])


# --- the recommendation --------------------------------------------------------------------

def check_theme(theme) -> np.ndarray:
    try:
        return sm.check_palette(theme, "the colour theme")
    except PaletteError as exc:
        raise ColorizerError(f"The colour theme is not five valid colours: {exc}") from None


def recommend(nodes, theme, *, db, model, objects=None, library=None, beta: float = sm.BETA,
              gamma: float = sm.GAMMA, seed: int = 0, top_k: int = 10, locks=None, progress=None,
              max_sweeps: int = MAX_SWEEPS, max_seconds: float = MAX_SECONDS,
              theme_strength: float = DEFAULT_STRENGTH) -> dict:
    """The ranked distinct samples of the scene's scheme MRF, as plain data.

    nodes: scene_nodes' nodes. objects: {name: Blender object}, needed for
    "CURRENT" locks (their palette is read off the object). progress(fraction)
    may return False to stop early. Returns {"samples": [{"energy", "terms":
    {"E_D", "E_S", "E_C"}, "choice": {name: image object id | "CURRENT"}, "theme": [[r, g, b] x5],
    "theme_strength", "locked": [names]}], "stopped", "sweeps", "seconds", "locked": {name: id | "CURRENT"}}.
    """
    problem = build_problem(nodes, theme, db=db, model=model, objects=objects, library=library, beta=beta,
                            gamma=gamma, locks=locks, theme_strength=theme_strength)
    if top_k < 1:
        raise ColorizerError("The number of samples must be at least 1")
    return problem.sample(seed=seed, top_k=top_k, progress=progress, max_sweeps=max_sweeps, max_seconds=max_seconds)


@dataclass(frozen=True)
class SceneProblem:
    """The scheme MRF of one scene, built from Blender state; sampling it touches no Blender data.

    So a modal operator can sample in a worker thread and write in the main one.
    """
    nodes: tuple
    scheme: object        # core.scheme_model.SchemeProblem
    locks: dict           # node index -> image object id, or a (5, 3) palette for "CURRENT"
    theme: tuple = ()     # the theme, five (r, g, b) in 0-1
    theme_strength: float = 0.0
    db: object = None     # with model and areas: E_C of the samples on the room's adapted palettes
    model: object = None
    areas: tuple = ()     # per node, the object's surface area (room_weights)
    library: object = None  # the texture library whose gamuts bound the natural parts (adapter_of)
    resolved: tuple = ()  # per node, {image object id: that photo image object resolved on the node's mesh}
    matched: tuple = ()   # groups of node indices that take one image object (matching_groups)

    def state_object(self, i: int, ident: str):
        """Node i's image object `ident` as it colours the node's mesh (resolve_parts: a photo's parts matched)."""
        found = self.resolved[i].get(ident) if i < len(self.resolved) else None
        return found if found is not None else self.db.image_objects[ident]

    def room_terms(self, configs) -> list:
        """[(E_D, E_C)] of configurations on the palettes the room will be written with (room_adapted's).

        The MRF adapts every state on its own (what a node's state can know);
        the sample's objects are adapted together (theme_adapt.room_assignment),
        so the final samples are ranked on these. E_D of all the configurations'
        adapted palettes is computed in one call per category.
        """
        from ..core.palette import srgb_to_lab

        sp = self.scheme
        out, rows = [], {}
        for c, config in enumerate(configs):
            described = sp.describe(config)
            free = [i for i, (_, ident) in enumerate(described) if i not in self.locks and ident is not None]
            kept = [i for i in range(len(described)) if i not in free]
            e_d = sum(float(sp.data[i][int(config[i])]) for i in kept)
            e_c = sum(float(sp.theme[i][int(config[i])]) for i in kept)
            if free:
                objs = [self.state_object(i, described[i][1]) for i in free]
                pals = adapter_of(self.db, self.library).room_palettes(objs, [self.areas[i] for i in free], self.theme,
                                                         self.theme_strength)
                lab = srgb_to_lab(np.clip(np.stack(pals), 0.0, 1.0))
                e_c += float(self.model.theme_distance(np.asarray(self.theme), lab).sum() / self.model.theme_scale)
                for k, i in enumerate(free):
                    rows.setdefault(described[i][0], []).append((c, lab[k]))
            out.append([e_d, e_c])
        for category, entries in rows.items():
            energies = self.model.data_energy(category, np.stack([lab for _, lab in entries]))
            for (c, _), e in zip(entries, energies):
                out[c][0] += float(e)
        return [tuple(v) for v in out]

    def room_e_c(self, config) -> float:
        return self.room_terms([config])[0][1]

    def sample(self, *, seed: int = 0, top_k: int = 10, progress=None, max_sweeps: int = MAX_SWEEPS,
               max_seconds: float = MAX_SECONDS) -> dict:
        start = time.perf_counter()
        timed_out = [False]

        def tick(fraction):
            if progress is not None and progress(fraction) is False:
                return False
            if time.perf_counter() - start > max_seconds:
                timed_out[0] = True
                return False
            return True

        sp, nodes = self.scheme, self.nodes
        # Every node has one state when all are locked: the sampler returns that configuration ("fixed").
        # Copies that must match are one node of the sampled problem (mrf.contract).
        contracted = mrf.contract(sp.problem, self.matched) if self.matched else None
        result = mrf.sample(sp.problem if contracted is None else contracted.problem, seed=seed, top_k=top_k,
                            max_sweeps=max(1, max_sweeps), progress=tick, progress_every=1)
        configs, energies = result.configs, result.energies
        if contracted is not None:
            configs = contracted.expand(configs)
            energies = sp.problem.energies(configs)
        samples = []
        theme = [list(c) for c in self.theme]
        locked_names = sorted(nodes[i].name for i in self.locks)
        room = self.theme_strength > 0 and self.db is not None and self.model is not None
        room_terms = self.room_terms(configs) if room else None
        for n, (config, energy) in enumerate(zip(configs, energies)):
            terms = sp.terms(config)
            if room:
                # E_S stays the MRF's: its independent edges count the states' own adapted E_D.
                terms["E_D"], terms["E_C"] = room_terms[n]
                energy = terms["E_D"] + sp.beta * terms["E_S"] + sp.gamma * terms["E_C"]
            choice = {}
            for node, (_, ident) in zip(nodes, sp.describe(config)):
                choice[node.name] = CURRENT if ident is None else ident
            samples.append({"energy": float(energy),
                            "terms": {k: float(terms[k]) for k in ("E_D", "E_S", "E_C")},
                            "choice": choice, "theme": theme, "theme_strength": self.theme_strength,
                            "locked": locked_names})
        if room:
            samples.sort(key=lambda sample: sample["energy"])  # stable: the sampler's order among equals
        stopped = "max_seconds" if timed_out[0] else result.stopped
        locked = {nodes[i].name: (CURRENT if not isinstance(v, str) else v) for i, v in self.locks.items()}
        return {"samples": samples, "stopped": stopped, "sweeps": int(result.sweeps),
                "distinct": int(result.distinct), "seconds": time.perf_counter() - start, "locked": locked,
                "all_locked": len(locked) == len(nodes),
                "matched": [[nodes[i].name for i in group] for group in self.matched]}


def build_problem(nodes, theme, *, db, model, objects=None, library=None, beta: float = sm.BETA,
                  gamma: float = sm.GAMMA, locks=None, theme_strength: float = DEFAULT_STRENGTH) -> SceneProblem:
    """Check the request and build the scene's MRF (reads the locked objects' current looks).

    With a theme strength above 0, E_D and E_C of every state are measured on
    its image object adapted toward the theme (what plan_sample will write),
    and E_C weighs theme_adapt.theme_gamma(gamma, strength).
    """
    nodes = list(nodes)
    if not nodes:
        raise ColorizerError("No object to recommend a scheme for: the scene has no mesh object with a furniture "
                             "category that the database has image objects of (guess or set the categories first)")
    theme_rgb = check_theme(theme)
    strength = check_strength(theme_strength)
    for name, value in (("beta", beta), ("gamma", gamma)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
            raise ColorizerError(f"{name} must be a finite number >= 0, not {value!r}")
    index = {node.name: i for i, node in enumerate(nodes)}
    core_locks = {}
    for name, value in sorted((locks or {}).items()):
        if name not in index:
            raise ColorizerError(f"A lock names {name!r}, which is not an object of the recommendation")
        node = nodes[index[name]]
        if value == CURRENT:
            obj = (objects or {}).get(name)
            if obj is None:
                raise ColorizerError(f"{name} is locked to its current materials, but the object is not given")
            core_locks[index[name]] = current_palette(obj, library)
        else:
            found = db.image_objects.get(value) if isinstance(value, str) else None
            if found is None:
                raise ColorizerError(f"{name} is locked to {value!r}, which is not an image object of the database")
            if found.category != node.category:
                raise ColorizerError(f"{name} is locked to {value}, a {found.category}, but {name} is a "
                                     f"{node.category}")
            core_locks[index[name]] = value
    theme_palettes = None
    resolved = ()
    if strength > 0:
        adapter = adapter_of(db, library)
        theme_palettes, resolved, adapted, states_of = [], [], {}, {}
        for i, node in enumerate(nodes):
            if i in core_locks:
                theme_palettes.append(None)  # kept as it is: E_C of what it shows
                resolved.append({})
                continue
            if node.category not in states_of:  # once per category: a room has a dozen chairs
                states_of[node.category] = sorted(db.of_category(node.category), key=lambda o: o.id)
            states = states_of[node.category]
            on_mesh = resolved_states((objects or {}).get(node.name), node.category, states)
            resolved.append({o.id: o for o, stored in zip(on_mesh, states) if o is not stored})
            # Nodes of one category on one mesh (a room's chairs) share their states' palettes.
            key = tuple(id(o) for o in on_mesh)
            if key not in adapted:
                adapted[key] = adapter.palettes(on_mesh, theme_rgb, strength) if states else None
            theme_palettes.append(adapted[key])
    try:
        sp = sm.build_problem(model, db, [n.category for n in nodes], theme_rgb, beta=beta,
                              gamma=theme_adapt.theme_gamma(gamma, strength),
                              locks=core_locks, theme_palettes=theme_palettes,
                              rooms=[room_of((objects or {}).get(n.name)) for n in nodes])
    except sm.SchemeModelError as exc:
        raise ColorizerError(f"Cannot build the scheme problem: {exc}") from None
    areas = room_weights(nodes, objects) if strength > 0 else ()
    return SceneProblem(tuple(nodes), sp, core_locks, tuple(tuple(float(v) for v in c) for c in theme_rgb),
                        strength, db if strength > 0 else None, model if strength > 0 else None, areas, library,
                        tuple(resolved), matching_groups(nodes, objects, core_locks))


def room_of(obj) -> str:
    """The room of a home the object stands in: its ROOM_KEY property (build_room sets it for each room
    of a home); "" without one, so a scene of one room is one room whatever its collections."""
    room = obj.get(ROOM_KEY) if obj is not None else None
    return room if isinstance(room, str) else ""


def matching_groups(nodes, objects, locked=()) -> tuple:
    """Groups of node indices that take one image object: copies of one model in one room, none locked.

    A room is room_of's; a model is the category and the mesh's vertices (its
    copies, imported again or duplicated, have the same ones in their own space).
    Six dining chairs then always match, as one chair; the chairs of two rooms
    may differ. A locked copy keeps its lock and leaves its group, and so does
    a copy whose Match copies the user turned off (obj.fcol.match_copies).
    """
    groups = {}
    for i, node in enumerate(nodes):
        obj = (objects or {}).get(node.name)
        if obj is None or i in locked or not obj.fcol.match_copies:
            continue
        groups.setdefault((node.category, room_of(obj), mesh_shape(obj.data)), []).append(i)
    return tuple(tuple(group) for group in groups.values() if len(group) > 1)


SHAPES_CAPACITY = 256
_shapes: dict = {}  # digest of a mesh's read geometry (bridge/segment.mesh_geometry) -> mesh_shape's digest


def mesh_shape(mesh) -> tuple:
    """(vertices, faces, digest of the vertex positions to 0.1 mm): equal for the copies of one model.

    The positions are the ones segment.mesh_geometry keeps (read again only when they changed; reading
    them as float64 through the vertices costs some 1 ms per chair), and the digest is kept by theirs."""
    geometry = segment.mesh_geometry(mesh)
    digest = _shapes.get(geometry.digest)
    if digest is None:
        co = geometry.positions.astype(np.float64)  # float32 as stored: the values vertices.co reads
        # + 0.0: a -0.0 rounded is 0.0, so the copies hash alike
        digest = hashlib.blake2b((np.round(co, 4) + 0.0).tobytes(), digest_size=16).hexdigest()
        if len(_shapes) >= SHAPES_CAPACITY:
            _shapes.clear()
        _shapes[geometry.digest] = digest
    return len(mesh.vertices), len(mesh.polygons), digest


def resolved_states(obj, category, image_objects) -> list:
    """The image objects as they colour `obj` (colorization.resolve_parts): its photo image objects' parts
    take the roles, and so the materials, the photo match gives them on this mesh, so the theme adapts
    them as it will write them. Without the object, as stored."""
    if obj is None:
        return list(image_objects)
    return colorization.resolve_parts(obj, category, image_objects)


def room_weights(nodes, objects=None) -> tuple:
    """Per node, the surface of its object's world bounding box (objects by name, else the Blender data's):
    how much of the room it is, for theme_adapt.room_assignment. An object not found weighs 1 m^2."""
    out = []
    for node in nodes:
        obj = (objects or {}).get(node.name)
        if obj is None:
            try:
                import bpy

                obj = bpy.data.objects.get(node.name)
            except ImportError:
                obj = None
        area = 1.0
        if obj is not None:
            x, y, z = (float(v) for v in obj.dimensions)
            area = 2.0 * (x * y + y * z + z * x)
        out.append(area if math.isfinite(area) and area > 0 else 1.0)
    return tuple(out)


def room_adapted(sample, nodes, objects, db, keep=(), library=None) -> dict:
    """{node name: image object as the sample writes it}: the objects not kept adapted together toward
    the sample's theme (theme_adapt.room_assignment), each resolved on its mesh first (resolved_states);
    strength 0 or no theme: as stored."""
    theme = sample.get("theme")
    strength = check_strength(sample.get("theme_strength", 0.0) if theme is not None else 0.0)
    choice = sample["choice"]
    names, objs = [], []
    for node in nodes:
        ident = choice.get(node.name)
        if ident is None or ident == CURRENT or node.name in keep:
            continue
        found = db.image_objects.get(ident)
        if found is not None:
            names.append(node)
            objs.append(found)
    if strength == 0 or theme is None or not objs:
        return {node.name: o for node, o in zip(names, objs)}
    objs = [resolved_states((objects or {}).get(node.name), node.category, [o])[0] for node, o in zip(names, objs)]
    weights = room_weights(names, objects)
    adapted = adapter_of(db, library).room(objs, weights, check_theme(theme), strength)
    return {node.name: o for node, o in zip(names, adapted)}


def check_strength(value) -> float:
    try:
        return theme_adapt.check_strength(value)
    except theme_adapt.ThemeAdaptError as exc:
        raise ColorizerError(f"The theme strength is not usable: {exc}") from None


_adapters: dict = {}


def adapter_of(db, library=None) -> theme_adapt.Adapter:
    """One theme adapter (layouts of the image objects) per loaded database and texture library.

    The library's natural gamuts let natural parts move toward the theme inside
    them (theme_adapt.natural_shifts); None: the bundled library's.
    """
    if library is None:
        from .library import get_library

        library = get_library()
    key = (id(db), id(library))
    found = _adapters.get(key)
    if found is None or found[0] is not db or found[1] is not library:
        _adapters.clear()
        found = (db, library, theme_adapt.Adapter(gamut_of=library.gamut, store=kept.store(kept.LAYOUTS)))
        _adapters[key] = found
    return found[2]


def adapted_image_object(image_object, db, theme, strength: float, library=None):
    """The image object as the sample writes it: adapted toward the theme (strength 0: as stored)."""
    strength = check_strength(strength)
    if strength == 0 or theme is None:
        return image_object
    return adapter_of(db, library).image_object(image_object, check_theme(theme), strength)


# --- applying one sample ------------------------------------------------------------------------

def plan_sample(sample, nodes, objects, db, library, settings=None, *, keep=None) -> list:
    """[(object, ObjectPlan)] of every object the sample gives an image object; raises, changes nothing.

    Objects kept on their current materials ("CURRENT") and the locked ones
    (keep, else the sample's "locked") are not planned: they keep their
    materials. With the sample's "theme" and "theme_strength" the image
    objects are adapted toward the theme first, all together (room_adapted).
    """
    keep = set(sample.get("locked", ()) if keep is None else keep)
    options = {}
    if settings is not None:
        options = {"randomize": settings.randomize, "seed": settings.seed, "space": settings.color_space}
    choice = sample["choice"]
    adapted = room_adapted(sample, nodes, objects, db, keep, library)
    out = []
    for node in nodes:
        ident = choice.get(node.name)
        if ident is None:
            raise ColorizerError(f"The sample has no choice for {node.name}: recommend again")
        if ident == CURRENT or node.name in keep:
            continue
        obj = objects.get(node.name)
        if obj is None:
            raise ColorizerError(f"{node.name} is no longer in the scene: recommend again")
        image_object = db.image_objects.get(ident)
        if image_object is None:
            raise ColorizerError(f"The database has no image object {ident!r} any more: recommend again")
        written = adapted.get(node.name, image_object)
        out.append((obj, colorization.plan_object(obj, node.category, image_object, library=library,
                                                  written=None if written is image_object else written,
                                                  designer_classes=False, **options)))
    return out


# --- walls and floors ------------------------------------------------------------------------------

@dataclass(frozen=True)
class SurfacePlan:
    """One material group of the room's walls and floors: the slots and what they get."""
    slots: tuple          # ((object, slot index), ...)
    category: str         # the slots' material category
    theme_index: int      # the theme colour the group follows
    color: np.ndarray     # the target colour, sRGB (the group's own moved toward the theme colour)
    swatch: object        # the library swatch, or None: a flat colour
    tint: np.ndarray | None  # the colour the swatch is written in (None: as it is)


def surface_objects(objects) -> list:
    """The walls and floors among the objects that a recommendation may retexture (not ignored or locked)."""
    from ..core import roles

    out = []
    for obj in sorted(objects, key=lambda o: o.name):
        if obj.type != "MESH" or obj.fcol.ignore or obj.fcol.scheme_lock or len(obj.data.polygons) == 0:
            continue
        if obj.library is not None or obj.data.library is not None:
            continue
        category = colorization.object_category(obj)
        if category is not None and roles.BY_NAME[category].surface:
            out.append(obj)
    return out


def plan_surfaces(objects, theme, strength: float, library, settings=None) -> list:
    """[SurfacePlan] for the walls and floors among `objects`; changes nothing ([] at strength 0).

    The slots are grouped by their original material and category, and the
    groups take theme colours by lightness as Retexture by Theme does
    (core/retexture.assign_theme_colors); each group's target is its own
    colour moved toward its theme colour by the strength. A group gets the
    swatch of its category nearest the target, written in it where the
    category is recolourable (paint, wallpaper); natural categories (a
    wooden floor) stay inside their category's colours (core/recolour.py).
    """
    from . import mesh, slots

    strength = check_strength(strength)
    surfaces = surface_objects(objects)
    if strength == 0 or not surfaces:
        return []
    theme_rgb = check_theme(theme)
    areas, members, colours = {}, {}, {}
    for obj in surfaces:
        entries = slots.sync_slots(obj)
        slot_areas = mesh.slot_areas(obj)
        for index, entry in enumerate(entries):
            state = obj.fcol
            if state.has_originals and index < len(state.originals):
                original = state.originals[index].material
            else:
                original = obj.material_slots[index].material if index < len(obj.material_slots) else None
            key = (original.name if original else f"{obj.name}#{index}", entry.category)
            areas[key] = areas.get(key, 0.0) + float(slot_areas[index])
            members.setdefault(key, []).append((obj, index))
            if key not in colours:
                colours[key] = slots.slot_color(original)
    groups = [core_retexture.SlotGroup(k, k[1], a, colours[k]) for k, a in areas.items()]
    available = library.categories()
    space = getattr(settings, "color_space", None) or "lab"
    out = []
    for group, (k, target) in zip(groups, theme_adapt.surface_targets(groups, theme_rgb, strength)):
        swatch = None
        if available.get(group.category):
            # Written as core/recolour.py says: a recolourable swatch in the target colour, a natural one
            # moved a little toward it inside its category's colours.
            swatch = library.as_written(library.nearest_to_color(target, group.category, space=space)[0].swatch,
                                        target)
        tint = None if swatch is None else swatch.tint
        out.append(SurfacePlan(tuple(members[group.key]), group.category, k, target, swatch, tint))
    return out


def write_surfaces(plans) -> None:
    """Write the surface plans (only writes; inside the action's writing context)."""
    from . import materials

    for plan in plans:
        if plan.swatch is None:
            material = materials.flat_material(plan.category, plan.color)
        else:
            material = materials.swatch_material(plan.swatch)  # in the swatch's own tint
        for obj, index in plan.slots:
            materials.assign_slot(obj, index, material)
            obj.fcol.slots[index].swatch_id = material.get(materials.SWATCH_ID, "")


# --- stored samples ---------------------------------------------------------------------------------

def encode_choice(choice: dict) -> str:
    return json.dumps(choice, sort_keys=True)


def decode_choice(text: str) -> dict:
    try:
        value = json.loads(text)
    except (TypeError, ValueError):
        raise ColorizerError("The stored sample is corrupt: recommend again") from None
    if not isinstance(value, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in value.items()):
        raise ColorizerError("The stored sample is corrupt: recommend again")
    return value
