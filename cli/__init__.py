"""The headless commands, registered as Blender command-line commands of the installed extension.

    blender -b -c fcol_colorize ARGS     colorize a model, a .blend or a scene after an image, a photo or a record
    blender -b -c fcol_recommend ARGS    recommend schemes for a scene from a theme
    blender -b -c fcol_batch ARGS        many scenes, resumable, one JSON line per scene and scheme
    blender -b -c fcol_segment ARGS      segment a model (OBJ: no Blender needed; glTF, FBX) into its parts
    blender -b -c fcol_list [WHAT]       list the preset themes, image objects, scene records, categories

Blender wants command ids that are Python identifiers, hence the underscore.
From a git checkout: `python cli/run.py fcol_batch ARGS` with the bpy module,
or `blender -b --factory-startup --python cli/run.py -- fcol_batch ARGS`.

HANDLERS maps each id to the function Blender calls with the arguments that
follow the id; each returns the exit status.
"""

import importlib


def _command(module_name: str, name: str = ""):
    def handler(argv) -> int:
        return importlib.import_module(f"{__name__}.{module_name}").main(list(argv))

    handler.__name__ = f"fcol_{name or module_name}"
    return handler


HANDLERS = {f"fcol_{name}": _command(name) for name in ("colorize", "recommend", "batch", "segment")}
# The module is not cli/list.py: a submodule named `list` would hide the builtin in this package.
HANDLERS["fcol_list"] = _command("listing", "list")

_handles = []


def _as_process(handler):
    """What `blender -b -c ID` calls: the command owns the process, so stdout carries its result alone."""
    def command(argv) -> int:
        from .output import keep_stdout_for_results

        keep_stdout_for_results()
        return handler(argv)

    return command


def register():
    import bpy

    # The bpy module has no command line for `-c` to come from, and each register_cli_command
    # leaves one block that Blender reports as unfreed memory when the process exits.
    if bpy.app.binary_path:
        register_commands()


def register_commands():
    import bpy

    for command_id, handler in HANDLERS.items():
        _handles.append(bpy.utils.register_cli_command(command_id, _as_process(handler)))


def unregister():
    import bpy

    for handle in reversed(_handles):
        bpy.utils.unregister_cli_command(handle)
    _handles.clear()
