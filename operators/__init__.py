"""Operators: one module per user action, each thin: gather -> core -> write."""

import bpy

from . import retexture, theme

classes = (*theme.classes, *retexture.classes)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
