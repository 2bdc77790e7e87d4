"""Property groups: the scene's settings and theme, and per-object state."""

import bpy
from bpy.props import (
    BoolProperty,
    CollectionProperty,
    EnumProperty,
    FloatProperty,
    FloatVectorProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)

from .core import materials, palette, roles, theme_adapt

# Folder settings accept Blender's "//" (relative to the .blend); newer Blenders warn unless told so.
_BLEND_RELATIVE = {"PATH_SUPPORTS_BLEND_RELATIVE"} if bpy.app.version >= (4, 5, 0) else set()

DEFAULT_THEME = ("#3E4A59", "#D9CBB8", "#8C6A4F", "#F2EEE8", "#A8B5A2")

MATERIAL_ITEMS = [(c.name, c.label, f"Swatches of {c.label.lower()}") for c in materials.CATEGORIES]

NO_CATEGORY = "NONE"
CATEGORY_ITEMS = [(NO_CATEGORY, "None", "No furniture category: the object is not colorized by image")] + [
    (c.name, c.label, f"Colorize as a {c.label.lower()}") for c in roles.CATEGORIES
]


# The gallery and the scene record list: dynamic enums whose choice is kept by
# id in a string, so it survives the items changing with the active object's
# category or a reloaded database. The callbacks live in bridge/previews.py.

def _gallery_items(self, context):
    from .bridge import previews

    return previews.gallery_items(self, context)


def _gallery_get(self):
    from .bridge import previews

    return previews.gallery_index(self, bpy.context)


def _gallery_set(self, value):
    from .bridge import previews

    previews.gallery_pick(self, bpy.context, value)


def _search_image_objects(self, context, edit_text):
    from .bridge import previews

    return previews.search_image_objects(self, context, edit_text)


def _record_items(self, context):
    from .bridge import previews

    return previews.record_items(self, context)


def _record_get(self):
    from .bridge import previews

    return previews.record_index(self, bpy.context)


def _record_set(self, value):
    from .bridge import previews

    previews.record_pick(self, bpy.context, value)


def _search_records(self, context, edit_text):
    from .bridge import previews

    return previews.search_records(self, context, edit_text)


_preset_items_alive = []  # Blender needs the items of a dynamic enum kept alive by Python


def _theme_preset_items(self, context):
    from .core import theme_presets

    items = [("NONE", "Choose a preset", "Pick a preset theme (database/themes/presets.json)")]
    for k, theme in enumerate(theme_presets.preset_themes()):
        items.append((theme["id"], theme["name"], " ".join(theme["colors"]), k + 1))
    _preset_items_alive[:] = items
    return _preset_items_alive


def _theme_preset_update(self, context):
    # Picking a preset sets the five colours (fcol.theme_from_preset does the same, with a report).
    from .core import theme_presets
    from .core.errors import ColorizerError

    if self.theme_preset not in ("", "NONE"):
        try:
            self.set_theme(theme_presets.preset_theme(self.theme_preset)["rgb"])
        except ColorizerError:
            pass


def _theme_color(index):
    return FloatVectorProperty(
        name=f"Colour {index + 1}",
        subtype="COLOR_GAMMA",
        size=3,
        min=0.0,
        max=1.0,
        default=tuple(palette.parse_hex(DEFAULT_THEME[index])),
    )


