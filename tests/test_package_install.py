"""The linux-x64 extension zip installs into a fresh Blender and colorizes the sample room.

The zip is built from the current tree by dev/release.py (the wheels come
from .cache/wheels/, downloaded once), so a stale dist/ zip is never what
is tested. A fresh Blender runs in a subprocess whose user resources live in
a tmp folder: Blender installs the zip into the tmp user_default repository,
and its bundled wheels into the tmp extensions' site-packages. The venv has
scipy and the rest too, so the subprocess is barred from importing them from
anywhere but the tmp extensions folder: then every import of them, the
add-on's included, has to find the wheels that came in the zip.
"""

import importlib.util
import json
import os
import platform
import subprocess
import sys
import tomllib
import urllib.request
import zipfile
from pathlib import Path

import pytest
from packaging.utils import parse_wheel_filename

from dev.paths import ROOT

ROOM = ROOT / "samples" / "room" / "room.json"
THEME = "#264653 #2A9D8F #E9C46A #F4A261 #E76F51"

pytestmark = [
    pytest.mark.blender,
    pytest.mark.network,  # the wheels come from PyPI into .cache/wheels on a clean machine
    pytest.mark.skipif(not (sys.platform == "linux" and platform.machine() == "x86_64"),
                       reason="installs the linux-x64 package"),
]

# Runs in the fresh Blender. argv: the zip, the room, the theme.
SCRIPT = r'''
import importlib, importlib.machinery, json, os, sys

EXTENSIONS = os.path.join(os.environ["BLENDER_USER_RESOURCES"], "extensions")
BUNDLED = ("scipy", "sklearn", "joblib", "threadpoolctl", "narwhals", "cloudpickle", "xatlas", "cv2")


class OnlyFromExtensions:
    """Top-level bundled modules load from the tmp extensions folder or not at all.

    Submodules come from their package's own __path__, so the top level is
    enough; it is searched on sys.path entries under EXTENSIONS only, which
    is where Blender puts the extensions' site-packages.
    """

    def find_spec(self, name, path=None, target=None):
        if name not in BUNDLED:
            return None
        allowed = [p for p in sys.path if os.path.abspath(p).startswith(EXTENSIONS + os.sep)]
        spec = importlib.machinery.PathFinder.find_spec(name, allowed)
        if spec is None:
            raise ModuleNotFoundError(f"{name} is not in {EXTENSIONS}", name=name)
        return spec


sys.meta_path.insert(0, OnlyFromExtensions())
assert not set(BUNDLED) & set(sys.modules)

import bpy

zip_path, room, theme = sys.argv[1:4]
out = {"extensions": bpy.utils.user_resource("EXTENSIONS")}
out["install"] = sorted(bpy.ops.extensions.package_install_files(
    filepath=zip_path, repo="user_default", enable_on_install=True))

addon = importlib.import_module("bl_ext.user_default.furniture_colorizer")
out["addon_file"] = addon.__file__
out["enabled"] = addon.__name__ in bpy.context.preferences.addons
out["modules"] = {name: importlib.import_module(name).__file__ for name in BUNDLED}

# GrabCut (Colorize from Photo) through the installed copy and its OpenCV:
# a red box on a grey-blue ground is found as the object, exactly.
import numpy as np
photo_parts = importlib.import_module(addon.__name__ + ".core.photo_parts")
image = np.full((64, 64, 3), (0.55, 0.6, 0.7))
image[12:52, 16:48] = (0.8, 0.2, 0.1)
image = np.clip(image + np.random.default_rng(0).normal(0, 0.02, image.shape), 0, 1)
expected = np.zeros((64, 64), bool)
expected[12:52, 16:48] = True
found = photo_parts.grabcut_mask(image)
out["grabcut_iou"] = float((found & expected).sum() / (found | expected).sum())

for obj in list(bpy.data.objects):  # the startup cube, light and camera
    bpy.data.objects.remove(obj)
scene_builder = importlib.import_module(addon.__name__ + ".bridge.scene_builder")
objects = scene_builder.build_room(room)
for obj in bpy.context.view_layer.objects:
    obj.select_set(obj in objects)
bpy.context.view_layer.objects.active = objects[0]
out["theme"] = sorted(bpy.ops.fcol.theme_from_hex(codes=theme))
out["retexture"] = sorted(bpy.ops.fcol.retexture_by_theme())

out["slots"] = [
    {"object": obj.name, "material": slot.material.name if slot.material else None,
     "keyed": bool(slot.material and "fcol_material" in slot.material),
     "images": [bpy.path.abspath(n.image.filepath) for n in (slot.material.node_tree.nodes if slot.material else ())
                if n.type == "TEX_IMAGE" and n.image]}
    for obj in objects for slot in obj.material_slots
]
print("RESULT " + json.dumps(out))
'''


def _pypi_reachable() -> bool:
    try:
        urllib.request.urlopen("https://pypi.org/simple/xatlas/", timeout=10).close()
        return True
    except OSError:
        return False


def _build_linux_zip(tmp_path) -> Path:
    build = subprocess.run(
        [sys.executable, "-m", "dev.release", "--platforms", "linux-x64",
         "--dist", str(tmp_path / "dist"), "--stage", str(tmp_path / "stage")],
        capture_output=True, text=True, timeout=600, cwd=ROOT,
    )
    if build.returncode != 0:
        if not _pypi_reachable():
            pytest.skip("PyPI is unreachable and the linux-x64 wheels are not all in .cache/wheels")
        pytest.fail(build.stdout + build.stderr)
    (archive,) = (tmp_path / "dist").glob("furniture_colorizer-*-linux_x64.zip")
    return archive


