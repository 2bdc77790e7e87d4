"""Theme adaptation: the chosen image objects' recolourable parts move toward the user's theme.

The database's image objects are real rooms' furniture, nearly all neutral
or warm, so the MRF alone (E = E_D + beta E_S + gamma E_C) can only choose
the nearest of them to a teal theme. It still chooses the structure: which
parts are light or dark, which are wood, which objects go together. This
module then recolours the chosen image object's palettes, as palette-based
photo recolouring does (Chang et al. 2015), with the palette entries of the
recolourable parts (fabric, leather, paint, plastic, carpet, wallpaper) as
the editable palette:

1. Sources: every recolourable part's main colour (its palette's largest
   bin), in CIELAB. Natural parts (wood, stone, metal, ...) move apart from
   them, and only inside their category's gamut (see 5).
2. Assignment: each source takes a theme colour, one-to-one while there are
   no more sources than theme colours, by least total cost
   |dL| + AB_WEIGHT * |d(a, b)| among the maps that keep the sources'
   lightness order: a light fabric takes a light theme colour, and the
   lighter of two parts the lighter of their two colours.
3. Targets: source + strength * (theme colour - source). Their lightnesses
   are then re-sorted into the sources' lightness order (Chang et al.'s
   monotonic lightness constraint): what was lighter stays lighter.
4. Transfer: every colour of a recolourable part (its five palette bins, and
   the object palette's entries that belong to it) moves by its part's
   (a, b) shift and through one monotone piecewise-linear lightness curve
   through (0, 0), the (source L, target L) points and (100, 100), so the
   lightness order of all recoloured colours of the object is kept.
5. Natural parts (natural_shifts, with the texture library's gamuts): each
   one's colours move together toward the theme colour its main colour can
   come nearest to, by NATURAL_SHARE of the strength, and never past the
   edge of its category's gamut (the colours its real swatches come in): a
   dark theme gets a dark wood, never a teal one.

A recommended room's objects are adapted together (assign_room): step 2's
theme colours are then given over the whole room, its largest recolourable
part groups one-to-one in lightness order as Retexture by Theme gives them
(the five largest, then the next five),
so its few large pieces spread over the theme instead of each taking the
theme colour nearest it; a large natural part takes one of those colours
too, the one it can come nearest to (room_assignment); steps 3 to 5 are the
same per object.

Strength 0 returns the image object unchanged (the paper's pure retrieval);
strength 1 puts each source exactly on its (re-sorted) theme colour. Pure
numpy; the Blender layer (bridge/recommend.py) hands the adapted image
objects to colorization.plan_object, and their palettes to the MRF's E_D and E_C.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field, replace

import numpy as np

from . import materials
from .errors import ColorizerError
from .palette import PALETTE_SIZE, Palette, srgb_to_lab

# Categories whose material takes any colour. core/materials may say so per
# category (a `recolourable` attribute); until it does, this set decides.
RECOLOURABLE = frozenset({"fabric", "leather", "paint", "plastic", "carpet", "wallpaper"})
# Weight of the chromatic distance beside the lightness distance when sources
# take theme colours: lightness leads (light stays light), hue breaks ties.
AB_WEIGHT = 0.5
DEFAULT_STRENGTH = 1.0  # chosen by `make eval-theme` (README, Theme strength): the strongest measured strength more natural than Retexture by Theme
# How much more E_C weighs at strength 1 than at 0 (linearly between): see theme_gamma.
THEME_WEIGHT = 4.0
# How far, as a share of the strength, a natural part moves toward its theme colour inside its
# category's gamut (natural_shifts). Chosen by `dev.eval.theme --tuning` (20 themes that are no test
# theme), at commit 094b8cd: 0, 0.5 and 1 gave own 136.6, 131.7, 135.2, specificity 0.591, 0.554, 0.564 and plausibility
# -92.4, -92.8, -95.8.
NATURAL_SHARE = 0.5
# Spacing that keeps equal source lightnesses distinct points of the curve.
_EPS = 1e-6


class ThemeAdaptError(ColorizerError):
    """A theme strength or theme that cannot be used."""


def is_recolourable(category: str | None) -> bool:
    """Whether a material category takes the theme's colours (else it keeps its natural gamut)."""
    if category is None:
        return False
    known = materials.BY_NAME.get(category)
    flag = getattr(known, "recolourable", None) if known is not None else None
    if isinstance(flag, bool):
        return flag
    return category in RECOLOURABLE


