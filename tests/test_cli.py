"""The headless commands (cli/): registration, argument checks, model units, clean JSON, the installed zip."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("bpy")

ROOT = Path(__file__).resolve().parents[1]
RUN = ROOT / "cli" / "run.py"
SOFA = ROOT / "samples" / "room" / "models" / "sofa2" / "sofa2.obj"
WARDROBE_DIR = ROOT / "samples" / "scenes" / "models" / "wardrobeWithSlidingDoors"
WARDROBE_IMAGE = "render-sh3d-blendswap-cc0-wardrobeWithSlidingDoors-v0"
BEDROOM = ROOT / "samples" / "scenes" / "bedroom" / "scene.json"
COMMANDS = {"fcol_colorize", "fcol_recommend", "fcol_batch", "fcol_segment", "fcol_list"}

pytestmark = pytest.mark.blender


def run_py(*args, timeout=180):
    return subprocess.run([sys.executable, str(RUN), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


def metres_z_up_copy(folder: Path) -> Path:
    """The wardrobe as a metres, Z-up OBJ (what Blender's own OBJ export writes), beside its materials."""
    shutil.copytree(WARDROBE_DIR, folder)
    source = folder / "wardrobeWithSlidingDoors.obj"
    lines = []
    for line in source.read_text(errors="replace").splitlines():
        if line.startswith(("v ", "vn ")):
            tag, x, y, z = line.split()[:4]
            scale = 0.01 if tag == "v" else 1.0
            # Blender reads Y-up (x, y, z) as (x, -z, y): that is the Z-up file of the same object.
            line = f"{tag} {float(x) * scale:.6f} {-float(z) * scale:.6f} {float(y) * scale:.6f}"
        lines.append(line)
    target = folder / "wardrobe_m_zup.obj"
    target.write_text("\n".join(lines) + "\n")
    return target


def test_every_command_is_registered_with_blender(addon):
    from furniture_colorizer import cli

    assert set(cli.HANDLERS) == COMMANDS
    assert cli._handles == []  # the bpy module: no `-c` to serve, so nothing is registered
    # What Blender's binary does at register, in a process of its own: Blender reports the block
    # each registration leaves when that process exits, which must not end this one's output.
    script = ("import dev, bpy; from furniture_colorizer import cli; cli.register_commands(); "
              "print(len(cli._handles)); cli.unregister(); print(len(cli._handles))")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    counts = [line for line in proc.stdout.splitlines() if line.isdigit()]  # the leak report is there too
    assert counts == [str(len(COMMANDS)), "0"]  # one handle each, all removed again


@pytest.mark.parametrize("argv, message", [
    (["--model", SOFA, "--category", "spaceship", "--image-object", "x"], "unknown category 'spaceship'"),
    (["--model", SOFA, "--category", "wall", "--image-object", "x"], "'wall' is a room surface, not furniture"),
    (["--room", BEDROOM, "--category", "floor", "--image-object", "x"], "'floor' is a room surface"),
    (["--model", SOFA, "--category", "sofa", "--image-object", "x", "--render", "x.png", "--resolution", "0", "0"],
     "--resolution: 0 is less than 1"),
    (["--model", SOFA, "--category", "sofa", "--image-object", "x", "--seed", "-1"], "--seed: -1 is less than 0"),
])
def test_a_bad_argument_is_one_error_line_and_exit_2(addon, capfd, argv, message):
    from furniture_colorizer import cli

    assert cli.HANDLERS["fcol_colorize"]([str(a) for a in argv]) == 2
    out, err = capfd.readouterr()
    assert out == ""
    assert len(err.splitlines()) == 1 and err.startswith("error:") and message in err, err


def test_bad_batch_and_segment_arguments_are_refused_the_same_way(addon, capfd, tmp_path):
    from furniture_colorizer import cli

    assert cli.HANDLERS["fcol_batch"]([str(BEDROOM), "--out", str(tmp_path), "--resolution", "0", "0"]) == 2
    assert cli.HANDLERS["fcol_segment"]([str(SOFA), "--category", "wall"]) == 2
    assert cli.HANDLERS["fcol_recommend"]([str(BEDROOM), "--theme", "ncp-001", "--samples", "0"]) == 2
    out, err = capfd.readouterr()
    assert out == "" and len(err.splitlines()) == 3 and all(line.startswith("error:") for line in err.splitlines())
    assert not (tmp_path / "results.jsonl").exists()


def test_a_model_in_centimetres_y_up_and_in_metres_z_up_stands_at_the_same_real_size(addon, tmp_path):
    from furniture_colorizer.cli import scene

    cm_y = scene.load(WARDROBE_DIR / "wardrobeWithSlidingDoors.obj", category="wardrobe")
    cm_dims = tuple(cm_y.objects[0].dimensions)
    m_z = scene.load(metres_z_up_copy(tmp_path / "wardrobe"), category="wardrobe")
    m_dims = tuple(m_z.objects[0].dimensions)
    assert (cm_y.units.unit, cm_y.units.up) == ("cm", "y")
    assert (m_z.units.unit, m_z.units.up) == ("m", "z")
    assert m_dims == pytest.approx(cm_dims, abs=1e-3)
    assert m_dims == pytest.approx((1.519, 0.641, 2.364), abs=0.01)  # 2.36 m tall, not 2.4 cm
    low = min((m_z.objects[0].matrix_world @ v.co).z for v in m_z.objects[0].data.vertices)
    assert low == pytest.approx(0.0, abs=1e-6)  # standing on the ground


def test_colorize_reports_the_unit_it_assumed_and_prints_only_json(addon, capfd, tmp_path):
    from furniture_colorizer import cli

    model = metres_z_up_copy(tmp_path / "wardrobe")
    code = cli.HANDLERS["fcol_colorize"](["--model", str(model), "--category", "wardrobe",
                                          "--image-object", WARDROBE_IMAGE, "--json"])
    out, err = capfd.readouterr()
    assert code == 0, err
    report = json.loads(out)
    assert report["action"] == "colorize_by_image" and report["changed"] == ["wardrobe_m_zup"]
    units = report["scene"]["units"]
    assert (units["unit"], units["up"], units["source"]) == ("m", "z", "size")
    assert report["reports"]["wardrobe_m_zup"]["image_object"] == WARDROBE_IMAGE


def test_stdout_stays_json_while_blender_prints_its_own_lines(tmp_path):
    proc = run_py("fcol_colorize", "--model", SOFA, "--category", "sofa", "--image-object",
                  "render-sh3d-blendswap-cc0-couch-v0", "--json", "--render", tmp_path / "sofa.png",
                  "--resolution", "16", "16", "--render-samples", "1", "--save", tmp_path / "sofa.blend")
    assert proc.returncode == 0, proc.stderr[-2000:]
    report = json.loads(proc.stdout)  # the whole of stdout, nothing else on it
    assert Path(report["render"]).is_file() and Path(report["saved"]).is_file()
    assert "OBJ import" in proc.stderr  # Blender's own lines went to stderr


def test_run_py_names_its_commands_and_refuses_an_unknown_one():
    proc = run_py("fcol_paint")
    assert proc.returncode == 2 and "unknown command 'fcol_paint'" in proc.stderr
    assert all(c in proc.stderr for c in COMMANDS)
    proc = run_py("fcol-segment", SOFA, "--category", "sofa", "--json")  # the hyphen spelling works too
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert json.loads(proc.stdout)["category"] == "sofa"


# --- the installed extension ---------------------------------------------------------------------------------

# Runs in a fresh Blender whose user resources are a tmp folder. argv: the zip, the scene, the output folder.
INSTALLED = r'''
import importlib, json, sys
import bpy

zip_path, scene, out = sys.argv[1:4]
result = {"install": sorted(bpy.ops.extensions.package_install_files(
    filepath=zip_path, repo="user_default", enable_on_install=True))}
addon = importlib.import_module("bl_ext.user_default.furniture_colorizer")
cli = importlib.import_module(addon.__name__ + ".cli")
result["addon_file"] = addon.__file__
result["handles"] = len(cli._handles)  # none under the bpy module: it has no `-c`
cli.register_commands()  # what enabling it in Blender's binary does
result["handles_registered"] = len(cli._handles)
# What `blender -b -c fcol_batch ARGS` calls: the registered handler, with the arguments after the id.
argv = [scene, scene, "--mode", "recommend", "--theme", "ncp-001", "--seed", "1", "--out", out, "--json"]
result["code"] = cli.HANDLERS["fcol_batch"](argv)
result["enabled_after"] = addon.__name__ in bpy.context.preferences.addons
result["code_again"] = cli.HANDLERS["fcol_batch"](argv)
result["list_code"] = cli.HANDLERS["fcol_list"](["themes", "categories", "--json"])
print("RESULT " + json.dumps(result))
'''

STAGE_SKIP = {".git", ".cache", ".pytest_cache", "dist", "out", "wheels", "__pycache__", "tests", "docs", "reports",
              "samples", "dev", "tools"}


def test_the_installed_zip_runs_a_batch_through_its_registered_command(tmp_path):
    """The add-on zip (as `make zip` builds it) installed into a fresh user repository, then fcol_batch."""
    import importlib.util

    stage = tmp_path / "stage"
    shutil.copytree(ROOT, stage, ignore=lambda folder, names: {
        n for n in names if n in STAGE_SKIP or n.startswith(".venv")} if Path(folder) == ROOT else
        {n for n in names if n == "__pycache__"})
    bpy_dir = Path(next(iter(importlib.util.find_spec("bpy").submodule_search_locations)))
    blender_ext = sorted(bpy_dir.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))[-1]
    (tmp_path / "dist").mkdir()
    build = subprocess.run([sys.executable, str(blender_ext), "build", "--source-dir", str(stage),
                            "--output-dir", str(tmp_path / "dist")], capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    (archive,) = (tmp_path / "dist").glob("furniture_colorizer-*.zip")

    user, out = tmp_path / "blender-user", tmp_path / "out"
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(user), PYTHONNOUSERSITE="1")
    for name in ("BLENDER_USER_CONFIG", "BLENDER_USER_SCRIPTS", "BLENDER_USER_EXTENSIONS", "PYTHONPATH"):
        env.pop(name, None)
    proc = subprocess.run([sys.executable, "-c", INSTALLED, str(archive), str(BEDROOM), str(out)],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("RESULT ")]
    assert proc.returncode == 0 and lines, proc.stdout[-3000:] + proc.stderr[-3000:]
    result = json.loads(lines[-1][len("RESULT "):])
    installed = user / "extensions" / "user_default" / "furniture_colorizer"
    assert result["install"] == ["FINISHED"] and Path(result["addon_file"]) == installed / "__init__.py"
    assert result["handles"] == 0 and result["handles_registered"] == len(COMMANDS)
    assert result["code"] == 0 and result["code_again"] == 0, proc.stderr[-3000:]
    assert result["enabled_after"]  # loading scenes did not disable the extension
    printed = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    summaries = [s for s in printed if "done" in s]
    assert [(s["done"], s["skipped"]) for s in summaries] == [(1, 0), (0, 1)]  # the same scene twice is one job
    (listed,) = [s for s in printed if "themes" in s]  # fcol_list, from the installed copy's own database
    assert result["list_code"] == 0 and len(listed["themes"]) == 100 and len(listed["categories"]) == 18
    assert Path(listed["database"]) == installed / "database"
    records = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert len(records) == 1 and records[0]["status"] == "ok" and records[0]["seed"] == 1
    assert Path(records[0]["outputs"]["blend"]).is_file()


