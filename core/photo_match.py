"""Which roles of a segmented model each part of the user's photo covers.

`core/photo_parts.py` splits a photographed piece of furniture into 1-4 parts
by colour, but a photo part has no roles. The segmented model has roles but
no colours. What both sides can measure is the same few numbers: each part's
share of the object's visible area and its vertical layout (centroid and
range of heights, 0 at the bottom of the object's bounding box, 1 at the top),
plus a material category where one is known on both sides.

The model's side: `role_stats`
    The photo shows the object from the front or three-quarters, a little
    from above, so a role's share of the photo is its share of what such a
    view sees, not of the mesh's surface. Points are sampled uniformly on the
    surface and splatted orthographically into a coarse grid seen from each
    direction in `view`; the point nearest the camera wins each cell (a
    point z-buffer: back faces and hidden surfaces count nothing, without an
    exact visibility test and whatever way the mesh's normals point). A role's
    area is its share of the cells won, over all views together; its heights
    are those of its winning points along the view's screen-up axis (Z for a
    horizontal view), as shares of the visible object's height in that view,
    which is how photo_parts measures a photo part.

    The default view is the two three-quarter views, 35 degrees to either
    side and 20 degrees above: a real photo's angle is unknown, and the two
    together are symmetric. Checked against the pixel counts of the
    database's renders of the TRAIN models (732 renders), the mean
    total-variation distance between estimated and rendered role shares is
    0.091-0.095 with these views (elevation 25 or 18), 0.106 with one
    frontal view 20 degrees up, 0.20 with a horizontal front view, 0.175 for
    plain surface area, and 0.165-0.25 for area weighted by |normal . view|
    (the weighting without occlusion, which lets the underside of a seat and
    the inside of a cabinet count). Two of the renders' four cameras are
    35 degrees round and 18 up, so these numbers flatter the choice a
    little; a photo's angle varies more.

The matching: `match_photo_parts`
    A model has at most 8 roles and a photo at most 4 parts, so every
    assignment of roles to parts is enumerated (4^8 = 65536 at most, as
    arrays). When there are no more parts than roles, every part must get a
    role; with more parts than roles, parts may stay empty at a price. The
    roles given to a part form its union: areas summed, centroid weighted by
    area, height range the union of ranges. Its cost, summed over parts:

        W_AREA     * |area - union area|
      + W_CENTROID * |centroid - union centroid|
      + W_RANGE    * (|low - union low| + |high - union high|) / 2
      + W_EMPTY    per part left without a role (only possible with more parts than roles)
      + W_MATERIAL per role whose material category is known and differs from
                   its part's (when the part's is known too)

    Photo parts are put in a canonical order first (area, then height) and
    ties between assignments are broken by that order, so the answer does not
    depend on the order the parts came in.

    The weights were picked by a grid search on the render image objects of
    the TRAIN models with at least two parts (524 of them, roles stripped;
    `python -m dev.eval.photo_match`, which also scores the test models):
    W_AREA 1 (only ratios matter), W_CENTROID 8, W_RANGE 16 put 0.819 of
    them exactly right (area alone 0.573, layout alone 0.800). The optimum
    is flat: every centroid weight from 4 to 16 with a range weight from 16
    to 32 gives 0.815-0.821, one to three objects apart, so what matters is
    that area counts little beside layout. W_MATERIAL 4 was chosen on the
    same objects with the renders' material categories on both sides (0.924
    exactly right). W_EMPTY matters only with more parts than roles, which
    no render has, and is set by hand to 0.25: leaving a part empty should
    cost less than a poor fit but not be free. Test numbers:
    reports/photo_match.json. Render parts are exact, so a real photo's
    colour parts will do worse.

The aligned view
    With the silhouette-aligned label view (core/silhouette.py) the matching
    knows more: how many of each role's pixels fall in each photo part
    (`votes`). Two things come from them. The roles' area shares are the
    view's (`vote_stats`): the view was searched to fit the photo, so a
    cabinet's top seen edge-on or a handle hidden behind a door counts as
    little as it shows, where the default views above guess. And
    W_OVERLAP times the share of the role pixels that fall outside the part
    given to their role (`overlap_terms`). The layout terms keep the default
    views' heights, weighted by ALIGNED_WEIGHTS. All of W_OVERLAP,
    OVERLAP_NORM and ALIGNED_WEIGHTS' centroid and range were chosen together
    on the train render objects (each render's "photo" its model's own label
    pass from the render's camera, which the candidate views do not
    include): W_CENTROID 0, W_RANGE 1, W_OVERLAP 10 with the shares of all
    pixels put 0.966 of the 524 exactly right, against 0.920 with the
    default views' areas at the same weights. The grid's runners-up are
    0.960-0.964.

Confidence
    Costs are turned into a Boltzmann distribution over all assignments,
    p_i = exp(-(cost_i - cost_best) / T) / sum_j exp(-(cost_j - cost_best) / T),
    and the confidence is the expected share of the model's visible area
    that an assignment drawn from it puts where the best one does:

        confidence = sum_i p_i * sum_r area_r * [part_i(r) == part_best(r)]

    It is 1 when the best clearly beats every alternative and lower when
    close runners-up move much area; runners-up that only move a sliver of
    handle barely count. With one photo part there is one possible
    assignment, every role to it, and the confidence is 1: there is nothing
    to choose. T = CONFIDENCE_TEMPERATURE = 0.5 ranks right above
    wrong answers best on the train objects at the weights above (AUC 0.855
    for an exactly right assignment). A factor
    exp(-cost_best / CONFIDENCE_COST) for how small the cost itself is was
    tried and is off (CONFIDENCE_COST None): the best cost barely tells
    right from wrong, and the factor lowered the train AUC to 0.74 at best.
    Read the confidence as the expected share of the area placed right, not
    as the probability that every role is right, which it overstates
    (reports/photo_match.json, test.confidence).

Pure numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ColorizerError

W_AREA = 1.0
W_CENTROID = 8.0
W_RANGE = 16.0
W_EMPTY = 0.25
W_MATERIAL = 4.0
WEIGHTS = {"area": W_AREA, "centroid": W_CENTROID, "range": W_RANGE, "empty": W_EMPTY, "material": W_MATERIAL}
TERMS = tuple(WEIGHTS)

CONFIDENCE_TEMPERATURE = 0.5
CONFIDENCE_COST = None  # off: see the module docstring's Confidence

MAX_ASSIGNMENTS = 1_000_000  # 5 parts x 8 roles is 390,625; photo_parts gives at most 4 parts

# The point z-buffer. A cell that no point of the nearest surface fell in is
# won by one behind it, mostly the same part's far side; splatting each point
# into 2x2 cells to close such holes, or 200,000 samples, or a 128 or 160 grid
# changed the train renders' share error by under 0.007 (0.092 here), so the
# cheap setting stays (about 0.1 s per model on one core).
GRID = 96
SAMPLES = 60_000


class PhotoMatchError(ColorizerError):
    """Photo parts or model roles that cannot be matched (none, or malformed)."""


def view_direction(azimuth: float, elevation: float) -> np.ndarray:
    """Unit vector from the object towards a camera `azimuth` degrees round from the front (-Y), `elevation` up."""
    a, e = math.radians(azimuth), math.radians(elevation)
    return np.array([math.sin(a) * math.cos(e), -math.cos(a) * math.cos(e), math.sin(e)])


PHOTO_VIEWS = (tuple(view_direction(-35.0, 20.0)), tuple(view_direction(35.0, 20.0)))


@dataclass(frozen=True)
class RoleStats:
    role: str
    area: float                       # share of the model's visible area; sums to 1 over roles
    centroid_y: float                 # 0 bottom .. 1 top of the visible object's bounding box
    y_range: tuple[float, float]


@dataclass(frozen=True)
class PhotoMatch:
    parts: tuple          # per photo part (in the order given), the tuple of roles it covers
    cost: float           # mismatch of the chosen assignment, lower is better
    confidence: float     # 0..1, see the module docstring
    alternatives: int     # assignments compared


# --- the model's side ------------------------------------------------------------------------------

def _screen_axes(toward_camera: np.ndarray) -> tuple:
    """(right, up) of an orthographic camera looking along -toward_camera, Z up on screen."""
    forward = -toward_camera
    right = np.cross(forward, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-9:  # looking straight down or up: screen-up is +Y
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    return right, np.cross(right, forward)


def _views(view) -> np.ndarray:
    views = np.atleast_2d(np.asarray(view, dtype=np.float64))
    if views.ndim != 2 or views.shape[1] != 3 or not np.all(np.isfinite(views)):
        raise PhotoMatchError(f"a view is a direction (x, y, z) or a list of them, got {view!r}")
    norms = np.linalg.norm(views, axis=1)
    if np.any(norms < 1e-9):
        raise PhotoMatchError("a view direction is zero")
    return views / norms[:, None]


def role_stats(vertices, triangles, tri_component, component_role, category_roles,
               view=PHOTO_VIEWS, *, grid: int = GRID, samples: int = SAMPLES, seed: int = 0) -> list[RoleStats]:
    """Visible area share and vertical layout of every role present on a mesh (Z up, front facing -Y).

    `component_role` indexes `category_roles`; `view` is one direction from
    the object towards the camera or several (their visible cells are
    pooled). Roles are listed in `category_roles` order; a role whose
    surface is hidden in every view gets area 0 and the layout of its
    (hidden) points.
    """
    v = np.asarray(vertices, dtype=np.float64)
    t = np.asarray(triangles)
    comp = np.asarray(tri_component)
    comp_role = np.asarray(component_role)
    names = tuple(category_roles)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) == 0 or not np.all(np.isfinite(v)):
        raise PhotoMatchError(f"vertices should be finite (V, 3), got shape {v.shape}")
    if t.ndim != 2 or t.shape[1] != 3 or len(t) == 0 or t.dtype.kind not in "iu" or t.min() < 0 or t.max() >= len(v):
        raise PhotoMatchError("triangles should be (F, 3) vertex indices within range")
    if comp.shape != (len(t),) or comp.dtype.kind not in "iu" or comp.min() < 0 or comp.max() >= len(comp_role):
        raise PhotoMatchError("tri_component should give each triangle a component index within range")
    if comp_role.ndim != 1 or comp_role.dtype.kind not in "iu" or comp_role.min(initial=0) < 0 \
            or comp_role.max(initial=0) >= len(names):
        raise PhotoMatchError("component_role should index the category's roles")
    views = _views(view)

    p = v[t]
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area = np.linalg.norm(cross, axis=1) / 2
    tri_role = comp_role[comp].astype(np.int64)
    surface = np.bincount(tri_role, weights=area, minlength=len(names))
    present = np.flatnonzero(surface > 0)
    if len(present) == 0:
        raise PhotoMatchError("the mesh has no surface area")

    rng = np.random.default_rng(seed)
    pick = rng.choice(len(t), samples, p=area / area.sum())
    r1, r2 = np.sqrt(rng.random(samples)), rng.random(samples)
    points = ((1 - r1)[:, None] * p[pick, 0] + (r1 * (1 - r2))[:, None] * p[pick, 1]
              + (r1 * r2)[:, None] * p[pick, 2])
    point_role = tri_role[pick]

    won_role, won_height, hidden_height = [], [], []
    for toward in views:
        right, up = _screen_axes(toward)
        x, y, depth = points @ right, points @ up, points @ toward
        cell_size = max(np.ptp(x), np.ptp(y), 1e-12) / grid
        cols = np.minimum(((x - x.min()) / cell_size).astype(np.int64), grid - 1)
        rows = np.minimum(((y - y.min()) / cell_size).astype(np.int64), grid - 1)
        cell = rows * grid + cols
        order = np.lexsort((-depth, cell))  # within a cell, nearest the camera first
        first = np.r_[True, cell[order][1:] != cell[order][:-1]]
        winners = order[first]
        low, high = y[winners].min(), y[winners].max()
        span = max(high - low, 1e-12)
        won_role.append(point_role[winners])
        won_height.append((y[winners] - low) / span)
        hidden_height.append(np.clip((y - low) / span, 0.0, 1.0))
    won_role, won_height = np.concatenate(won_role), np.concatenate(won_height)
    all_height = np.concatenate(hidden_height)
    all_role = np.tile(point_role, len(views))

    cells = np.bincount(won_role, minlength=len(names)).astype(np.float64)
    out = []
    for r in present:
        heights = won_height[won_role == r]
        if len(heights) == 0:
            heights = all_height[all_role == r]
        if len(heights) == 0:  # too small to be sampled: its vertices' heights in the first view
            _, up = _screen_axes(views[0])
            y_all, y_role = points @ up, v[t[tri_role == r]].reshape(-1, 3) @ up
            heights = np.clip((y_role - y_all.min()) / max(np.ptp(y_all), 1e-12), 0.0, 1.0)
        out.append(RoleStats(names[r], float(cells[r] / cells.sum()), float(heights.mean()),
                             (float(heights.min()), float(heights.max()))))
    return out


# --- the photo's side ------------------------------------------------------------------------------

def _number(part: dict, key: str, i: int) -> float:
    value = part.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise PhotoMatchError(f"photo part {i}: '{key}' should be a finite number, got {value!r}")
    return float(value)


def _photo_arrays(photo_parts) -> tuple:
    """(area shares, centroids, lows, highs, materials) of the photo parts, checked."""
    if not isinstance(photo_parts, (list, tuple)) or len(photo_parts) == 0:
        raise PhotoMatchError("there are no photo parts to match")
    areas, centres, lows, highs, materials = [], [], [], [], []
    for i, part in enumerate(photo_parts):
        if not isinstance(part, dict):
            raise PhotoMatchError(f"photo part {i} is not a dict")
        area, centre = _number(part, "area", i), _number(part, "centroid_y", i)
        if area < 0:
            raise PhotoMatchError(f"photo part {i}: negative area {area}")
        if "y_range" in part and part["y_range"] is not None:
            rng = part["y_range"]
            if not isinstance(rng, (list, tuple)) or len(rng) != 2:
                raise PhotoMatchError(f"photo part {i}: 'y_range' should be [low, high], got {rng!r}")
            low, high = (_number({"y_range": x}, "y_range", i) for x in rng)
            if low > high:
                raise PhotoMatchError(f"photo part {i}: 'y_range' {rng} has low above high")
        elif "extent_y" in part:  # the database's parts keep only the extent
            half = _number(part, "extent_y", i) / 2
            low, high = max(0.0, centre - half), min(1.0, centre + half)
        else:
            raise PhotoMatchError(f"photo part {i} has neither 'y_range' nor 'extent_y'")
        material = part.get("material_category")
        if material is not None and not isinstance(material, str):
            raise PhotoMatchError(f"photo part {i}: 'material_category' should be a name or None")
        areas.append(area), centres.append(centre), lows.append(low), highs.append(high)
        materials.append(material)
    areas = np.array(areas)
    if areas.sum() <= 0:
        raise PhotoMatchError("the photo parts have no area")
    # parts too small to keep were dropped, so the shares are of what is left
    return areas / areas.sum(), np.array(centres), np.array(lows), np.array(highs), materials


# --- the matching ----------------------------------------------------------------------------------

def _check_stats(stats) -> list:
    stats = list(stats) if isinstance(stats, (list, tuple)) else None
    if not stats:
        raise PhotoMatchError("the model has no roles to match")
    if not all(isinstance(s, RoleStats) for s in stats):
        raise PhotoMatchError("stats should be RoleStats (from role_stats)")
    if len({s.role for s in stats}) != len(stats):
        raise PhotoMatchError("a role appears twice in the stats")
    return sorted(stats, key=lambda s: s.role)  # a canonical order: the answer cannot depend on it


def assignment_terms(photo_parts: list[dict], stats: list[RoleStats], material_of_role: dict | None = None):
    """Every allowed assignment and its unweighted cost terms.

    Returns (order, roles, labels, terms, role_area): `order` the photo
    parts' canonical order (indices into photo_parts), `roles` the role names
    in label column order, `labels` (N, R) the canonical part index of each
    role, `terms` (N, len(TERMS)) the terms the weights multiply, and
    `role_area` the roles' area shares in column order. Split from
    `match_photo_parts` so the weights can be tuned without recomputing.
    """
    areas, centres, lows, highs, materials = _photo_arrays(photo_parts)
    stats = _check_stats(stats)
    # canonical order of the parts: largest first, then lowest, then by range
    order = np.lexsort((highs, lows, centres, -areas))
    areas, centres, lows, highs = areas[order], centres[order], lows[order], highs[order]
    materials = [materials[i] for i in order]
    n_parts, n_roles = len(areas), len(stats)
    if n_parts ** n_roles > MAX_ASSIGNMENTS:
        raise PhotoMatchError(f"{n_parts} photo parts and {n_roles} roles are too many to compare")

    role_area, labels, used, groups = _role_groups(n_parts, stats)
    terms = np.zeros((len(labels), len(TERMS)))
    for k, (part_area, centre, low, high) in enumerate(groups):
        has = used[:, k]
        terms[:, 0] += np.abs(areas[k] - part_area)
        terms[:, 1] += np.where(has, np.abs(centres[k] - centre), 0.0)
        terms[:, 2] += np.where(has, (np.abs(lows[k] - low) + np.abs(highs[k] - high)) / 2, 0.0)
        terms[:, 3] += ~has
    if material_of_role:
        role_material = [material_of_role.get(s.role) for s in stats]
        clash = np.array([[rm is not None and pm is not None and rm != pm for pm in materials]
                          for rm in role_material])  # (R, P)
        terms[:, 4] = clash[np.arange(n_roles)[None, :], labels].sum(axis=1)
    return order, tuple(s.role for s in stats), labels, terms, role_area


_ROLE_GROUPS: dict = {}
ROLE_GROUPS_CAPACITY = 16  # a labelling table holds up to MAX_ASSIGNMENTS rows


def _role_groups(n_parts: int, stats: list) -> tuple:
    """What assignment_terms needs of the model alone: the roles' area shares, every allowed labelling
    (N, R) of the roles with n_parts parts, which parts each uses (N, P), and per part the area share,
    centroid height and height range its roles give it under each labelling. Only the photo's parts differ
    between the photo image objects matched to one mesh, so this is remembered per (n_parts, stats)."""
    key = (n_parts, tuple((s.role, float(s.area), float(s.centroid_y), float(s.y_range[0]), float(s.y_range[1]))
                          for s in stats))
    found = _ROLE_GROUPS.get(key)
    if found is not None:
        return found
    n_roles = len(stats)
    role_area = np.array([s.area for s in stats], dtype=np.float64)
    role_centre = np.array([s.centroid_y for s in stats], dtype=np.float64)
    role_low = np.array([s.y_range[0] for s in stats], dtype=np.float64)
    role_high = np.array([s.y_range[1] for s in stats], dtype=np.float64)
    if role_area.sum() > 0:
        role_area = role_area / role_area.sum()
    # hidden roles still need a centroid weight when a part has nothing else
    weight = role_area + 1e-9

    index = np.arange(n_parts ** n_roles)
    labels = (index[:, None] // n_parts ** np.arange(n_roles)[None, :]) % n_parts
    used = np.stack([(labels == k).any(axis=1) for k in range(n_parts)], axis=1)
    if n_parts <= n_roles:
        labels, used = labels[used.all(axis=1)], used[used.all(axis=1)]
    groups = []
    for k in range(n_parts):
        member = labels == k
        w = member @ weight
        groups.append((member @ role_area, (member @ (weight * role_centre)) / np.maximum(w, 1e-12),
                       np.where(member, role_low, np.inf).min(axis=1), np.where(member, role_high, -np.inf).max(axis=1)))
    found = (role_area, labels, used, tuple(groups))
    for array in (role_area, labels, used, *(a for g in groups for a in g)):
        array.setflags(write=False)
    if len(_ROLE_GROUPS) >= ROLE_GROUPS_CAPACITY:
        _ROLE_GROUPS.pop(next(iter(_ROLE_GROUPS)))
    _ROLE_GROUPS[key] = found
    return found


def confidence_of(costs: np.ndarray, labels: np.ndarray, role_area: np.ndarray, best: int,
                  temperature: float = CONFIDENCE_TEMPERATURE, cost_scale: float | None = CONFIDENCE_COST) -> float:
    """The module docstring's confidence for assignment `best` among all (costs, labels)."""
    if len(costs) == 1:
        return 1.0
    p = np.exp(-(costs - costs[best]) / temperature)
    p /= p.sum()
    margin = float(p @ ((labels == labels[best]) @ role_area))
    fit = 1.0 if cost_scale is None else math.exp(-costs[best] / cost_scale)
    return float(np.clip(margin * fit, 0.0, 1.0))