def check_strength(value) -> float:
    """The theme strength as a float in 0..1, or ThemeAdaptError saying what is wrong."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ThemeAdaptError(f"the theme strength must be a number from 0 to 1, got {value!r}")
    if not 0.0 <= value <= 1.0:
        raise ThemeAdaptError(f"the theme strength must be from 0 to 1, got {value!r}")
    return float(value)


def theme_gamma(gamma: float, strength: float) -> float:
    """The weight of E_C in a recommendation at `strength`: gamma (1 + (THEME_WEIGHT - 1) strength).

    The MRF's E_D is measured on the adapted palettes (what will be written),
    and adapting a state toward a saturated theme costs it far more E_D than
    it gains E_C: over the test themes the spread of E_D across a node's
    states grows two to eight times from strength 0 to 1, that of E_C hardly
    changes. At the paper's gamma the sampler then prefers states with little
    to adapt, and the room follows the theme less at strength 1 than without
    E_D on the adapted palettes. The strength therefore also weighs the theme
    term; at 0 it is the paper's gamma, so strength 0 stays pure retrieval.
    """
    return float(gamma) * (1.0 + (THEME_WEIGHT - 1.0) * float(strength))


# ---------------------------------------------------------------- colour


_XYZ_TO_LINEAR = np.array([[3.2404542, -1.5371385, -0.4985314],
                           [-0.9692660, 1.8760108, 0.0415560],
                           [0.0556434, -0.2040259, 1.0572252]])
_WHITE = np.array([0.95047, 1.0, 1.08883])
# Bisection steps of the chroma that brings a colour into the sRGB gamut (2^-12 of its chroma).
_GAMUT_STEPS = 12


def _lab_to_linear(lab: np.ndarray) -> np.ndarray:
    """Linear sRGB of CIELAB (D65) colours, not clipped (outside 0..1: out of gamut)."""
    fy = (lab[..., 0] + 16) / 116
    f = np.stack([fy + lab[..., 1] / 500, fy, fy - lab[..., 2] / 200], axis=-1)
    xyz = np.where(f > 6 / 29, f ** 3, (116 * f - 16) * 27 / 24389) * _WHITE
    return xyz @ _XYZ_TO_LINEAR.T


def _encode(linear: np.ndarray) -> np.ndarray:
    linear = np.clip(linear, 0.0, 1.0)
    return np.clip(np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * np.power(linear, 1 / 2.4) - 0.055),
                   0.0, 1.0)


def lab_to_srgb(lab: np.ndarray) -> np.ndarray:
    """sRGB in [0, 1] of CIELAB (D65) colours, the inverse of palette.srgb_to_lab.

    A colour outside the sRGB gamut is brought in at its own lightness and
    hue, by lowering its chroma (not by clipping each channel, which would
    change its lightness and so the order of the recoloured colours).
    """
    lab = np.array(lab, dtype=np.float64, copy=True)
    lab[..., 0] = np.clip(lab[..., 0], 0.0, 100.0)
    linear = _lab_to_linear(lab)
    outside = np.any((linear < -1e-9) | (linear > 1 + 1e-9), axis=-1)
    if outside.any():
        todo = lab[outside]
        lo, hi = np.zeros(len(todo)), np.ones(len(todo))  # scale of (a, b): lo inside (grey), hi outside
        for _ in range(_GAMUT_STEPS):
            mid = (lo + hi) / 2
            trial = np.concatenate([todo[:, :1], todo[:, 1:] * mid[:, None]], axis=1)
            lin = _lab_to_linear(trial)
            inside = np.all((lin >= -1e-9) & (lin <= 1 + 1e-9), axis=-1)
            lo, hi = np.where(inside, mid, lo), np.where(inside, hi, mid)
        todo[:, 1:] *= lo[:, None]
        linear[outside] = _lab_to_linear(todo)
    return _encode(linear)


# ---------------------------------------------------------------- one object


def _best_map(cost: np.ndarray, source_l: np.ndarray, theme_l: np.ndarray, objects=None) -> np.ndarray | None:
    """The one-to-one map of P sources (cost (P, 5), inf where a colour is not allowed) of least total
    cost among those that keep the sources' lightness order, or with `objects` (one key per source) only
    that of the sources of one object; None when every such map takes a colour that is not allowed."""
    maps = _injections(len(source_l), len(theme_l))
    if not len(maps):
        return None
    source_l = np.asarray(source_l, dtype=np.float64)
    index = np.arange(len(source_l))
    total = cost[index[None, :], maps].sum(axis=1)                                     # (M,)
    # i below j in the stable lightness order (equal lightnesses in source order)
    lighter = (source_l[:, None] < source_l[None, :]) | ((source_l[:, None] == source_l[None, :])
                                                          & (index[:, None] < index[None, :]))
    if objects is not None:
        keys = np.asarray([str(o) for o in objects], dtype=object)
        lighter &= keys[:, None] == keys[None, :]
    mapped = theme_l[maps]                                                             # (M, P)
    broken = (mapped[:, :, None] > mapped[:, None, :] + 1e-9) & lighter[None]
    total = np.where(broken.any(axis=(1, 2)), np.inf, total)
    best = int(total.argmin())  # the first of equal costs: deterministic
    return maps[best] if np.isfinite(total[best]) else None


@dataclass(frozen=True)
class Layout:
    """What of an image object can be recoloured: computed once per image object.

    parts: image-object part indices of the recolourable parts (one source each);
    sources: (P, 3) CIELAB main colour of each; entry_part: (5,) for each
    object-palette entry the source it belongs to, -1 for a natural part's.
    """

    parts: tuple
    sources: np.ndarray
    entry_part: np.ndarray
    # The natural parts (wood, stone, metal, ...): part indices, their main colours (Q, 3) CIELAB and
    # material categories, and for each object-palette entry the natural part it belongs to (-1: none).
    natural: tuple = ()
    natural_sources: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    natural_categories: tuple = ()
    entry_natural: np.ndarray = field(default_factory=lambda: np.full(PALETTE_SIZE, -1, dtype=np.int64))


def part_category(part) -> str | None:
    """The part's material category; None for a photo part (no category, no roles yet).

    A photo part's roles, and so its material, are known only once it is
    matched to a model's roles (bridge/colorization.plan_object): such parts
    are not adapted, so E_C sees them as they will be written.
    """
    from .part_swatches import part_material

    if part.material_category is None and not part.roles:
        return None
    return part_material(part)


def layout(image_object) -> Layout:
    categories = [part_category(p) for p in image_object.parts]
    parts = tuple(k for k, c in enumerate(categories) if is_recolourable(c))
    natural = tuple(k for k, c in enumerate(categories) if c is not None and not is_recolourable(c))

    def main_colours(indices):
        return (srgb_to_lab(np.stack([image_object.parts[k].palette.colors[0] for k in indices]))
                if indices else np.zeros((0, 3)))

    entry_part = np.full(PALETTE_SIZE, -1, dtype=np.int64)
    entry_natural = np.full(PALETTE_SIZE, -1, dtype=np.int64)
    if parts or natural:
        # Each object-palette entry belongs to the part with the nearest palette colour.
        entries = image_object.palette.lab  # srgb_to_lab of the colours, stored by the database
        colours, owner = [], []
        for k, p in enumerate(image_object.parts):
            colours.append(p.palette.lab)
            owner += [k] * len(p.palette.colors)
        nearest = np.asarray(owner)[np.linalg.norm(entries[:, None] - np.concatenate(colours)[None],
                                                   axis=-1).argmin(axis=1)]
        entry_part = np.array([parts.index(k) if k in parts else -1 for k in nearest], dtype=np.int64)
        entry_natural = np.array([natural.index(k) if k in natural else -1 for k in nearest], dtype=np.int64)
    return Layout(parts, main_colours(parts), entry_part, natural, main_colours(natural),
                  tuple(categories[k] for k in natural), entry_natural)


_INJECTIONS: dict = {}


def _injections(p: int, n: int) -> np.ndarray:
    """Every one-to-one map of p sources to n theme colours, (M, p)."""
    key = (p, n)
    if key not in _INJECTIONS:
        _INJECTIONS[key] = np.array(list(itertools.permutations(range(n), p)), dtype=np.int64).reshape(-1, p)
    return _INJECTIONS[key]


def assign(sources: np.ndarray, theme_lab: np.ndarray) -> np.ndarray:
    """The theme colour index of each source (CIELAB both): least total cost, one-to-one while p <= 5."""
    sources = np.asarray(sources, dtype=np.float64).reshape(-1, 3)
    theme_lab = np.asarray(theme_lab, dtype=np.float64)
    p, n = len(sources), len(theme_lab)
    if p == 0:
        return np.zeros(0, dtype=np.int64)
    cost = (np.abs(sources[:, None, 0] - theme_lab[None, :, 0])
            + AB_WEIGHT * np.linalg.norm(sources[:, None, 1:] - theme_lab[None, :, 1:], axis=-1))
    if p > n:
        return cost.argmin(axis=1)
    return _best_maps(cost[None], sources[None, :, 0], theme_lab[:, 0])[0]


def _best_maps(cost: np.ndarray, source_l: np.ndarray, theme_l: np.ndarray) -> np.ndarray:
    """Per object (N), the one-to-one map of its P sources to theme colours of least total cost
    among those that keep the sources' lightness order (one always does: sort both)."""
    n, p, _ = cost.shape
    maps = _injections(p, len(theme_l))                               # (M, P)
    total = cost[:, np.arange(p)[None, :], maps].sum(axis=2)           # (N, M)
    order = np.argsort(source_l, axis=1, kind="stable")                # (N, P)
    mapped = np.broadcast_to(theme_l[maps][None], (n,) + maps.shape)   # (N, M, P)
    ordered = np.take_along_axis(mapped, np.broadcast_to(order[:, None, :], mapped.shape), axis=2)
    keeps = np.all(np.diff(ordered, axis=2) >= -1e-9, axis=2)
    total = np.where(keeps, total, np.inf)
    return maps[total.argmin(axis=1)]  # the first of equal costs: deterministic