def test_recommend_applies_the_ranked_sample_asked_for_and_prints_json(addon, capfd):
    from furniture_colorizer import cli

    code = cli.HANDLERS["fcol_recommend"]([str(BEDROOM), "--theme", "#264653, #2A9D8F;#E9C46A #F4A261 #E76F51",
                                           "--samples", "2", "--apply", "2", "--seed", "1", "--json"])
    out, err = capfd.readouterr()
    assert code == 0, err
    report = json.loads(out)
    assert report["action"] == "recommend" and report["data"]["applied"] == 1
    assert len(report["data"]["samples"]) == 2 and "Applied sample 2 of 2" in report["message"]
    assert report["scene"]["source"] == str(BEDROOM) and report["changed"]


def test_a_theme_is_core_palettes_hex_codes_a_list_of_them_or_a_preset(addon):
    from furniture_colorizer.cli.theme import theme_colors
    from furniture_colorizer.core.errors import ColorizerError

    typed = theme_colors("#264653 #2A9D8F,#E9C46A; #F4A261  e76f51")[0]
    assert typed == theme_colors(["#264653", "#2A9D8F", "#E9C46A", "#F4A261", "#E76F51"])[0]
    assert typed[0] == pytest.approx((0x26 / 255, 0x46 / 255, 0x53 / 255))
    preset, given = theme_colors("ncp-001")
    assert len(preset) == 5 and given.startswith("ncp-001 (#")
    for bad in ("#264653 #2A9D8F", "ncp-999", "", ["#264653", 7]):
        with pytest.raises(ColorizerError):
            theme_colors(bad)