def match_photo_parts(photo_parts: list[dict], stats: list[RoleStats], material_of_role: dict | None = None,
                      *, weights: dict | None = None, votes: dict | None = None) -> PhotoMatch:
    """The assignment of the model's roles to the photo's parts that fits best (module docstring).

    `votes` (role -> pixel count per photo part, in the order given, from
    the silhouette-aligned label view) replaces the roles' areas by the
    view's (`vote_stats`), weighs the terms by ALIGNED_WEIGHTS and adds
    W_OVERLAP times `overlap_terms`.
    """
    unknown = set(weights or {}) - set(TERMS)
    if unknown:
        raise PhotoMatchError(f"unknown cost weights {sorted(unknown)}; known: {', '.join(TERMS)}")
    if votes:
        stats = vote_stats(_check_stats(stats), votes)
    w = dict(ALIGNED_WEIGHTS if votes else WEIGHTS, **(weights or {}))
    order, role_names, labels, terms, role_area = assignment_terms(photo_parts, stats, material_of_role)
    costs = terms @ np.array([w[k] for k in TERMS])
    if votes:
        costs = costs + W_OVERLAP * overlap_terms(labels, tuple(role_names), order, votes)
    best = int(np.argmin(costs))  # first minimum: ties go by the canonical enumeration
    parts = [[] for _ in photo_parts]
    for role, k in zip(role_names, labels[best]):
        parts[order[k]].append(role)
    # each part's roles in the order the stats listed them (the category's)
    listed = [s.role for s in stats]
    return PhotoMatch(
        parts=tuple(tuple(sorted(p, key=listed.index)) for p in parts),
        cost=float(costs[best]),
        confidence=confidence_of(costs, labels, role_area, best),
        alternatives=len(costs),
    )


