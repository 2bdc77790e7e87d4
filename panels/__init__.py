"""N-panel drawing only; every action is an operator."""

import bpy

from . import colorize

classes = colorize.classes

register, unregister = bpy.utils.register_classes_factory(classes)
