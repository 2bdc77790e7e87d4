"""Which way a furniture model stands and faces, read from its shape.

A model file's axes are the exporter's: Y-up or Z-up, facing +Z, -Y or
anywhere, and often scaled to a unit box, where the category's usual size
(core/units.py) says nothing. Everything after the import (the segmentation's
heights and normals, the photo fit's views round the front) wants the
extension's frame: Z up, the front facing -Y. This module finds the turn that
takes a model there, among the 24 that map axes onto axes (6 up axes x 4
fronts), in two steps, each a linear score over a few numbers of the shape
seen in a candidate frame (surface samples, the box scaled to unit sides, so
a unit-box file and a metre file read the same):

- Up, per candidate axis (`up_features`): the area along the height in
  horizontal surfaces (seats, tops, shelves) and in vertical ones, how much
  of the footprint each height covers, the footprint of the bottom and top
  slices, how far the area lies from the vertical axis per height, the
  proportions, and whether the model would stand: the margin by which its
  centre of area lies inside the support polygon of what touches the floor
  (a chair on its backrest's edge or a bed on its headboard would fall).
- Front, per horizontal axis once up is known (`front_features`): the area
  from front to back at four heights, split into faces that face the front
  or back (a back panel, a backrest, doors) and the rest, how far it lies
  from the middle plane, and how much of the front and back slices is
  covered (a bookcase's back panel against its open shelves).

The weights are per category on top of shared ones, fitted by logistic
regression on the library's TRAIN models turned every way (`python -m
dev.build.orientation`, database/orientation/scorer.json; `python -m
dev.eval.orientation` measures them on models they never saw, in
reports/segmentation.json's `orientation`). Where the category has a usual
size, what it says of each up axis is taken off its score (`size_misfit`,
core/units.up_misfits): that helps files in a real unit, not unit boxes.

The file's own convention (the turn an importer already applies) is kept
unless another reading scores better by a margin (`Margins`: to tip it onto
a side, to turn it upside down, to face it another way), chosen with the
weights on the train split: a file that is already right is not turned on a
near tie. Where the up axis wins by less than the close-call margin
(`Scorer.close_call`, chosen out of fold on the train split to flag the
most wrong up axes and the fewest right ones), the reason says so: the user
is asked to check it, and to give the up axis where it stands wrong.

Pure numpy.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ColorizerError

AXES = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0), "+z": (0, 0, 1), "-z": (0, 0, -1)}
# The extension's frame: what every core module after the import assumes.
UP, FRONT = "+z", "-y"
# What an OBJ file implies when it says nothing: Y up, facing +Z (what Blender imports is UP, FRONT).
OBJ_CONVENTION = ("+y", "+z")
SAMPLES = 10_000
HEIGHTS = 10          # bins along the height
FOOTPRINT = 6         # cells per side of a height bin's footprint
SLICE_CELLS = 12      # cells per side of the floor and top slices' footprints
SLICE = 0.03          # share of the height (or depth) that counts as the bottom, top, front or back slice
FLOOR = 0.02          # share of the height that touches the floor
DEPTHS, BANDS = 8, 4  # front-to-back bins, height bands of the front features
SIZE_WEIGHT = 2.0         # logit per unit of size misfit (capped at 1) taken off an up axis the size rules out
BUNDLED = Path(__file__).resolve().parents[1] / "database" / "orientation"
CLOSE_CALL_WORDS = "; a close call: give the up axis if it stands wrong"


class OrientationError(ColorizerError):
    """An up or front axis that is not one, or the two not at right angles."""


def parse_axis(text: str, what: str) -> str:
    """'+x', '-Y', 'z' (meaning +z) as one of AXES; OrientationError otherwise."""
    word = str(text).strip().lower()
    if word in ("x", "y", "z"):
        word = "+" + word
    if word not in AXES:
        raise OrientationError(f"unknown {what} axis {text!r} (expected one of {', '.join(AXES)})")
    return word


def rotation(up: str, front: str) -> np.ndarray:
    """The 3x3 turn that takes a model whose up is `up` and front `front` to Z up, facing -Y."""
    u, f = np.array(AXES[up], float), np.array(AXES[front], float)
    if abs(u @ f) > 0.5:
        raise OrientationError(f"the front {front} cannot lie along the up axis {up}")
    return np.stack([np.cross(-f, u), -f, u])


def fronts_of(up: str) -> list:
    """The four axes at right angles to `up`."""
    return [f for f in AXES if np.dot(AXES[f], AXES[up]) == 0]


def turns() -> list:
    """Every (up, front): the 24 turns of a box onto itself."""
    return [(u, f) for u in AXES for f in fronts_of(u)]


@dataclass(frozen=True)
class Orientation:
    up: str                  # the file's axis that points up
    front: str               # the file's axis the model faces along (towards the viewer)
    source: str              # "given", "shape" (the scores decided), "convention" (kept: nothing beat it)
    margin: float            # up score over the best other up axis (logit; 0 when given)
    reason: str
    close_call: bool = False  # the up axis was not given and won by less than the scorer's close-call margin

    @property
    def matrix(self) -> np.ndarray:
        return rotation(self.up, self.front)

    @property
    def is_identity(self) -> bool:
        return self.up == UP and self.front == FRONT

    def as_json(self) -> dict:
        return {"up": self.up, "front": self.front, "source": self.source, "margin": round(self.margin, 3),
                "close_call": self.close_call, "reason": self.reason}


# --- what the shape says ---------------------------------------------------------------------------------

def surface_samples(vertices, triangles, samples: int = SAMPLES, seed: int = 0) -> tuple:
    """(points, squared normal components) of `samples` points spread on the surface by area."""
    v = np.asarray(vertices, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    if len(t) == 0:
        raise OrientationError("the mesh has no faces to read its orientation from")
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    cross = np.cross(b - a, c - a)
    area = np.linalg.norm(cross, axis=1)
    if not np.isfinite(area).all() or area.sum() <= 0:
        raise OrientationError("the mesh has no area to read its orientation from")
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(t), size=samples, p=area / area.sum())
    r1, r2 = rng.random(samples), rng.random(samples)
    s = np.sqrt(r1)
    points = (1 - s)[:, None] * a[pick] + (s * (1 - r2))[:, None] * b[pick] + (s * r2)[:, None] * c[pick]
    normals = cross[pick] / area[pick][:, None]
    return points, normals ** 2


def _frame(points, normal_sq, up: str, front: str) -> tuple:
    """The samples in the candidate frame, each axis scaled to 0..1; their normals; the box's sides."""
    r = rotation(up, front)
    q = points @ r.T
    lo, hi = q.min(axis=0), q.max(axis=0)
    return (q - lo) / np.maximum(hi - lo, 1e-12), normal_sq @ np.abs(r).T, hi - lo