class FCOL_PG_scheme_sample(bpy.types.PropertyGroup):
    """One sample of the last "Recommend Scheme", ranked by energy."""

    energy: FloatProperty(name="Energy", description="E = E_D + beta E_S + gamma E_C (lower is better)")
    e_d: FloatProperty(name="E_D", description="Data term: how common each object's colours are")
    e_s: FloatProperty(name="E_S", description="Smoothness term: how common the pairs' colour combinations are")
    e_c: FloatProperty(name="E_C", description="Theme term: distance of the scene's colours to the theme")
    choice: StringProperty(name="Choice", description="JSON: object name -> image object id (or CURRENT)")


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
        options=_BLEND_RELATIVE,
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

    database_path: StringProperty(
        name="Database",
        subtype="DIR_PATH",
        options=_BLEND_RELATIVE,
        description="A folder with an image-model database to use instead of the bundled one (empty: bundled)",
    )
    image_object_id: StringProperty(
        name="Image object",
        description="Id of the database image object to colorize by (type to search; the gallery sets it)",
        search=_search_image_objects,
    )
    image_gallery: EnumProperty(
        name="Reference image",
        description="Database image objects of the active object's category",
        items=_gallery_items,
        get=_gallery_get,
        set=_gallery_set,
    )
    gallery_source: EnumProperty(
        name="Show",
        items=[
            ("ALL", "All", "Renders of designer models and real photos"),
            ("render", "Renders", "Renders of designer models, with exact part masks"),
            ("photo", "Photos", "Real photos, their parts found automatically"),
        ],
        default="ALL",
    )
    scene_record_id: StringProperty(
        name="Scene record",
        description="Id of the database scene record to colorize the scene by (type to search)",
        search=_search_records,
    )
    scene_record: EnumProperty(
        name="Scene record",
        description="A photographed scene of the database: its objects are the references of this scene's",
        items=_record_items,
        get=_record_get,
        set=_record_set,
    )
    scene_summary: StringProperty(
        name="Last scene by example",
        description="What the last scene by example did: which objects followed which reference, which kept "
                    "their materials",
    )

    theme_preset: EnumProperty(
        name="Preset theme",
        description="Set the five theme colours to a preset theme",
        items=_theme_preset_items,
        update=_theme_preset_update,
    )
    scheme_beta: FloatProperty(name="Beta", default=1.0, min=0.0, soft_max=10.0,
                               description="Weight of the smoothness term E_S (paper: 1)")
    scheme_gamma: FloatProperty(name="Gamma", default=10.0, min=0.0, soft_max=50.0,
                                description="Weight of the theme term E_C (paper: 10; 0 ignores the theme)")
    scheme_seed: IntProperty(name="Seed", default=0, min=0, description="Seed of the MCMC sampler")
    scheme_count: IntProperty(name="Samples", default=10, min=1, max=50,
                              description="How many of the best distinct samples to keep")
    scheme_max_seconds: FloatProperty(name="Max time", default=20.0, min=0.1, soft_max=120.0, subtype="TIME_ABSOLUTE",
                                      unit="TIME_ABSOLUTE", description="Stop sampling after this many seconds")
    theme_strength: FloatProperty(
        name="Theme strength", default=theme_adapt.DEFAULT_STRENGTH, min=0.0, max=1.0, subtype="FACTOR",
        description="How far the chosen objects' recolourable parts (fabric, paint, plastic, ...) and the walls "
                    "move toward the theme colours, lightness order kept; wood, stone and metal keep their "
                    "natural colours. 0: the paper's pure retrieval of database colours")
    scheme_samples: CollectionProperty(type=FCOL_PG_scheme_sample)
    scheme_samples_theme: StringProperty(name="Theme of the samples",
                                         description="The hex codes the stored samples were recommended for")
    scheme_samples_strength: FloatProperty(name="Theme strength of the samples", default=0.0, min=0.0, max=1.0,
                                           description="The theme strength the stored samples were recommended with")
    scheme_applied: IntProperty(name="Applied sample", default=-1, description="Which stored sample is applied")
    scheme_summary: StringProperty(name="Last recommendation", description="What the last recommendation did")

    def theme(self):
        return [tuple(getattr(self, f"color_{i + 1}")) for i in range(palette.PALETTE_SIZE)]

    def set_theme(self, colors):
        for i, color in enumerate(colors):
            setattr(self, f"color_{i + 1}", tuple(float(v) for v in color[:3]))


class FCOL_PG_alternative(bpy.types.PropertyGroup):
    """One of a part's M nearest swatches."""

    swatch_id: StringProperty(name="Swatch")
    distance: FloatProperty(name="Distance", description="Palette distance to the reference part (equation 2)")


class FCOL_PG_component(bpy.types.PropertyGroup):
    """A connected component of the mesh (its id, numbered as bridge.mesh.polygon_components does)."""

    index: IntProperty(min=0)


class FCOL_PG_slot(bpy.types.PropertyGroup):
    """The material category of one material slot, guessed once and then the user's.

    After "Colorize by image" slot i is the image object's part i: the fields
    below record the part. "Restore original materials" clears the slots, and
    with them the colorization record.
    """

    category: EnumProperty(name="Material", items=MATERIAL_ITEMS, default=materials.DEFAULT_CATEGORY)
    swatch_id: StringProperty(name="Swatch", description="The swatch now on this slot")
    is_part: BoolProperty(description="The slot is a part of a colorization by image")
    roles: StringProperty(name="Roles", description="The part's roles, joined by '+'")
    part_index: IntProperty(name="Part", min=0, description="The part's index in its image object")
    reference: StringProperty(name="Reference palette", description="The image part's five colours, hex")
    chosen: IntProperty(name="Choice", min=0, description="Which of the alternatives is on the part")
    distance: FloatProperty(name="Distance", description="Palette distance of the chosen swatch to the part")
    alternatives: CollectionProperty(type=FCOL_PG_alternative)
    components: CollectionProperty(type=FCOL_PG_component)
    show_alternatives: BoolProperty(name="Alternatives", description="Show the part's other swatches")


