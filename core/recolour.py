"""Colour-faithful swatches: what colour a part's swatch is written in.

A swatch of a recolourable category (fabric, leather, paint, ...; see
core/materials.py) keeps its texture and takes the colour asked for: the
written surface is the target colour times the texture's luminance relative
to its mean, so its mean albedo in linear light is the target. A swatch of a
natural category (wood, stone, metal, ...) stays near its own colour: it may
move at most MAX_NATURAL_SHIFT CIELAB units toward the target, and only inside
the category's natural gamut, the convex hull of its swatches' colours.

Colours are sRGB in [0, 1]. The same formulas run in the shader
(bridge/materials.py) with the swatch image's own statistics; here they run on
the swatch's palette, which is what distances are measured on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import materials
from .palette import srgb_to_lab

# Palette bins within this many CIELAB units of the largest bin are the same
# surface under a little more or less light: their mean is the part's colour.
DOMINANT_RADIUS = 12.0
# How far a natural swatch may move from its own colour toward the target.
MAX_NATURAL_SHIFT = 15.0
# A smaller shift is not worth a material of its own.
MIN_SHIFT = 1.0
# The relative luminance of a recoloured texture keeps at most this spread
# (standard deviation), so a dark noisy swatch recoloured light does not turn
# into speckle; below it the texture's detail carries over unchanged.
MAX_CONTRAST = 0.3
# Per-channel gains of a natural shift stay within this factor, so a nearly
# empty channel is not blown up into noise.
MAX_GAIN = 3.0
# Swatches farther from their category's median colour than this share of
# the category are its odd ones (a purple-stained plank) and do not widen the gamut.
GAMUT_QUANTILE = 0.95
# in_natural_gamut forgives rounding to 8-bit sRGB.
GAMUT_TOLERANCE = 1.0

LUMINANCE = np.array([0.2126, 0.7152, 0.0722])  # Rec. 709, the coefficients Blender's RGB to BW uses


def srgb_to_linear(c):
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c):
    c = np.clip(np.asarray(c, dtype=np.float64), 0.0, None)
    return np.clip(np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055), 0.0, 1.0)


_XYZ = np.array([[0.4124564, 0.3575761, 0.1804375],
                 [0.2126729, 0.7151522, 0.0721750],
                 [0.0193339, 0.1191920, 0.9503041]])
_WHITE = np.array([0.95047, 1.0, 1.08883])
_TOWARD_POINTS, _TOWARD_ROUNDS = 15, 4
_XYZ_TO_LINEAR_T = np.linalg.inv(_XYZ).T  # once: lab_to_srgb runs in every plan


def lab_to_srgb(lab):
    """The inverse of palette.srgb_to_lab (D65), clipped to the sRGB cube."""
    lab = np.asarray(lab, dtype=np.float64)
    fy = (lab[..., 0] + 16) / 116
    f = np.stack([fy + lab[..., 1] / 500, fy, fy - lab[..., 2] / 200], axis=-1)
    eps = 6 / 29
    xyz = np.where(f > eps, f ** 3, (116 * f - 16) * 27 / 24389) * _WHITE
    return linear_to_srgb(xyz @ _XYZ_TO_LINEAR_T)


def delta_e(a, b) -> float:
    """CIE76 distance of two sRGB colours."""
    return float(np.linalg.norm(srgb_to_lab(a) - srgb_to_lab(b)))


def palette_mean(colors, weights=None) -> np.ndarray:
    """The weighted mean of a palette in linear light, as sRGB: the colour its surface averages to."""
    linear = srgb_to_linear(np.asarray(colors, dtype=np.float64).reshape(-1, 3))
    w = np.ones(len(linear)) if weights is None else np.asarray(weights, dtype=np.float64)
    if w.sum() <= 0:
        w = np.ones(len(linear))
    return linear_to_srgb((linear * w[:, None]).sum(axis=0) / w.sum())


def target_colour(colors) -> np.ndarray:
    """The colour a part is written in: the mean, in linear light, of its palette's dominant bins.

    The largest bin alone is a thin slice of the part; the bins near it are the
    same surface, and averaging them steadies the colour. Bins farther away are
    other colours (a stripe, a shadow) and stay out, so a red-and-white fabric
    is red, not pink. Unweighted, so the colour can be recomputed from the
    palette's colours alone (as recorded on a colorized part).
    """
    colors = np.asarray(colors, dtype=np.float64).reshape(-1, 3)
    lab = srgb_to_lab(colors)
    near = np.linalg.norm(lab - lab[0], axis=1) <= DOMINANT_RADIUS
    return palette_mean(colors[near])


@dataclass(frozen=True)
class TextureStats:
    """What the recolouring needs of a texture, in linear light."""
    mean: np.ndarray          # (3,) mean colour
    luminance_mean: float
    luminance_std: float

    @staticmethod
    def of_linear_pixels(linear, weights=None) -> "TextureStats":
        linear = np.asarray(linear, dtype=np.float64).reshape(-1, 3)
        w = np.ones(len(linear)) if weights is None else np.asarray(weights, dtype=np.float64)
        w = w / max(w.sum(), 1e-12)
        mean = (linear * w[:, None]).sum(axis=0)
        y = linear @ LUMINANCE
        y_mean = float((y * w).sum())
        y_std = float(np.sqrt((w * (y - y_mean) ** 2).sum()))
        return TextureStats(mean, y_mean, y_std)

    @staticmethod
    def of_palette(palette) -> "TextureStats":
        return TextureStats.of_linear_pixels(srgb_to_linear(palette.colors), palette.weights)

    def contrast_scale(self) -> float:
        """s in 1 + s (Y / mean - 1): 1 keeps the texture's detail, less flattens it to MAX_CONTRAST."""
        relative_std = self.luminance_std / max(self.luminance_mean, 1e-4)
        return float(min(1.0, MAX_CONTRAST / max(relative_std, 1e-9)))

    def gains(self, tint) -> np.ndarray:
        """Per-channel factors that move the texture's mean to the tint (a natural shift)."""
        return np.clip(srgb_to_linear(tint) / np.maximum(self.mean, 1e-4), 1 / MAX_GAIN, MAX_GAIN)


