"""Registration in the real Blender: the round trip leaves nothing behind."""

import pytest

bpy = pytest.importorskip("bpy")

pytestmark = pytest.mark.blender


def _fcol_types():
    return sorted(name for name in dir(bpy.types) if name.startswith("FCOL_"))


def _handlers():
    return {name: len(getattr(bpy.app.handlers, name)) for name in dir(bpy.app.handlers)
            if isinstance(getattr(bpy.app.handlers, name), list)}


def test_register_unregister_round_trip_leaves_nothing(addon, empty_scene):
    assert hasattr(bpy.types.Scene, "fcol") and hasattr(bpy.types.Object, "fcol")
    assert "FCOL_OT_retexture_by_theme" in _fcol_types()
    before = _handlers()
    addon.unregister()
    try:
        assert _fcol_types() == []
        assert not hasattr(bpy.types.Scene, "fcol")
        assert not hasattr(bpy.types.Object, "fcol")
        assert not hasattr(bpy.ops.fcol, "retexture_by_theme") or _op_missing()
        assert _handlers() == before
    finally:
        addon.register()
    assert "FCOL_PT_colorize" in _fcol_types()


def _op_missing():
    try:
        bpy.ops.fcol.retexture_by_theme.get_rna_type()
    except KeyError:
        return True
    return False


def test_panel_is_in_the_sidebar_colorize_tab(addon, empty_scene):
    panel = bpy.types.FCOL_PT_colorize
    assert (panel.bl_space_type, panel.bl_region_type, panel.bl_category) == ("VIEW_3D", "UI", "Colorize")
