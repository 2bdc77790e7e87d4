"""Operators: one module per user action, each thin: gather -> core -> write."""

import bpy

from . import colorize, colorize_photo, recommend, retexture, theme

classes = (*theme.classes, *retexture.classes, *colorize.classes, *colorize_photo.classes, *recommend.classes)

register, unregister = bpy.utils.register_classes_factory(classes)
