"""Five-colour palettes: extraction (K-means histogram) and the paper's distance.

A palette is the five largest bins of a K=50 K-means histogram of a region's
pixels, with each bin's share of the region as its weight. Colours are sRGB in
[0, 1]; CIELAB is available as the space distances are measured in.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import PaletteError

PALETTE_SIZE = 5
KMEANS_CLUSTERS = 50
# K-means on a seeded sample of this many pixels estimates the bins of the
# whole region to within about 1.5% of weight and keeps a 512x512 region
# well under 50 ms (python -m dev.bench measures it).
MAX_SAMPLES = 4096
COLOR_SPACES = ("rgb", "lab")
# Chosen by python -m dev.eval.palette_space (reports/palette_space.json).
DEFAULT_SPACE = "lab"


@dataclass(frozen=True)
class Palette:
    colors: np.ndarray  # (5, 3) sRGB in [0, 1], largest bin first
    weights: np.ndarray  # (5,) share of the region's pixels

    @cached_property
    def lab(self) -> np.ndarray:
        """The colours in CIELAB (5, 3): srgb_to_lab(colors), or the database's stored copy of it."""
        return srgb_to_lab(self.colors)

    @staticmethod
    def with_lab(colors: np.ndarray, weights: np.ndarray, lab: np.ndarray) -> "Palette":
        """A palette whose CIELAB is known already (the database stores it: core/database_arrays.py)."""
        palette = Palette(colors, weights)
        palette.__dict__["lab"] = lab  # what cached_property would have stored; the dataclass stays frozen
        return palette

    def to_json(self) -> dict:
        return {
            "colors": [to_hex(c) for c in self.colors],
            "weights": [round(float(w), 4) for w in self.weights],
        }

    @staticmethod
    def from_json(data: dict) -> "Palette":
        colors = parse_hex_codes(data["colors"])
        weights = np.asarray(data["weights"], dtype=np.float64)
        if colors.shape != (PALETTE_SIZE, 3) or weights.shape != (PALETTE_SIZE,):
            raise PaletteError("a stored palette must have five colours and five weights")
        return Palette(colors, weights)


def as_pixels(image: np.ndarray) -> np.ndarray:
    """Pixels of an image or pixel list as (N, 3) floats in [0, 1].

    Grayscale images become gray RGB; with an alpha channel, only pixels that
    are at least half opaque count. Integer images are read as 8-bit.
    """
    arr = np.asarray(image)
    if arr.dtype.kind in "ui":
        arr = arr.astype(np.float64) / 255.0
    else:
        arr = arr.astype(np.float64, copy=False)
    if arr.ndim == 2 and arr.shape[1] not in (3, 4):
        arr = arr[..., None]  # a grayscale image (H, W)
    if arr.ndim == 3:
        arr = arr.reshape(-1, arr.shape[-1])
    if arr.ndim != 2 or arr.shape[1] not in (1, 2, 3, 4):
        raise PaletteError(f"cannot read pixels from an array of shape {np.shape(image)}")
    channels = arr.shape[1]
    if channels in (2, 4):
        arr = arr[arr[:, -1] >= 0.5, :-1]
    if arr.shape[1] == 1:
        arr = np.repeat(arr, 3, axis=1)
    if len(arr) == 0:
        raise PaletteError("the region has no visible pixels")
    if not np.all(np.isfinite(arr)):
        raise PaletteError("the region has pixels that are not finite numbers")
    return np.clip(arr, 0.0, 1.0)


def extract_palette(
    image: np.ndarray,
    *,
    clusters: int = KMEANS_CLUSTERS,
    size: int = PALETTE_SIZE,
    seed: int = 0,
    max_samples: int = MAX_SAMPLES,
) -> Palette:
    """The paper's palette of a region: the `size` largest of `clusters` K-means bins."""
    from sklearn.cluster import KMeans
    from threadpoolctl import threadpool_limits

    pixels = as_pixels(image)
    rng = np.random.default_rng(seed)
    if len(pixels) > max_samples:
        pixels = pixels[rng.choice(len(pixels), max_samples, replace=False)]
    q = np.round(pixels * 255).astype(np.int64)
    distinct = len(np.unique((q[:, 0] << 16) | (q[:, 1] << 8) | q[:, 2]))
    k = min(clusters, distinct)
    if k <= 1:
        centers = pixels.mean(axis=0, keepdims=True)
        counts = np.array([len(pixels)], dtype=np.float64)
    else:
        # One thread: a 4,096-pixel K-means is too small to gain from more, and
        # OpenMP threads on a busy machine make it ten times slower.
        with warnings.catch_warnings(), threadpool_limits(1):
            # Near-duplicate pixels can leave fewer distinct clusters than k.
            warnings.simplefilter("ignore")
            km = KMeans(n_clusters=k, n_init=1, max_iter=100, random_state=seed)
            labels = km.fit_predict(pixels)
        centers = km.cluster_centers_
        counts = np.bincount(labels, minlength=k).astype(np.float64)
    order = np.argsort(-counts, kind="stable")[:size]
    colors = np.clip(centers[order], 0.0, 1.0)
    weights = counts[order] / counts.sum()
    if len(order) < size:  # a region with fewer colours repeats its largest bin
        pad = size - len(order)
        colors = np.vstack([colors, np.repeat(colors[:1], pad, axis=0)])
        weights = np.concatenate([weights, np.zeros(pad)])
    return Palette(colors, weights)