def _wheels_per_python(names) -> dict:
    """{"cp311": {distribution, ...}, "cp313": {...}} of the wheels in the zip (abi3 and pure ones serve both)."""
    out = {"cp311": set(), "cp313": set()}
    for name in names:
        if name.startswith("wheels/") and name.endswith(".whl"):
            dist, _, _, tags = parse_wheel_filename(name.removeprefix("wheels/"))
            for abi in out:
                if any(t.interpreter == abi or t.abi in ("abi3", "none") for t in tags):
                    out[abi].add(str(dist))
    return out


def test_installed_zip_colorizes_the_sample_room_with_its_own_wheels(tmp_path):
    if importlib.util.find_spec("bpy") is None:  # Blender runs in the subprocess, not here
        pytest.skip("the bpy module is not installed")
    archive = _build_linux_zip(tmp_path)
    # Wheels for Blender 4.2-5.0 (Python 3.11) and 5.1+ (3.13), each Python a full set, and a
    # manifest that admits the Blenders they serve.
    with zipfile.ZipFile(archive) as z:
        names = z.namelist()
        manifest = tomllib.loads(z.read("blender_manifest.toml").decode("utf-8"))
    per_python = _wheels_per_python(names)
    needed = {"scipy", "scikit-learn", "xatlas", "opencv-python-headless", "joblib", "threadpoolctl"}
    assert needed <= per_python["cp311"] and per_python["cp311"] == per_python["cp313"], per_python
    assert any("-cp313-" in n for n in names) and any("-cp311-" in n for n in names)
    generated = manifest["build"]["generated"]  # what Blender's tool wrote for this platform's zip
    assert generated["platforms"] == ["linux-x64"]
    assert sorted(generated["wheels"]) == sorted(f"./{n}" for n in names if n.startswith("wheels/"))
    assert tuple(map(int, manifest["blender_version_max"].split("."))) > (5, 1, 0)
    user = tmp_path / "blender-user"
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(user), PYTHONNOUSERSITE="1")
    for name in ("BLENDER_USER_CONFIG", "BLENDER_USER_SCRIPTS", "BLENDER_USER_EXTENSIONS", "PYTHONPATH"):
        env.pop(name, None)  # these would win over BLENDER_USER_RESOURCES, or bring the checkout in
    run = subprocess.run([sys.executable, "-c", SCRIPT, str(archive), str(ROOM), THEME],
                         capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)
    lines = [line for line in run.stdout.splitlines() if line.startswith("RESULT ")]
    assert run.returncode == 0 and lines, run.stdout[-4000:] + run.stderr[-4000:]
    result = json.loads(lines[-1][len("RESULT "):])

    extensions = Path(result["extensions"])
    assert extensions == user / "extensions"
    assert result["install"] == ["FINISHED"] and result["enabled"]
    installed = extensions / "user_default" / "furniture_colorizer"
    assert Path(result["addon_file"]) == installed / "__init__.py"
    # The wheels from the zip, installed where Blender keeps extensions' wheels.
    python = f"python{sys.version_info.major}.{sys.version_info.minor}"  # 3.11 up to Blender 5.0, 3.13 from 5.1
    site_packages = extensions / ".local" / "lib" / python / "site-packages"
    for name, file in result["modules"].items():
        assert Path(file).is_relative_to(site_packages), (name, file)

    # The installed commands from a Python with numpy alone (what the bpy module brings): run.py
    # finds the zip's wheels where Blender put them, and segments the sofa.
    bare = tmp_path / "numpy-only"
    bare.mkdir()
    import numpy

    numpy_dir = Path(numpy.__file__).parent
    for folder in (numpy_dir, numpy_dir.parent / "numpy.libs"):
        if folder.is_dir():
            (bare / folder.name).symlink_to(folder)
    bare_env = {k: v for k, v in env.items() if not k.startswith("PYTHON")}
    bare_env["PYTHONPATH"] = str(bare)
    segment = subprocess.run([sys.executable, "-S", str(installed / "cli" / "run.py"), "fcol_segment",
                              str(ROOT / "samples" / "room" / "models" / "sofa2" / "sofa2.obj"),
                              "--category", "sofa", "--json"],
                             capture_output=True, text=True, timeout=300, cwd=tmp_path, env=bare_env)
    assert segment.returncode == 0, segment.stderr[-3000:]
    labels = json.loads(segment.stdout)
    assert labels["ok"] and labels["category"] == "sofa" and labels["faces"], segment.stdout[:500]

    assert result["grabcut_iou"] > 0.9

    assert result["theme"] == ["FINISHED"] and result["retexture"] == ["FINISHED"]
    slots = result["slots"]
    assert {s["object"] for s in slots} >= {"Sofa", "Armchair", "Rug"}
    assert all(s["keyed"] and s["material"].startswith("FCOL ") for s in slots), slots
    # Swatch textures come from the database inside the installed package.
    images = [Path(i) for s in slots for i in s["images"]]
    assert images and all(i.is_relative_to(installed / "database") and i.is_file() for i in images), images
