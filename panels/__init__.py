"""N-panel drawing only; every action is an operator."""

import bpy

from . import colorize, recommend

classes = (*colorize.classes, *recommend.classes)

register, unregister = bpy.utils.register_classes_factory(classes)