# --- the aligned view's overlap (core/silhouette.py) ---------------------------------------------------

# With the aligned view's votes, the roles' areas are the view's (vote_stats) and the matching weighs
# centroid and range by ALIGNED_WEIGHTS, plus W_OVERLAP times overlap_terms. All chosen together on the
# train render objects only (dev.eval.photo_match, test.aligned.tuning_on_train).
ALIGNED_WEIGHTS = dict(WEIGHTS, centroid=0.0, range=1.0)
W_OVERLAP = 10.0
# "area": the shares are of all roles' visible pixels together, so a large role's outline counts more;
# "role": each role's share of its own pixels, the roles then averaged, so a handle or a leg counts as
# much as a body.
OVERLAP_NORM = "area"
OVERLAP_NORMS = ("area", "role")


def vote_stats(stats, votes: dict) -> list[RoleStats]:
    """`stats` with each role's area share as the aligned view shows it over the photo's parts.

    `votes` maps a role to its aligned pixels per photo part (overlap_terms);
    a role's area is its pixels' share of all roles' pixels, 0 for a role
    the view hides. The view was searched to fit the photo, so these shares
    are the photo's angle's, not the default views' (role_stats). Layouts
    stay `stats`'; with no pixel at all, `stats` are returned as they are.
    """
    counts = {s.role: float(np.sum(votes.get(s.role, ()))) for s in stats}
    total = sum(counts.values())
    if total <= 0:
        return list(stats)
    return [RoleStats(s.role, counts[s.role] / total, s.centroid_y, s.y_range) for s in stats]


