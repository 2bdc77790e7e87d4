"""The headless commands, registered as Blender command-line commands of the installed extension.

    blender -b -c fcol_colorize ARGS     colorize a model, a .blend or a scene after an image, a photo or a record
    blender -b -c fcol_recommend ARGS    recommend schemes for a scene from a theme
    blender -b -c fcol_batch ARGS        many scenes, resumable, one JSON line per scene and scheme
    blender -b -c fcol_segment ARGS      segment a model (OBJ: no Blender needed; glTF, FBX) into its parts

Blender wants command ids that are Python identifiers, hence the underscore.
From a git checkout: `python cli/run.py fcol_batch ARGS` with the bpy module,
or `blender -b --factory-startup --python cli/run.py -- fcol_batch ARGS`.

HANDLERS maps each id to the function Blender calls with the arguments that
follow the id; each returns the exit status.
"""

import importlib


def _command(module_name: str):
    def handler(argv) -> int:
        return importlib.import_module(f"{__name__}.{module_name}").main(list(argv))

    handler.__name__ = f"fcol_{module_name}"
    return handler


HANDLERS = {f"fcol_{name}": _command(name) for name in ("colorize", "recommend", "batch", "segment")}

_handles = []


def register():
    import bpy

    for command_id, handler in HANDLERS.items():
        _handles.append(bpy.utils.register_cli_command(command_id, handler))


def unregister():
    import bpy

    for handle in reversed(_handles):
        bpy.utils.unregister_cli_command(handle)
    _handles.clear()
