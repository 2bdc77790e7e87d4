"""Which pixels of a photo show which role of the model: the silhouette-aligned view.

A photo part found by colour has no role, and matching parts to roles by area
and height alone swaps roles that look alike in those numbers (a POANG-style
chair's frame and cushion). The model itself says where each role is, once
it is seen from the photo's angle. So:

1. The model's role-label pass is rendered from CANDIDATE_VIEWS
   (bridge/label_views.py; azimuths round the front, four elevations, a wide
   and a long lens).
2. `search_views`: each view's silhouette is aligned to the photo's object
   mask by their bounding boxes (one uniform scale, centres on each other),
   then nudged by a little scale and shift where that raises the overlap; the
   view with the highest IoU wins. A low IoU is low confidence: the mask
   holds something else, or the photo shows another kind of furniture.
3. `refine_mask` (core/photo_parts.py) re-runs GrabCut seeded by the aligned
   silhouette, and the search runs again on the new mask (`read_roles`
   alternates them REFINE_ROUNDS times): the books beside a bookcase and the
   shadow under a sofa leave the mask because the model has nothing there.
4. Each role's pixels: photo pixels under that role in the aligned view,
   inside the object's mask, both eroded (ERODE_SHARE of the object's size)
   so that edges, where the alignment is least sure, do not count; then
   pixels much darker than their role's median (DARK_DL, shadows and
   cavities) are dropped. A role with at least MIN_ROLE_PIXELS gets the
   palette of its pixels; fewer, and the caller falls back to the matching
   by area and layout (core/photo_match.py).

Pure numpy/scipy; GrabCut (OpenCV) only through photo_parts.refine_mask.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import ndimage

from .errors import ColorizerError
from .palette import extract_palette, srgb_to_lab

# (azimuth from the front in degrees, negative to the viewer's left; elevation; field of view)
AZIMUTHS = (-80.0, -60.0, -40.0, -20.0, 0.0, 20.0, 40.0, 60.0, 80.0)
ELEVATIONS = (5.0, 20.0, 35.0, 50.0)
FOVS = (50.0, 20.0)
CANDIDATE_VIEWS = tuple((a, e, f) for f in FOVS for e in ELEVATIONS for a in AZIMUTHS)

# Label colours as 8-bit sRGB, far apart (>= 100 in some channel), as the database renders use them.
LABEL_COLOURS = np.array([
    (255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 0), (255, 0, 255), (0, 255, 255),
    (128, 0, 0), (0, 128, 0), (0, 0, 128), (128, 128, 0), (128, 0, 128), (0, 128, 128),
], dtype=np.int16)
LABEL_TOLERANCE = 3

SEARCH_SIDE = 96          # the IoU search runs on the photo mask scaled to this long side
NUDGE_SCALES = (0.9, 1.0, 1.1)
NUDGE_SHIFTS = (-0.06, 0.0, 0.06)  # share of the box's size
NUDGE_TOP = 4             # views whose alignment is nudged
MIN_IOU = 0.6             # below: the view search is not sure of the object; the caller asks to confirm
REFINE_ROUNDS = 2
ERODE_SHARE = 0.02        # of the object's long side, at least one pixel
DARK_DL = 22.0            # CIELAB L this far under the role's median: shadow or cavity, dropped
MIN_ROLE_PIXELS = 60      # at working size (about 320 px on the long side)
# A role whose usual material is a natural one (wood, metal) but whose colour read from the photo lies
# farther than this (CIELAB) from every colour that material's swatches come in is painted or laminated
# (a white LACK table, a black metal frame): it is planned as paint, which takes any colour, instead of
# the nearest wood that stays brown. Half the shift a natural swatch may make (recolour.MAX_NATURAL_SHIFT
# 15): a colour nearer than that is one the natural swatch itself reaches. Fixed, not fitted to photos.
NATURAL_REACH = 7.5
PAINTED = "paint"


class AlignmentError(ColorizerError):
    """The photo's object and the model's silhouettes do not match well enough to read colours by role."""

    def __init__(self, reason: str, message: str, iou: float | None = None):
        super().__init__(message)
        self.reason = reason
        self.iou = iou


# --- labels ---------------------------------------------------------------------------------------

def decode_labels(rgba: np.ndarray, n_roles: int) -> np.ndarray:
    """Role index per pixel (-1 background or a colour that is no role's) of an RGBA uint8 label render."""
    rgba = np.asarray(rgba)
    rgb = rgba[..., :3].astype(np.int16)
    diff = np.abs(rgb[..., None, :] - LABEL_COLOURS[None, None, :n_roles]).max(axis=-1)
    labels = diff.argmin(axis=-1).astype(np.int8)
    ok = (diff.min(axis=-1) <= LABEL_TOLERANCE) & (rgba[..., 3] == 255)
    return np.where(ok, labels, -1).astype(np.int8)


def bbox(mask: np.ndarray) -> tuple | None:
    """(x0, y0, x1, y1) of the true pixels, end-exclusive; None when there are none."""
    rows = np.flatnonzero(mask.any(axis=1))
    if not len(rows):
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    return int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1


def _downscale(mask: np.ndarray, side: int) -> np.ndarray:
    h, w = mask.shape
    scale = min(1.0, side / max(h, w))
    if scale >= 1.0:
        return mask.astype(bool)
    th, tw = max(2, int(round(h * scale))), max(2, int(round(w * scale)))
    return ndimage.zoom(mask.astype(np.float32), (th / h, tw / w), order=1) >= 0.5


# --- alignment ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Transform:
    """Label-render pixel (x, y) -> photo pixel: (x - lx) * scale + px, (y - ly) * scale + py (box centres)."""
    scale: float
    label_centre: tuple
    photo_centre: tuple


def box_transform(label_box: tuple, photo_box: tuple, scale_factor: float = 1.0, shift=(0.0, 0.0)) -> Transform:
    lx0, ly0, lx1, ly1 = label_box
    px0, py0, px1, py1 = photo_box
    lw, lh, pw, ph = lx1 - lx0, ly1 - ly0, px1 - px0, py1 - py0
    scale = float(np.sqrt((pw * ph) / max(lw * lh, 1))) * scale_factor
    return Transform(scale, ((lx0 + lx1) / 2, (ly0 + ly1) / 2),
                     ((px0 + px1) / 2 + shift[0] * pw, (py0 + py1) / 2 + shift[1] * ph))


def warp(label: np.ndarray, transform: Transform, shape: tuple, photo_scale: float = 1.0) -> np.ndarray:
    """The label render in the photo's frame (`shape`), nearest neighbour; -1 (or False) outside it.

    `photo_scale` maps the transform's photo pixels to `shape`'s (the search
    runs on a smaller copy of the photo mask than the colours are read from).
    """
    h, w = shape
    ys = (np.arange(h) + 0.5) / photo_scale
    xs = (np.arange(w) + 0.5) / photo_scale
    sx = np.floor((xs - transform.photo_centre[0]) / transform.scale + transform.label_centre[0]).astype(np.int64)
    sy = np.floor((ys - transform.photo_centre[1]) / transform.scale + transform.label_centre[1]).astype(np.int64)
    inside_x = (sx >= 0) & (sx < label.shape[1])
    inside_y = (sy >= 0) & (sy < label.shape[0])
    out = label[np.clip(sy, 0, label.shape[0] - 1)[:, None], np.clip(sx, 0, label.shape[1] - 1)[None, :]]
    fill = False if label.dtype == bool else -1
    return np.where(inside_y[:, None] & inside_x[None, :], out, fill)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.count_nonzero(a | b)
    return float(np.count_nonzero(a & b) / union) if union else 0.0


def aligned_iou(photo_mask: np.ndarray, silhouette: np.ndarray, nudge: bool = False) -> tuple:
    """(IoU, Transform) of a silhouette aligned to a mask by their boxes (and nudged, when asked)."""
    pbox, lbox = bbox(photo_mask), bbox(silhouette)
    if pbox is None or lbox is None:
        return 0.0, None
    best = (-1.0, None)
    scales = NUDGE_SCALES if nudge else (1.0,)
    shifts = NUDGE_SHIFTS if nudge else (0.0,)
    for s in scales:
        for dx in shifts:
            for dy in shifts:
                t = box_transform(lbox, pbox, s, (dx, dy))
                score = iou(photo_mask, warp(silhouette, t, photo_mask.shape))
                if score > best[0]:
                    best = (score, t)
    return best


@dataclass(frozen=True)
class ViewSearch:
    best: int                 # index into the views
    iou: float
    transform: Transform      # in the photo mask's full (working) resolution
    ious: np.ndarray          # bbox-aligned IoU of every view


def search_views(photo_mask: np.ndarray, label_views: np.ndarray) -> ViewSearch:
    """The view whose silhouette best matches the photo's mask (module docstring, step 2)."""
    photo_mask = np.asarray(photo_mask, dtype=bool)
    views = np.asarray(label_views)
    if views.ndim != 3 or not len(views):
        raise AlignmentError("no_views", "there are no label views to compare the photo with")
    if not photo_mask.any():
        raise AlignmentError("empty_mask", "the photo's object mask is empty")
    small = _downscale(photo_mask, SEARCH_SIDE)
    factor = small.shape[1] / photo_mask.shape[1]
    silhouettes = [v >= 0 for v in views]
    ious = np.array([aligned_iou(small, s)[0] for s in silhouettes])
    top = np.argsort(-ious, kind="stable")[:NUDGE_TOP]
    nudged = [(aligned_iou(small, silhouettes[k], nudge=True), k) for k in top]
    (score, t), k = max(nudged, key=lambda x: (x[0][0], -x[1]))
    if t is None:
        raise AlignmentError("no_silhouette", "the model shows nothing in any view")
    # the chosen view aligned again on the full-size mask (the small one rounds the boxes)
    full_iou, full = aligned_iou(photo_mask, silhouettes[k], nudge=True)
    return ViewSearch(int(k), float(full_iou), full, ious)


# --- reading colours by role ------------------------------------------------------------------------

def role_pixel_masks(photo_mask: np.ndarray, aligned: np.ndarray, n_roles: int, image: np.ndarray | None = None,
                     erode_share: float = ERODE_SHARE, dark_dl: float | None = DARK_DL) -> list:
    """Per role, the photo pixels that are read for it (module docstring, step 4)."""
    box = bbox(photo_mask)
    side = max(box[2] - box[0], box[3] - box[1]) if box else 1
    radius = max(1, int(round(erode_share * side)))
    structure = ndimage.generate_binary_structure(2, 1)
    inner = ndimage.binary_erosion(photo_mask, structure, iterations=radius)
    lightness = srgb_to_lab(image)[..., 0] if image is not None and dark_dl is not None else None
    out = []
    for r in range(n_roles):
        m = ndimage.binary_erosion(aligned == r, structure, iterations=radius) & inner
        if lightness is not None and m.any():
            m &= lightness >= np.median(lightness[m]) - dark_dl
        out.append(m)
    return out


def dark_pixels(image: np.ndarray, mask: np.ndarray, dark_dl: float = DARK_DL) -> np.ndarray:
    """Pixels of `mask` much darker than its median lightness (shadows, cavities)."""
    lightness = srgb_to_lab(image)[..., 0]
    if not mask.any():
        return mask.copy()
    return mask & (lightness < np.median(lightness[mask]) - dark_dl)


@dataclass
class RoleReading:
    """What was read from a photo with the aligned view: the view, its IoU and each role's pixels."""
    view: int
    view_angles: tuple            # (azimuth, elevation, field of view)
    iou: float
    mask: np.ndarray              # the (refined) object mask at working size
    aligned: np.ndarray           # role index per working pixel of the aligned view (-1 none)
    role_masks: list              # per role, the pixels read
    pixel_counts: dict            # role name -> pixels read
    palettes: dict                # role name -> Palette, for roles with MIN_ROLE_PIXELS or more
    rounds: list = field(default_factory=list)  # (view, IoU) of each search

    def data(self) -> dict:
        """Plain data for a report: the chosen view, the IoU, per-role pixel counts."""
        a, e, f = self.view_angles
        return {"view": {"index": self.view, "azimuth": a, "elevation": e, "fov": f},
                "iou": round(self.iou, 4), "role_pixels": dict(self.pixel_counts),
                "roles_read": sorted(self.palettes), "searches": [[v, round(i, 4)] for v, i in self.rounds]}


def read_roles(image: np.ndarray, mask: np.ndarray, label_views: np.ndarray, role_names, *,
               views=CANDIDATE_VIEWS, refine=None, rounds: int = REFINE_ROUNDS, seed: int = 0,
               min_pixels: int = MIN_ROLE_PIXELS) -> RoleReading:
    """Search the view, refine the mask with it (`refine(image, mask, silhouette)`), read each role's pixels.

    `image` (h, w, 3) in [0, 1] and `mask` (h, w) are the object at working
    size (photo_parts.Segmentation); `label_views` (V, S, S) the model's
    label renders from `views`, whose role indices index `role_names`.
    """
    image = np.asarray(image, dtype=np.float64)
    mask = np.asarray(mask, dtype=bool)
    names = tuple(role_names)
    found = search_views(mask, label_views)
    history = [(found.best, found.iou)]
    for _ in range(rounds if refine is not None else 0):
        silhouette = warp(label_views[found.best] >= 0, found.transform, mask.shape)
        new_mask = refine(image, mask, silhouette)
        if new_mask is None or np.array_equal(new_mask, mask):
            break
        again = search_views(new_mask, label_views)
        history.append((again.best, again.iou))
        if again.iou < found.iou - 0.02:  # the refined mask fits no view better: keep the first
            break
        mask, found = new_mask, again
    aligned = warp(label_views[found.best], found.transform, mask.shape)
    masks = role_pixel_masks(mask, aligned, len(names), image)
    counts = {names[r]: int(m.sum()) for r, m in enumerate(masks)}
    palettes = {names[r]: extract_palette(image[m], seed=seed) for r, m in enumerate(masks) if m.sum() >= min_pixels}
    return RoleReading(found.best, tuple(views[found.best]), found.iou, mask, aligned, masks, counts, palettes,
                       history)


def check_confidence(reading: RoleReading, min_iou: float = MIN_IOU) -> None:
    """Raise AlignmentError when the best view matches the photo's object too poorly to trust."""
    if reading.iou < min_iou:
        raise AlignmentError(
            "low_iou", f"the photo's object matches the model's outline poorly (best view IoU {reading.iou:.2f}, "
                       f"at least {min_iou:.2f} expected): the photo may show another kind of furniture, or the "
                       "object was not found; confirm to use it anyway (the panel's Use Anyway, "
                       "the command line's --confirm)", reading.iou)
    if not reading.palettes:
        raise AlignmentError("no_role_pixels", "no role of the model shows enough pixels in the aligned view",
                             reading.iou)


def role_assignment(reading: RoleReading, photo_labels: np.ndarray, role_names) -> dict:
    """Role name -> the photo part (index in photo_labels) most of its read pixels lie in, for roles read."""
    out = {}
    for r, name in enumerate(role_names):
        if name not in reading.palettes:
            continue
        under = photo_labels[reading.role_masks[r]]
        under = under[under >= 0]
        if len(under):
            out[name] = int(np.bincount(under).argmax())
    return out


# --- what was read, for the user --------------------------------------------------------------------

def overlay(image: np.ndarray, reading: RoleReading) -> np.ndarray:
    """RGB uint8: the photo dimmed outside the mask, each role's read pixels tinted with its label colour."""
    rgb = np.asarray(image, dtype=np.float64).copy()
    rgb[~reading.mask] *= 0.3
    for r, m in enumerate(reading.role_masks):
        rgb[m] = 0.55 * rgb[m] + 0.45 * LABEL_COLOURS[r % len(LABEL_COLOURS)] / 255.0
    edge = reading.mask & ~ndimage.binary_erosion(reading.mask)
    rgb[edge] = 1.0
    return np.round(np.clip(rgb, 0, 1) * 255).astype(np.uint8)


def write_png(path, rgb: np.ndarray) -> Path:
    """Write an RGB uint8 (h, w, 3) array as a PNG (no imaging library needed); returns the path."""
    rgb = np.ascontiguousarray(np.asarray(rgb, dtype=np.uint8))
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"expected an (h, w, 3) image, got {rgb.shape}")
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(h))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
           + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    tmp.write_bytes(png)
    tmp.replace(path)
    return path


