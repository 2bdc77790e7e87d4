"""Colorize by image, scene by example, per-part alternatives, hand corrections, object categories.

Each operator gathers what the user pointed at and the panel's settings and
calls its action in app/, which checks everything before it changes the
scene; one undo step each.
"""

import bpy
import numpy as np
from bpy.props import BoolProperty, IntProperty, StringProperty

from ..app import result as app_result
from . import report


def _shown(settings, enum_name) -> str:
    """The item a dynamic enum of the settings shows now ("" for its placeholder)."""
    value = getattr(settings, enum_name)
    return "" if value in ("", "NONE") else value


class FCOL_OT_colorize_by_image(bpy.types.Operator):
    """Colorize the selected furniture like a database image object: segment, then the nearest swatch per part"""

    bl_idname = "fcol.colorize_by_image"
    bl_label = "Colorize by Image"
    bl_options = {"REGISTER", "UNDO"}

    image_object: StringProperty(
        name="Image object",
        description="Id of the image object to follow (empty: the one picked in the panel)",
        options={"SKIP_SAVE"},
    )

    @classmethod
    def poll(cls, context):
        return context.scene is not None and context.mode == "OBJECT"

    def execute(self, context):
        settings = context.scene.fcol
        # The id typed or picked; else the gallery tile shown (its first one until something is picked).
        ident = self.image_object or settings.image_object_id or _shown(settings, "image_gallery")
        return report.run(self, lambda: report.app("colorize").by_image(context.selected_objects, ident,
                                                              report.options(context)))[0]


class FCOL_OT_scene_by_example(bpy.types.Operator):
    """Colorize every furniture object of the scene like its counterpart in a database scene record"""

    bl_idname = "fcol.scene_by_example"
    bl_label = "Scene by Example"
    bl_options = {"REGISTER", "UNDO"}

    record: StringProperty(
        name="Scene record",
        description="Id of the scene record to follow (empty: the one picked in the panel)",
        options={"SKIP_SAVE"},
    )

    @classmethod
    def poll(cls, context):
        return context.scene is not None and context.mode == "OBJECT"

    def execute(self, context):
        settings = context.scene.fcol
        ident = self.record or settings.scene_record_id or _shown(settings, "scene_record")
        status, result = report.run(self, lambda: report.app("colorize").scene_by_example(
            list(context.scene.objects), ident, report.options(context)))
        if result is not None:
            settings.scene_summary = _scene_summary(result)
        return status


def _scene_summary(result) -> str:
    """One line for the panel: who followed whom, who kept their materials."""
    summary = f"{result.data['record']}: colorized " + ", ".join(
        f"{name} <- {ident}" for name, ident in result.data["followed"].items())
    for notice in result.notices:
        if notice.kind in (app_result.NO_COUNTERPART, app_result.SKIPPED):
            summary += "; " + notice.text
    return summary


class FCOL_OT_pick_part_swatch(bpy.types.Operator):
    """Put another of the part's nearest swatches on it (only this part changes)"""

    bl_idname = "fcol.pick_part_swatch"
    bl_label = "Pick Part Swatch"
    bl_options = {"REGISTER", "UNDO"}

    part: IntProperty(name="Part", min=0, description="Index of the part (material slot) of the active object")
    choice: IntProperty(name="Choice", default=-1, min=-1,
                        description="Which alternative, 0 the nearest (-1: step from the current one)")
    step: IntProperty(name="Step", default=1, description="With choice -1: how many alternatives to move on")

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "MESH" and context.mode == "OBJECT"

    def execute(self, context):
        return report.run(self, lambda: report.app("colorize").pick_swatch(
            context.active_object, self.part, self.choice, report.options(context), step=self.step))[0]


class FCOL_OT_assign_part(bpy.types.Operator):
    """Move the selected faces' whole pieces, as the colorization labelled them, to a part of it (Edit Mode)"""

    bl_idname = "fcol.assign_part"
    bl_label = "Assign to Part"
    bl_options = {"REGISTER", "UNDO"}

    part: IntProperty(name="Part", min=0, description="Index of the part (material slot) to move the components to")

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "MESH" and context.mode == "EDIT_MESH"

    def execute(self, context):
        obj = context.active_object
        editing = obj.mode == "EDIT"
        if editing:
            bpy.ops.object.mode_set(mode="OBJECT")  # the mesh data is only current outside Edit Mode
        try:
            selected = np.zeros(len(obj.data.polygons), dtype=bool)
            obj.data.polygons.foreach_get("select", selected)
            status, result = report.run(self, lambda: report.app("colorize").assign_part(obj, self.part, selected))
            if result is not None:
                from ..bridge import mesh

                moved = np.isin(mesh.colorized_components(obj), result.data["components"])
                _select_polygons(obj.data, moved)
        finally:
            if editing:
                bpy.ops.object.mode_set(mode="EDIT")
        return status


def _select_polygons(mesh, mask):
    """Select exactly these polygons with their edges and vertices (so every select mode shows them)."""
    mask = np.asarray(mask, dtype=bool)
    mesh.polygons.foreach_set("select", mask)
    starts = np.empty(len(mesh.polygons), dtype=np.int64)
    mesh.polygons.foreach_get("loop_start", starts)
    totals = np.empty(len(mesh.polygons), dtype=np.int64)
    mesh.polygons.foreach_get("loop_total", totals)
    loop_selected = np.repeat(mask, totals)
    loop_vertices = np.empty(len(mesh.loops), dtype=np.int64)
    mesh.loops.foreach_get("vertex_index", loop_vertices)
    loop_edges = np.empty(len(mesh.loops), dtype=np.int64)
    mesh.loops.foreach_get("edge_index", loop_edges)
    vertices = np.zeros(len(mesh.vertices), dtype=bool)
    vertices[loop_vertices[loop_selected]] = True
    edges = np.zeros(len(mesh.edges), dtype=bool)
    edges[loop_edges[loop_selected]] = True
    mesh.vertices.foreach_set("select", vertices)
    mesh.edges.foreach_set("select", edges)
    mesh.update()


class FCOL_OT_guess_object_categories(bpy.types.Operator):
    """Guess the furniture category of the selected objects from their tag, name and size"""

    bl_idname = "fcol.guess_object_categories"
    bl_label = "Guess Categories"
    bl_options = {"REGISTER", "UNDO"}

    overwrite: BoolProperty(name="Overwrite", default=False,
                            description="Also guess again categories that were set by hand")

    def execute(self, context):
        scale = context.scene.unit_settings.scale_length or 1.0
        return report.run(self, lambda: report.app("categories").guess(context.selected_objects, unit_scale=scale,
                                                         overwrite=self.overwrite))[0]


classes = (FCOL_OT_colorize_by_image, FCOL_OT_scene_by_example, FCOL_OT_pick_part_swatch, FCOL_OT_assign_part,
           FCOL_OT_guess_object_categories)
