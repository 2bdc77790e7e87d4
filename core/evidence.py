"""What a model file says about its own parts: materials, transparency, textures and names.

A designer's file names its materials ("Translucent_Glass_Gray", "Eiche",
"chrome"), marks glass transparent (OBJ `d`/`Tr`, a Principled alpha or
transmission) and paints wood with a grain texture. Two readers gather it
into a ModelEvidence, one material per index and a material index per
triangle: `from_obj` for an OBJ and its MTL (core/obj.py), and
bridge/evidence.py for the materials of a Blender object (glTF, FBX, .blend).
`component_evidence` turns either into the same per-component arrays, which
segmentation (core/segmentation.py) and the output use.

A file that says nothing (one default grey material, `Material.001`) has
`says_something` False and changes no segmentation.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import materials
from .errors import ColorizerError, PaletteError
from .palette import Palette, extract_palette

# Below this opacity (OBJ d, 1 - Tr, a Principled alpha) a material is glass. In the Sweet Home 3D catalogs
# the glass of tables and cabinets has d 0.0 to 0.5; from 0.6 to 0.95 are, besides materials named glass
# (found by their name), water, flames, frosted shades, a "fabric" at 0.66 and a "tabletop" at 0.65.
TRANSPARENT_BELOW = 0.6
TRANSMISSIVE_FROM = 0.5  # a Principled transmission weight this high is glass as well
METALLIC_FROM = 0.5
TEXTURE_KINDS = ("grain", "weave", "flat")
# Texture kind: a luminance spread (standard deviation, 0-1) below FLAT_SPREAD is a flat colour; above it a
# texture whose gradients mostly share one direction (coherence of the structure tensor) is grain, the rest
# (crossing threads, speckle) weave. Set on the Sweet Home 3D library's textures by their material names: of
# 66 wood textures 56 read grain, of 15 fabric ones 11 weave (tests/test_evidence.py checks two of each).
FLAT_SPREAD = 0.012
GRAIN_COHERENCE = 0.35
KIND_SIDE = 256  # textures are judged on at most this many pixels a side
PALETTE_SIDE = 64  # and their palettes taken from at most this many (4,096 pixels: core/palette.MAX_SAMPLES)
# Names exporters give a material nobody named: they say nothing about what it is.
_GENERIC = re.compile(r"^(|default|material|mat|none|no ?name|untitled|unnamed|defaultmaterial|default ?material|"
                      r"lambert|phong|blinn|standard|surface|initialshadinggroup|wire|color|colour|"
                      r"flgrey|white|grey|gray|black)$")
_NUMBERS = re.compile(r"^[\d ._#-]+|([ ._#-]*\d+)+$")  # '15 - Default', 'Material.001', 'wire_088199225'


class EvidenceError(ColorizerError):
    """A model file whose materials or textures cannot be read."""


@dataclass(frozen=True)
class MaterialEvidence:
    name: str
    opacity: float = 1.0          # 1 opaque, 0 fully transparent
    transmission: float = 0.0
    metallic: float = 0.0
    color: tuple | None = None    # sRGB 0-1 base colour as written; None: none written
    texture: str | None = None    # the colour texture's file name
    texture_kind: str | None = None  # grain, weave or flat; None: no pixels read
    texture_color: tuple | None = None  # the texture's mean sRGB colour
    # A few of the texture's pixels (at most PALETTE_SIDE a side), for its palette on demand: K-means and
    # the import of scikit-learn cost more than reading the rest of a model, and segmenting never needs it.
    texture_sample: np.ndarray | None = field(default=None, compare=False, repr=False)

    @property
    def texture_palette(self) -> Palette | None:
        return extract_palette(self.texture_sample) if self.texture_sample is not None else None

    @property
    def transparent(self) -> bool:
        return self.opacity < TRANSPARENT_BELOW or self.transmission >= TRANSMISSIVE_FROM

    @property
    def named(self) -> bool:
        """Whether the name is the designer's, not an exporter's default ('Material.001', 'default')."""
        return not _GENERIC.match(_NUMBERS.sub("", self.name.strip()).strip(" ._-").lower())

    @property
    def tokens(self) -> tuple:
        """The name's words, lower case and without accents (what the vocabulary is matched on)."""
        return materials.name_words(self.name) if self.named else ()

    @property
    def material_class(self) -> str | None:
        """What the material says it is (core/materials.py categories); None where it says nothing."""
        if self.transparent:
            return "glass"
        texture_stem = Path(self.texture.replace("\\", "/")).stem if self.texture else None
        by_name = materials.guess_from_names(texture_stem, self.name if self.named else None)
        if by_name:
            return by_name
        if self.metallic >= METALLIC_FROM:
            return "metal"
        if self.texture_kind == "grain" and self.texture_color is not None and \
                materials.looks_like_wood(self.texture_color):
            return "wood"
        return None

    @property
    def says_something(self) -> bool:
        return (self.named or self.transparent or self.texture is not None or self.metallic >= METALLIC_FROM)

    def used(self) -> tuple:
        """What of this material is evidence, in words (the output's per-part `evidence`)."""
        out = []
        if self.named:
            out.append(f"material {self.name!r}")
        if self.opacity < TRANSPARENT_BELOW:
            out.append(f"transparent (opacity {self.opacity:.2f})")
        elif self.transmission >= TRANSMISSIVE_FROM:
            out.append(f"transmissive ({self.transmission:.2f})")
        if self.metallic >= METALLIC_FROM:
            out.append(f"metallic {self.metallic:.2f}")
        if self.texture:
            kind = f", {self.texture_kind}" if self.texture_kind else ""
            out.append(f"texture {Path(self.texture.replace(chr(92), '/')).name}{kind}")
        cls = self.material_class
        if cls is not None:
            out.append(f"class {cls} ({'recolourable' if cls in materials.RECOLOURABLE else 'natural'})")
        return tuple(out)

    def as_json(self, palette: bool = True) -> dict:
        """The evidence as JSON values; `palette`: with the texture's palette (K-means on its pixels)."""
        out = {"name": self.name, "opacity": round(float(self.opacity), 3),
               "transmission": round(float(self.transmission), 3), "metallic": round(float(self.metallic), 3),
               "color": _rounded(self.color), "texture": self.texture, "texture_kind": self.texture_kind,
               "texture_color": _rounded(self.texture_color), "tokens": list(self.tokens),
               "transparent": self.transparent, "material_class": self.material_class}
        if palette:
            found = self.texture_palette
            out["texture_palette"] = None if found is None else found.to_json()
        return out


