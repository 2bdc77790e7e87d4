"""The default database loads in Blender through the add-on."""

import pytest

bpy = pytest.importorskip("bpy")

pytestmark = pytest.mark.blender


def test_default_database_loads_through_the_addon(addon, empty_scene):
    from furniture_colorizer.bridge import database

    db = database.get_database()
    assert db is database.get_database()  # loaded once
    chairs = db.of_category("chair")
    assert chairs and all(o.category == "chair" for o in chairs)
    renders = [o for o in chairs if o.source == "render"]
    assert renders and renders[0].thumbnail.is_file()
    # A thumbnail opens as a Blender image, as the gallery will show it.
    image = bpy.data.images.load(str(renders[0].thumbnail))
    assert image.size[0] > 0
