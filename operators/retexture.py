"""Retexture by theme, guessing slot categories, and restoring the original materials."""

import bpy
import numpy as np

from ..bridge import library, materials, mesh, slots
from ..core import retexture
from ..core.errors import ColorizerError
from .selection import meshes_or_report, selected_meshes


def _original_material(obj, index):
    """The material a slot had before any retexture, which is what groups slots."""
    state = obj.fcol
    if state.has_originals and index < len(state.originals):
        return state.originals[index].material
    if index < len(obj.material_slots):
        return obj.material_slots[index].material
    return None


def _slot_groups(objects):
    """Slot groups keyed by (original material, category), with their world areas."""
    areas, members, colors = {}, {}, {}
    for obj in objects:
        entries = slots.sync_slots(obj)
        slot_areas = mesh.slot_areas(obj)
        for index, entry in enumerate(entries):
            original = _original_material(obj, index)
            # Slots without a material are alike only within their object.
            key = (original.name if original else f"{obj.name}#{index}", entry.category)
            areas[key] = areas.get(key, 0.0) + float(slot_areas[index])
            members.setdefault(key, []).append((obj, index))
            if key not in colors:
                colors[key] = slots.slot_color(original)
    groups = [retexture.SlotGroup(k, k[1], a, colors[k]) for k, a in areas.items()]
    return groups, members


class FCOL_OT_retexture_by_theme(bpy.types.Operator):
    """Give each material slot of the selected objects the swatch nearest to a theme colour"""

    bl_idname = "fcol.retexture_by_theme"
    bl_label = "Retexture by Theme"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def execute(self, context):
        settings = context.scene.fcol
        try:
            objects, skipped = selected_meshes(context)
            lib = library.get_library(settings)
            groups, members = _slot_groups(objects)
            choices = retexture.plan(groups, np.array(settings.theme()), lib, randomize=settings.randomize,
                                     seed=settings.seed, space=settings.color_space)
        except ColorizerError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        # Everything that can fail has been checked; only now is the scene changed.
        flat = []
        for choice in choices:
            if choice.match is None:
                material = materials.flat_material(choice.group.category, choice.color)
                flat.append(choice.group.category)
            else:
                material = materials.swatch_material(choice.match.swatch, tint=choice.tint)
            for obj, index in members[choice.group.key]:
                materials.assign_slot(obj, index, material)
                obj.fcol.slots[index].swatch_id = material.get(materials.SWATCH_ID, "")
        materials.purge_unused_swatch_materials()
        message = f"Retextured {len(objects)} object(s), {len(choices)} material group(s)"
        if flat:
            message += "; no swatches of " + ", ".join(sorted(set(flat))) + " in the library, used flat colours"
        if skipped:
            message += "; skipped " + ", ".join(skipped)
            self.report({"WARNING"}, message)
        else:
            self.report({"INFO"}, message)
        return {"FINISHED"}


class FCOL_OT_guess_categories(bpy.types.Operator):
    """Guess again the material category of every slot of the selected objects"""

    bl_idname = "fcol.guess_categories"
    bl_label = "Guess Materials"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        objects = meshes_or_report(self, context)
        if objects is None:
            return {"CANCELLED"}
        for obj in objects:
            obj.fcol.slots.clear()
            slots.sync_slots(obj)
        return {"FINISHED"}


class FCOL_OT_restore_originals(bpy.types.Operator):
    """Bring back the materials the selected objects had before they were colorized"""

    bl_idname = "fcol.restore_originals"
    bl_label = "Restore Original Materials"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        objects = meshes_or_report(self, context)
        if objects is None:
            return {"CANCELLED"}
        restored = [obj.name for obj in objects if materials.restore_originals(obj)]
        materials.purge_unused_swatch_materials()
        if not restored:
            self.report({"WARNING"}, "The selected objects have their original materials already")
            return {"CANCELLED"}
        self.report({"INFO"}, f"Restored the original materials of {len(restored)} object(s)")
        return {"FINISHED"}


classes = (FCOL_OT_retexture_by_theme, FCOL_OT_guess_categories, FCOL_OT_restore_originals)
