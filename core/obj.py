"""A small Wavefront OBJ + MTL reader: triangles, groups and materials as numpy arrays.

Enough for the Sweet Home 3D furniture libraries: `v`, `vt` (u, v),
`f` with any polygon size (triangulated as a fan), negative (relative)
indices, `g`/`o` group names, `usemtl`, `mtllib`; MTL `newmtl`, `Kd`,
`d`/`Tr` and `map_Kd`. Normals, lines, points and smoothing groups are
ignored. Text is UTF-8 when it decodes as such, else latin-1 (several of
these files were written by Windows tools), and a trailing backslash
continues a line.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

DEFAULT_KD = (0.8, 0.8, 0.8)  # what OBJ viewers show for a material they cannot find
DEFAULT_GROUP = "default"
DEFAULT_MATERIAL = "default"


@dataclass
class Material:
    name: str
    kd: tuple = DEFAULT_KD
    opacity: float = 1.0
    texture: str | None = None  # the map_Kd value as written (a path, maybe with options removed)
    found: bool = True  # False when no MTL defines it


@dataclass
class ObjMesh:
    vertices: np.ndarray  # (V, 3) float64, as in the file
    triangles: np.ndarray  # (F, 3) int64 indices into vertices
    tri_group: np.ndarray  # (F,) int64 index into groups
    tri_material: np.ndarray  # (F,) int64 index into materials
    groups: list  # group names, in order of first use by a face
    materials: list  # Material per index, in order of first use by a face
    mtllibs: list = field(default_factory=list)  # mtllib file names as written
    n_texcoords: int = 0
    # Texture coordinates: (T, 2) u, v as in the file, and per triangle corner
    # an index into them, -1 where the corner names none (or a bad one).
    texcoords: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.float64))
    tri_texcoords: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.int64))
    tri_face: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # (F,) the file's face, in order
    n_faces: int = 0  # faces ("f" lines) in the file, including ones that made no triangle
    # What read_obj could not read of the MTL files: named ones that are not there (notes) and ones
    # that are there but are no MTL text (errors); the materials are then the default grey.
    mtl_notes: list = field(default_factory=list)
    mtl_errors: list = field(default_factory=list)

    @property
    def material_names(self) -> list:
        return [m.name for m in self.materials]


def decode_text(data: bytes) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def _logical_lines(text: str):
    """Lines with `\\` continuations joined and comments stripped."""
    pending = ""
    for raw in text.splitlines():
        line = raw.rstrip()
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        line = pending + line
        pending = ""
        line = line.strip()
        # Only whole-line comments: material names and texture paths may hold a '#'.
        if line and not line.startswith("#"):
            yield line
    if pending.strip():
        yield pending.strip()


def _texture_path(args: list) -> str | None:
    """The file name of a map_Kd statement, skipping options such as `-s 1 1 1`."""
    # Options take numeric arguments; the path is what is left after them.
    # Paths may contain spaces, so keep everything from the first non-option token.
    i = 0
    while i < len(args) and args[i].startswith("-"):
        i += 1
        while i < len(args) and _is_number(args[i]):
            i += 1
    rest = " ".join(args[i:]).strip()
    return rest or None


def _is_number(token: str) -> bool:
    try:
        float(token)
        return True
    except ValueError:
        return False


def parse_mtl(text: str) -> dict:
    """Materials of an MTL text by name."""
    materials: dict = {}
    current = None
    for line in _logical_lines(text):
        key, _, rest = line.partition(" ")
        key = key.lower()
        args = rest.split()
        if key == "newmtl":
            name = rest.strip() or DEFAULT_MATERIAL
            current = materials[name] = Material(name)
        elif current is None:
            continue
        elif key == "kd" and len(args) >= 3:
            try:
                current.kd = tuple(float(a) for a in args[:3])
            except ValueError:
                pass
        elif key == "d" and args:
            try:
                current.opacity = float(args[-1])
            except ValueError:
                pass
        elif key == "tr" and args:
            try:
                current.opacity = 1.0 - float(args[-1])
            except ValueError:
                pass
        elif key == "map_kd":
            current.texture = _texture_path(rest.split())
    return materials


def read_mtl(path) -> dict:
    return parse_mtl(decode_text(Path(path).read_bytes()))


def mtl_problem(path) -> str | None:
    """Why an MTL file is not one (binary data, or text that defines no material); None when it is."""
    data = Path(path).read_bytes()
    if b"\0" in data:
        return f"{Path(path).name} is not an MTL text file (it holds binary data)"
    if not parse_mtl(decode_text(data)) and any(not line.startswith("#") for line in _logical_lines(decode_text(data))):
        return f"{Path(path).name} defines no material (no newmtl line)"
    return None


class _Indexer:
    """Names to indices in order of first use."""

    def __init__(self):
        self.names: list = []
        self.index: dict = {}

    def __call__(self, name: str) -> int:
        if name not in self.index:
            self.index[name] = len(self.names)
            self.names.append(name)
        return self.index[name]


def parse_obj(text: str, materials: dict | None = None) -> ObjMesh:
    """Parse OBJ text; `materials` (name -> Material) are what the MTL files define."""
    materials = materials or {}
    vertex_lines: list = []
    texcoord_lines: list = []
    # Per polygon: its index text, the vertex and texcoord counts when it was
    # read (for negative indices), its group and material; triangulated in one go below.
    face_texts: list = []
    face_n_vertices: list = []
    face_n_texcoords: list = []
    face_group: list = []
    face_material: list = []
    groups, used_materials = _Indexer(), _Indexer()
    group_name, material_name = DEFAULT_GROUP, DEFAULT_MATERIAL
    mtllibs: list = []

    for line in _logical_lines(text):
        key, _, rest = line.partition(" ")
        if key == "v":
            vertex_lines.append(rest)
        elif key == "f":
            face_texts.append(rest)
            face_n_vertices.append(len(vertex_lines))
            face_n_texcoords.append(len(texcoord_lines))
            face_group.append(groups(group_name))
            face_material.append(used_materials(material_name))
        elif key == "vt":
            texcoord_lines.append(rest)
        elif key in ("g", "o"):
            group_name = rest.strip() or DEFAULT_GROUP
        elif key == "usemtl":
            material_name = rest.strip() or DEFAULT_MATERIAL
        elif key == "mtllib":
            mtllibs.append(rest.strip())

    vertices = _parse_vertices(vertex_lines)
    triangles, face_of_triangle, tri_texcoords = _triangulate(
        face_texts, np.asarray(face_n_vertices, dtype=np.int64), np.asarray(face_n_texcoords, dtype=np.int64)
    )
    return ObjMesh(
        vertices=vertices,
        triangles=triangles,
        tri_group=np.asarray(face_group, dtype=np.int64)[face_of_triangle],
        tri_material=np.asarray(face_material, dtype=np.int64)[face_of_triangle],
        groups=groups.names,
        materials=[materials.get(name) or Material(name, found=False) for name in used_materials.names],
        mtllibs=mtllibs,
        n_texcoords=len(texcoord_lines),
        texcoords=_parse_vertices(texcoord_lines, columns=2),
        tri_texcoords=tri_texcoords,
        tri_face=np.asarray(face_of_triangle, dtype=np.int64),
        n_faces=len(face_texts),
    )


def _int_tokens(tokens: list) -> np.ndarray:
    """Index tokens as integers; an empty or malformed one becomes 0 (never a valid OBJ index)."""
    try:
        return np.asarray(tokens, dtype=np.int64) if tokens else np.zeros(0, dtype=np.int64)
    except ValueError:
        return np.asarray([int(t) if t.lstrip("-").isdigit() else 0 for t in tokens], dtype=np.int64)


def _corner_indices(face_texts: list) -> tuple:
    """Flat vertex and texcoord indices as written (1-based or negative, 0 = none), corner count per face."""
    vertex_tokens, texcoord_tokens, counts = [], [], []
    for text in face_texts:
        corners = text.split()
        counts.append(len(corners))
        for corner in corners:
            fields = corner.split("/", 2)
            vertex_tokens.append(fields[0])
            texcoord_tokens.append(fields[1] if len(fields) > 1 and fields[1] else "0")
    # A corner without a vertex index ('/2/3' or garbage) spoils its face only.
    return _int_tokens(vertex_tokens), _int_tokens(texcoord_tokens), np.asarray(counts, dtype=np.int64)


def _absolute(flat: np.ndarray, limit: np.ndarray) -> tuple:
    """0-based indices of 1-based or negative (relative to `limit`) ones, and which are out of range."""
    absolute = np.where(flat > 0, flat - 1, limit + flat)  # 0 stays invalid: limit + 0 is out of range
    return absolute, (absolute < 0) | (absolute >= limit)


def _triangulate(face_texts: list, face_n_vertices: np.ndarray, face_n_texcoords: np.ndarray | None = None) -> tuple:
    """Fan triangles (F, 3) of the polygons, the polygon of each triangle, and corner texcoords (F, 3).

    A polygon with fewer than three corners or with an index outside the
    vertices read so far is dropped, as OBJ viewers do. A missing or bad
    texcoord index only marks its corner -1.
    """
    flat, flat_uv, counts = _corner_indices(face_texts)
    n_faces = len(counts)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64) if n_faces else counts
    face_of_corner = np.repeat(np.arange(n_faces), counts)
    limit = face_n_vertices[face_of_corner] if n_faces else flat
    absolute, bad_corner = _absolute(flat, limit)
    bad_face = np.zeros(n_faces, dtype=bool)
    np.logical_or.at(bad_face, face_of_corner, bad_corner)
    keep = ~bad_face & (counts >= 3)
    n_triangles = np.where(keep, counts - 2, 0)
    face_of_triangle = np.repeat(np.arange(n_faces), n_triangles)
    # The j-th triangle of a face is (corner 0, corner j+1, corner j+2).
    first_triangle = np.cumsum(n_triangles) - n_triangles
    j = np.arange(len(face_of_triangle)) - first_triangle[face_of_triangle]
    base = starts[face_of_triangle]
    corners = np.stack([base, base + j + 1, base + j + 2], axis=1).reshape(-1, 3)
    triangles = absolute[corners]
    if face_n_texcoords is None:
        face_n_texcoords = np.zeros(n_faces, dtype=np.int64)
    uv_absolute, bad_uv = _absolute(flat_uv, face_n_texcoords[face_of_corner] if n_faces else flat_uv)
    tri_texcoords = np.where(bad_uv, -1, uv_absolute)[corners]
    return triangles.astype(np.int64), face_of_triangle, tri_texcoords.astype(np.int64)


def _parse_vertices(lines: list, columns: int = 3) -> np.ndarray:
    """(V, 3) positions (or (T, 2) texcoords); what follows the first `columns` numbers is dropped."""
    if not lines:
        return np.zeros((0, columns), dtype=np.float64)
    try:
        rows = [line.split()[:columns] for line in lines]
        return np.asarray(rows, dtype=np.float64).reshape(-1, columns)
    except ValueError:
        # A malformed or short line: parse one by one, a bad or missing coordinate becomes 0.
        out = np.zeros((len(lines), columns), dtype=np.float64)
        for i, line in enumerate(lines):
            for j, token in enumerate(line.split()[:columns]):
                try:
                    out[i, j] = float(token)
                except ValueError:
                    pass
        return out


def _split_mtllib(value: str, folder: Path) -> list:
    """An mtllib value names one or more files; a single name may contain spaces."""
    if (folder / value).is_file():
        return [folder / value]
    return [folder / name for name in value.split()]


def read_obj(path, extra_mtl: list | tuple = ()) -> ObjMesh:
    """Read an OBJ file with the MTL files it names (relative to its folder).

    `extra_mtl` are MTL files read first, so the file's own definitions win:
    Sweet Home 3D's default catalog uses its loader's built-in materials
    (amber, flgrey, ...) without any mtllib.
    """
    path = Path(path)
    text = decode_text(path.read_bytes())
    materials: dict = {}
    notes, errors = [], []
    for extra in extra_mtl:
        materials.update(read_mtl(extra))
    for value in re.findall(r"^mtllib[ \t]+(.+?)\s*$", text, flags=re.MULTILINE):
        for mtl in _split_mtllib(value, path.parent):
            if not mtl.is_file():
                notes.append(f"{mtl.name} (the OBJ's mtllib) not found: its materials read as default grey")
                continue
            problem = mtl_problem(mtl)
            if problem:
                errors.append(problem)
                continue
            materials.update(read_mtl(mtl))
    mesh = parse_obj(text, materials)
    mesh.mtl_notes, mesh.mtl_errors = notes, errors
    return mesh


def resolve_texture(texture: str | None, folder) -> Path | None:
    """The texture file of a map_Kd value, looked up beside the MTL.

    Designers' exporters left absolute paths such as
    `C:/Documents and Settings/.../WoodFine0031.jpg`; the file that ships is
    the one with the same base name in the model's folder.
    """
    if not texture:
        return None
    folder = Path(folder)
    candidate = folder / texture.replace("\\", "/")
    if candidate.is_file():
        return candidate
    base = texture.replace("\\", "/").rsplit("/", 1)[-1]
    candidate = folder / base
    if candidate.is_file():
        return candidate
    lower = base.lower()
    for item in folder.iterdir() if folder.is_dir() else ():
        if item.name.lower() == lower:
            return item
    return None