@dataclass(frozen=True)
class Transfer:
    """The recolouring of one image object: (a, b) shift per source and the lightness curve."""

    shift_ab: np.ndarray   # (P, 2)
    curve_x: np.ndarray    # increasing source lightnesses, with 0 and 100
    curve_y: np.ndarray    # their target lightnesses, non-decreasing
    targets: np.ndarray    # (P, 3) CIELAB, where each source goes
    offset: np.ndarray     # (P,) each source's spacing on the curve (sources of equal lightness apart)

    def apply(self, lab: np.ndarray, source: np.ndarray) -> np.ndarray:
        """CIELAB colours (N, 3) moved as the sources they belong to (source (N,), -1: unchanged)."""
        lab = np.array(lab, dtype=np.float64, copy=True)
        moved = source >= 0
        if moved.any():
            query = np.clip(lab[moved, 0], 0.0, 100.0) + self.offset[source[moved]]
            lab[moved, 0] = np.interp(query, self.curve_x, self.curve_y)
            lab[moved, 1:] += self.shift_ab[source[moved]]
        return lab


def transfer(sources: np.ndarray, theme_lab: np.ndarray, strength: float) -> Transfer:
    sources = np.asarray(sources, dtype=np.float64).reshape(-1, 3)
    picked = np.asarray(theme_lab, dtype=np.float64)[assign(sources, theme_lab)]
    return transfer_to(sources, picked, strength)