def recolour_linear(linear, tint, category: str, stats: TextureStats) -> np.ndarray:
    """Linear colours of a texture as written with `tint`: the formula the shader applies."""
    linear = np.asarray(linear, dtype=np.float64)
    if materials.category(category).recolourable:
        y = linear @ LUMINANCE
        s = stats.contrast_scale()
        relative = 1.0 + s * (y / max(stats.luminance_mean, 1e-4) - 1.0)
        return srgb_to_linear(tint) * relative[..., None]
    return linear * stats.gains(tint)


def recolour_palette(palette, tint, category: str) -> np.ndarray:
    """The swatch palette's colours as written with `tint` (sRGB); the palette itself without one."""
    if tint is None:
        return np.asarray(palette.colors)
    stats = TextureStats.of_palette(palette)
    return linear_to_srgb(recolour_linear(srgb_to_linear(palette.colors), tint, category, stats))


def recolour_palettes(colors, weights, tints, categories) -> np.ndarray:
    """recolour_palette of many swatch palettes at once: colors (M, K, 3), weights (M, K), tints (M, 3) sRGB,
    one category each. The same formulas as recolour_linear, row by row."""
    colors = np.asarray(colors, dtype=np.float64)
    weights = np.asarray(weights, dtype=np.float64)
    tints = np.asarray(tints, dtype=np.float64).reshape(-1, 3)
    linear = srgb_to_linear(colors)
    w = weights / np.maximum(weights.sum(axis=1, keepdims=True), 1e-12)
    mean = (linear * w[..., None]).sum(axis=1)                                    # (M, 3)
    y = linear @ LUMINANCE                                                        # (M, K)
    y_mean = (y * w).sum(axis=1)
    y_std = np.sqrt((w * (y - y_mean[:, None]) ** 2).sum(axis=1))
    scale = np.minimum(1.0, MAX_CONTRAST / np.maximum(y_std / np.maximum(y_mean, 1e-4), 1e-9))
    relative = 1.0 + scale[:, None] * (y / np.maximum(y_mean, 1e-4)[:, None] - 1.0)
    tint_linear = srgb_to_linear(tints)
    dyed = tint_linear[:, None, :] * relative[..., None]
    gains = np.clip(tint_linear / np.maximum(mean, 1e-4), 1 / MAX_GAIN, MAX_GAIN)
    shifted = linear * gains[:, None, :]
    free = np.array([materials.category(c).recolourable for c in categories], dtype=bool)
    return linear_to_srgb(np.where(free[:, None, None], dyed, shifted))


