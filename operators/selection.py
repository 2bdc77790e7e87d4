"""Which of the selected objects an action can work on, and why the others are skipped."""

from ..core.errors import ColorizerError


def selected_meshes(context):
    """Selected mesh objects with faces; raises with a clear message when there are none."""
    selected = list(context.selected_objects)
    if not selected:
        raise ColorizerError("Nothing is selected: select one or more mesh objects")
    meshes, skipped = [], []
    for obj in selected:
        if obj.type != "MESH":
            skipped.append(f"{obj.name} (not a mesh)")
        elif len(obj.data.polygons) == 0:
            skipped.append(f"{obj.name} (mesh without faces)")
        elif obj.data.library is not None or obj.library is not None:
            skipped.append(f"{obj.name} (linked from a library)")
        else:
            meshes.append(obj)
    if not meshes:
        raise ColorizerError("No selected object can be colorized: " + ", ".join(skipped))
    return meshes, skipped


def meshes_or_report(operator, context):
    """The selected meshes, or None after reporting why there are none."""
    try:
        meshes, _ = selected_meshes(context)
    except ColorizerError as exc:
        operator.report({"ERROR"}, str(exc))
        return None
    return meshes