def _rounded(color) -> list | None:
    return None if color is None else [round(float(c), 4) for c in color]


@dataclass(frozen=True)
class ModelEvidence:
    materials: tuple              # MaterialEvidence per material index
    tri_material: np.ndarray      # (F,) material index of each triangle
    groups: tuple = ()            # group / object names
    tri_group: np.ndarray | None = None  # (F,) index into groups; None: one
    notes: tuple = field(default=())     # what could not be read (a missing .mtl), in words

    @property
    def says_something(self) -> bool:
        return any(m.says_something for m in self.materials)

    def decision_digest(self) -> str:
        """Identifies what of the evidence decides a segmentation (whether it says anything, each material's
        class and transparency, which triangles have it): copies of one model whose materials differ only
        by name ("Fabric.001", "Fabric.002") are one segmentation."""
        h = hashlib.blake2b(digest_size=16)
        h.update(repr([self.says_something, *((m.material_class, m.transparent) for m in self.materials)]).encode())
        h.update(np.ascontiguousarray(self.tri_material, dtype=np.int64).tobytes())
        return h.hexdigest()

    def digest(self) -> str:
        """Identifies the evidence (for caches of segmentations)."""
        h = hashlib.blake2b(digest_size=16)
        h.update(repr([m.as_json(palette=False) for m in self.materials]).encode())
        h.update(np.ascontiguousarray(self.tri_material, dtype=np.int64).tobytes())
        return h.hexdigest()

    def as_json(self, palette: bool = True) -> dict:
        return {"materials": [m.as_json(palette) for m in self.materials], "says_something": self.says_something,
                "notes": list(self.notes)}


@dataclass(frozen=True)
class ComponentEvidence:
    """Per component: its material and what that material says."""

    material: np.ndarray          # (C,) material index (the one of most of its triangles)
    transparent: np.ndarray       # (C,) bool
    opacity: np.ndarray           # (C,)
    color: np.ndarray             # (C, 3) sRGB base colour, NaN where none is written
    textured: np.ndarray          # (C,) bool
    texture_kind: tuple           # (C,) grain / weave / flat / None
    material_class: tuple         # (C,) core/materials.py category or None
    names: tuple                  # (C,) the material's name
    group: tuple                  # (C,) the group / object name, "" where none
    used: tuple                   # (C,) tuple of words: the evidence the component has
    says_something: np.ndarray | None = None  # (C,) bool: its material says anything (see MaterialEvidence)
    metallic: np.ndarray | None = None        # (C,)