LAB_DECIMALS = 9


def srgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    """CIELAB (D65) of sRGB colours in [0, 1]; any leading shape."""
    rgb = np.asarray(rgb, dtype=np.float64)
    linear = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    m = np.array(
        [
            [0.4124564, 0.3575761, 0.1804375],
            [0.2126729, 0.7151522, 0.0721750],
            [0.0193339, 0.1191920, 0.9503041],
        ]
    )
    xyz = linear @ m.T / np.array([0.95047, 1.0, 1.08883])
    eps = 216 / 24389
    f = np.where(xyz > eps, np.cbrt(xyz), (24389 / 27 * xyz + 16) / 116)
    L = 116 * f[..., 1] - 16
    a = 500 * (f[..., 0] - f[..., 1])
    b = 200 * (f[..., 1] - f[..., 2])
    # Rounded far below any colour difference that matters, to what every machine computes alike: the
    # power and cube root (numpy's AVX-512 loops or the C library's) and the product (each BLAS kernel)
    # differ in their last bits between machines, and equal swatches' distances then tie on one machine
    # and not on another, so Retexture by Theme chose other swatches there.
    return np.round(np.stack([L, a, b], axis=-1), LAB_DECIMALS)


def to_space(colors: np.ndarray, space: str) -> np.ndarray:
    """Colours in the space distances are measured in: RGB scaled to 0-255, or CIELAB."""
    if space == "rgb":
        return np.asarray(colors, dtype=np.float64) * 255.0
    if space == "lab":
        return srgb_to_lab(colors)
    raise PaletteError(f"unknown colour space {space!r}; use one of {', '.join(COLOR_SPACES)}")


def palette_distances(query: np.ndarray, candidates: np.ndarray, space: str = DEFAULT_SPACE) -> np.ndarray:
    """Paper equation 2, D(C_O, C_T) = sum_k min_j ||C_O,k - C_T,j||, for many C_T.

    `query` is (K, 3) and `candidates` (N, J, 3), both sRGB in [0, 1].
    """
    return distances_in_space(to_space(query, space), to_space(candidates, space))


def distances_in_space(query: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """palette_distances of palettes already in the space distances are measured in (to_space)."""
    gaps = np.linalg.norm(query[None, :, None, :] - candidates[:, None, :, :], axis=-1)  # (N, K, J)
    return gaps.min(axis=2).sum(axis=1)


def palette_distance(a: np.ndarray, b: np.ndarray, space: str = DEFAULT_SPACE) -> float:
    """D(C_O, C_T) for a single pair of palettes (colour arrays)."""
    return float(palette_distances(np.asarray(a), np.asarray(b)[None], space)[0])


_HEX = re.compile(r"^#?([0-9a-fA-F]{6}|[0-9a-fA-F]{3})$")


def parse_hex(code: str) -> np.ndarray:
    """sRGB in [0, 1] of a hex code such as '#A1B2C3', 'a1b2c3' or '#abc'."""
    match = _HEX.match(code.strip()) if isinstance(code, str) else None
    if not match:
        raise PaletteError(f"{code!r} is not a hex colour such as #A1B2C3")
    digits = match.group(1)
    if len(digits) == 3:
        digits = "".join(ch * 2 for ch in digits)
    return np.array([int(digits[i : i + 2], 16) for i in (0, 2, 4)], dtype=np.float64) / 255.0


def parse_hex_codes(codes) -> np.ndarray:
    """(N, 3) sRGB of hex codes, exactly what parse_hex gives each: the usual '#A1B2C3' form all at once
    (a database or library loads thousands), any other form one by one."""
    if isinstance(codes, (list, tuple)) and all(type(c) is str and len(c) == 7 and c[0] == "#" for c in codes):
        try:
            digits = bytes.fromhex("".join(c[1:] for c in codes))
        except ValueError:
            digits = b""
        # fromhex skips spaces: 3 bytes a code means every one of the 6N characters was a hex digit
        if len(digits) == 3 * len(codes):
            return np.frombuffer(digits, dtype=np.uint8).reshape(-1, 3).astype(np.float64) / 255.0
    return np.array([parse_hex(h) for h in codes], dtype=np.float64).reshape(-1, 3)


def to_hex(color) -> str:
    rgb = np.clip(np.round(np.asarray(color, dtype=np.float64) * 255), 0, 255).astype(int)
    return "#{:02X}{:02X}{:02X}".format(*rgb)


def parse_theme(text: str, size: int = PALETTE_SIZE) -> np.ndarray:
    """A theme of exactly `size` colours from hex codes separated by spaces, commas or semicolons."""
    codes = [c for c in re.split(r"[\s,;]+", text.strip()) if c]
    if len(codes) != size:
        raise PaletteError(f"a theme needs {size} hex colours, got {len(codes)}")
    return np.array([parse_hex(c) for c in codes])
