"""Which of the objects a user pointed at an action can work on, and why the others are left out."""

from __future__ import annotations

from ..bridge.colorization import object_category
from ..bridge.mesh import vertex_problem
from ..core import roles
from ..core.errors import ColorizerError
from . import result


def usable_meshes(objects, *, what: str = "colorized") -> tuple[list, list]:
    """(meshes with faces that are not linked, Notices for the rest); raises when none is left."""
    objects = [o for o in objects if o is not None]
    if not objects:
        raise ColorizerError("Nothing is selected: select one or more mesh objects")
    meshes, skipped = [], []
    for obj in objects:
        if obj.type != "MESH":
            why = "not a mesh"
        elif len(obj.data.polygons) == 0:
            why = "mesh without faces"
        elif obj.library is not None or obj.data.library is not None:
            why = "linked from a library"
        else:
            if obj.mode == "EDIT":
                obj.update_from_editmode()  # plan on the mesh as the user sees it, not as it was on entering
            why = vertex_problem(obj.data)
            if why is None:
                meshes.append(obj)
                continue
        skipped.append(result.Notice(result.SKIPPED, f"{obj.name} ({why})", (obj.name,)))
    if not meshes:
        raise ColorizerError(f"No selected object can be {what}: " + ", ".join(n.text for n in skipped))
    return meshes, skipped


def furniture(objects) -> tuple[list, list]:
    """(objects with a furniture category, not ignored, not a wall or floor; Notices for the rest)."""
    kept, skipped = [], []
    for obj in objects:
        category = object_category(obj)
        if obj.fcol.ignore:
            why = "set to be ignored"
        elif category is None:
            why = "no furniture category: set one in the Object panel or guess it"
        elif roles.BY_NAME[category].surface:
            why = f"a {roles.BY_NAME[category].label.lower()}, not furniture"
        else:
            kept.append(obj)
            continue
        skipped.append(result.Notice(result.SKIPPED, f"{obj.name} ({why})", (obj.name,)))
    return kept, skipped


def label(category: str) -> str:
    return roles.BY_NAME[category].label.lower()
