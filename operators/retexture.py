"""Retexture by theme, guessing slot categories, and restoring the original materials."""

import bpy

from ..core.errors import ColorizerError
from . import report


class FCOL_OT_retexture_by_theme(bpy.types.Operator):
    """Give each material slot of the selected objects the swatch nearest to a theme colour"""

    bl_idname = "fcol.retexture_by_theme"
    bl_label = "Retexture by Theme"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def execute(self, context):
        return report.run(self, lambda: report.app("retexture").retexture(
            context.selected_objects, context.scene.fcol.theme(), report.options(context)))[0]


class FCOL_OT_guess_categories(bpy.types.Operator):
    """Guess again the material category of every slot of the selected objects"""

    bl_idname = "fcol.guess_categories"
    bl_label = "Guess Materials"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        return report.run(self, lambda: report.app("retexture").guess_materials(context.selected_objects))[0]


class FCOL_OT_restore_originals(bpy.types.Operator):
    """Bring back the materials the selected objects had before they were colorized"""

    bl_idname = "fcol.restore_originals"
    bl_label = "Restore Original Materials"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        try:
            result = report.app("retexture").restore(context.selected_objects)
        except ColorizerError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        if not result.changed:
            self.report({"WARNING"}, result.message)
            return {"CANCELLED"}  # nothing to undo
        return report.finish(self, result)


classes = (FCOL_OT_retexture_by_theme, FCOL_OT_guess_categories, FCOL_OT_restore_originals)
