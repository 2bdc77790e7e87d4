"""Loading what a command works on into an empty Blender: a .blend, a scene description, or one model file.

One copy for fcol_colorize, fcol_recommend and fcol_batch. Every loader
starts from an empty scene and returns the loaded mesh objects with their
categories set from the `fcol_category` tag where the panel's is unset;
problems are ColorizerError with a clear message.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import bpy
import numpy as np
from mathutils import Matrix

from ..bridge import colorization, scene_builder
from ..core import obj as objreader
from ..core import orientation, roles, units
from ..core.errors import ColorizerError
from .output import stdout_to_stderr

# The scale bridge.scene_builder's OBJ import applies (it assumes Sweet Home 3D's centimetres, Y-up).
IMPORT_SCALE = 0.01
# Blender's Y-up import turns the file's (x, y, z) into (x, -z, y); this maps that back to a Z-up file's own axes.
Y_UP_TO_Z_UP = Matrix(((1, 0, 0, 0), (0, 0, 1, 0), (0, -1, 0, 0), (0, 0, 0, 1)))


MODEL_SUFFIXES = (".obj", ".glb", ".gltf", ".fbx")
# What a file's axes mean when nothing else tells: an OBJ is Y-up facing +Z (Sweet Home 3D, the OBJ
# convention); a glTF or FBX is as Blender's importer turned it, Z-up facing -Y.
IMPORTED_CONVENTION = (orientation.UP, orientation.FRONT)


@dataclass
class Loaded:
    objects: list                               # the scene's mesh objects
    source: str
    units: units.UnitGuess | None = None        # a model file's unit and up axis, as assumed
    notes: list = field(default_factory=list)
    orientation: orientation.Orientation | None = None  # a model file's up and front, as assumed

    def as_json(self) -> dict:
        out = {"source": self.source, "objects": sorted(o.name for o in self.objects)}
        if self.units is not None:
            out["units"] = self.units.as_json()
        if self.orientation is not None:
            out["orientation"] = self.orientation.as_json()
        return out


def reset() -> None:
    """An empty scene. read_homefile, not read_factory_settings: that one would also disable the extension."""
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)


def load(path, *, category: str | None = None, unit: str | None = None, up: str | None = None,
         front: str | None = None) -> Loaded:
    """A .blend, a scene.json / room.json, or a model file (.obj, .glb, .gltf, .fbx; it needs its category).

    A model file's `up` and `front` are its own axes (+x .. -z; "y", "z" mean +y, +z): an OBJ's as
    written, a glTF's or FBX's as Blender's importer holds them. Unset, they are found from the shape.
    """
    path = Path(path)
    if not path.is_file():
        raise ColorizerError(f"no such file: {path}")
    with stdout_to_stderr():
        reset()
        if path.suffix.lower() == ".blend":
            loaded = _blend(path)
        elif path.suffix.lower() == ".json":
            loaded = _description(path)
        elif path.suffix.lower() in MODEL_SUFFIXES:
            if category is None:
                raise ColorizerError(f"{path.name}: a model file needs its category (--category)")
            if path.suffix.lower() == ".obj":
                loaded = _model(path, category, unit, up, front)
            else:
                loaded = _imported_model(path, category, unit, up, front)
        else:
            raise ColorizerError(f"{path.name} is neither a .blend, a scene .json nor a model "
                                 f"({', '.join(MODEL_SUFFIXES)})")
    tag_categories(loaded.objects)
    return loaded


def tag_categories(objects) -> None:
    """The `fcol_category` tag (scene generators, the sample scenes) becomes the panel's category where unset."""
    for obj in objects:
        tag = obj.get(scene_builder.CATEGORY_KEY)
        if colorization.object_category(obj) is None or obj.fcol.category == colorization.NO_CATEGORY:
            if isinstance(tag, str) and tag in roles.BY_NAME:
                obj.fcol.category = tag


def categorised(objects, category: str | None = None) -> list:
    """The objects with a category (that category, when given), by name."""
    found = [o for o in objects if colorization.object_category(o) and (category is None or
                                                                        colorization.object_category(o) == category)]
    return sorted(found, key=lambda o: o.name)


