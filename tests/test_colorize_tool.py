"""tools/colorize.py, the headless "colorize by image", run as users run it (plain Python with bpy)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("bpy")

ROOT = Path(__file__).resolve().parents[1]
TOOL = ROOT / "tools" / "colorize.py"
SOFA = ROOT / "samples" / "room" / "models" / "sofa2" / "sofa2.obj"
IMAGE_OBJECTS = json.loads((ROOT / "database" / "image_objects.json").read_text())["image_objects"]


def run(*args):
    return subprocess.run([sys.executable, str(TOOL), *map(str, args)], capture_output=True, text=True, timeout=300)


def test_colorizes_a_model_after_an_image_object_and_reports_every_part(tmp_path):
    image = next(o for o in IMAGE_OBJECTS if o["category"] == "sofa" and len(o["parts"]) >= 2)
    out = run("--model", SOFA, "--category", "sofa", "--image-object", image["id"], "--json",
              "--save", tmp_path / "sofa.blend")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout.strip().splitlines()[-1])
    (name, obj), = report["objects"].items()
    assert obj["image_object"] == image["id"]
    assert [p["roles"] for p in obj["parts"]] == [p["roles"] for p in image["parts"]]
    for part, reference in zip(obj["parts"], image["parts"]):
        assert part["reference_palette"] == reference["palette"]["colors"]
        if part["swatch"]:
            distances = [a["distance"] for a in part["alternatives"]]
            assert part["distance"] == min(distances) and distances == sorted(distances)
    assert (tmp_path / "sofa.blend").is_file()


def test_a_photo_without_an_object_and_unknown_references_are_refused_with_exit_2(tmp_path):
    from PIL import Image

    blank = tmp_path / "blank.png"
    Image.fromarray(np.full((64, 64, 3), 200, np.uint8)).save(blank)
    cases = [
        (["--model", SOFA, "--category", "sofa", "--photo", blank], "object"),
        (["--model", SOFA, "--category", "sofa", "--image-object", "nope"], "no image object"),
        (["--model", tmp_path / "missing.obj", "--category", "sofa", "--image-object", "x"], "no such model"),
        (["--blend", tmp_path / "missing.blend", "--scene-record", "x"], "no such .blend"),
    ]
    for args, message in cases:
        out = run(*args)
        assert out.returncode == 2, (args, out.stderr[-500:])
        assert "error:" in out.stderr and message in out.stderr.lower(), out.stderr[-500:]
