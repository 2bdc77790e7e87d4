"""What a first Recommend computes per mesh and per database content, kept on disk beside the feature cache.

A recommendation matches every photo image object of a node's category to
the node's mesh (role statistics by visibility sampling, then one
assignment per photo) and lays out every state for the theme adaptation.
On the same meshes and the same database, the next session's first
Recommend finds them here instead of computing them again, and its first
write the UV layer of each mesh (bridge/uv.py); so does Colorize from photo
the role-label views it renders of a mesh (bridge/label_views.py). Every entry is
keyed by a digest of all it is computed from, the code computing it
included (core/array_store.py), and holds exactly what was computed (float64
as floats, text as text), so what is found is bit for bit what computing
would give; anything unreadable is computed again. Segmentations are kept
too (bridge/segment.py), by the mesh and the files of the classifier sets.
"""

from __future__ import annotations

import hashlib

import numpy as np

from ..core import components, face_labels, jointboost, mesh_features, photo_match, roles, segmentation
from ..core import evidence as model_evidence
from ..core import single_piece
from ..core.array_store import ArrayStore, code_digest

ROLE_STATS = "role_stats"
PHOTO_MATCHES = "photo_matches"
LAYOUTS = "layouts"
LABEL_VIEWS = "label_views"   # bridge/label_views.py: the role-label renders of a mesh that photo colorizing reads
UV_LAYERS = "uv_layers"       # bridge/uv.py: the metre-scaled UVs the first write makes of each mesh
SEGMENTATIONS = "segmentations"  # bridge/segment.py: a mesh's roles (and image parts) by the classifiers
SEPARATOR = "|"

_stores: dict = {}


def store(kind: str) -> ArrayStore:
    """The folder of one kind of result, beside the feature cache (bridge/segment.feature_folder)."""
    from .segment import feature_folder

    folder = feature_folder().parent / kind
    found = _stores.get(kind)
    if found is None or found.folder != folder:
        found = _stores[kind] = ArrayStore(folder)
    return found


def _digest(*parts) -> str:
    digest = hashlib.blake2b(digest_size=16)
    for part in parts:
        digest.update(part if isinstance(part, bytes) else repr(part).encode())
        digest.update(b"\0")
    return digest.hexdigest()


# --- role statistics -------------------------------------------------------------------------------------

def role_stats_key(mesh_key: str, seg) -> str:
    return _digest(ROLE_STATS, code_digest(photo_match), mesh_key, tuple(seg.roles),
                   np.ascontiguousarray(seg.tri_component, dtype=np.int64).tobytes(),
                   np.ascontiguousarray(seg.component_role, dtype=np.int64).tobytes())


def role_stats_arrays(stats: list) -> dict:
    return {"role": np.array([s.role for s in stats], dtype=str),
            "area": np.array([s.area for s in stats], dtype=np.float64),
            "centroid_y": np.array([s.centroid_y for s in stats], dtype=np.float64),
            "y_range": np.array([s.y_range for s in stats], dtype=np.float64).reshape(-1, 2)}


def role_stats_of(arrays: dict) -> list | None:
    try:
        return [photo_match.RoleStats(str(r), float(a), float(c), (float(lo), float(hi)))
                for r, a, c, (lo, hi) in zip(arrays["role"].tolist(), arrays["area"], arrays["centroid_y"],
                                             arrays["y_range"])]
    except (KeyError, TypeError, ValueError):
        return None


# --- photo matches ----------------------------------------------------------------------------------------

def photo_matches_key(stats: list, photos: list, match_inputs) -> str:
    """The match of these photo image objects (in this order) to a mesh with these role statistics."""
    # repr of a float is exact: equal keys, equal inputs
    return _digest(PHOTO_MATCHES, code_digest(photo_match), [(s.role, s.area, s.centroid_y, s.y_range) for s in stats],
                   [(o.id, match_inputs(o)) for o in photos])


