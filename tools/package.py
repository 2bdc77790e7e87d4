"""Import this repository as the `furniture_colorizer` package, whatever its folder is called.

Inside Blender the extension is a package with relative imports; the headless
tools and the tests load it the same way instead of putting its folders on
sys.path one by one.
"""

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NAME = "furniture_colorizer"


def load(name: str = NAME):
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(
        name, ROOT / "__init__.py", submodule_search_locations=[str(ROOT)]
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
