"""The "Recommend Scheme" panel: theme (preset or the Colour Theme panel's), weights, samples, locks."""

import bpy

from .colorize import SidebarTab


class FCOL_PT_recommend(SidebarTab, bpy.types.Panel):
    bl_idname = "FCOL_PT_recommend"
    bl_label = "Recommend Scheme"
    bl_parent_id = "FCOL_PT_colorize"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.fcol
        col = layout.column(align=True)
        col.label(text="Theme (set in Colour Theme):")
        row = col.row(align=True)
        for i in range(5):
            row.prop(settings, f"color_{i + 1}", text="")
        row = layout.row(align=True)
        row.prop(settings, "theme_preset", text="")
        row.operator("fcol.theme_from_preset", text="", icon="CHECKMARK")
        col = layout.column(align=True)
        row = col.row(align=True)
        row.prop(settings, "scheme_beta")
        row.prop(settings, "scheme_gamma")
        row = col.row(align=True)
        row.prop(settings, "scheme_seed")
        row.prop(settings, "scheme_count")
        col.prop(settings, "scheme_max_seconds")
        layout.prop(settings, "theme_strength", slider=True)
        layout.operator("fcol.recommend_scheme", icon="SHADERFX")
        if settings.scheme_summary:
            layout.label(text=settings.scheme_summary, icon="INFO")
        if settings.scheme_samples:
            box = layout.box()
            for k, sample in enumerate(settings.scheme_samples):
                row = box.row(align=True)
                icon = "RADIOBUT_ON" if k == settings.scheme_applied else "RADIOBUT_OFF"
                row.label(text=f"{k + 1}. E {sample.energy:.1f}  E_C {sample.e_c:.1f}", icon=icon)
                row.operator("fcol.apply_scheme_sample", text="Apply").index = k
        obj = context.active_object
        if obj is not None and obj.type == "MESH":
            row = layout.row()
            row.prop(obj.fcol, "scheme_lock", text=f"Lock {obj.name}", icon="LOCKED" if obj.fcol.scheme_lock
                     else "UNLOCKED")
            if obj.fcol.scheme_lock:
                on = obj.fcol.colorized_by or "its current materials"
                layout.label(text=f"Kept on {on}")
            layout.prop(obj.fcol, "match_copies", text="Match its copies in the room")


classes = (FCOL_PT_recommend,)
