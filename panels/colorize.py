"""The "Colorize" tab of the 3D viewport's sidebar: drawing only, no logic."""

import bpy


class SidebarTab:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Colorize"


class FCOL_PT_colorize(SidebarTab, bpy.types.Panel):
    bl_idname = "FCOL_PT_colorize"
    bl_label = "Furniture Colorizer"

    def draw(self, context):
        layout = self.layout
        layout.operator("fcol.retexture_by_theme", icon="MATERIAL")
        layout.operator("fcol.restore_originals", icon="LOOP_BACK")


class FCOL_PT_theme(SidebarTab, bpy.types.Panel):
    bl_idname = "FCOL_PT_theme"
    bl_label = "Colour Theme"
    bl_parent_id = "FCOL_PT_colorize"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.fcol
        row = layout.row(align=True)
        for i in range(5):
            row.prop(settings, f"color_{i + 1}", text="")
        row = layout.row(align=True)
        row.prop(settings, "hex_codes", text="")
        row.operator("fcol.theme_from_hex", text="", icon="CHECKMARK")
        layout.operator("fcol.theme_from_image", icon="IMAGE_DATA")
        row = layout.row(align=True)
        row.prop(settings, "palette_source", text="")
        row.operator("fcol.theme_from_palette", text="", icon="IMPORT")
        layout.operator("fcol.theme_to_palette", icon="EXPORT")


class FCOL_PT_options(SidebarTab, bpy.types.Panel):
    bl_idname = "FCOL_PT_options"
    bl_label = "Options"
    bl_parent_id = "FCOL_PT_colorize"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        settings = context.scene.fcol
        row = layout.row(align=True)
        row.prop(settings, "randomize")
        sub = row.row(align=True)
        sub.active = settings.randomize
        sub.prop(settings, "seed")
        layout.prop(settings, "color_space")
        layout.prop(settings, "library_path")


class FCOL_PT_slots(SidebarTab, bpy.types.Panel):
    bl_idname = "FCOL_PT_slots"
    bl_label = "Material Slots"
    bl_parent_id = "FCOL_PT_colorize"

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "MESH"

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        state = obj.fcol
        if not state.slots:
            layout.label(text="Materials not guessed yet", icon="INFO")
        for index, entry in enumerate(state.slots):
            slot = obj.material_slots[index] if index < len(obj.material_slots) else None
            name = slot.material.name if slot and slot.material else "(empty slot)"
            row = layout.row(align=True)
            row.label(text=name, icon="MATERIAL")
            row.prop(entry, "category", text="")
        layout.operator("fcol.guess_categories", icon="VIEWZOOM")


classes = (FCOL_PT_colorize, FCOL_PT_theme, FCOL_PT_options, FCOL_PT_slots)
