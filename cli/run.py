"""Run a headless command without installing the extension, or from an installed one's folder.

    python cli/run.py fcol_batch ARGS                               (the bpy module)
    blender -b --factory-startup --python cli/run.py -- fcol_batch ARGS

Run as a script, it loads its parent folder as the extension package
(`furniture_colorizer`), registers it for the command's run and unregisters it
after; when that folder is already loaded and registered (the enabled
extension), it uses it as it is. "fcol-batch" is accepted for "fcol_batch".
"""

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NAME = "furniture_colorizer"


def loaded_package():
    """The extension package of ROOT if this process already has it (an enabled extension), else None."""
    init = ROOT / "__init__.py"
    for module in list(sys.modules.values()):
        file = getattr(module, "__file__", None)
        if file and Path(file).resolve() == init:
            return module
    return None


def load_package():
    spec = importlib.util.spec_from_file_location(NAME, ROOT / "__init__.py", submodule_search_locations=[str(ROOT)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[NAME] = module
    spec.loader.exec_module(module)
    return module


def add_extension_wheels() -> None:
    """The wheels an installed copy brought (scipy, scikit-learn, ...), found where Blender puts them:
    <extensions>/.local/lib/pythonX.Y/site-packages, ahead of the Python's own site-packages."""
    extensions = ROOT.parents[1]
    version = f"python{sys.version_info.major}.{sys.version_info.minor}"
    site = extensions / ".local" / "lib" / version / "site-packages"
    if site.is_dir() and str(site) not in sys.path:
        sys.path.insert(0, str(site))


def missing_packages() -> list:
    """What the commands need that this Python cannot import."""
    needed = {"numpy": "numpy", "scipy": "scipy", "sklearn": "scikit-learn"}
    return [name for module, name in needed.items() if importlib.util.find_spec(module) is None]


def main(argv) -> int:
    from_blender = "--" in argv
    argv = argv[argv.index("--") + 1:] if from_blender else argv[1:]
    package = loaded_package()
    registered = package is not None
    if package is None:
        package = load_package()
    output = importlib.import_module(package.__name__ + ".cli.output")
    output.keep_stdout_for_results()  # before bpy loads: Blender 5.x logs to stdout from its first line
    cli = importlib.import_module(package.__name__ + ".cli")
    commands = ", ".join(cli.HANDLERS)
    if not argv or argv[0].replace("-", "_") not in cli.HANDLERS:
        print(f"usage: run.py COMMAND ARGS (a command: {commands})", file=sys.stderr)
        return output.refuse("no command" if not argv else f"unknown command {argv[0]!r}", output.wants_json(argv))
    add_extension_wheels()
    missing = missing_packages()
    if missing:
        return output.refuse(
            f"this Python lacks {', '.join(missing)}, which the extension brings as wheels for Blender: run "
            f"`blender -b -c {argv[0]} ...` with the extension installed, or this script with a Python that has "
            f"them (pip install -r requirements.txt)", output.wants_json(argv))
    command = argv[0].replace("-", "_")
    if command in ("fcol_segment", "fcol_list"):  # no Blender needed
        return cli.HANDLERS[command](argv[1:])
    importlib.import_module(package.__name__ + ".cli.launch").started_by_script(from_blender)
    if not registered:
        package.register()
    try:
        return cli.HANDLERS[command](argv[1:])
    finally:
        if not registered:
            package.unregister()


def exit_process(code: int) -> None:
    """Exit with `code`. Under the bpy module, Blender 4.2 crashes and 4.5 can hang in C++ exit handlers
    that call into Python after it has shut down, so run Python's exit handlers (bpy's shuts Blender
    down), flush, and leave without the C++ ones."""
    import atexit
    import os

    bpy = sys.modules.get("bpy")
    if bpy is None or bpy.app.binary_path:  # plain Python without bpy, or inside Blender: exit as usual
        sys.exit(code)
    atexit._run_exitfuncs()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    exit_process(main(sys.argv))