def _covered(uv: np.ndarray, cells: int) -> float:
    """Share of a cells x cells footprint that points (0..1 coordinates) fall in."""
    if not len(uv):
        return 0.0
    c = np.clip((uv * cells).astype(np.int64), 0, cells - 1)
    return len(np.unique(c[:, 0] * cells + c[:, 1])) / cells ** 2


def convex_hull(points: np.ndarray) -> np.ndarray:
    """The 2D convex hull, counter-clockwise (Andrew's monotone chain), of points rounded to 1e-3."""
    pts = np.unique(np.round(points, 3), axis=0)
    if len(pts) < 3:
        return pts

    def half(chain):
        # plain floats: np.cross per point pair took most of the pose's time
        out = []
        for x, y in chain:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (y - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (x - out[-2][0])) <= 0:
                out.pop()
            out.append((x, y))
        return out

    listed = pts.tolist()
    lower, upper = half(listed), half(listed[::-1])
    return np.array(lower[:-1] + upper[:-1])


def stability(u: np.ndarray) -> tuple:
    """(margin of the centre of area inside the floor's support polygon, the polygon's area), unit footprint."""
    hull = convex_hull(u[u[:, 2] < FLOOR, :2])
    if len(hull) < 3:
        return -0.5, 0.0
    edge = np.roll(hull, -1, axis=0) - hull
    inward = np.stack([-edge[:, 1], edge[:, 0]], axis=1) / np.maximum(np.linalg.norm(edge, axis=1), 1e-12)[:, None]
    margin = float(((u[:, :2].mean(axis=0) - hull) * inward).sum(axis=1).min())
    area = 0.5 * abs(np.dot(hull[:, 0], np.roll(hull[:, 1], -1)) - np.dot(hull[:, 1], np.roll(hull[:, 0], -1)))
    return float(np.clip(margin, -0.5, 0.5)), float(area)