def component_evidence(evidence: ModelEvidence, tri_component, n_components: int | None = None) -> ComponentEvidence:
    """The evidence of each component: its material's (the one most of its triangles have) and its group."""
    tri_component = np.asarray(tri_component, dtype=np.int64)
    n = int(tri_component.max()) + 1 if n_components is None else int(n_components)
    material = _majority(evidence.tri_material, tri_component, n, len(evidence.materials))
    mats = [evidence.materials[k] for k in material]
    if evidence.tri_group is not None and evidence.groups:
        group_index = _majority(evidence.tri_group, tri_component, n, len(evidence.groups))
        group = tuple(evidence.groups[g] for g in group_index)
    else:
        group = ("",) * n
    color = np.array([m.color if m.color is not None else (np.nan,) * 3 for m in mats], dtype=np.float64)
    return ComponentEvidence(
        material=material,
        transparent=np.array([m.transparent for m in mats], dtype=bool),
        opacity=np.array([m.opacity for m in mats], dtype=np.float64),
        color=color.reshape(n, 3),
        textured=np.array([m.texture is not None for m in mats], dtype=bool),
        texture_kind=tuple(m.texture_kind for m in mats),
        material_class=tuple(m.material_class for m in mats),
        names=tuple(m.name for m in mats),
        group=group,
        used=tuple(m.used() for m in mats),
        says_something=np.array([m.says_something for m in mats], dtype=bool),
        metallic=np.array([m.metallic for m in mats], dtype=np.float64),
    )


# The evidence as columns of the segmentation's unary (core/segmentation.py): what a component's material
# says, 0/1 each. A component whose material says nothing has a row of zeros and is never scored on it.
# Besides what the material is, how the model uses it: the share of the model's area in the component's
# material and whether that is the model's main material (a frame's wood, a sofa's fabric) or an accent.
FEATURE_NAMES = ("says_something", "transparent", "metallic", "textured",
                 *(f"texture_{kind}" for kind in TEXTURE_KINDS),
                 *(f"class_{name}" for name in materials.NAMES),
                 "material_area_share", "main_material")


def component_features(evidence: ComponentEvidence, component_area) -> np.ndarray:
    """(C, len(FEATURE_NAMES)): each component's evidence as features, 0/1 but the area share; zeros where its
    material says nothing."""
    n = len(evidence.material)
    area = np.asarray(component_area, dtype=np.float64).reshape(-1)
    if area.shape != (n,):
        raise ValueError("component_area must have one entry per component")
    says = evidence.says_something if evidence.says_something is not None else np.ones(n, dtype=bool)
    metallic = evidence.metallic if evidence.metallic is not None else np.zeros(n)
    kinds = np.array([[kind == k for k in TEXTURE_KINDS] for kind in evidence.texture_kind], dtype=bool)
    classes = np.array([[cls == c for c in materials.NAMES] for cls in evidence.material_class], dtype=bool)
    by_material = np.bincount(evidence.material, weights=area)
    share = by_material[evidence.material] / area.sum() if area.sum() > 0 else np.zeros(n)
    main = evidence.material == by_material.argmax()
    rows = np.column_stack([says, evidence.transparent, metallic >= METALLIC_FROM, evidence.textured,
                            kinds.reshape(n, len(TEXTURE_KINDS)), classes.reshape(n, len(materials.NAMES)),
                            share, main]).astype(np.float64)
    return np.where(says[:, None], rows, 0.0)


def _majority(per_triangle, tri_component, n: int, n_values: int) -> np.ndarray:
    values = np.asarray(per_triangle, dtype=np.int64)
    counts = np.zeros((n, max(n_values, 1)), dtype=np.int64)
    np.add.at(counts, (tri_component, values), 1)
    return counts.argmax(axis=1)


def glass_components(evidence: ComponentEvidence, category_roles: tuple) -> np.ndarray:
    """(C,) bool: the components that are the role `glass`: their material is transparent or named glass."""
    if "glass" not in category_roles:
        return np.zeros(len(evidence.transparent), dtype=bool)
    return np.array([c == "glass" for c in evidence.material_class], dtype=bool).reshape(-1)


# ---------------------------------------------------------------- textures