class FCOL_PG_original_slot(bpy.types.PropertyGroup):
    """One material slot as it was before the first change, to restore it exactly."""

    material: PointerProperty(type=bpy.types.Material)  # what the slot showed
    data_material: PointerProperty(type=bpy.types.Material)  # the mesh's own, under an object link
    link: StringProperty(default="DATA")


def _category_edited(self, context):
    # Any write marks the category as the user's; the guess operator clears the mark after its own writes.
    self.category_by_user = True


def _colorized_by_get(self):
    return self.colorized_by_raw if self.colorization_active() else ""


def _colorized_by_set(self, value):
    self.colorized_by_raw = value


# The object's own axes, for its Up and Front fields (bridge/segment.AXIS_OF reads them).
AXIS_ITEMS = [("POS_X", "+X", ""), ("NEG_X", "-X", ""), ("POS_Y", "+Y", ""), ("NEG_Y", "-Y", ""),
              ("POS_Z", "+Z", ""), ("NEG_Z", "-Z", "")]


class FCOL_PG_object(bpy.types.PropertyGroup):
    slots: CollectionProperty(type=FCOL_PG_slot)
    originals: CollectionProperty(type=FCOL_PG_original_slot)
    has_originals: BoolProperty(default=False)
    active_slot: IntProperty(default=0)
    category: EnumProperty(
        name="Category",
        items=CATEGORY_ITEMS,
        default=NO_CATEGORY,
        update=_category_edited,
        description="The object's furniture category: which image objects, classifier and roles apply to it",
    )
    category_by_user: BoolProperty(
        default=False, description="The category was set by hand: guessing keeps it unless asked to overwrite"
    )
    category_reason: StringProperty(name="Why", description="Why the category was guessed so")
    ignore: BoolProperty(
        name="Ignore",
        default=False,
        description="Leave this object out of colorize by image and scene by example",
    )
    scheme_lock: BoolProperty(
        name="Lock",
        default=False,
        description="Keep this object as it is when recommending a scheme (on its image object if colorized by "
                    "one, else on its current materials); the others are re-optimised around it",
    )
    match_copies: BoolProperty(
        name="Match copies",
        default=True,
        description="When recommending a scheme, give this object the image object of the other copies of its "
                    "model in its room (the six chairs of a dining table); off: it is chosen on its own",
    )
    colorized_by: StringProperty(
        name="Colorized by",
        description="The image object the object's parts follow (empty: not colorized by image)",
        get=_colorized_by_get,
        set=_colorized_by_set,
    )
    up: EnumProperty(
        name="Up", items=AXIS_ITEMS, default="POS_Z",
        description="Which of the object's own axes points up (+Z as imported): the segmentation's heights and "
                    "the photo fit's views follow it")
    front: EnumProperty(
        name="Front", items=AXIS_ITEMS, default="NEG_Y",
        description="Which of the object's own axes its front faces along (-Y as imported), at right angles to "
                    "Up: the photo fit's views are placed round it")
    orientation_reason: StringProperty(
        name="Orientation", description="What was assumed of the model file's unit, up axis and front when it was "
                                        "loaded (the object was turned to stand on Z and face -Y)")
    photo_match_confidence: FloatProperty(
        name="Photo match confidence", default=-1.0, min=-1.0, max=1.0,
        description="How sure the match of a photo's parts to the object's parts is (-1: not after a photo)")
    colorized_by_raw: StringProperty(options={"HIDDEN"})
    colorize_note: StringProperty(name="Segmentation", description="How the components were labelled")
    colorize_fallback: BoolProperty(description="No classifier: every component took the category's first role")
    colorize_confidence: FloatProperty(name="Confidence", min=0.0, max=1.0)
    colorized_polygons: IntProperty(description="Polygons of the mesh when it was colorized")

    def colorization_active(self) -> bool:
        """Whether the slots are the parts of a colorization by image (restore and retexture guesses clear it)."""
        return bool(self.has_originals and self.colorized_by_raw and len(self.slots)
                    and all(slot.is_part for slot in self.slots))


classes = (FCOL_PG_scheme_sample, FCOL_PG_settings, FCOL_PG_alternative, FCOL_PG_component, FCOL_PG_slot,
           FCOL_PG_original_slot,
           FCOL_PG_object)


def register():
    from .bridge import previews

    previews.register()
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.fcol = PointerProperty(type=FCOL_PG_settings)
    bpy.types.Object.fcol = PointerProperty(type=FCOL_PG_object)


def unregister():
    from .bridge import previews

    del bpy.types.Object.fcol
    del bpy.types.Scene.fcol
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
    previews.unregister()