def up_features(points, normal_sq, up: str) -> np.ndarray:
    """What the shape says of `up` being its up axis (module docstring); the same for every front."""
    u, w, sides = _frame(points, normal_sq, up, fronts_of(up)[0])
    z, n = u[:, 2], len(u)
    level = np.clip((z * HEIGHTS).astype(np.int64), 0, HEIGHTS - 1)
    flat = np.bincount(level, weights=w[:, 2], minlength=HEIGHTS) / n
    upright = np.bincount(level, weights=1 - w[:, 2], minlength=HEIGHTS) / n
    cover = [_covered(u[level == b, :2], FOOTPRINT) for b in range(HEIGHTS)]
    bottom, top = z < SLICE, z > 1 - SLICE
    ends = [_covered(u[bottom, :2], SLICE_CELLS), _covered(u[top, :2], SLICE_CELLS), bottom.mean(), top.mean()]
    spread = np.abs(u[:, :2] - 0.5).max(axis=1)
    spread = [spread[level == b].mean() if (level == b).any() else 0.0 for b in range(0, HEIGHTS, 2)]
    across = np.sort(sides[:2])
    aspect = np.log(np.array([sides[2] / max(across[1], 1e-12), sides[2] / max(across[0], 1e-12)]) + 1e-6)
    return np.concatenate([np.sqrt(flat), np.sqrt(upright), cover, ends, spread, aspect, [z.mean()],
                           stability(u), [1.0]])


def front_features(points, normal_sq, up: str, front: str) -> np.ndarray:
    """What the shape says of `front` being its front, `up` its up (module docstring)."""
    u, w, sides = _frame(points, normal_sq, up, front)
    depth, z, n = u[:, 1], u[:, 2], len(u)
    cell = (np.clip((z * BANDS).astype(np.int64), 0, BANDS - 1) * DEPTHS
            + np.clip((depth * DEPTHS).astype(np.int64), 0, DEPTHS - 1))
    facing = np.bincount(cell, weights=w[:, 1], minlength=DEPTHS * BANDS) / n
    other = np.bincount(cell, weights=1 - w[:, 1], minlength=DEPTHS * BANDS) / n
    side = np.clip((np.abs(u[:, 0] - 0.5) * 6).astype(np.int64), 0, 2)
    by_side = np.bincount(side * DEPTHS + np.clip((depth * DEPTHS).astype(np.int64), 0, DEPTHS - 1),
                          minlength=3 * DEPTHS) / n
    near, far = depth < SLICE, depth > 1 - SLICE
    ends = [_covered(u[near][:, [0, 2]], SLICE_CELLS), _covered(u[far][:, [0, 2]], SLICE_CELLS), near.mean(), far.mean()]
    return np.concatenate([np.sqrt(facing), np.sqrt(other), np.sqrt(by_side), ends,
                           [np.log(sides[1] / max(sides[0], 1e-12) + 1e-6), depth.mean(), 1.0]])


# --- the scores --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Margins:
    """How much better (logit) another reading must score than the file's convention to be taken.

    Exporters swap Y and Z but hardly ever write a model upside down, so turning the convention's up
    axis over (`flip`) may take more than tipping it onto a side (`up`); `front`: another front, once up
    is known. Chosen by dev.build.orientation on the train split, kept in scorer.json.
    """
    up: float
    flip: float
    front: float


