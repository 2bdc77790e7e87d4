"""Image objects from photos: a piece of furniture's mask, its parts and their palettes.

The paper's database has, per furniture object in a photo, a region split into
parts by colour and material, each part with its palette. This module finds
them automatically:

1. The object's mask: given (a COCO polygon rasterised by `polygon_mask`), or
   found by OpenCV's GrabCut seeded with a rectangle slightly inside a crop
   box around the object (the IKEA crops). Masks that cannot be right (too
   small, the whole box, in pieces, not filling the box) are rejected with a
   reason rather than passed on.
2. Its parts: K-means in CIELAB plus a little position and local texture,
   K = 1..4 chosen by silhouette, similar clusters and tiny parts merged, and
   a majority filter so parts are spatially coherent.
3. Plain data per part (area, vertical layout, palette) and for the whole.

Pure numpy/scipy/scikit-learn; OpenCV is imported only for GrabCut, so a
caller that has a mask (a user's own painted mask) needs nothing else.
Everything is deterministic under `seed`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .errors import ColorizerError
from .palette import extract_palette, srgb_to_lab

# Parts and palettes are found on the object scaled to at most this many
# pixels on the long side: parts of a piece of furniture stay tens of pixels
# wide, and the clustering works on a sample of pixels anyway.
WORK_SIDE = 320

# --- GrabCut ---------------------------------------------------------------------
# The crops are cut around their object, often tightly, so the crop's border
# is room in some places and object in others. GrabCut is seeded accordingly:
# a core in the middle is certainly object (the crop is centred on it), and a
# strip along the border is "probably room" except where its colour is one the
# core has too; the rest is "probably object". Seeding the room's colours from
# the whole strip, as a plain rectangle does, hands GrabCut the object's colours
# as room wherever the object touches the crop's edge, and it then calls most
# of the object room. Checked against the COCO polygons (34 furniture boxes,
# padded by 5% like a crop; `photo_objects.py --eval-grabcut`): precision 0.62
# and recall 0.65 with these seeds, 0.58 / 0.45 with the whole strip seeded as
# room, 0.13 / 0.10 with a plain rectangle; the whole box is 0.48 precise. A
# larger GRABCUT_SAME_DE finds more of the object (recall 0.81 at 5) but takes
# in walls as pale as a pale chair, which the IKEA review sheets showed often.
# When the mask from the small core is implausible, a larger core is tried (a
# sofa or bookcase filling its crop needs it; a chair seen through its back
# would lose room pixels to the object with it every time).
GRABCUT_STRIP = 0.06        # share of the crop's width/height along each side
GRABCUT_SAME_DE = 2.5       # a strip pixel this close (ΔE) to a core colour is not seeded as room
GRABCUT_CORES = (0.2, 0.4)  # the core's width and height as a share of the crop's, tried in order
GRABCUT_ITERATIONS = 5
# GrabCut runs at most this size on the long side and its mask is scaled up:
# its cost is about a second per 50,000 pixels, and a mask needs less detail
# than the parts do.
GRABCUT_SIDE = 160

# --- plausibility of a mask --------------------------------------------------------
MIN_PIXELS = 400          # fewer mask pixels at working size: parts and palettes would be noise
MIN_SIDE = 2              # an image narrower than this has no piece of furniture to find
MIN_AREA = 0.12           # GrabCut: under this share of the box, it found a detail, not the object
MAX_AREA = 0.97           # GrabCut: all but the frame (nothing told apart from the room)
MIN_BOX_SPAN = 0.45       # GrabCut: the mask's bbox spans at least this share of the box each way,
                          # since each crop was cut around its object
MIN_LARGEST = 0.6         # the largest connected piece holds this share of the mask, else fragmented
UNIFORM_STD = 2.0         # RMS ΔE around the mean colour below this: a blank image, nothing to find
SPECK = 0.01              # pieces under this share of the mask are noise, dropped

# --- what the mask says about the photo ----------------------------------------------
# A mask that runs along the photo's own edge holds more than one piece of furniture (a room render
# read as a sofa: the floor and walls reach every side) or a piece cut off by the frame. Either way the
# model's outline, aligned to the mask's box and refined with it, can fit it well (IoU 0.96 for the
# living room's render against the sample sofa), so a good IoU says little. Measured on the refined
# masks of sample photos (sofa2 model): product shots 0 to 0.03 of a side, room renders 0.89 to 0.91.
EDGE_SHARE = 0.05         # the mask covers more than this share of a side of the photo: it touches it
PIECE_SHARE = 0.15        # a separate piece of the mask holding at least this share of it counts as one

# --- parts -------------------------------------------------------------------------
MAX_PARTS = 4
SAMPLE = 2000             # pixels K-means and the silhouette work on
L_WEIGHT = 0.6            # lightness counts less than chroma: shading changes L, not the material
POSITION_WEIGHT = 8.0     # ΔE units across the object's full extent: a little, to split same-coloured
                          # parts only when colour barely differs
TEXTURE_WEIGHT = 0.5      # per ΔE of local lightness spread (wood grain, fabric weave vs flat paint)
TEXTURE_WINDOW = 5
MIN_SILHOUETTE = 0.3      # best silhouette of K >= 2 under this: one part
MERGE_DE = 9.0            # clusters whose mean colours differ less than this ΔE are one part
SHADE_CHROMA = 0.03       # ... and so are clusters this close in linear-RGB chromaticity
SHADE_RATIO = 3.0         # ... whose luminances differ by less than this factor (light and shadow)
MIN_PART = 0.05           # parts under this share of the object join their nearest-coloured part
SMOOTH_WINDOW = 5         # majority filter over labels, in pixels


class PhotoObjectError(ColorizerError):
    """No plausible object mask (or no OpenCV to find one); `reason` is a short code."""

    def __init__(self, reason: str, message: str, *, image=None, mask=None):
        super().__init__(message)
        self.reason = reason
        # what was looked at, at working size, when a found mask was rejected (for review)
        self.image = image
        self.mask = mask


@dataclass
class Segmentation:
    """An object at working size: its image, mask, part labels (-1 outside) and where it came from."""

    image: np.ndarray      # (h, w, 3) float in [0, 1], the crop around the object
    mask: np.ndarray       # (h, w) bool
    labels: np.ndarray     # (h, w) int, part index (largest part 0) inside the mask, -1 outside
    source_box: tuple      # (x0, y0, x1, y1) of the crop in the input image's pixels
    source_shape: tuple    # (H, W) of the input image
    method: str            # "mask" (given) or "grabcut core <c>" (found, with that core)
    silhouettes: dict      # K -> silhouette score of the K-means that chose the parts


# --- small image helpers ------------------------------------------------------------

def as_image(image) -> np.ndarray:
    """An RGB float image in [0, 1] from uint8 or float input; alpha is dropped."""
    arr = np.asarray(image)
    if arr.dtype.kind in "ui":
        arr = arr.astype(np.float64) / 255.0
    arr = np.asarray(arr, dtype=np.float64)
    if arr.ndim == 2:
        arr = np.repeat(arr[..., None], 3, axis=2)
    if arr.ndim != 3 or arr.shape[2] not in (3, 4):
        raise PhotoObjectError("bad_image", f"expected an RGB image (H, W, 3), got shape {np.shape(image)}")
    h, w = arr.shape[:2]
    if min(h, w) < MIN_SIDE or h * w < MIN_PIXELS:
        # no mask of MIN_PIXELS pixels fits: there cannot be a piece of furniture to find
        raise PhotoObjectError("too_small", f"the image is {w}x{h} pixels: too small to find a piece of furniture "
                                            f"in (at least {MIN_PIXELS} pixels needed)")
    if not np.all(np.isfinite(arr)):
        raise PhotoObjectError("bad_image", "the image has pixels that are not finite numbers")
    return np.clip(arr[..., :3], 0.0, 1.0)


def resize_area(arr: np.ndarray, shape: tuple) -> np.ndarray:
    """Downscale by averaging the source pixels under each target pixel (no OpenCV needed)."""
    h, w = arr.shape[:2]
    th, tw = shape
    rows = (np.arange(th) * h) // th
    cols = (np.arange(tw) * w) // tw
    out = np.add.reduceat(arr.astype(np.float64), rows, axis=0)
    out /= np.diff(np.append(rows, h)).reshape((-1,) + (1,) * (arr.ndim - 1))
    out = np.add.reduceat(out, cols, axis=1)
    out /= np.diff(np.append(cols, w)).reshape((1, -1) + (1,) * (arr.ndim - 2))
    return out


def work_shape(h: int, w: int, side: int = WORK_SIDE) -> tuple:
    scale = min(1.0, side / max(h, w))
    return max(2, int(round(h * scale))), max(2, int(round(w * scale)))


def upscale_mask(mask: np.ndarray, shape: tuple) -> np.ndarray:
    """Nearest-neighbour upscaling of a mask to `shape`."""
    h, w = mask.shape
    rows = (np.arange(shape[0]) * h) // shape[0]
    cols = (np.arange(shape[1]) * w) // shape[1]
    return mask[rows[:, None], cols[None, :]]


def polygon_mask(shape: tuple, points) -> np.ndarray:
    """Pixels whose centres lie inside a polygon (even-odd rule), points (N, 2) as (x, y) pixels.

    Even-odd keeps the zero-width bridges YOLO labels use to join the pieces
    of an occluded object from adding area.
    """
    h, w = shape
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    mask = np.zeros((h, w), dtype=bool)
    if len(pts) < 3:
        return mask
    x0, y0 = pts[:, 0], pts[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    for r in range(h):
        y = r + 0.5
        crossing = (y0 <= y) != (y1 <= y)  # half-open, so a vertex on the row counts once
        if not crossing.any():
            continue
        t = (y - y0[crossing]) / (y1[crossing] - y0[crossing])
        xs = np.sort(x0[crossing] + t * (x1[crossing] - x0[crossing]))
        for a, b in zip(xs[0::2], xs[1::2]):
            # pixel c is inside when its centre c + 0.5 lies in [a, b)
            c0, c1 = int(np.ceil(a - 0.5)), int(np.ceil(b - 0.5))
            mask[r, max(c0, 0):min(c1, w)] = True
    return mask


def bbox_of(mask: np.ndarray) -> tuple:
    """(x0, y0, x1, y1) of a mask's true pixels, end-exclusive."""
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    return int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1


