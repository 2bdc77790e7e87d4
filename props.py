"""Property groups: the scene's settings and theme, and per-object state."""

import bpy
from bpy.props import (
    BoolProperty,
    CollectionProperty,
    EnumProperty,
    FloatVectorProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)

from .core import materials, palette

DEFAULT_THEME = ("#3E4A59", "#D9CBB8", "#8C6A4F", "#F2EEE8", "#A8B5A2")

MATERIAL_ITEMS = [(c.name, c.label, f"Swatches of {c.label.lower()}") for c in materials.CATEGORIES]


def _theme_color(index):
    return FloatVectorProperty(
        name=f"Colour {index + 1}",
        subtype="COLOR_GAMMA",
        size=3,
        min=0.0,
        max=1.0,
        default=tuple(palette.parse_hex(DEFAULT_THEME[index])),
    )


class FCOL_PG_settings(bpy.types.PropertyGroup):
    color_1: _theme_color(0)
    color_2: _theme_color(1)
    color_3: _theme_color(2)
    color_4: _theme_color(3)
    color_5: _theme_color(4)
    hex_codes: StringProperty(
        name="Hex codes",
        description="Five hex colours separated by spaces or commas, e.g. #3E4A59 #D9CBB8 ...",
    )
    palette_source: PointerProperty(
        name="Blender palette",
        type=bpy.types.Palette,
        description="A Blender Palette datablock to read the theme from",
    )
    randomize: BoolProperty(
        name="Random among top 10",
        description="Pick a seeded random swatch among the ten nearest instead of the nearest, for variety",
        default=False,
    )
    seed: IntProperty(name="Seed", default=0, min=0, description="Seed of the random pick")
    library_path: StringProperty(
        name="Texture library",
        subtype="DIR_PATH",
        description="A folder with a texture library to use instead of the bundled one (empty: bundled)",
    )
    color_space: EnumProperty(
        name="Colour space",
        items=[
            ("lab", "CIELAB", "Palette distances in CIELAB"),
            ("rgb", "RGB", "Palette distances in RGB, as in the paper"),
        ],
        default=palette.DEFAULT_SPACE,
    )

    def theme(self):
        return [tuple(getattr(self, f"color_{i + 1}")) for i in range(palette.PALETTE_SIZE)]

    def set_theme(self, colors):
        for i, color in enumerate(colors):
            setattr(self, f"color_{i + 1}", tuple(float(v) for v in color[:3]))


class FCOL_PG_slot(bpy.types.PropertyGroup):
    """The material category of one material slot, guessed once and then the user's."""

    category: EnumProperty(name="Material", items=MATERIAL_ITEMS, default=materials.DEFAULT_CATEGORY)
    swatch_id: StringProperty(name="Swatch", description="The swatch now on this slot")


class FCOL_PG_original_slot(bpy.types.PropertyGroup):
    """One material slot as it was before the first change, to restore it exactly."""

    material: PointerProperty(type=bpy.types.Material)  # what the slot showed
    data_material: PointerProperty(type=bpy.types.Material)  # the mesh's own, under an object link
    link: StringProperty(default="DATA")


class FCOL_PG_object(bpy.types.PropertyGroup):
    slots: CollectionProperty(type=FCOL_PG_slot)
    originals: CollectionProperty(type=FCOL_PG_original_slot)
    has_originals: BoolProperty(default=False)
    active_slot: IntProperty(default=0)


classes = (FCOL_PG_settings, FCOL_PG_slot, FCOL_PG_original_slot, FCOL_PG_object)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.fcol = PointerProperty(type=FCOL_PG_settings)
    bpy.types.Object.fcol = PointerProperty(type=FCOL_PG_object)


def unregister():
    del bpy.types.Object.fcol
    del bpy.types.Scene.fcol
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