def overlap_terms(labels: np.ndarray, roles: tuple, order: np.ndarray, votes: dict,
                  norm: str | None = None) -> np.ndarray:
    """Per assignment, the share of the aligned view's role pixels that fall outside the part given to their role.

    `labels`, `roles` and `order` are assignment_terms' (canonical parts);
    `votes` maps a role to its pixel counts per photo part in the order the
    parts were given (from the aligned label view over the photo's parts);
    `norm` (default OVERLAP_NORM) one of OVERLAP_NORMS.
    """
    norm = OVERLAP_NORM if norm is None else norm
    if norm not in OVERLAP_NORMS:
        raise PhotoMatchError(f"unknown overlap normalisation {norm!r}; known: {', '.join(OVERLAP_NORMS)}")
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order))  # given part -> canonical index
    total = sum(float(np.sum(v)) for v in votes.values()) or 1.0
    voting = sum(1 for j, role in enumerate(roles) if np.sum(votes.get(role, ())) > 0) or 1
    out = np.zeros(len(labels))
    for j, role in enumerate(roles):
        v = np.asarray(votes.get(role, ()), dtype=np.float64)
        if not v.sum():
            continue
        canonical = np.zeros(len(order))
        canonical[rank[:len(v)]] = v[:len(order)]
        outside = v.sum() - canonical[labels[:, j]]
        out += outside / total if norm == "area" else outside / v.sum() / voting
    return out