def transfer_to(sources: np.ndarray, picked: np.ndarray, strength: float) -> Transfer:
    """The Transfer that moves each source toward its picked colour (CIELAB, (P, 3) both) by `strength`."""
    sources = np.asarray(sources, dtype=np.float64).reshape(-1, 3)
    picked = np.asarray(picked, dtype=np.float64).reshape(-1, 3)
    targets = sources + strength * (picked - sources)
    # Monotonic lightness: the target lightnesses in the sources' lightness order.
    order = np.argsort(sources[:, 0], kind="stable")
    targets[order, 0] = np.sort(targets[:, 0])
    xs = np.clip(sources[order, 0], 0.0, 100.0) + _EPS * np.arange(1, len(order) + 1)
    xs = np.maximum.accumulate(xs)
    curve_x = np.concatenate([[0.0], xs, [100.0 + _EPS * (len(order) + 2)]])
    curve_y = np.concatenate([[0.0], np.clip(targets[order, 0], 0.0, 100.0), [100.0]])
    offset = np.empty(len(order))
    offset[order] = _EPS * np.arange(1, len(order) + 1)
    return Transfer(targets[:, 1:] - sources[:, 1:], curve_x, curve_y, targets, offset)


_THEME_LABS: dict = {}


def theme_lab(theme) -> np.ndarray:
    """The theme in CIELAB, read-only: remembered by its colours, since every state adapted toward one
    theme converts it."""
    arr = np.asarray(theme, dtype=np.float64)
    if arr.shape != (PALETTE_SIZE, 3) or not np.all(np.isfinite(arr)) or arr.min() < 0 or arr.max() > 1:
        raise ThemeAdaptError(f"a theme is {PALETTE_SIZE} sRGB colours in 0..1, got an array of shape {arr.shape}")
    key = arr.tobytes()
    found = _THEME_LABS.get(key)
    if found is None:
        if len(_THEME_LABS) >= 256:
            _THEME_LABS.clear()
        found = _THEME_LABS[key] = srgb_to_lab(arr)
        found.setflags(write=False)
    return found


def _transfer_of(lay: Layout, theme, strength: float, picked) -> Transfer:
    if picked is None:
        return transfer(lay.sources, theme_lab(theme), strength)
    picked = np.asarray(picked, dtype=np.float64)
    if picked.shape != lay.sources.shape:
        raise ThemeAdaptError(f"one picked colour per recolourable part ({len(lay.parts)}), got shape {picked.shape}")
    return transfer_to(lay.sources, picked, strength)


def reach_toward(gamut, sources, theme_lab) -> tuple:
    """How far (0..1) each source (R, 3) gets toward each theme colour (T, 3) inside `gamut`, (R, T),
    and how far from that colour it then stays, (R, T): what a natural part can do with a theme."""
    sources = np.asarray(sources, dtype=np.float64).reshape(-1, 3)
    r, t = len(sources), len(theme_lab)
    reach = gamut.reach(np.repeat(sources, t, axis=0), np.tile(theme_lab, (r, 1))).reshape(r, t)
    toward = theme_lab[None] - sources[:, None]
    left = np.linalg.norm(sources[:, None] + reach[..., None] * toward - theme_lab[None], axis=-1)
    return reach, left


def natural_shifts(sources, categories, theme_lab, strength: float, gamut_of, picked=None) -> np.ndarray:
    """The CIELAB shift (Q, 3) of each natural part: toward the theme colour it can come nearest to.

    A natural part cannot take any colour, but its category comes in a range
    of them (core/recolour.Gamut: a pale or a dark wood, a grey or a warm
    stone). Its main colour moves straight toward each theme colour as far as
    the category's gamut reaches; it goes to the one it gets nearest, moved by
    `strength` and never past the gamut's edge. So oak never turns teal, but a
    dark theme gets a dark wood and a pale one a pale wood; the swatch written
    is the real one of its category nearest the moved colour. It moves
    NATURAL_SHARE of `strength` of the way. A main colour
    outside its gamut (an odd swatch) stays where it is. gamut_of(category):
    the Gamut, None for a category nothing bounds (it stays as it is).
    picked: (Q, 3) CIELAB, the colour each part goes toward (room_assignment's)
    instead of the one it gets nearest to.
    """
    sources = np.asarray(sources, dtype=np.float64).reshape(-1, 3)
    shifts = np.zeros_like(sources)
    if strength == 0 or gamut_of is None or not len(sources):
        return shifts
    categories = np.asarray(categories, dtype=object)
    for category in sorted(set(categories.tolist())):
        gamut = gamut_of(category)
        if gamut is None:
            continue
        rows = np.flatnonzero(categories == category)
        src = sources[rows]
        if picked is not None:
            goal = np.asarray(picked, dtype=np.float64).reshape(-1, 3)[rows]
            along = np.minimum(gamut.reach(src, goal), NATURAL_SHARE * strength)
            shifts[rows] = along[:, None] * (goal - src)
            continue
        reach, left = reach_toward(gamut, src, theme_lab)
        best = left.argmin(axis=1)                                                # the first of equals
        along = np.minimum(reach[np.arange(len(rows)), best], NATURAL_SHARE * strength)
        shifts[rows] = along[:, None] * (theme_lab[best] - src)
    return shifts


def _natural_shifts_of(lay: Layout, theme, strength: float, gamut_of, natural_picked=None) -> np.ndarray | None:
    """natural_shifts of a layout's natural parts; None when none moves."""
    if not lay.natural or gamut_of is None or strength == 0:
        return None
    shifts = natural_shifts(lay.natural_sources, lay.natural_categories, theme_lab(theme), strength, gamut_of,
                            natural_picked)
    return shifts if np.any(shifts != 0) else None


