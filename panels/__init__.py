"""N-panel drawing only; every action is an operator."""

import bpy

from . import colorize

classes = colorize.classes


def register():
    for cls in classes:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