@dataclass(frozen=True)
class Scorer:
    categories: tuple        # the categories with weights of their own
    up: np.ndarray           # (1 + len(categories), n_up_features): shared weights, then each category's
    front: np.ndarray        # (1 + len(categories), n_front_features)
    margins: Margins
    close_call: float        # an up axis found by less than this (logit) over the next one is a close call

    @classmethod
    def load(cls, folder: Path = BUNDLED) -> "Scorer":
        path = Path(folder) / "scorer.json"
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            margins = data["margins"]
            out = cls(tuple(data["categories"]), np.asarray(data["up"], dtype=np.float64),
                      np.asarray(data["front"], dtype=np.float64),
                      Margins(float(margins["up"]), float(margins["flip"]), float(margins["front"])),
                      float(data["close_call"]["margin"]))
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise OrientationError(f"no usable orientation scorer at {path}: {exc}") from None
        if out.up.shape[0] != len(out.categories) + 1 or out.front.shape[0] != len(out.categories) + 1:
            raise OrientationError(f"the orientation scorer at {path} has weights for another set of categories")
        return out

    def weights(self, table: np.ndarray, category: str | None) -> np.ndarray:
        if category in self.categories:
            return table[0] + table[1 + self.categories.index(category)]
        return table[0]


def with_category(rows: np.ndarray, category: str | None, categories) -> np.ndarray:
    """Feature rows laid out for shared + per-category weights (what Scorer.weights sums)."""
    rows = np.atleast_2d(rows)
    out = np.zeros((len(rows), rows.shape[1] * (1 + len(categories))))
    out[:, :rows.shape[1]] = rows
    if category in categories:
        k = 1 + list(categories).index(category)
        out[:, k * rows.shape[1]:(k + 1) * rows.shape[1]] = rows
    return out


_loaded: dict = {}


def bundled() -> Scorer:
    if "bundled" not in _loaded:
        _loaded["bundled"] = Scorer.load()
    return _loaded["bundled"]


def up_scores(points, normal_sq, category: str | None, scorer: Scorer) -> dict:
    w = scorer.weights(scorer.up, category)
    return {up: float(up_features(points, normal_sq, up) @ w) for up in AXES}


def front_scores(points, normal_sq, up: str, category: str | None, scorer: Scorer) -> dict:
    w = scorer.weights(scorer.front, category)
    return {f: float(front_features(points, normal_sq, up, f) @ w) for f in fronts_of(up)}


def decide_up(scores: dict, conv_up: str, margins: Margins, *, front: str | None = None,
              size_misfit=None) -> tuple:
    """(up axis, its margin over the best other, whether it is the convention's) from up_scores.

    `size_misfit` {axis: misfit} is taken off the scores; with `front` given, only the axes at right
    angles to it can be up. The convention's axis is kept unless another beats it by margins.up
    (margins.flip for the axis opposite).
    """
    scores = dict(scores)
    for axis, misfit in (size_misfit or {}).items():
        scores[axis] -= SIZE_WEIGHT * min(float(misfit), 1.0)
    if front is not None:
        scores = {a: s for a, s in scores.items() if np.dot(AXES[a], AXES[front]) == 0}
    found = max(scores, key=lambda a: (scores[a], a == conv_up))
    flipped = tuple(-np.array(AXES[conv_up])) == AXES[found]
    if conv_up in scores and scores[conv_up] >= scores[found] - (margins.flip if flipped else margins.up):
        found = conv_up
    margin = scores[found] - max(s for a, s in scores.items() if a != found)
    return found, float(margin), found == conv_up


def decide_front(scores: dict, conv_front: str, margins: Margins) -> tuple:
    """(front, whether it is the convention's) from front_scores: the convention's unless beaten by margins.front."""
    front = max(scores, key=lambda f: (scores[f], f == conv_front))
    if conv_front in scores and scores[conv_front] >= scores[front] - margins.front:
        front = conv_front
    return front, front == conv_front


def find(vertices, triangles, category: str | None, *, up: str | None = None, front: str | None = None,
         convention=(UP, FRONT), size_misfit=None, scorer: Scorer | None = None, seed: int = 0) -> Orientation:
    """The file's up and front axes. `up`/`front` given are taken as told; the other is found.

    `convention` is the (up, front) the file's format implies (an OBJ: +y,
    +z; what Blender imported: +z, -y). `size_misfit`, where given, is
    {up axis: how far the category's usual size is from the best reading of
    the file with that up} (core/units.py), subtracted from the up scores.
    """
    up = parse_axis(up, "up") if up is not None else None
    front = parse_axis(front, "front") if front is not None else None
    if up is not None and front is not None:
        rotation(up, front)
        return Orientation(up, front, "given", 0.0, f"up {up}, front {front} as given")
    points, normal_sq = surface_samples(vertices, triangles, seed=seed)
    return find_in_samples(points, normal_sq, category, up=up, front=front, convention=convention,
                           size_misfit=size_misfit, scorer=scorer)


