"""fcol_list: the preset themes, image objects, scene records and categories, as text or one JSON object."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RUN = ROOT / "cli" / "run.py"
DATABASE = ROOT / "database"

# The command as Blender-less code runs it: bpy cannot be imported at all.
WITHOUT_BPY = """
import sys
sys.modules['bpy'] = None
sys.modules['mathutils'] = None
import dev
from furniture_colorizer import cli
sys.exit(cli.HANDLERS['fcol_list'](sys.argv[1:]))
"""


def fcol_list(*args, with_blender=False):
    command = [sys.executable, str(RUN), "fcol_list"] if with_blender else [sys.executable, "-c", WITHOUT_BPY]
    return subprocess.run(command + [str(a) for a in args], capture_output=True, text=True, timeout=120, cwd=ROOT)


def records(name: str, key: str) -> list:
    return json.loads((DATABASE / name).read_text())[key]


def test_json_lists_every_theme_image_object_scene_record_and_category_without_blender():
    from furniture_colorizer.core import roles

    proc = fcol_list("--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    presets = json.loads((DATABASE / "themes" / "presets.json").read_text())["themes"]
    assert [t["id"] for t in out["themes"]] == [t["id"] for t in presets] and len(out["themes"]) == 100
    assert out["themes"][0] == {"id": "ncp-001", "name": "Palette 1",
                                "colors": ["#69D2E7", "#A7DBD8", "#E0E4CC", "#F38630", "#FA6900"]}
    assert [o["id"] for o in out["image_objects"]] == [o["id"] for o in records("image_objects.json", "image_objects")]
    assert [r["id"] for r in out["scene_records"]] == [r["id"] for r in records("scene_records.json", "scene_records")]
    assert [c["id"] for c in out["categories"]] == list(roles.NAMES)
    sofa = next(c for c in out["categories"] if c["id"] == "sofa")
    assert sofa["roles"][0] == "frame" and not sofa["surface"]
    assert sofa["image_objects"] == sum(o["category"] == "sofa" for o in out["image_objects"]) > 0
    record = out["scene_records"][0]
    by_id = {o["id"]: o for o in out["image_objects"]}
    assert record["categories"] == sorted({by_id[i]["category"] for i in record["objects"]})


def test_one_kind_and_a_category_narrow_the_list():
    proc = fcol_list("image-objects", "scene-records", "--category", "sofa", "--source", "photo", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert set(out) == {"ok", "database", "image_objects", "scene_records"}
    assert out["image_objects"] and all(o["category"] == "sofa" and o["source"] == "photo"
                                        for o in out["image_objects"])
    listed = {o["id"] for o in out["image_objects"]}
    assert out["scene_records"] and all(listed.intersection(r["objects"]) for r in out["scene_records"])
    assert len(out["scene_records"]) < len(records("scene_records.json", "scene_records"))


def test_text_has_a_heading_per_kind_and_an_item_a_line():
    proc = fcol_list("themes", "categories")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == "themes (100), for --theme:"
    assert lines[1].split()[:2] == ["ncp-001", "#69D2E7"]
    assert "categories (18), for --category:" in lines and len(lines) == 1 + 100 + 1 + 18
    assert any(line.split()[0] == "wall" and "room surface" in line for line in lines[102:])


def test_a_bad_kind_or_database_is_one_error_line_and_exit_2(tmp_path):
    for args, message in ((["chairs"], "unknown list 'chairs'"),
                          (["--category", "spaceship"], "invalid choice: 'spaceship'"),
                          (["image-objects", "--database", tmp_path], "manifest.json")):
        proc = fcol_list(*args)
        assert proc.returncode == 2 and proc.stdout == "", proc.stderr
        assert len(proc.stderr.splitlines()) == 1 and proc.stderr.startswith("error:") and message in proc.stderr


@pytest.mark.blender
def test_run_py_runs_it_like_the_other_commands():
    pytest.importorskip("bpy")
    proc = fcol_list("themes", "--json", with_blender=True)
    assert proc.returncode == 0, proc.stderr
    assert len(json.loads(proc.stdout)["themes"]) == 100