# --- the object's mask ----------------------------------------------------------------

def _require_cv2():
    try:
        import cv2
    except ImportError:
        raise PhotoObjectError(
            "no_opencv",
            "finding an object's mask from a box needs OpenCV (pip install opencv-python-headless); "
            "pass a mask instead",
        ) from None
    return cv2


def check_uniform(image: np.ndarray) -> None:
    lab = srgb_to_lab(image.reshape(-1, 3))
    spread = float(np.sqrt(((lab - lab.mean(axis=0)) ** 2).sum(axis=1).mean()))
    if spread < UNIFORM_STD:
        raise PhotoObjectError(
            "uniform", f"the image is nearly one colour (RMS ΔE {spread:.1f}); there is no object to find"
        )


def grabcut_seeds(image: np.ndarray, core: float) -> np.ndarray:
    """GrabCut's seed labels for a crop around one object (see GRABCUT_STRIP)."""
    from scipy.spatial import cKDTree

    cv2 = _require_cv2()
    h, w = image.shape[:2]
    sy, sx = max(2, int(round(h * GRABCUT_STRIP))), max(2, int(round(w * GRABCUT_STRIP)))
    strip = np.zeros((h, w), dtype=bool)
    strip[:sy], strip[-sy:], strip[:, :sx], strip[:, -sx:] = True, True, True, True
    centre = np.zeros((h, w), dtype=bool)
    ry, rx = max(1, int(h * core / 2)), max(1, int(w * core / 2))
    centre[h // 2 - ry:h // 2 + ry, w // 2 - rx:w // 2 + rx] = True
    lab = srgb_to_lab(image)
    distance, _ = cKDTree(lab[centre]).query(lab[strip])
    room = np.zeros((h, w), dtype=bool)
    room[strip] = distance > GRABCUT_SAME_DE
    frame = np.zeros((h, w), dtype=bool)
    frame[0], frame[-1], frame[:, 0], frame[:, -1] = True, True, True, True
    seeds = np.full((h, w), cv2.GC_PR_FGD, np.uint8)
    seeds[room] = cv2.GC_PR_BGD
    # GrabCut needs some certain room to model it from: the frame where it looks like room,
    # or the whole frame when nothing does (an object filling its crop)
    seeds[frame & room if (frame & room).any() else frame] = cv2.GC_BGD
    seeds[centre] = cv2.GC_FGD
    return seeds


def grabcut_mask(image: np.ndarray, core: float = GRABCUT_CORES[0], seed: int = 0) -> np.ndarray:
    """The foreground of a crop around one object, by GrabCut from `grabcut_seeds`."""
    cv2 = _require_cv2()
    h, w = image.shape[:2]
    if min(h, w) < 12:
        raise PhotoObjectError("too_small", f"the crop is too small ({w}x{h} px) to find an object in")
    seeds = grabcut_seeds(image, core)
    img8 = np.ascontiguousarray(np.round(image * 255).astype(np.uint8))
    bgd, fgd = np.zeros((1, 65), np.float64), np.zeros((1, 65), np.float64)
    cv2.setRNGSeed(seed)  # GrabCut seeds its colour models with k-means on OpenCV's RNG
    cv2.grabCut(img8, seeds, None, bgd, fgd, GRABCUT_ITERATIONS, cv2.GC_INIT_WITH_MASK)
    return (seeds == cv2.GC_FGD) | (seeds == cv2.GC_PR_FGD)


def clean_mask(mask: np.ndarray) -> np.ndarray:
    """Drop specks and one-pixel threads, fill pinholes: GrabCut leaves both along edges."""
    mask = ndimage.binary_opening(mask, structure=np.ones((3, 3)))
    labels, n = ndimage.label(mask, structure=np.ones((3, 3)))
    if n == 0:
        return mask
    sizes = np.bincount(labels.ravel())[1:]
    keep = np.flatnonzero(sizes >= SPECK * sizes.sum()) + 1
    mask = np.isin(labels, keep)
    holes = ndimage.binary_fill_holes(mask) & ~mask
    hole_labels, _ = ndimage.label(holes)
    hole_sizes = np.bincount(hole_labels.ravel())
    small = np.flatnonzero(hole_sizes < SPECK * mask.sum())
    small = small[small > 0]
    return mask | np.isin(hole_labels, small)


def mask_problem(mask: np.ndarray, from_box: bool) -> tuple | None:
    """(reason, message) when a mask cannot be the object, else None.

    The area and span limits apply to GrabCut masks only: a given polygon is
    the annotator's, and its size is whatever the object's is.
    """
    n = int(mask.sum())
    if n < MIN_PIXELS:
        return "too_small", f"the mask has {n} pixels at working size (at least {MIN_PIXELS} needed)"
    area = n / mask.size
    if from_box and area < MIN_AREA:
        return "too_small", f"the mask covers {area:.0%} of the crop (at least {MIN_AREA:.0%} expected)"
    if from_box and area > MAX_AREA:
        return "too_big", f"the mask covers {area:.1%} of the crop: nothing was told apart from the room"
    x0, y0, x1, y1 = bbox_of(mask)
    span_x, span_y = (x1 - x0) / mask.shape[1], (y1 - y0) / mask.shape[0]
    if from_box and min(span_x, span_y) < MIN_BOX_SPAN:
        return "not_filling_crop", (
            f"the mask spans {span_x:.0%} x {span_y:.0%} of the crop; the object should fill most of it")
    labels, count = ndimage.label(mask, structure=np.ones((3, 3)))
    largest = np.bincount(labels.ravel())[1:].max() / n
    if largest < MIN_LARGEST:
        return "fragmented", f"the mask is in {count} pieces, the largest only {largest:.0%} of it"
    return None


# Refinement with the model's aligned silhouette (core/silhouette.py): certain object where the
# GrabCut mask and the silhouette, eroded by REFINE_SURE of the object's size, agree; probable
# object in the silhouette; probable room in the mask outside it (books, a shadow) and in a ring
# REFINE_NEAR wide around it; certain room beyond.
REFINE_SURE = 0.04
REFINE_NEAR = 0.06


def refine_mask(image: np.ndarray, mask: np.ndarray, silhouette: np.ndarray, seed: int = 0) -> np.ndarray | None:
    """The object's mask found again by GrabCut seeded by the model's aligned silhouette; None when implausible.

    `image`, `mask` and `silhouette` are at working size (a Segmentation's).
    """
    cv2 = _require_cv2()
    image = np.asarray(image, dtype=np.float64)
    shape = image.shape[:2]
    small_shape = work_shape(*shape, side=GRABCUT_SIDE)
    if small_shape != shape:
        small = np.clip(resize_area(image, small_shape), 0.0, 1.0)
        m = resize_area(np.asarray(mask, dtype=np.float64), small_shape) >= 0.5
        sil = resize_area(np.asarray(silhouette, dtype=np.float64), small_shape) >= 0.5
    else:
        small, m, sil = image, np.asarray(mask, bool), np.asarray(silhouette, bool)
    if not sil.any():
        return None
    x0, y0, x1, y1 = bbox_of(sil)
    side = max(x1 - x0, y1 - y0)
    sure = ndimage.binary_erosion(sil, iterations=max(1, int(round(REFINE_SURE * side)))) & m
    near = ndimage.binary_dilation(sil, iterations=max(1, int(round(REFINE_NEAR * side))))
    seeds = np.full(small_shape, cv2.GC_BGD, np.uint8)
    seeds[near | m] = cv2.GC_PR_BGD
    seeds[sil] = cv2.GC_PR_FGD
    seeds[sure] = cv2.GC_FGD
    if not sure.any() or not (seeds == cv2.GC_BGD).any() and not (seeds == cv2.GC_PR_BGD).any():
        return None
    img8 = np.ascontiguousarray(np.round(small * 255).astype(np.uint8))
    bgd, fgd = np.zeros((1, 65), np.float64), np.zeros((1, 65), np.float64)
    cv2.setRNGSeed(seed)
    try:
        cv2.grabCut(img8, seeds, None, bgd, fgd, GRABCUT_ITERATIONS, cv2.GC_INIT_WITH_MASK)
    except cv2.error:
        return None
    found = (seeds == cv2.GC_FGD) | (seeds == cv2.GC_PR_FGD)
    refined = clean_mask(upscale_mask(found, shape) if small_shape != shape else found)
    if mask_problem(refined, from_box=False):
        return None
    return refined


# --- parts ------------------------------------------------------------------------

def pixel_features(image: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Per mask pixel: weighted Lab, position within the object's bbox, local lightness spread."""
    lab = srgb_to_lab(image)
    L = lab[..., 0]
    mean = ndimage.uniform_filter(L, TEXTURE_WINDOW)
    spread = np.sqrt(np.maximum(ndimage.uniform_filter(L * L, TEXTURE_WINDOW) - mean * mean, 0.0))
    rows, cols = np.nonzero(mask)
    x0, y0, x1, y1 = bbox_of(mask)
    px = (cols - x0) / max(x1 - x0 - 1, 1)
    py = (rows - y0) / max(y1 - y0 - 1, 1)
    return np.column_stack([
        L[rows, cols] * L_WEIGHT,
        lab[rows, cols, 1],
        lab[rows, cols, 2],
        px * POSITION_WEIGHT,
        py * POSITION_WEIGHT,
        spread[rows, cols] * TEXTURE_WEIGHT,
    ])


def choose_clusters(features: np.ndarray, max_parts: int, seed: int) -> tuple:
    """K-means centres for K in 1..max_parts chosen by silhouette on a sample, and the scores."""
    from sklearn.cluster import KMeans
    from sklearn.metrics import silhouette_score

    rng = np.random.default_rng(seed)
    sample = features[rng.choice(len(features), min(SAMPLE, len(features)), replace=False)]
    best_score, best_centres, scores = -1.0, sample.mean(axis=0, keepdims=True), {}
    for k in range(2, max_parts + 1):
        if len(np.unique(sample.round(3), axis=0)) < k:
            break
        km = KMeans(n_clusters=k, n_init=1, random_state=seed).fit(sample)
        if len(np.unique(km.labels_)) < 2:
            break
        score = float(silhouette_score(sample, km.labels_, sample_size=min(1500, len(sample)),
                                       random_state=seed))
        scores[k] = round(score, 4)
        if score > best_score:
            best_score, best_centres = score, km.cluster_centers_
    if best_score < MIN_SILHOUETTE:
        best_centres = sample.mean(axis=0, keepdims=True)
    return best_centres, scores


def _linear(rgb: np.ndarray) -> np.ndarray:
    rgb = np.asarray(rgb, dtype=np.float64)
    return np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)


def same_material(rgb_a: np.ndarray, rgb_b: np.ndarray) -> bool:
    """Whether two mean colours look like one surface: nearly equal, or one a shaded copy of the other.

    Shading scales linear RGB, so it keeps the chromaticity rgb / (r + g + b)
    and changes only the luminance, by a bounded factor; black and white share
    a chromaticity too, but not a luminance within that factor.
    """
    if np.linalg.norm(srgb_to_lab(rgb_a) - srgb_to_lab(rgb_b)) < MERGE_DE:
        return True
    la, lb = _linear(rgb_a) + 1e-4, _linear(rgb_b) + 1e-4
    chroma = np.linalg.norm(la / la.sum() - lb / lb.sum())
    y = np.array([0.2126, 0.7152, 0.0722])
    ratio = max(la @ y, lb @ y) / min(la @ y, lb @ y)
    return bool(chroma < SHADE_CHROMA and ratio < SHADE_RATIO)


def _merge_similar(means: np.ndarray) -> np.ndarray:
    """Cluster index -> group index, joining clusters of the same material (`same_material`)."""
    group = np.arange(len(means))
    for i in range(len(means)):
        for j in range(i + 1, len(means)):
            if group[j] != group[i] and same_material(means[i], means[j]):
                group[group == group[j]] = group[i]
    return np.unique(group, return_inverse=True)[1]


def _majority_filter(labels: np.ndarray, mask: np.ndarray, k: int) -> np.ndarray:
    """Each mask pixel takes the part most common in its window: removes speckle, keeps edges."""
    votes = np.stack([ndimage.uniform_filter((labels == i).astype(np.float64), SMOOTH_WINDOW)
                      for i in range(k)])
    return np.where(mask, votes.argmax(axis=0), -1)


def _absorb_small(labels: np.ndarray, lab: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Parts under MIN_PART of the object join the remaining part nearest in mean colour."""
    while True:
        ids, counts = np.unique(labels[mask], return_counts=True)
        if len(ids) <= 1 or counts.min() >= MIN_PART * mask.sum():
            return labels
        small = ids[counts.argmin()]
        means = {i: lab[labels == i].mean(axis=0) for i in ids}
        target = min((i for i in ids if i != small), key=lambda i: np.linalg.norm(means[i] - means[small]))
        labels = np.where(labels == small, target, labels)


def find_parts(image: np.ndarray, mask: np.ndarray, *, max_parts: int = MAX_PARTS, seed: int = 0) -> tuple:
    """Part labels inside the mask (largest part 0, -1 outside) and the silhouette scores."""
    features = pixel_features(image, mask)
    centres, scores = choose_clusters(features, max_parts, seed)
    nearest = ((features[:, None, :] - centres[None]) ** 2).sum(axis=2).argmin(axis=1)
    pixels = image[mask]
    means = np.array([pixels[nearest == i].mean(axis=0) if (nearest == i).any() else pixels.mean(axis=0)
                      for i in range(len(centres))])
    group = _merge_similar(means)
    labels = np.full(mask.shape, -1)
    labels[mask] = group[nearest]
    k = int(group.max()) + 1
    if k > 1:
        labels = _majority_filter(labels, mask, k)
        labels = _absorb_small(labels, srgb_to_lab(image), mask)
    # renumber by area, largest first, so part 0 is the object's main material
    ids, counts = np.unique(labels[mask], return_counts=True)
    order = ids[np.argsort(-counts, kind="stable")]
    relabel = np.full(labels.max() + 2, -1)
    relabel[order] = np.arange(len(order))
    return np.where(mask, relabel[labels], -1), scores


# --- the whole thing -------------------------------------------------------------------

def segment_object(image, *, mask=None, box=None, seed: int = 0, max_parts: int = MAX_PARTS) -> Segmentation:
    """Find an object's mask (given, or GrabCut inside `box`) and its parts.

    `mask` is (H, W) bool over the image; `box` is (x0, y0, x1, y1) in pixels,
    the crop the object fills most of (default: the whole image). Raises
    PhotoObjectError with a reason when no plausible mask comes out.
    """
    image = as_image(image)
    H, W = image.shape[:2]
    if mask is not None:
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (H, W):
            raise PhotoObjectError("bad_mask", f"the mask is {mask.shape}, the image {(H, W)}")
        if not mask.any():
            raise PhotoObjectError("too_small", "the mask is empty")
        box = bbox_of(mask)
    elif box is None:
        box = (0, 0, W, H)
    x0, y0, x1, y1 = (int(round(v)) for v in box)
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, W), min(y1, H)
    if x1 - x0 < 2 or y1 - y0 < 2:
        raise PhotoObjectError("too_small", f"the box {box} holds no pixels of the {W}x{H} image")
    crop = image[y0:y1, x0:x1]
    shape = work_shape(*crop.shape[:2])
    if shape != crop.shape[:2]:
        crop = np.clip(resize_area(crop, shape), 0.0, 1.0)
    if mask is not None:
        sub = mask[y0:y1, x0:x1].astype(np.float64)
        sub = resize_area(sub, shape) >= 0.5 if shape != sub.shape else sub > 0.5
        problem = mask_problem(sub, from_box=False)
        method = "mask"
    else:
        check_uniform(crop)
        small_shape = work_shape(*shape, side=GRABCUT_SIDE)
        small = np.clip(resize_area(crop, small_shape), 0.0, 1.0) if small_shape != shape else crop
        for core in GRABCUT_CORES:
            sub = clean_mask(upscale_mask(grabcut_mask(small, core=core, seed=seed), shape))
            problem = mask_problem(sub, from_box=True)
            if not problem:
                break
        method = f"grabcut core {core}"
    if problem:
        raise PhotoObjectError(*problem, image=crop, mask=sub)
    labels, scores = find_parts(crop, sub, max_parts=max_parts, seed=seed)
    return Segmentation(crop, sub, labels, (x0, y0, x1, y1), (H, W), method, scores)


def check_box(box: tuple, shape: tuple) -> None:
    """Raise PhotoObjectError unless `box` (x0, y0, x1, y1) has a positive size and lies inside a (H, W) image."""
    H, W = shape[:2]
    x0, y0, x1, y1 = box
    if x1 <= x0 or y1 <= y0:
        raise PhotoObjectError("bad_box", f"the box from ({x0}, {y0}) to ({x1}, {y1}) has no size")
    if x0 < 0 or y0 < 0 or x1 > W or y1 > H:
        raise PhotoObjectError("bad_box", f"the box from ({x0}, {y0}) to ({x1}, {y1}) reaches outside the "
                                          f"{W}x{H} photo")


def edges_touched(mask: np.ndarray, source_box: tuple, source_shape: tuple, share: float = EDGE_SHARE) -> tuple:
    """The sides of the photo ("top", "bottom", "left", "right") the object's mask runs along.

    `mask` is at working size over the crop `source_box` of a `source_shape`
    image; a crop side inside the photo (a box the user drew) is never the
    photo's edge.
    """
    mask = np.asarray(mask, dtype=bool)
    H, W = source_shape[:2]
    x0, y0, x1, y1 = source_box
    sides = (("top", y0 == 0, mask[0]), ("bottom", y1 == H, mask[-1]),
             ("left", x0 == 0, mask[:, 0]), ("right", x1 == W, mask[:, -1]))
    return tuple(name for name, on_edge, line in sides if on_edge and line.mean() > share)


def separate_pieces(mask: np.ndarray, share: float = PIECE_SHARE) -> int:
    """How many separate pieces of the mask hold at least `share` of it each."""
    labels, count = ndimage.label(np.asarray(mask, dtype=bool), structure=np.ones((3, 3)))
    if not count:
        return 0
    sizes = np.bincount(labels.ravel())[1:]
    return int(np.count_nonzero(sizes >= share * sizes.sum()))


def with_mask(seg: Segmentation, mask: np.ndarray, *, seed: int = 0, max_parts: int = MAX_PARTS) -> Segmentation:
    """The same crop with another mask of it (refined by the model's silhouette), its parts found again inside."""
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != seg.mask.shape:
        raise PhotoObjectError("bad_mask", f"the mask is {mask.shape}, the crop {seg.mask.shape}")
    labels, scores = find_parts(seg.image, mask, max_parts=max_parts, seed=seed)
    return Segmentation(seg.image, mask, labels, seg.source_box, seg.source_shape, f"{seg.method} refined", scores)


def _layout(rows: np.ndarray, top: int, bottom: int) -> dict:
    """Vertical layout of a part's pixel rows in an object spanning rows [top, bottom).

    Heights are shares of the object's height above its bottom edge: 0 at the
    bottom, 1 at the top (image rows grow downwards, so they are flipped).
    """
    height = bottom - top
    low = (bottom - rows.max() - 1) / height
    high = (bottom - rows.min()) / height
    centre = (bottom - rows.mean() - 0.5) / height
    return {
        "centroid_y": round(float(centre), 4),
        "extent_y": round(float(high - low), 4),
        "y_range": [round(float(low), 4), round(float(high), 4)],
    }


def describe(seg: Segmentation, *, seed: int = 0) -> dict:
    """Plain data of a segmentation: mask statistics, parts (area, layout, palette), whole palette."""
    mask, labels, image = seg.mask, seg.labels, seg.image
    n = int(mask.sum())
    mx0, my0, mx1, my1 = bbox_of(mask)
    # the mask's bbox in the input image, normalised to its size
    bx0, by0, bx1, by1 = seg.source_box
    sx, sy = (bx1 - bx0) / mask.shape[1], (by1 - by0) / mask.shape[0]
    H, W = seg.source_shape
    bbox = [round((bx0 + mx0 * sx) / W, 4), round((by0 + my0 * sy) / H, 4),
            round((bx0 + mx1 * sx) / W, 4), round((by0 + my1 * sy) / H, 4)]
    box_share = (bx1 - bx0) * (by1 - by0) / (W * H)
    parts = []
    for i in range(int(labels.max()) + 1):
        part = labels == i
        rows = np.nonzero(part)[0]
        parts.append({
            "area": round(float(part.sum() / n), 4),
            **_layout(rows, my0, my1),
            "material_category": None,  # colour alone does not tell paint from plastic or fabric from leather
            "palette": extract_palette(image[part], seed=seed).to_json(),
        })
    return {
        "method": seg.method,
        "mask": {
            "area_fraction": round(n / mask.size * box_share, 4),  # of the input image
            "area_of_box": round(n / mask.size, 4),  # of the crop box it was found in (or its own bbox)
            "bbox": bbox,
            "pixels": n,
            "work_size": [int(mask.shape[1]), int(mask.shape[0])],
        },
        "silhouettes": {str(k): v for k, v in seg.silhouettes.items()},
        "parts": parts,
        "palette": extract_palette(image[mask], seed=seed).to_json(),
    }


def analyse_object(image, *, mask=None, box=None, seed: int = 0, max_parts: int = MAX_PARTS) -> dict:
    """`segment_object` then `describe`: the plain-data image object of one piece of furniture."""
    return describe(segment_object(image, mask=mask, box=box, seed=seed, max_parts=max_parts), seed=seed)


def image_object_from_photo(image, category: str, *, name: str = "photo", mask=None, box=None, seed: int = 0):
    """A user's photo of one piece of furniture as an image object whose parts have no roles yet.

    The parts get their roles from the model they colorize (core/photo_match.py).
    Raises PhotoObjectError when no plausible object is found in the photo.
    """
    from .database import ImageObject, Part
    from .palette import Palette

    return image_object_from_segmentation(segment_object(image, mask=mask, box=box, seed=seed), category,
                                          name=name, seed=seed)


def image_object_from_segmentation(seg: Segmentation, category: str, *, name: str = "photo", seed: int = 0):
    """`image_object_from_photo` of an object already segmented (so GrabCut runs once per photo)."""
    from .database import ImageObject, Part
    from .palette import Palette

    found = describe(seg, seed=seed)
    parts = tuple(Part((), p["material_category"], Palette.from_json(p["palette"]), p["area"], p["centroid_y"],
                       p["extent_y"]) for p in found["parts"])
    return ImageObject(f"photo:{name}", "photo", category, None, parts, Palette.from_json(found["palette"]), None,
                       "the user's own", {"file": name, "method": found["method"]})