@pytest.mark.parametrize("value", ["1.5", "-0.1", "nan", "strong"])
def test_a_theme_strength_outside_0_1_is_one_error_line_and_exit_2(addon, capfd, tmp_path, value):
    from furniture_colorizer import cli

    assert cli.HANDLERS["fcol_recommend"]([str(BEDROOM), "--theme", "ncp-001", "--theme-strength", value]) == 2
    assert cli.HANDLERS["fcol_batch"]([str(BEDROOM), "--out", str(tmp_path), "--theme", "ncp-001",
                                       "--theme-strength", value]) == 2
    out, err = capfd.readouterr()
    lines = err.splitlines()
    assert out == "" and len(lines) == 2, err
    assert all(line.startswith("error:") and "--theme-strength" in line and "0 to 1" in line for line in lines), err
    assert not (tmp_path / "results.jsonl").exists()


def test_the_theme_strength_reaches_the_recommendation(addon, capfd):
    from furniture_colorizer import cli
    from furniture_colorizer.cli import batch
    from furniture_colorizer.core.theme_adapt import DEFAULT_STRENGTH

    reports = {}
    for value in ("0", "1"):
        code = cli.HANDLERS["fcol_recommend"]([str(BEDROOM), "--theme", "ncp-001", "--samples", "1",
                                               "--theme-strength", value, "--json"])
        out, err = capfd.readouterr()
        assert code == 0, err
        reports[value] = json.loads(out)["data"]
    assert reports["0"]["theme_strength"] == 0 and reports["0"]["surfaces"] == []  # walls and floor kept
    assert reports["1"]["theme_strength"] == 1 and reports["1"]["surfaces"]        # they took theme colours
    assert batch.options_of({"randomize": False, "seed": 0, "color_space": "lab", "samples": 1,
                             "theme_strength": 0.25}).theme_strength == 0.25
    args = batch.parser().parse_args([str(BEDROOM), "--out", "x"])
    assert batch.defaults(args)["theme_strength"] == DEFAULT_STRENGTH


