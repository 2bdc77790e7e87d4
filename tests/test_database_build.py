"""The quick database build runs end to end on real models and photos and loads."""

import json
import shutil
import subprocess
import sys

import pytest

from dev.paths import ROOT, SH3D
from furniture_colorizer.core.database import Database

FETCH = ROOT / "dev" / "build" / "fetch_sweethome3d.sh"

pytestmark = pytest.mark.network  # the Sweet Home 3D packages from Debian, on a clean machine


@pytest.fixture(scope="module")
def sh3d():
    if not (SH3D / ".complete").is_file():
        missing = [tool for tool in ("apt-get", "dpkg", "unzip") if shutil.which(tool) is None]
        if missing:
            pytest.skip(f"the Sweet Home 3D models come from Debian packages; {', '.join(missing)} missing")
        subprocess.run([str(FETCH), str(SH3D)], check=True, timeout=900)
    return SH3D


def test_quick_build(tmp_path, sh3d):
    out, cache = tmp_path / "database", tmp_path / "cache"
    command = [sys.executable, "-m", "dev.build.database", "--quick", "--sh3d", str(sh3d),
               "--out", str(out), "--cache", str(cache)]
    result = subprocess.run(command, capture_output=True, text=True, timeout=1800, cwd=ROOT)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    database = Database.load(out)
    assert len(database.models) == 3
    sources = {o.source for o in database.image_objects.values()}
    assert sources == {"render", "photo"}
    assert "shipped database:" in result.stdout
    # The image objects come as arrays too, made by the same build from its image_objects.json.
    manifest = json.loads((out / "manifest.json").read_text())
    assert (out / manifest["arrays"]["image_objects"]["file"]).is_file()
    assert "lab" in next(iter(database.image_objects.values())).palette.__dict__  # loaded from the arrays
    # A rerun finds everything cached and gives the same database.
    again = subprocess.run(command, capture_output=True, text=True, timeout=1800, cwd=ROOT)
    assert again.returncode == 0, again.stderr[-3000:]
    assert Database.load(out).image_objects.keys() == database.image_objects.keys()