def _blend(path: Path) -> Loaded:
    try:
        bpy.ops.wm.open_mainfile(filepath=str(path.resolve()))
    except RuntimeError as exc:
        last = str(exc).strip().splitlines()[-1] if str(exc).strip() else "unreadable"
        raise ColorizerError(f"{path.name} cannot be opened (missing or corrupt .blend): {last}") from None
    return Loaded([o for o in bpy.context.scene.objects if o.type == "MESH"], str(path))


def _description(path: Path) -> Loaded:
    try:
        objects = scene_builder.build_room(path)
    except (OSError, ValueError, KeyError, TypeError, RuntimeError) as exc:
        raise ColorizerError(f"{path} is not a usable scene description: {exc}") from None
    return Loaded([o for o in objects if o.type == "MESH"], str(path))


def _pose(path: Path, vertices, triangles, category: str, unit, up, front, convention) -> tuple:
    try:
        return orientation.read_pose(vertices, triangles, category, unit=unit, up=up, front=front,
                                     convention=convention)
    except ColorizerError as exc:
        raise ColorizerError(f"{path.name}: {exc}") from None


def _turn(pose) -> Matrix:
    return Matrix(pose.matrix.tolist()).to_4x4()


def _model(path: Path, category: str, unit: str | None, up: str | None, front: str | None = None) -> Loaded:
    """One OBJ as one object of `category`, in metres and Z-up whatever the file's unit and axis."""
    try:
        mesh = objreader.read_obj(path)
    except (OSError, ValueError) as exc:
        raise ColorizerError(f"{path.name} is not a readable OBJ file: {exc}") from None
    if len(mesh.vertices) == 0 or len(mesh.triangles) == 0:
        raise ColorizerError(f"{path.name} holds no faces")
    pose, guess = _pose(path, mesh.vertices, mesh.triangles, category, unit, up, front,
                        orientation.OBJ_CONVENTION)
    try:
        obj = scene_builder.import_obj_as_one(path, path.stem)
    except (ValueError, RuntimeError) as exc:
        raise ColorizerError(f"{path.name} cannot be imported: {exc}") from None
    # The import assumed centimetres, Y-up facing +Z: back to the file's own axes, then turned upright.
    correction = Matrix.Scale(guess.scale / IMPORT_SCALE, 4) @ _turn(pose) @ Y_UP_TO_Z_UP
    return _placed(obj, correction, category, path, guess, pose)


def _placed(obj, correction: Matrix, category: str, path: Path, guess: units.UnitGuess, pose=None) -> Loaded:
    """The imported object corrected to metres and Z-up, standing on the ground, of `category`."""
    obj.data.transform(correction)
    scene_builder.stand_on_origin(obj)
    obj.fcol.category = category
    if pose is not None:  # turned upright above: the object's own Up and Front are as imported
        obj.fcol.orientation_reason = guess.reason
    bpy.context.view_layer.update()
    return Loaded([obj], str(path), guess, orientation=pose)


def _imported_model(path: Path, category: str, unit: str | None, up: str | None, front: str | None = None) -> Loaded:
    """A glTF or FBX model as one object of `category`, its material slots and UVs kept.

    Blender's importers already turn the file into Z-up metres by what the file
    declares (glTF is metres and Y-up by definition, FBX says its unit), so
    that is the default reading; only a size far from the category's usual one
    (a centimetre model exported as metres) makes the unit guess differ.
    """
    try:
        obj = scene_builder.import_model_as_one(path, path.stem)
    except (ValueError, RuntimeError) as exc:
        raise ColorizerError(f"{path.name} cannot be imported: {exc}") from None
    if len(obj.data.polygons) == 0:
        raise ColorizerError(f"{path.name} holds no faces")
    co = np.empty(len(obj.data.vertices) * 3)
    obj.data.vertices.foreach_get("co", co)  # not obj.dimensions: that lags until the depsgraph updates
    co = co.reshape(-1, 3)
    obj.data.calc_loop_triangles()
    triangles = np.empty(len(obj.data.loop_triangles) * 3, dtype=np.int64)
    obj.data.loop_triangles.foreach_get("vertices", triangles)
    pose, guess = _pose(path, co, triangles.reshape(-1, 3), category, unit, up, front, IMPORTED_CONVENTION)
    correction = _turn(pose) @ Matrix.Scale(guess.scale, 4)
    return _placed(obj, correction, category, path, guess, pose)