def photo_matches_arrays(matches: list) -> dict:
    """matches: per photo image object, (roles of each part, confidence)."""
    return {"part_count": np.array([len(parts) for parts, _ in matches], dtype=np.int64),
            "part_roles": np.array([SEPARATOR.join(roles) for parts, _ in matches for roles in parts], dtype=str),
            "confidence": np.array([c for _, c in matches], dtype=np.float64)}


def photo_matches_of(arrays: dict, photos: list) -> list | None:
    """Per photo image object, (roles of each part, confidence); None when the entry does not fit them."""
    try:
        counts, texts, confidence = arrays["part_count"], arrays["part_roles"].tolist(), arrays["confidence"]
    except KeyError:
        return None
    if len(counts) != len(photos) or len(confidence) != len(photos) or int(counts.sum()) != len(texts) \
            or any(int(n) != len(o.parts) for n, o in zip(counts, photos)):
        return None
    out, start = [], 0
    for n, c in zip(counts.tolist(), confidence.tolist()):
        out.append((tuple(tuple(t.split(SEPARATOR)) if t else () for t in texts[start:start + n]), float(c)))
        start += n
    return out


# --- segmentations ---------------------------------------------------------------------------------------

def folder_digest(folder) -> str:
    """A digest of the files of a classifier folder: what a loaded set was read from."""
    from pathlib import Path

    digest = hashlib.blake2b(digest_size=16)
    for path in sorted(p for p in Path(folder).iterdir() if p.is_file()):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def segmentation_key(geometry_digest: bytes, scale: np.ndarray, category: str, parts, classifiers: str,
                     face_classifiers: str, evidence: str) -> str:
    """segmentation.segment of one mesh, scaled, by classifier sets of these contents (folder_digest), with
    the file's materials of this digest (ModelEvidence.digest)."""
    return _digest(SEGMENTATIONS, code_digest(segmentation, single_piece, face_labels, jointboost, mesh_features,
                                              components, roles, model_evidence),
                   geometry_digest, np.asarray(scale, dtype=np.float64).tobytes(), category,
                   None if parts is None else tuple(tuple(p) for p in parts), classifiers, face_classifiers, evidence)


def segmentation_arrays(seg) -> dict:
    out = {"roles": np.array(seg.roles, dtype=str), "tri_component": seg.tri_component,
           "component_area": seg.component_area, "role_scores": seg.role_scores,
           "component_role": seg.component_role, "confidence": seg.confidence, "note": np.array(seg.note)}
    if seg.parts is not None:
        out["parts"] = np.array([SEPARATOR.join(p) for p in seg.parts], dtype=str)
        out["component_part"] = seg.component_part
    if seg.glass is not None:
        out["glass"] = seg.glass
    return out


def segmentation_of(arrays: dict, category_roles: tuple, parts, evidence=None):
    """The Segmentation of segmentation_arrays' columns; None when they are not of these roles and parts.
    `evidence`: the file's materials it was segmented with (what each component's says is derived again)."""
    try:
        roles_, note = tuple(arrays["roles"].tolist()), str(arrays["note"])
        columns = [arrays[k] for k in ("tri_component", "component_area", "role_scores", "component_role",
                                       "confidence")]
        stored = (tuple(tuple(t.split(SEPARATOR)) if t else () for t in arrays["parts"].tolist())
                  if "parts" in arrays else None)
        component_part = arrays.get("component_part")
        glass = arrays.get("glass")
    except (KeyError, TypeError, ValueError):
        return None
    wanted = None if parts is None else tuple(tuple(p) for p in parts)
    n = len(columns[1])
    if roles_ != tuple(category_roles) or stored != wanted or (wanted is not None and component_part is None) \
            or columns[2].shape != (n, len(roles_)) or any(len(c) != n for c in columns[3:]) \
            or (evidence is not None) != (glass is not None) or (glass is not None and glass.shape != (n,)):
        return None
    tri_component, component_area, role_scores, component_role, confidence = columns
    per_component = None if evidence is None else model_evidence.component_evidence(evidence, tri_component, n)
    return segmentation.Segmentation(roles_, tri_component, component_area, role_scores, component_role, stored,
                                     component_part, confidence, note, per_component,
                                     None if glass is None else glass.astype(bool))
