"""Test set-up: the repository loads as the `furniture_colorizer` package.

Tests marked `blender` drive the real Blender through the bpy module: the
add-on is registered once per session and every test starts from an empty
factory file.
"""

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("fcol_repo_package", ROOT / "tools" / "package.py")
_package = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_package)
_package.load()


def pytest_configure(config):
    config.addinivalue_line("markers", "blender: drives the real Blender through the bpy module")


@pytest.fixture(scope="session")
def addon():
    import bpy  # noqa: F401

    import furniture_colorizer

    furniture_colorizer.register()
    yield furniture_colorizer
    furniture_colorizer.unregister()


@pytest.fixture
def empty_scene(addon):
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    yield bpy.context.scene