# --- natural gamuts -------------------------------------------------------------------

class Gamut:
    """A natural category's colours: the convex hull, in CIELAB, of its swatches' mean colours.

    The odd swatches (beyond GAMUT_QUANTILE of distances from the median)
    stay out of the hull. Fewer than five usable swatches, or a flat set,
    give their bounding box instead.
    """

    def __init__(self, means_srgb):
        lab = srgb_to_lab(np.asarray(means_srgb, dtype=np.float64).reshape(-1, 3))
        if len(lab) >= 5:
            far = np.linalg.norm(lab - np.median(lab, axis=0), axis=1)
            lab = lab[far <= np.quantile(far, GAMUT_QUANTILE)]
        self.points = lab
        self.centre = lab.mean(axis=0)
        self.low, self.high = lab.min(axis=0), lab.max(axis=0)
        self._hull = None
        # Half-spaces n . x + d <= 0 of the same set: the box's six sides until the hull replaces them.
        eye = np.eye(3)
        self._planes = np.concatenate([np.hstack([eye, -self.high[:, None]]), np.hstack([-eye, self.low[:, None]])])
        if len(lab) >= 5:
            from scipy.spatial import ConvexHull, Delaunay, QhullError

            try:
                self._hull = Delaunay(lab)
                self._planes = ConvexHull(lab).equations
            except QhullError:
                self._hull = None

    def _inside(self, lab) -> np.ndarray:
        """Whether each point (..., 3) lies in the gamut."""
        lab = np.asarray(lab, dtype=np.float64)
        if self._hull is None:
            return np.all((lab >= self.low - 1e-9) & (lab <= self.high + 1e-9), axis=-1)
        return self._hull.find_simplex(lab.reshape(-1, 3)).reshape(lab.shape[:-1]) >= 0

    def toward(self, start, end) -> np.ndarray:
        """The point farthest along the line from `start` (inside) to `end` that is still inside the gamut."""
        start, end = np.asarray(start, dtype=np.float64), np.asarray(end, dtype=np.float64)
        if self._inside(end):
            return end
        # A convex set meets the line in one interval, which holds 0: narrow [lo, hi] down by
        # testing _TOWARD_POINTS points of it at once, _TOWARD_ROUNDS times (to 1/16^4 of the line).
        lo, hi = 0.0, 1.0
        for _ in range(_TOWARD_ROUNDS):
            t = np.linspace(lo, hi, _TOWARD_POINTS + 2)[1:-1]
            inside = self._inside(start + t[:, None] * (end - start))
            k = int(np.argmin(inside)) if not inside.all() else len(t)
            lo, hi = (lo if k == 0 else t[k - 1]), (hi if k == len(t) else t[k])
        return start + lo * (end - start)

    def reach(self, starts, ends) -> np.ndarray:
        """For many segments at once ((N, 3) CIELAB each), how far along from start to end (0..1) the
        gamut reaches: the exact exit through the hull's faces, where toward() bisects one segment.
        A start outside the gamut reaches 0."""
        starts, ends = np.asarray(starts, dtype=np.float64), np.asarray(ends, dtype=np.float64)
        normals, offsets = self._planes[:, :3], self._planes[:, 3]
        room = -(starts @ normals.T + offsets)            # (N, F) >= 0 inside
        going = (ends - starts) @ normals.T               # (N, F) > 0: heading out through that face
        with np.errstate(divide="ignore", invalid="ignore"):
            exits = np.where(going > 1e-12, room / going, np.inf)
        t = np.minimum(exits.min(axis=1, initial=np.inf), 1.0)
        return np.where(room.min(axis=1) < -1e-7, 0.0, np.clip(t, 0.0, 1.0))

    def clamp_many(self, lab) -> np.ndarray:
        """clamp_lab of many points (N, 3) at once, by reach."""
        lab = np.asarray(lab, dtype=np.float64).reshape(-1, 3)
        centre = np.broadcast_to(self.centre, lab.shape)
        return centre + self.reach(centre, lab)[:, None] * (lab - centre)

    def clamp_lab(self, lab) -> np.ndarray:
        """The point itself when inside; else where the line from it to the gamut's centre enters the gamut."""
        return self.toward(self.centre, lab)

    def contains(self, srgb, tolerance: float = GAMUT_TOLERANCE) -> bool:
        lab = srgb_to_lab(np.asarray(srgb, dtype=np.float64))
        return bool(np.linalg.norm(self.clamp_lab(lab) - lab) <= tolerance)


