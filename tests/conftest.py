"""Test set-up: the repository loads as the `furniture_colorizer` package.

pytest runs as `python -m pytest` from the repository root, so the root is
importable and `import dev` loads the package (and gives the tests the
development code as `dev.x`).

Tests marked `blender` drive the real Blender through the bpy module: the
add-on is registered once per session and every test starts from an empty
factory file.
"""

import pytest

import dev  # noqa: F401  (loads the repository as furniture_colorizer)


def pytest_configure(config):
    config.addinivalue_line("markers", "blender: drives the real Blender through the bpy module")
    config.addinivalue_line("markers", "network: downloads what a clean machine lacks (Debian packages, PyPI "
                            "wheels); `make test` leaves these out, `make test-network` runs them")
    config.addinivalue_line("markers", "library: needs the full model library in .cache (`make models`, "
                            "which `make test-network` runs first); skipped without it")


def pytest_collection_modifyitems(config, items):
    from dev import paths

    if (paths.MODELS / "index.json").is_file() and (paths.OUTSIDE_MODELS / "quaternius" / "index.json").is_file():
        return
    skip = pytest.mark.skip(reason="needs the full model library (make models)")
    for item in items:
        if "library" in item.keywords:
            item.add_marker(skip)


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