def write_mask_png(path, image: np.ndarray, reading: RoleReading) -> Path:
    """The mask and the pixels read per role over the photo (`overlay`), as a PNG at `path`."""
    return write_png(path, overlay(image, reading))


# --- the image object --------------------------------------------------------------------------------

def reachable_material(roles, palette, library) -> str | None:
    """The material category a photo part is planned in; None: its roles' usual one (part_swatches.part_material).

    The usual material when it can come in the part's colour, else PAINTED
    (NATURAL_REACH says when). `library` is the texture library whose
    swatches bound each natural category's colours.
    """
    from types import SimpleNamespace

    from . import materials, part_swatches, recolour

    usual = part_swatches.part_material(SimpleNamespace(material_category=None, roles=tuple(roles)))
    if library is None or materials.category(usual).recolourable:
        return None
    gamut = library.gamut(usual)
    if gamut is None:
        return None
    lab = srgb_to_lab(recolour.target_colour(np.asarray(palette.colors, dtype=np.float64)))
    return PAINTED if float(np.linalg.norm(gamut.clamp_lab(lab) - lab)) > NATURAL_REACH else None


def aligned_image_object(photo_object, reading: RoleReading, role_names, match_parts, present=None,
                         library=None) -> tuple:
    """(image object with one part per role, {role: "read" | "matched"}) from a photo's roleless image object.

    `photo_object` is core.photo_parts.image_object_from_photo's; `role_names`
    are the names reading's role indices stand for, `present` the roles the
    model has (None: all); `match_parts`
    is photo_match.match_photo_parts(...).parts for the same photo parts: the
    roles read too little of (hidden in the chosen view, or thin) take the
    palette of the photo part the matching by area and layout gave them.
    """
    from dataclasses import replace

    from .database import Part

    base = photo_object.parts
    matched = {role: k for k, roles in enumerate(match_parts) for role in roles}
    largest = int(np.argmax([p.area for p in base]))
    total = sum(reading.pixel_counts.get(r, 0) for r in reading.palettes) or 1
    h = reading.mask.shape[0]
    parts, how = [], {}
    for r, role in enumerate(role_names):
        if present is not None and role not in present:
            continue
        if role in reading.palettes:
            rows = np.nonzero(reading.role_masks[r])[0]
            y0, y1 = (bbox(reading.mask) or (0, 0, 0, h))[1::2]
            height = max(y1 - y0, 1)
            low, high = (y1 - rows.max() - 1) / height, (y1 - rows.min()) / height
            parts.append(Part((role,), reachable_material((role,), reading.palettes[role], library),
                              reading.palettes[role], reading.pixel_counts[role] / total,
                              float((y1 - rows.mean() - 0.5) / height), float(high - low)))
            how[role] = "read"
        else:
            source = base[matched.get(role, largest)]
            parts.append(Part((role,), source.material_category or reachable_material((role,), source.palette, library),
                              source.palette, 0.0, source.centroid_y,
                              source.extent_y))
            how[role] = "matched"
    origin = dict(photo_object.origin, method="aligned", view=list(reading.view_angles), iou=round(reading.iou, 4))
    return replace(photo_object, parts=tuple(parts), origin=origin), how