def test_a_job_lists_theme_strength_is_checked_and_part_of_the_job_key():
    from furniture_colorizer.cli import jobs
    from furniture_colorizer.core.theme_adapt import DEFAULT_STRENGTH

    job = {"scene": str(BEDROOM), "mode": "recommend", "theme": "ncp-001", "seed": 0, "samples": 1,
           "randomize": False, "color_space": "lab", "theme_strength": DEFAULT_STRENGTH}
    assert "theme_strength" in jobs.FIELDS and jobs.problem(job) is None
    # A rerun at another strength is another request, not one already done.
    assert jobs.job_key(job, 0) != jobs.job_key({**job, "theme_strength": 0.0}, 0)
    # The default leaves the key as it was before the option existed.
    assert jobs.job_key(job, 0) == jobs.job_key({k: v for k, v in job.items() if k != "theme_strength"}, 0)
    for bad in (1.5, -0.1, "strong", True):
        assert "theme_strength" in jobs.problem({**job, "theme_strength": bad})


def exported_wardrobe(tmp_path: Path, suffix: str, scale: float = 1.0) -> tuple[Path, tuple, int]:
    """The wardrobe written by Blender's own glTF or FBX exporter (times `scale`), with its size and slots."""
    import bpy
    from furniture_colorizer.cli import scene

    obj = scene.load(WARDROBE_DIR / "wardrobeWithSlidingDoors.obj", category="wardrobe").objects[0]
    dims, slots = tuple(obj.dimensions), len(obj.material_slots)
    obj.scale = (scale,) * 3
    bpy.context.view_layer.update()
    target = tmp_path / f"wardrobe{suffix}"
    with bpy.context.temp_override(selected_objects=[obj], active_object=obj):
        if suffix == ".glb":
            bpy.ops.export_scene.gltf(filepath=str(target), export_format="GLB", use_selection=True)
        else:
            bpy.ops.export_scene.fbx(filepath=str(target), use_selection=True)
    return target, dims, slots