def adapt_palette(image_object, theme, strength: float, lay: Layout | None = None, picked=None,
                  gamut_of=None, natural_picked=None) -> np.ndarray:
    """The (5, 3) sRGB object palette the adapted image object will have (what E_D and E_C should see).

    picked: (P, 3) CIELAB, the theme colour each recolourable part goes to
    (assign_room's); None: the object's own one-to-one assignment (assign).
    gamut_of: category -> core.recolour.Gamut, which lets natural parts move
    (natural_shifts); None: they keep their colours. natural_picked: (Q, 3)
    CIELAB, the colour each natural part moves toward (room_assignment's);
    None: the one it can come nearest to.
    """
    strength = check_strength(strength)
    lay = lay if lay is not None else layout(image_object)
    colors = np.asarray(image_object.palette.colors, dtype=np.float64)
    shifts = _natural_shifts_of(lay, theme, strength, gamut_of, natural_picked)
    if strength == 0 or (not lay.parts and shifts is None):
        return colors.copy()
    moved = srgb_to_lab(colors)
    changed = np.zeros(len(colors), dtype=bool)
    if lay.parts:
        moved = _transfer_of(lay, theme, strength, picked).apply(moved, lay.entry_part)
        changed |= lay.entry_part >= 0
    if shifts is not None:
        mine = lay.entry_natural >= 0
        moved[mine] += shifts[lay.entry_natural[mine]]
        changed |= mine & np.any(shifts[np.clip(lay.entry_natural, 0, None)] != 0, axis=1)
    out = colors.copy()  # what is not moved exactly as stored
    out[changed] = lab_to_srgb(moved[changed])
    return out


def adapt_image_object(image_object, theme, strength: float, lay: Layout | None = None, picked=None,
                       gamut_of=None, natural_picked=None):
    """The image object with its parts' palettes and its palette moved toward the theme.

    Strength 0 (or nothing that moves) gives back the very same object.
    picked, gamut_of, natural_picked: as adapt_palette's.
    """
    strength = check_strength(strength)
    lay = lay if lay is not None else layout(image_object)
    shifts = _natural_shifts_of(lay, theme, strength, gamut_of, natural_picked)
    if strength == 0 or (not lay.parts and shifts is None):
        return image_object
    parts = list(image_object.parts)
    if lay.parts:
        t = _transfer_of(lay, theme, strength, picked)
        for s, k in enumerate(lay.parts):
            p = parts[k]
            lab = srgb_to_lab(np.asarray(p.palette.colors, dtype=np.float64))
            colors = lab_to_srgb(t.apply(lab, np.full(len(lab), s, dtype=np.int64)))
            parts[k] = replace(p, palette=Palette(colors, np.asarray(p.palette.weights).copy()))
    for q, k in enumerate(lay.natural if shifts is not None else ()):
        if np.any(shifts[q] != 0):
            p = parts[k]
            colors = lab_to_srgb(srgb_to_lab(np.asarray(p.palette.colors, dtype=np.float64)) + shifts[q])
            parts[k] = replace(p, palette=Palette(colors, np.asarray(p.palette.weights).copy()))
    palette = Palette(adapt_palette(image_object, theme, strength, lay, picked, gamut_of, natural_picked),
                      np.asarray(image_object.palette.weights).copy())
    return replace(image_object, parts=tuple(parts), palette=palette)


# ---------------------------------------------------------------- many objects


