"""Colorize from my photo: any photo of a piece of furniture as the reference, parts found automatically."""

from pathlib import Path

import bpy
from bpy.props import BoolProperty, IntVectorProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from . import report


class FCOL_OT_colorize_from_photo(bpy.types.Operator, ImportHelper):
    """Colorize the selected furniture after your own photo of a piece of furniture: its mask and parts are found automatically"""

    bl_idname = "fcol.colorize_from_photo"
    bl_label = "Colorize from Photo"
    bl_options = {"REGISTER", "UNDO"}

    filter_glob: StringProperty(default="*.jpg;*.jpeg;*.png;*.webp;*.tif;*.tiff;*.bmp", options={"HIDDEN"})
    confirm: BoolProperty(name="Use Anyway", default=False,
                          description="Colorize even when the object's outline fits the photo's object poorly")
    box: IntVectorProperty(name="Box", size=4, default=(0, 0, 0, 0), min=0,
                           description="The photo's object in pixels: left, top, right, bottom (all 0: find it)")
    save_mask: BoolProperty(name="Save Mask", default=False,
                            description="Save what was read (the mask and each part's pixels) as a PNG beside the photo")

    @classmethod
    def poll(cls, context):
        return context.scene is not None and context.mode == "OBJECT"

    def execute(self, context):
        box = tuple(self.box) if any(self.box) else None
        mask = Path(self.filepath).with_suffix(".fcol-mask.png") if self.save_mask and self.filepath else None
        return report.run(self, lambda: report.app("colorize").from_photo(
            context.selected_objects, self.filepath, report.options(context), box=box, confirm=self.confirm,
            mask_path=mask))[0]


classes = (FCOL_OT_colorize_from_photo,)
