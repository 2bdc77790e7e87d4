"""Setting the five-colour theme: from hex codes, an image file, or a Blender palette."""

import bpy
from bpy.props import StringProperty
from bpy_extras.io_utils import ImportHelper

from ..bridge import images
from ..core import palette
from ..core.errors import ColorizerError

SAVED_PALETTE_NAME = "FCOL Theme"


class FCOL_OT_theme_from_hex(bpy.types.Operator):
    """Set the theme from five hex codes"""

    bl_idname = "fcol.theme_from_hex"
    bl_label = "Apply Hex Codes"
    bl_options = {"REGISTER", "UNDO"}

    codes: StringProperty(name="Hex codes", description="Five hex colours; empty: the panel's field")

    def execute(self, context):
        settings = context.scene.fcol
        try:
            theme = palette.parse_theme(self.codes or settings.hex_codes)
        except ColorizerError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        settings.set_theme(theme)
        return {"FINISHED"}


class FCOL_OT_theme_from_image(bpy.types.Operator, ImportHelper):
    """Set the theme to the five-colour palette of an image file"""

    bl_idname = "fcol.theme_from_image"
    bl_label = "Theme from Image"
    bl_options = {"REGISTER", "UNDO"}

    filter_glob: StringProperty(
        default="*.png;*.jpg;*.jpeg;*.webp;*.bmp;*.tif;*.tiff;*.exr;*.hdr;*.tga", options={"HIDDEN"}
    )

    def execute(self, context):
        settings = context.scene.fcol
        try:
            pixels = images.read_pixels(self.filepath)
            theme = palette.extract_palette(pixels, seed=settings.seed).colors
        except ColorizerError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        settings.set_theme(theme)
        self.report({"INFO"}, "Theme: " + " ".join(palette.to_hex(c) for c in theme))
        return {"FINISHED"}


class FCOL_OT_theme_from_palette(bpy.types.Operator):
    """Set the theme from the first five colours of a Blender Palette"""

    bl_idname = "fcol.theme_from_palette"
    bl_label = "Theme from Palette"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        settings = context.scene.fcol
        source = settings.palette_source
        if source is None:
            self.report({"ERROR"}, "Choose a Blender palette to read the theme from")
            return {"CANCELLED"}
        colors = [tuple(c.color) for c in source.colors]
        if len(colors) < palette.PALETTE_SIZE:
            self.report({"ERROR"}, f"Palette '{source.name}' has {len(colors)} colours; a theme needs 5")
            return {"CANCELLED"}
        settings.set_theme(colors[: palette.PALETTE_SIZE])
        return {"FINISHED"}


class FCOL_OT_theme_to_palette(bpy.types.Operator):
    """Save the theme as a Blender Palette datablock (reused when saved again)"""

    bl_idname = "fcol.theme_to_palette"
    bl_label = "Save as Palette"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        settings = context.scene.fcol
        target = bpy.data.palettes.get(SAVED_PALETTE_NAME) or bpy.data.palettes.new(SAVED_PALETTE_NAME)
        target.use_fake_user = True
        while target.colors:
            target.colors.remove(target.colors[0])
        for color in settings.theme():
            target.colors.new().color = color
        settings.palette_source = target
        settings.hex_codes = " ".join(palette.to_hex(c) for c in settings.theme())
        self.report({"INFO"}, f"Saved the theme to palette '{target.name}'")
        return {"FINISHED"}


classes = (FCOL_OT_theme_from_hex, FCOL_OT_theme_from_image, FCOL_OT_theme_from_palette, FCOL_OT_theme_to_palette)