def texture_kind(pixels) -> str:
    """grain, weave or flat: what a texture's pixels hold (see FLAT_SPREAD, GRAIN_COHERENCE)."""
    rgb = np.asarray(pixels, dtype=np.float64)
    if rgb.ndim != 3 or rgb.shape[0] < 2 or rgb.shape[1] < 2:
        raise PaletteError("a texture must be an image of at least 2x2 pixels")
    step = max(1, int(np.ceil(max(rgb.shape[:2]) / KIND_SIDE)))
    rgb = rgb[::step, ::step, :3]
    luminance = rgb @ np.array([0.2126, 0.7152, 0.0722])[: rgb.shape[2]] if rgb.shape[2] == 3 else rgb[..., 0]
    if luminance.std() < FLAT_SPREAD:
        return "flat"
    gy, gx = np.gradient(luminance)
    jxx, jyy, jxy = (gx * gx).mean(), (gy * gy).mean(), (gx * gy).mean()
    total = jxx + jyy
    coherence = np.sqrt((jxx - jyy) ** 2 + 4 * jxy ** 2) / total if total > 0 else 0.0
    return "grain" if coherence >= GRAIN_COHERENCE else "weave"


def texture_evidence(pixels) -> dict:
    """The MaterialEvidence fields of a texture's (H, W, 3 or 4) sRGB pixels: its kind, mean colour, sample."""
    rgb = np.asarray(pixels, dtype=np.float64)[..., :3]
    if rgb.ndim != 3 or rgb.shape[0] * rgb.shape[1] == 0 or not np.isfinite(rgb).all():
        raise PaletteError("a texture must be an image with finite pixels")
    step = max(1, int(np.ceil(max(rgb.shape[:2]) / PALETTE_SIDE)))
    return {"texture_kind": texture_kind(rgb), "texture_color": tuple(float(c) for c in rgb.reshape(-1, 3).mean(0)),
            "texture_sample": np.ascontiguousarray(rgb[::step, ::step])}


# ---------------------------------------------------------------- OBJ + MTL

def from_obj(mesh, folder, read_pixels=None) -> ModelEvidence:
    """The evidence of an OBJ read by core/obj.py (`folder`: where its MTL and textures are).

    `read_pixels(path)` gives a texture's (H, W, 4) sRGB pixels (bridge/images.py), or raises
    PaletteError; None: textures are named but their pixels not read (a note says so). A texture the
    MTL names that is not there is a note; one that is there but does not load is an EvidenceError.
    """
    from . import obj as objreader

    folder = Path(folder)
    notes = list(getattr(mesh, "mtl_notes", ()))
    out, textures = [], {}
    for material in mesh.materials:
        found = {}
        if material.texture:
            path = objreader.resolve_texture(material.texture, folder)
            if path is None:
                notes.append(f"texture {material.texture} of material {material.name!r} not found")
            elif read_pixels is None:
                notes.append(f"texture {path.name} not read (its pixels need Blender's image loader)")
            elif path in textures:
                found = textures[path]
            else:
                try:
                    found = textures[path] = texture_evidence(read_pixels(path))
                except PaletteError as exc:
                    raise EvidenceError(f"texture {path.name} of material {material.name!r} does not load: "
                                        f"{exc}") from None
        color = tuple(float(c) for c in material.kd) if material.found else None
        out.append(MaterialEvidence(material.name if material.found or material.name != "default" else "",
                                    opacity=float(np.clip(material.opacity, 0.0, 1.0)), color=color,
                                    texture=material.texture, **found))
    return ModelEvidence(tuple(out), np.asarray(mesh.tri_material, dtype=np.int64), tuple(mesh.groups),
                         np.asarray(mesh.tri_group, dtype=np.int64), tuple(notes))


# ---------------------------------------------------------------- material class of parts

CLASS_SHARE = 0.9  # a part takes the class the designer's materials give at least this share of its area


def part_classes(evidence: ComponentEvidence, component_part, component_area, n_parts: int) -> list:
    """Per part, the material class the designer's materials say for (nearly) all its area, else None.

    So an oak frame stays wood (natural) whatever class the reference image gave that part. A part that
    mixes classes (a door of wood and glass) keeps the image's: one material slot serves the whole part.
    """
    part = np.asarray(component_part, dtype=np.int64)
    area = np.asarray(component_area, dtype=np.float64)
    out = []
    for k in range(n_parts):
        members = np.flatnonzero(part == k)
        total = area[members].sum()
        by_class: dict = {}
        for c in members:
            if evidence.material_class[c] is not None:
                by_class[evidence.material_class[c]] = by_class.get(evidence.material_class[c], 0.0) + area[c]
        best = max(by_class, key=by_class.get) if by_class else None
        out.append(best if best is not None and total > 0 and by_class[best] >= CLASS_SHARE * total else None)
    return out
