"""Operators: one module per user action, each thin: gather -> core -> write."""

import bpy

from . import retexture, theme

classes = (*theme.classes, *retexture.classes)

register, unregister = bpy.utils.register_classes_factory(classes)