def find_in_samples(points, normal_sq, category: str | None, *, up: str | None = None, front: str | None = None,
                    convention=(UP, FRONT), size_misfit=None, scorer: Scorer | None = None) -> Orientation:
    """find, from the file's surface_samples (the axes given already parsed, not both)."""
    scorer = scorer or bundled()
    if up is None:
        scores = up_scores(points, normal_sq, category, scorer)
        up, margin, kept = decide_up(scores, convention[0], scorer.margins, front=front, size_misfit=size_misfit)
        up_source = "convention" if kept else "shape"
    else:
        margin, up_source = 0.0, "given"
    if front is None:
        front, kept = decide_front(front_scores(points, normal_sq, up, category, scorer),
                                   conventional_front(convention, up), scorer.margins)
        front_source = "convention" if kept else "shape"
    else:
        front_source = "given"
    sources = {up_source, front_source}
    source = "shape" if "shape" in sources else ("convention" if "convention" in sources else "given")
    words = {"given": "as given", "convention": "the file's convention", "shape": "from the shape"}
    close = up_source != "given" and margin < scorer.close_call
    reason = f"up {up} ({words[up_source]}{CLOSE_CALL_WORDS if close else ''}), front {front} ({words[front_source]})"
    return Orientation(up, front, source, float(margin), reason, close)


def conventional_front(convention, up: str) -> str:
    """The convention's front, or where `up` lies along it, the one a tip onto its back or face gives."""
    conv_up, conv_front = convention
    along = int(np.dot(AXES[up], AXES[conv_front]))
    if along == 0:
        return conv_front
    return next(a for a, v in AXES.items() if tuple(-along * np.array(AXES[conv_up])) == v)


def read_pose(vertices, triangles, category: str | None, *, unit: str | None = None, up: str | None = None,
              front: str | None = None, convention=(UP, FRONT)) -> tuple:
    """(Orientation, units.UnitGuess) of a model file: which way it stands and faces, then its unit.

    The up axis from the shape and, where the category has a usual size, from
    that size too (core/units.up_misfits); the unit from the size of the
    model turned upright. The guess's `up` names the file's up axis ("y" and
    "z" for +y and +z, as before six axes were read) and its reason says
    both.
    """
    from dataclasses import replace

    from . import object_category, units

    vertices = np.asarray(vertices, dtype=np.float64)
    extents = vertices.max(axis=0) - vertices.min(axis=0)
    try:
        misfit = units.up_misfits(extents, category, unit) if category in object_category.SIZES else None
    except KeyError:
        raise OrientationError(f"unknown unit {unit!r} (expected {', '.join(units.UNITS)})") from None
    pose = find(vertices, triangles, category, up=up, front=front, convention=convention, size_misfit=misfit)
    try:
        guess = units.guess(np.abs(pose.matrix) @ extents, category, unit=unit, up="z")
    except ValueError as exc:
        raise OrientationError(str(exc)) from None
    short = pose.up[1:] if pose.up.startswith("+") else pose.up
    size = object_category.describe_size(guess.dimensions)
    # "given" only when both were told; a unit told with the axes found says how they were found
    source = guess.source if unit is None else ("given" if pose.source == "given" else pose.source)
    reason = f"{guess.unit}{' as given' if unit else ''}, {pose.reason}: {size}"
    if unit is None and guess.source == "size" and object_category.misfit(category, guess.dimensions) > 0:
        reason += f" (no reading fits a {category}'s usual size)"
    return pose, replace(guess, up=short, source=source, reason=reason)


def upright(vertices, orientation: Orientation) -> np.ndarray:
    """The vertices turned to Z up, facing -Y (the same array when no turn is needed)."""
    if orientation.is_identity:
        return vertices
    return np.asarray(vertices, dtype=np.float64) @ orientation.matrix.T
