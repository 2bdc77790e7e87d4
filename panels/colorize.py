"""The "Colorize" tab of the 3D viewport's sidebar: drawing only, no logic."""

import bpy

from ..core import materials, roles


class SidebarTab:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Colorize"


class FCOL_PT_colorize(SidebarTab, bpy.types.Panel):
    bl_idname = "FCOL_PT_colorize"
    bl_label = "Furniture Colorizer"

    def draw(self, context):
        layout = self.layout
        layout.operator("fcol.colorize_by_image", icon="BRUSH_DATA")
        layout.operator("fcol.colorize_from_photo", icon="IMAGE_DATA")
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


def _active_mesh(context):
    obj = context.active_object
    return obj if obj is not None and obj.type == "MESH" else None


class FCOL_PT_object(SidebarTab, bpy.types.Panel):
    bl_idname = "FCOL_PT_object"
    bl_label = "Object"
    bl_parent_id = "FCOL_PT_colorize"

    @classmethod
    def poll(cls, context):
        return _active_mesh(context) is not None

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        state = obj.fcol
        row = layout.row(align=True)
        row.prop(state, "category")
        row.prop(state, "ignore", text="", icon="HIDE_ON" if state.ignore else "HIDE_OFF")
        if state.category_reason:
            layout.label(text=("Set by hand" if state.category_by_user else state.category_reason), icon="INFO")
        row = layout.row(align=True)
        row.prop(state, "up")
        row.prop(state, "front")
        if state.orientation_reason:
            layout.label(text=state.orientation_reason, icon="ORIENTATION_GLOBAL")
        row = layout.row(align=True)
        row.operator("fcol.guess_object_categories", icon="VIEWZOOM")
        row.operator("fcol.guess_object_categories", text="", icon="FILE_REFRESH").overwrite = True


class FCOL_PT_by_image(SidebarTab, bpy.types.Panel):
    bl_idname = "FCOL_PT_by_image"
    bl_label = "Colorize by Image"
    bl_parent_id = "FCOL_PT_colorize"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.fcol
        obj = _active_mesh(context)
        if obj is None or obj.fcol.category == "NONE":
            layout.label(text="Give the active object a category first", icon="INFO")
        layout.prop(settings, "gallery_source", expand=True)
        layout.template_icon_view(settings, "image_gallery", show_labels=True, scale=6.0, scale_popup=5.0)
        layout.prop(settings, "image_object_id", text="", icon="VIEWZOOM")
        reference = _chosen_image_object(settings)
        if reference is not None:
            col = layout.column(align=True)
            col.label(text=f"{roles.BY_NAME[reference.category].label}, {reference.source}, "
                           f"{len(reference.parts)} part(s)")
            for k, part in enumerate(reference.parts):
                col.label(text=f"  {k + 1}. {'+'.join(part.roles) or 'photo part'}"
                               f"{' (' + part.material_category + ')' if part.material_category else ''}")
            if obj is not None and obj.fcol.category not in ("NONE", reference.category):
                layout.label(text=f"Not a {roles.BY_NAME[obj.fcol.category].label.lower()}", icon="ERROR")
        elif settings.image_object_id:
            layout.label(text="No such image object in the database", icon="ERROR")
        layout.operator("fcol.colorize_by_image", icon="BRUSH_DATA")
        layout.operator("fcol.colorize_from_photo", icon="IMAGE_DATA")
        if obj is not None and obj.fcol.colorization_active():
            state = obj.fcol
            box = layout.box()
            box.label(text=f"Colorized by {state.colorized_by}", icon="CHECKMARK")
            box.label(text=state.colorize_note, icon="ERROR" if state.colorize_fallback else "INFO")
            box.label(text=f"Segmentation confidence {state.colorize_confidence:.0%}")
            if state.photo_match_confidence >= 0:
                box.label(text=f"Photo match confidence {state.photo_match_confidence:.0%}")


def _chosen_image_object(settings):
    from ..bridge import colorization
    from ..core.errors import ColorizerError

    if not settings.image_object_id:
        return None
    try:
        return colorization.get_database(settings).image_objects.get(settings.image_object_id)
    except ColorizerError:
        return None


class FCOL_PT_parts(SidebarTab, bpy.types.Panel):
    bl_idname = "FCOL_PT_parts"
    bl_label = "Parts"
    bl_parent_id = "FCOL_PT_by_image"

    @classmethod
    def poll(cls, context):
        obj = _active_mesh(context)
        return obj is not None and obj.fcol.colorization_active()

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        editing = context.mode == "EDIT_MESH"
        if editing:
            layout.label(text="Select faces, then assign their components to a part", icon="INFO")
        for index, slot in enumerate(obj.fcol.slots):
            box = layout.box()
            row = box.row(align=True)
            row.prop(slot, "show_alternatives", text="", emboss=False,
                     icon="TRIA_DOWN" if slot.show_alternatives else "TRIA_RIGHT")
            row.label(text=f"{index + 1}. {slot.roles or '(no role seen)'}")
            row.label(text=materials.BY_NAME[slot.category].label)
            if slot.alternatives:
                sub = row.row(align=True)
                op = sub.operator("fcol.pick_part_swatch", text="", icon="TRIA_LEFT")
                op.part, op.choice, op.step = index, -1, -1
                op = sub.operator("fcol.pick_part_swatch", text="", icon="TRIA_RIGHT")
                op.part, op.choice, op.step = index, -1, 1
            if slot.swatch_id:
                box.label(text=f"{slot.swatch_id}  (d {slot.distance:.1f}, {slot.chosen + 1}/{len(slot.alternatives)})",
                          icon="TEXTURE")
            else:
                box.label(text=f"Flat colour {slot.reference.split()[0] if slot.reference else ''}", icon="COLOR")
            box.label(text=f"{len(slot.components)} component(s); reference {slot.reference}")
            if slot.show_alternatives:
                col = box.column(align=True)
                for choice, alternative in enumerate(slot.alternatives):
                    op = col.operator("fcol.pick_part_swatch", depress=choice == slot.chosen,
                                      text=f"{choice + 1}. {alternative.swatch_id}  d {alternative.distance:.1f}")
                    op.part, op.choice = index, choice
            if editing:
                box.operator("fcol.assign_part", text="Assign Selected Faces", icon="FACESEL").part = index


class FCOL_PT_scene_example(SidebarTab, bpy.types.Panel):
    bl_idname = "FCOL_PT_scene_example"
    bl_label = "Scene by Example"
    bl_parent_id = "FCOL_PT_colorize"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        settings = context.scene.fcol
        layout.prop(settings, "scene_record", text="")
        layout.prop(settings, "scene_record_id", text="", icon="VIEWZOOM")
        layout.operator("fcol.scene_by_example", icon="SCENE_DATA")
        if settings.scene_summary:
            col = layout.column(align=True)
            for line in settings.scene_summary.split("; "):
                col.label(text=line)


classes = (FCOL_PT_colorize, FCOL_PT_object, FCOL_PT_by_image, FCOL_PT_parts, FCOL_PT_scene_example, FCOL_PT_theme,
           FCOL_PT_options, FCOL_PT_slots)