def natural_gamut(swatches) -> Gamut:
    """The gamut of a category's swatches (core.textures.Swatch objects)."""
    return Gamut([palette_mean(s.palette.colors, s.palette.weights) for s in swatches])


_NATURAL_TINTS: dict = {}
_NATURAL_TINTS_MAX = 4096


def natural_tint(swatch_palette, target, gamut: Gamut | None):
    """natural_tint_of, remembered: a wooden part's target recurs from one plan to the next."""
    colors = np.asarray(swatch_palette.colors, dtype=np.float64)
    weights = np.asarray(swatch_palette.weights, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    key = (colors.tobytes(), weights.tobytes(), target.tobytes(), id(gamut))
    found = _NATURAL_TINTS.get(key)
    if found is None or found[0] is not gamut:
        if len(_NATURAL_TINTS) >= _NATURAL_TINTS_MAX:
            _NATURAL_TINTS.clear()
        tint = natural_tint_of(swatch_palette, target, gamut, _own_colour(key[:2], swatch_palette, gamut))
        found = (gamut, None if tint is None else tint.copy())
        _NATURAL_TINTS[key] = found
    return None if found[1] is None else found[1].copy()


def own_colour(swatch_palette, gamut: Gamut | None) -> tuple:
    """(the swatch's own colour, that colour brought into the gamut), CIELAB: where natural_tint_of starts."""
    start = srgb_to_lab(palette_mean(swatch_palette.colors, swatch_palette.weights))
    return start, (start if gamut is None else gamut.clamp_many(start)[0])


_OWN_COLOURS: dict = {}
_TARGET_LABS: dict = {}


def _target_lab(target: np.ndarray) -> np.ndarray:
    """srgb_to_lab of a target colour, read-only, remembered by its value: each of a part's swatches meets it."""
    key = (target.shape, target.tobytes())
    found = _TARGET_LABS.get(key)
    if found is None:
        if len(_TARGET_LABS) >= _NATURAL_TINTS_MAX:
            _TARGET_LABS.clear()
        found = _TARGET_LABS[key] = srgb_to_lab(target)
        found.setflags(write=False)
    return found


def _own_colour(key, swatch_palette, gamut: Gamut | None) -> tuple:
    """own_colour, remembered by the palette's bytes (`key`) and the gamut: it does not depend on the
    target, and every theme plans the same natural swatches toward other targets."""
    found = _OWN_COLOURS.get((key, id(gamut)))
    if found is None or found[0] is not gamut:
        if len(_OWN_COLOURS) >= _NATURAL_TINTS_MAX:
            _OWN_COLOURS.clear()
        colours = own_colour(swatch_palette, gamut)
        for array in colours:
            array.setflags(write=False)  # shared by every later call
        found = _OWN_COLOURS[(key, id(gamut))] = (gamut, colours)
    return found[1]


def natural_tint_of(swatch_palette, target, gamut: Gamut | None, own=None):
    """The colour a natural swatch is written in toward `target`, or None to keep it as it is.

    The swatch's own colour moves straight toward the target, by at most
    MAX_NATURAL_SHIFT and no farther than the category's gamut reaches, so it
    only ever comes nearer the target and never leaves the colours its
    category comes in. An odd swatch outside the gamut is brought into it first.
    own: the swatch's own_colour, when the caller has it.
    """
    start, own = own_colour(swatch_palette, gamut) if own is None else own
    goal = _target_lab(np.asarray(target, dtype=np.float64))
    shift = goal - own
    size = float(np.linalg.norm(shift))
    if size > MAX_NATURAL_SHIFT:
        shift *= MAX_NATURAL_SHIFT / size
    written = own + shift if gamut is None else own + gamut.reach(own[None], (own + shift)[None])[0] * shift
    if np.linalg.norm(written - start) < MIN_SHIFT:
        return None
    return lab_to_srgb(written)


def tint_for(category: str, swatch_palette, target, gamut: Gamut | None = None):
    """The colour a swatch of `category` is written in for `target` (None: as it is)."""
    if materials.category(category).recolourable:
        return np.asarray(target, dtype=np.float64)
    return natural_tint(swatch_palette, target, gamut)
