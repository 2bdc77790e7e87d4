"""Colorize from my photo: any photo of a piece of furniture as the reference, parts found automatically."""

from pathlib import Path

import bpy
from bpy.props import BoolProperty, IntVectorProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from ..app.options import box_corners
from . import report


class FCOL_OT_colorize_from_photo(bpy.types.Operator, ImportHelper):
    """Colorize the selected furniture after your own photo of a piece of furniture: its mask and parts are found automatically"""

    bl_idname = "fcol.colorize_from_photo"
    bl_label = "Colorize from Photo"
    bl_options = {"REGISTER", "UNDO"}

    filter_glob: StringProperty(default="*.jpg;*.jpeg;*.png;*.webp;*.tif;*.tiff;*.bmp", options={"HIDDEN"})
    confirm: BoolProperty(name="Use Anyway", default=False,
                          description="Colorize even when the object's outline fits the photo's object poorly")
    # X Y W H, as image editors give a rectangle selection's position and size, and as fcol_colorize's and
    # fcol_batch's --box and a job list's "box" take it.
    object_box: IntVectorProperty(name="Box", size=4, default=(0, 0, 0, 0), min=0,
                                  description="Where the photo's object is, in pixels from the photo's top left "
                                              "corner: X (left), Y (top), width, height, as the commands' --box "
                                              "X Y W H (all 0: find it in the whole photo)")
    # The older Box, its corners (left, top, right, bottom): a script's call or a value Blender remembers from
    # before is taken over into Box, as its X Y W H.
    box: IntVectorProperty(name="Box Corners", size=4, default=(0, 0, 0, 0), min=0, options={"HIDDEN"},
                           description="Older form of Box: left, top, right and bottom in pixels, taken over "
                                       "into Box")
    save_mask: BoolProperty(name="Save Mask", default=False,
                            description="Save what was read (the mask and each part's pixels) as a PNG beside the photo")

    @classmethod
    def poll(cls, context):
        return context.scene is not None and context.mode == "OBJECT"

    def take_over_corners(self):
        """A box given as corners (the older Box) becomes Box's X Y W H, unless Box is given itself."""
        if any(self.box) and not any(self.object_box):
            x0, y0, x1, y1 = self.box
            self.object_box = (x0, y0, max(x1 - x0, 0), max(y1 - y0, 0))
        self.box = (0, 0, 0, 0)

    def invoke(self, context, event):
        self.take_over_corners()  # before the file browser shows Box
        return ImportHelper.invoke(self, context, event)

    def execute(self, context):
        self.take_over_corners()
        box = box_corners(tuple(self.object_box))
        mask = Path(self.filepath).with_suffix(".fcol-mask.png") if self.save_mask and self.filepath else None
        return report.run(self, lambda: report.app("colorize").from_photo(
            context.selected_objects, self.filepath, report.options(context), box=box, confirm=self.confirm,
            mask_path=mask))[0]


classes = (FCOL_OT_colorize_from_photo,)