@pytest.mark.parametrize("suffix", [".glb", ".fbx"])
def test_a_gltf_or_fbx_model_stands_at_its_real_size_with_its_material_slots(addon, tmp_path, suffix):
    from furniture_colorizer.cli import scene

    path, dims, slots = exported_wardrobe(tmp_path, suffix)
    loaded = scene.load(path, category="wardrobe")
    (obj,) = loaded.objects
    assert (loaded.units.unit, loaded.units.up) == ("m", "z")
    assert tuple(obj.dimensions) == pytest.approx(dims, abs=0.01)
    assert len(obj.material_slots) == slots > 1  # the designer's materials survive the import
    assert obj.fcol.category == "wardrobe"
    low = min((obj.matrix_world @ v.co).z for v in obj.data.vertices)
    assert low == pytest.approx(0.0, abs=1e-5)


def test_a_centimetre_model_exported_as_metres_is_brought_back_to_its_real_size(addon, tmp_path):
    from furniture_colorizer.cli import scene

    path, dims, _ = exported_wardrobe(tmp_path, ".glb", scale=100.0)  # a 236 m wardrobe, as read
    loaded = scene.load(path, category="wardrobe")
    assert loaded.units.unit == "cm"
    assert tuple(loaded.objects[0].dimensions) == pytest.approx(dims, abs=0.01)


def test_colorize_takes_a_gltf_model_and_refuses_an_unknown_format(addon, tmp_path):
    path, _, _ = exported_wardrobe(tmp_path, ".glb")
    proc = run_py("fcol_colorize", "--model", path, "--category", "wardrobe", "--image-object", WARDROBE_IMAGE,
                  "--json")
    assert proc.returncode == 0, proc.stderr[-2000:]
    report = json.loads(proc.stdout)  # the glTF importer's log lines went to stderr
    assert report["changed"] == ["wardrobe"] and report["scene"]["units"]["unit"] == "m"
    assert "glTF import" in proc.stderr
    stl = tmp_path / "wardrobe.stl"
    stl.write_text("solid x\nendsolid x\n")
    proc = run_py("fcol_colorize", "--model", stl, "--category", "wardrobe", "--image-object", WARDROBE_IMAGE)
    assert proc.returncode == 2
    assert "neither a .blend, a scene .json nor a model (.obj, .glb, .gltf, .fbx)" in proc.stderr