def _interp_rows(v: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """np.interp row by row: v (N, E) through the knots xs, ys (N, K), xs increasing per row."""
    k = xs.shape[1]
    seg = np.clip((xs[:, None, :] <= v[:, :, None]).sum(axis=2) - 1, 0, k - 2)
    x0 = np.take_along_axis(xs, seg, axis=1)
    x1 = np.take_along_axis(xs, seg + 1, axis=1)
    y0 = np.take_along_axis(ys, seg, axis=1)
    y1 = np.take_along_axis(ys, seg + 1, axis=1)
    t = np.clip((v - x0) / np.maximum(x1 - x0, 1e-12), 0.0, 1.0)
    return y0 + t * (y1 - y0)


def transfer_many(sources: np.ndarray, theme_lab: np.ndarray, strength: float) -> tuple:
    """transfer() of N objects with P sources each, (N, P, 3): shift_ab (N, P, 2), curve_x, curve_y (N, P + 2),
    offset (N, P)."""
    n, p, _ = sources.shape
    cost = (np.abs(sources[:, :, None, 0] - theme_lab[None, None, :, 0])
            + AB_WEIGHT * np.linalg.norm(sources[:, :, None, 1:] - theme_lab[None, None, :, 1:], axis=-1))
    if p > len(theme_lab):
        assigned = cost.argmin(axis=2)
    else:
        assigned = _best_maps(cost, sources[:, :, 0], theme_lab[:, 0])  # (N, P)
    targets = sources + strength * (theme_lab[assigned] - sources)
    order = np.argsort(sources[:, :, 0], axis=1, kind="stable")
    np.put_along_axis(targets[:, :, 0], order, np.sort(targets[:, :, 0], axis=1), axis=1)
    xs = np.take_along_axis(np.clip(sources[:, :, 0], 0.0, 100.0), order, axis=1) + _EPS * np.arange(1, p + 1)
    xs = np.maximum.accumulate(xs, axis=1)
    curve_x = np.concatenate([np.zeros((n, 1)), xs, np.full((n, 1), 100.0 + _EPS * (p + 2))], axis=1)
    ty = np.take_along_axis(np.clip(targets[:, :, 0], 0.0, 100.0), order, axis=1)
    curve_y = np.concatenate([np.zeros((n, 1)), ty, np.full((n, 1), 100.0)], axis=1)
    offset = np.empty((n, p))
    np.put_along_axis(offset, order, np.broadcast_to(_EPS * np.arange(1, p + 1), (n, p)), axis=1)
    return targets[:, :, 1:] - sources[:, :, 1:], curve_x, curve_y, offset


def _key(image_object) -> tuple:
    """What tells an image object's adaptations apart: its id and its parts' roles (a photo image object's
    parts take their roles from the mesh they colour, bridge/colorization.resolve_parts)."""
    return image_object.id, tuple(p.roles for p in image_object.parts)


ROOM_CAPACITY = 4096  # adapted palettes and image objects an Adapter keeps of rooms


class Adapter:
    """Adapted palettes of many image objects under one theme, with their layouts remembered.

        adapter = Adapter()                           # one per database
        pal = adapter.palettes(objects, theme, 0.8)   # (N, 5, 3) sRGB, for E_D and E_C

    The objects are grouped by their number of recolourable parts, and each
    group is adapted in one batch of array operations (the same result as
    adapt_palette one by one).
    """

    def __init__(self, gamut_of=None, store=None):
        self.gamut_of = gamut_of  # category -> core.recolour.Gamut: natural parts move too (natural_shifts)
        self.store = store        # a core.array_store.ArrayStore: a batch's layouts kept across sessions
        self._layouts: dict = {}
        self._batches: dict = {}
        self._room: dict = {}          # room_palettes' palettes
        self._room_objects: dict = {}  # room()'s adapted image objects

    def layout(self, image_object) -> Layout:
        key = _key(image_object)
        found = self._layouts.get(key)
        if found is None or found[0] is not image_object:
            found = (image_object, layout(image_object))
            self._layouts[key] = found
        return found[1]

    def _recall_layouts(self, image_objects) -> None:
        """The layouts of a batch from the store when an earlier session kept them, else computed and kept."""
        def known(o):
            found = self._layouts.get(_key(o))
            return found is not None and found[0] is o

        if self.store is None or all(known(o) for o in image_objects):
            return
        from . import layout_arrays

        key = layout_arrays.content_key(image_objects)
        found = self.store.get(key)
        layouts = layout_arrays.from_arrays(found, len(image_objects)) if found is not None else None
        if layouts is None:
            layouts = [self.layout(o) for o in image_objects]
            self.store.put(key, layout_arrays.to_arrays(layouts))
        for o, lay in zip(image_objects, layouts):
            self._layouts[_key(o)] = (o, lay)

    def _batch(self, image_objects) -> tuple:
        # By the objects themselves, kept in the entry (so their ids are theirs): cheaper than their _keys.
        key = tuple(id(o) for o in image_objects)
        found = self._batches.get(key)
        if found is None or any(a is not b for a, b in zip(found[0], image_objects)):
            self._recall_layouts(image_objects)
            colors = np.stack([np.asarray(o.palette.colors, dtype=np.float64) for o in image_objects])
            groups = {}
            for n, obj in enumerate(image_objects):
                lay = self.layout(obj)
                if lay.parts:
                    groups.setdefault(len(lay.parts), []).append(n)
            batches = []
            for p, rows in sorted(groups.items()):
                rows = np.asarray(rows, dtype=np.int64)
                sources = np.stack([self.layout(image_objects[r]).sources for r in rows])
                entry = np.stack([self.layout(image_objects[r]).entry_part for r in rows])
                batches.append((rows, sources, entry))
            # The natural parts of all the objects, numbered together; per entry, which one it belongs to.
            natural_sources, natural_categories = [np.zeros((0, 3))], []
            entry_natural = np.full(colors.shape[:2], -1, dtype=np.int64)
            for n, obj in enumerate(image_objects):
                lay = self.layout(obj)
                if lay.natural:
                    first = len(natural_categories)
                    natural_sources.append(lay.natural_sources)
                    natural_categories += list(lay.natural_categories)
                    entry_natural[n] = np.where(lay.entry_natural >= 0, lay.entry_natural + first, -1)
            natural = (np.concatenate(natural_sources), tuple(natural_categories), entry_natural)
            if len(self._batches) >= 64:
                self._batches.pop(next(iter(self._batches)))
            found = (tuple(image_objects), colors, srgb_to_lab(colors), batches, natural)
            self._batches[key] = found
        return found[1:]

    def palettes(self, image_objects, theme, strength: float) -> np.ndarray:
        strength = check_strength(strength)
        image_objects = list(image_objects)
        if not image_objects:
            return np.zeros((0, PALETTE_SIZE, 3))
        colors, lab, batches, (natural_sources, natural_categories, entry_natural) = self._batch(image_objects)
        out = colors.copy()
        if strength == 0:
            return out
        tl = theme_lab(theme)
        moved = lab.copy()
        changed = np.zeros(colors.shape[:2], dtype=bool)
        for rows, sources, entry in batches:
            shift, cx, cy, offset = transfer_many(sources, tl, strength)
            block = moved[rows]
            mask = entry >= 0
            query = np.clip(block[:, :, 0], 0.0, 100.0) + np.take_along_axis(offset, np.clip(entry, 0, None), axis=1)
            new_l = _interp_rows(query, cx, cy)
            shift_e = np.take_along_axis(shift, np.clip(entry, 0, None)[:, :, None], axis=1)
            block[:, :, 0] = np.where(mask, new_l, block[:, :, 0])
            block[:, :, 1:] += np.where(mask[:, :, None], shift_e, 0.0)
            moved[rows] = block
            changed[rows] |= mask
        if self.gamut_of is not None and natural_categories:
            shifts = natural_shifts(natural_sources, natural_categories, tl, strength, self.gamut_of)
            mine = entry_natural >= 0
            moved[mine] += shifts[entry_natural[mine]]
            changed |= mine & np.any(shifts[np.clip(entry_natural, 0, None)] != 0, axis=2)
        out[changed] = lab_to_srgb(moved[changed])  # only the moved entries; the rest as stored
        return out

    def image_object(self, image_object, theme, strength: float, picked=None):
        return adapt_image_object(image_object, theme, strength, self.layout(image_object), picked, self.gamut_of)

    def room(self, image_objects, weights, theme, strength: float) -> list:
        """The image objects of a room adapted together: assign_room's colours, then each adapted to them."""
        out = []
        for o, lay, p, q, key in self._room_picks(image_objects, weights, theme, strength):
            # Copies of one model (a dining room's chairs) take one image object and its colours: adapted once.
            out.append(self._remembered(self._room_objects, key, adapt_image_object, o, theme, strength, lay, p,
                                        self.gamut_of, q))
        return out

    def room_palettes(self, image_objects, weights, theme, strength: float) -> list:
        """The (5, 3) sRGB palettes room() gives the image objects (what E_D and E_C of the room should see)."""
        out = []
        for o, lay, p, q, key in self._room_picks(image_objects, weights, theme, strength):
            # The samples of one recommendation share most objects and their colours: adapted once each.
            out.append(self._remembered(self._room, key, adapt_palette, o, theme, strength, lay, p, self.gamut_of, q))
        return out

    def _room_picks(self, image_objects, weights, theme, strength: float) -> list:
        """Per image object (object, layout, picked, natural picked, key): room_assignment's colours, and the
        key of all its adaptation to them reads but the layout (the object's own)."""
        strength = check_strength(strength)
        lays = [self.layout(o) for o in image_objects]
        picked = room_assignment(image_objects, weights, theme, lays, self.gamut_of)
        theme_key = np.asarray(theme, dtype=np.float64).tobytes()
        return [(o, lay, p, q, (_key(o), strength, theme_key, np.asarray(p).tobytes(), np.asarray(q).tobytes()))
                for o, lay, (p, q) in zip(image_objects, lays, picked)]

    @staticmethod
    def _remembered(memo: dict, key, adapt, image_object, *args):
        """adapt(image_object, *args), kept in `memo` by key with the object (so its id is not another's)."""
        found = memo.get(key)
        if found is None or found[0] is not image_object:
            if len(memo) >= ROOM_CAPACITY:
                memo.clear()
            found = memo[key] = (image_object, adapt(image_object, *args))
        return found[1]


# ---------------------------------------------------------------- a room


def assign_room(image_objects, weights, theme, layouts=None) -> list:
    """The theme colour (CIELAB) each recolourable part of a room's image objects goes to, per object (P, 3):
    room_assignment's without the natural parts."""
    return [picked for picked, _ in room_assignment(image_objects, weights, theme, layouts)]


def room_assignment(image_objects, weights, theme, layouts=None, gamut_of=None) -> list:
    """Per object, the theme colours (CIELAB) its recolourable parts (P, 3) and natural parts (Q, 3) go to.

    Retexture by Theme's rule over the whole room rather than per object: the
    room's part groups (an image object's part; an image object chosen for
    several objects, the chairs of a dining room, is one group), weighted by
    weights[i] (the object's surface area) times the part's share of its
    object, the largest PALETTE_SIZE take distinct theme colours by least
    total cost among the maps that keep their lightness order (as assign
    does within one object), the next PALETTE_SIZE likewise, every other the
    colour of least cost. So a room's few large pieces spread over the theme
    instead of each landing on the theme colour nearest it. A group in a
    later tier, or after them, takes only colours that keep its image
    object's recolourable parts in their lightness order with the colours
    its parts already took: the monotonic lightness curve (transfer_to)
    would otherwise swap two parts' lightnesses, and write both with one
    theme colour's hue and another's lightness. Where that leaves no map of a
    tier that keeps the whole tier's lightness order (a group pinned to the
    colour its object's lighter part took), the tier is still one-to-one,
    each object's parts in their order; only where no one-to-one map is
    allowed does each group take its best allowed colour.

    A recolourable part's cost is |dL| + AB_WEIGHT |d(a, b)| to the colour. A
    natural part takes part only with gamut_of (category -> Gamut) and where
    its category has a gamut: its cost is how far from the colour it stays
    when moved toward it as far as the gamut reaches (natural_shifts), so a
    large wooden piece takes the theme colour a wood can come near, and the
    others are left to the parts that can take any colour. Without gamut_of
    (or a gamut) a natural part keeps its own colour: (Q, 3) of its sources.
    """
    tl = theme_lab(theme)
    layouts = [layout(o) for o in image_objects] if layouts is None else list(layouts)
    keys, sources, weight, category, index = [], [], [], [], {}
    for obj, w, lay in zip(image_objects, weights, layouts):
        groups = [((_key(obj), "r", s), k, lay.sources[s], None) for s, k in enumerate(lay.parts)]
        if gamut_of is not None:
            groups += [((_key(obj), "n", q), k, lay.natural_sources[q], lay.natural_categories[q])
                       for q, k in enumerate(lay.natural) if gamut_of(lay.natural_categories[q]) is not None]
        for key, k, source, cat in groups:
            if key not in index:
                index[key] = len(keys)
                keys += [key]
                sources += [source]
                weight += [0.0]
                category += [cat]
            weight[index[key]] += max(float(w), 0.0) * max(float(getattr(obj.parts[k], "area", 1.0) or 0.0), 0.0)
    sources = np.asarray(sources, dtype=np.float64).reshape(-1, 3)
    cost = (np.abs(sources[:, None, 0] - tl[None, :, 0])
            + AB_WEIGHT * np.linalg.norm(sources[:, None, 1:] - tl[None, :, 1:], axis=-1))
    # A natural group's cost: how far from each colour it stays once moved toward it as far as its gamut
    # reaches (one reach per category for all its groups).
    for cat in sorted({c for c in category if c is not None}):
        rows = [i for i, c in enumerate(category) if c == cat]
        cost[rows] = reach_toward(gamut_of(cat), sources[rows], tl)[1]
    assigned = np.zeros(0, dtype=np.int64)
    if keys:
        assigned = cost.argmin(axis=1)
        ranked = sorted(range(len(keys)), key=lambda i: (-weight[i], i))
        order_rank = _lightness_ranks(keys, sources)
        done: list = []
        for tier in range(0, min(len(ranked), 2 * len(tl)), len(tl)):
            largest = ranked[tier:tier + len(tl)]
            allowed = _keeps_object_order(largest, done, keys, order_rank, assigned, tl)
            # Equal lightnesses of one object's parts in the order transfer_to keeps them (part order).
            tier_l = sources[largest, 0] + _EPS * np.array([order_rank.get(keys[i], 0) for i in largest])
            tier_cost = np.where(allowed, cost[largest], np.inf)
            found = _best_map(tier_cost, tier_l, tl[:, 0])
            if found is None:  # one-to-one still, each object's parts in their order, the tier's not
                found = _best_map(tier_cost, tier_l, tl[:, 0], [keys[i][0] for i in largest])
            if found is not None:
                assigned[largest] = found
            else:  # no one-to-one map keeps every object's order: each its best allowed colour
                for i in largest:
                    assigned[i] = _best_allowed(i, done, keys, order_rank, assigned, tl, cost)
                    done.append(i)
                continue
            done += largest
        for i in ranked[2 * len(tl):]:
            assigned[i] = _best_allowed(i, done, keys, order_rank, assigned, tl, cost)
            done.append(i)
    out = []
    for obj, lay in zip(image_objects, layouts):
        picked = (tl[assigned[[index[(_key(obj), "r", s)] for s in range(len(lay.parts))]]]
                  if lay.parts else np.zeros((0, 3)))
        natural = np.array([tl[assigned[index[(_key(obj), "n", q)]]] if (_key(obj), "n", q) in index
                            else lay.natural_sources[q] for q in range(len(lay.natural))]).reshape(-1, 3)
        out.append((picked, natural))
    return out


def _lightness_ranks(keys, sources) -> dict:
    """Per recolourable group key, its rank among its image object's recolourable parts by source
    lightness (ties by part order): the order transfer_to keeps."""
    by_object: dict = {}
    for i, key in enumerate(keys):
        if key[1] == "r":
            by_object.setdefault(key[0], []).append(i)
    ranks = {}
    for members in by_object.values():
        members.sort(key=lambda i: (sources[i, 0], keys[i][2]))
        ranks.update({keys[i]: r for r, i in enumerate(members)})
    return ranks


def _keeps_object_order(groups, done, keys, ranks, assigned, tl) -> np.ndarray:
    """(len(groups), 5): which theme colours each group may take so that, with the colours the groups
    in `done` took, every image object's recolourable parts keep their lightness order. A part whose
    colour broke it would have its lightness swapped with another's by transfer_to's monotonic curve,
    and both would be written off their theme colours."""
    allowed = np.ones((len(groups), len(tl)), dtype=bool)
    for g, i in enumerate(groups):
        key = keys[i]
        if key[1] != "r":
            continue
        for j in done:
            other = keys[j]
            if other[1] != "r" or other[0] != key[0]:
                continue
            picked_l = tl[assigned[j], 0]
            if ranks[other] < ranks[key]:
                allowed[g] &= tl[:, 0] >= picked_l - 1e-9
            else:
                allowed[g] &= tl[:, 0] <= picked_l + 1e-9
    return allowed


def _best_allowed(i, done, keys, ranks, assigned, tl, cost) -> int:
    allowed = _keeps_object_order([i], done, keys, ranks, assigned, tl)[0]
    return int(np.where(allowed, cost[i], np.inf).argmin()) if allowed.any() else int(cost[i].argmin())


# ---------------------------------------------------------------- walls and floors


def surface_targets(groups, theme, strength: float) -> list:
    """The colour each wall or floor slot group goes to: its theme colour by lightness, mixed by strength.

    groups: core.retexture.SlotGroup of the surfaces. Theme colours go to
    groups as Retexture by Theme gives them (the largest groups one-to-one in
    lightness order, the rest to the nearest lightness); the target is the
    group's own colour moved toward it by `strength`, in CIELAB.
    """
    from .retexture import NEUTRAL, assign_theme_colors

    strength = check_strength(strength)
    theme = np.asarray(theme, dtype=np.float64)
    lab = theme_lab(theme)
    out = []
    for group, k in zip(groups, assign_theme_colors(list(groups), theme)):
        own = srgb_to_lab(NEUTRAL if group.color is None else np.asarray(group.color, dtype=np.float64)[:3])
        out.append((int(k), lab_to_srgb(own + strength * (lab[k] - own))))
    return out
