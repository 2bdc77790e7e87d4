"""Damaged inputs: truncated, zero-byte and mislabelled images (theme image, photo, swatch image), meshes
(.obj, .glb, .blend, scene .json) and job lists, through the operators and the commands.

A damaged file is refused by what its decoder says (one message; a command: one `error:` line, exit 2)
and changes nothing; a mislabelled but whole file is read by what it holds. Sizes in messages are the
user's file's.
"""

import json
import shutil

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from scene_state import PHOTOS, ROOM, ROOT, SOFA_OBJ, build_room, files_state, only, scene_state  # noqa: E402

pytestmark = pytest.mark.blender

PHOTO = PHOTOS / "000000000110.jpg"
SOFA_GLB = ROOT.parent / "shared" / "data" / "models" / "kenney_furniture_kit" / "loungeSofa.glb"
BEDROOM = ROOT / "samples" / "scenes" / "bedroom" / "scene.json"


def _png_of_photo(path):
    from PIL import Image

    with Image.open(PHOTO) as photo:
        photo.save(path)
    return path


def _image(tmp_path, damage):
    """A copy of a real room photo, damaged as named."""
    if damage == "truncated JPEG":
        path = tmp_path / "photo.jpg"
        data = PHOTO.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif damage == "truncated PNG":
        path = _png_of_photo(tmp_path / "full.png").with_name("photo.png")
        data = (tmp_path / "full.png").read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif damage == "zero bytes":
        path = tmp_path / "photo.jpg"
        path.write_bytes(b"")
    elif damage == "text named .jpg":
        path = tmp_path / "photo.jpg"
        path.write_text("a photo of my sofa, honestly")
    elif damage == "JPEG named .png":
        path = tmp_path / "photo.png"
        shutil.copy(PHOTO, path)
    elif damage == "4000x3 strip":
        from PIL import Image

        path = tmp_path / "strip.png"
        Image.fromarray(np.full((3, 4000, 3), 120, np.uint8)).save(path)
    else:
        raise ValueError(damage)
    return path


IMAGE_REFUSALS = {
    "truncated JPEG": "is damaged, the decoder says: Corrupt JPEG data",
    "truncated PNG": "is not an image Blender can read",
    "zero bytes": "is an empty file \\(0 bytes\\)",
    "text named .jpg": "is not an image Blender can read",
}


# --- images ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("damage", list(IMAGE_REFUSALS))
def test_a_damaged_theme_image_is_refused_and_changes_nothing(empty_scene, tmp_path, damage):
    build_room()
    path = _image(tmp_path, damage)
    before = scene_state()
    with pytest.raises(RuntimeError, match=f"photo\\.(jpg|png) {IMAGE_REFUSALS[damage]}"):
        bpy.ops.fcol.theme_from_image(filepath=str(path))
    assert scene_state() == before


def test_a_mislabelled_but_whole_theme_image_is_read_by_what_it_holds(empty_scene, tmp_path):
    build_room()
    assert bpy.ops.fcol.theme_from_image(filepath=str(_image(tmp_path, "JPEG named .png"))) == {"FINISHED"}
    mislabelled = bpy.context.scene.fcol.theme()
    assert bpy.ops.fcol.theme_from_image(filepath=str(PHOTO)) == {"FINISHED"}
    assert np.allclose(bpy.context.scene.fcol.theme(), mislabelled)
    assert not [i for i in bpy.data.images if "photo" in i.name]


@pytest.mark.parametrize("damage", ["truncated JPEG", "zero bytes"])
def test_a_damaged_photo_is_refused_by_the_operator_and_changes_nothing(empty_scene, tmp_path, damage):
    room = build_room()
    only(room["Sofa"])
    before = scene_state()
    with pytest.raises(RuntimeError, match=IMAGE_REFUSALS[damage]):
        bpy.ops.fcol.colorize_from_photo(filepath=str(_image(tmp_path, damage)))
    assert scene_state() == before


def _colorize(capfd, *argv):
    from furniture_colorizer import cli

    code = cli.HANDLERS["fcol_colorize"]([str(a) for a in argv])
    out, err = capfd.readouterr()
    return code, out, err


def _refused(code, out, err, message):
    """Exit 2 and one `error:` line, the last, matching `message`; no traceback and no result printed (an
    importer's own report of the failure may show on stdout, as Blender prints it)."""
    import re

    assert code == 2, err
    assert "Traceback" not in out + err and not out.lstrip().startswith("{"), out + err
    (line,) = [x for x in out.splitlines() + err.splitlines() if x.startswith("error:")]
    assert err.rstrip().endswith(line) and re.search(message, line), err


@pytest.mark.parametrize("damage, message", [
    ("truncated JPEG", IMAGE_REFUSALS["truncated JPEG"]),
    ("zero bytes", IMAGE_REFUSALS["zero bytes"]),
    ("4000x3 strip", "strip.png is 4000x3 pixels: too narrow"),  # the file's size, not the downscaled 1024x1
])
def test_a_damaged_photo_is_refused_by_the_command(addon, capfd, tmp_path, damage, message):
    path = _image(tmp_path, damage)
    _refused(*_colorize(capfd, "--model", SOFA_OBJ, "--category", "sofa", "--photo", path), message)


def test_a_truncated_swatch_image_stops_retexture_before_any_write(empty_scene, tmp_path):
    library = tmp_path / "textures"
    shutil.copytree(ROOT / "database" / "textures", library)
    bpy.context.scene.fcol.library_path = str(library)
    room = build_room()
    only(*room.values())
    for image in (library / "images").iterdir():  # every swatch, so the one the plan picks is damaged
        data = image.read_bytes()
        image.write_bytes(data[: len(data) * 2 // 3])
    before = scene_state()
    with pytest.raises(RuntimeError, match="swatch image .* cannot be read .*(Corrupt|error|Premature)"):
        bpy.ops.fcol.retexture_by_theme()
    assert scene_state() == before


# --- meshes and scenes -----------------------------------------------------------------------------

def _model(tmp_path, damage):
    if damage == "zero-byte .obj":
        path = tmp_path / "sofa.obj"
        path.write_bytes(b"")
    elif damage == "binary named .obj":
        path = tmp_path / "sofa.obj"
        path.write_bytes(np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8).tobytes())
    elif damage == "truncated .glb":
        path = tmp_path / "sofa.glb"
        data = SOFA_GLB.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif damage == "text named .glb":
        path = tmp_path / "sofa.glb"
        path.write_text("v 0 0 0\n")
    else:
        raise ValueError(damage)
    return path


@pytest.mark.parametrize("damage, message", [
    ("zero-byte .obj", "sofa.obj holds no faces"),
    ("binary named .obj", "sofa.obj holds no faces"),
    ("truncated .glb", "sofa.glb cannot be imported"),
    ("text named .glb", "sofa.glb cannot be imported"),
])
def test_a_damaged_model_is_refused_by_the_command(addon, capfd, tmp_path, damage, message):
    path = _model(tmp_path, damage)
    _refused(*_colorize(capfd, "--model", path, "--category", "sofa", "--image-object", "x"), message)


def test_a_truncated_obj_colorizes_what_it_holds(addon, capfd, tmp_path):
    path = tmp_path / "sofa2.obj"
    text = SOFA_OBJ.read_text(errors="replace")
    path.write_text(text[: len(text) * 9 // 10].rsplit("\n", 1)[0][:-3])  # cut in the middle of a face line
    shutil.copy(SOFA_OBJ.with_suffix(".mtl"), tmp_path)
    from scene_state import sofa_image

    code, out, err = _colorize(capfd, "--model", path, "--category", "sofa", "--image-object", sofa_image().id,
                               "--json")
    assert code == 0 and "Traceback" not in err, err
    assert json.loads(out)["changed"] == ["sofa2"]


def _scene_file(tmp_path, damage):
    if damage == "zero-byte .blend":
        path = tmp_path / "room.blend"
        path.write_bytes(b"")
    elif damage == "truncated .blend":
        bpy.ops.wm.read_factory_settings(use_empty=True)
        build_room()
        path = tmp_path / "room.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif damage == "text named .blend":
        path = tmp_path / "room.blend"
        path.write_text("my room")
    elif damage == "truncated scene .json":
        path = tmp_path / "room.json"
        text = ROOM.read_text()
        path.write_text(text[: len(text) // 2])
    elif damage == "binary scene .json":
        path = tmp_path / "room.json"
        path.write_bytes(bytes(range(256)) * 8)
    else:
        raise ValueError(damage)
    return path


@pytest.mark.parametrize("damage, message", [
    ("zero-byte .blend", "room.blend cannot be opened"),
    ("truncated .blend", "room.blend cannot be opened"),
    ("text named .blend", "room.blend cannot be opened"),
    ("truncated scene .json", "room.json is not a usable scene description: .*not valid JSON"),
    ("binary scene .json", "room.json is not a usable scene description: .*not valid JSON"),
])
def test_a_damaged_scene_file_is_refused_by_the_command(addon, capfd, tmp_path, damage, message):
    path = _scene_file(tmp_path, damage)
    capfd.readouterr()
    option = "--blend" if path.suffix == ".blend" else "--room"
    _refused(*_colorize(capfd, option, path, "--scene-record", "x"), message)


# --- job lists -------------------------------------------------------------------------------------

def _batch(capfd, *argv):
    from furniture_colorizer import cli

    code = cli.HANDLERS["fcol_batch"]([str(a) for a in argv])
    out, err = capfd.readouterr()
    return code, out, err


@pytest.mark.parametrize("content, message", [
    (b"", "is empty \\(0 bytes\\): no jobs"),
    (b"\n \n", "is empty \\(3 bytes\\)"),
    (bytes(range(128, 256)) * 4, "is not text \\(byte 0 of 512 is not UTF-8\\)"),
])
def test_an_empty_or_binary_job_list_is_refused(addon, capfd, tmp_path, content, message):
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_bytes(content)
    out = tmp_path / "out"
    out.mkdir()
    _refused(*_batch(capfd, jobs, "--out", out, "--theme", "ncp-001"), f"{jobs} {message}")
    assert files_state(out) == {}


def test_a_job_list_cut_short_records_its_last_line_as_failed(addon, capfd, tmp_path):
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text(json.dumps({"scene": str(BEDROOM), "mode": "recommend", "theme": "ncp-001"})[:30])
    out = tmp_path / "out"
    code, _, err = _batch(capfd, jobs, "--out", out)
    assert code == 1 and "Traceback" not in err, err
    (line,) = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    assert line["status"] == "failed" and line["error"].startswith("jobs.jsonl line 1: broken job line")


def test_a_job_naming_a_damaged_scene_fails_with_the_reason(addon, capfd, tmp_path):
    scene = tmp_path / "broken" / "scene.json"
    scene.parent.mkdir()
    scene.write_bytes(b"")
    out = tmp_path / "out"
    code, _, err = _batch(capfd, scene, "--out", out, "--theme", "ncp-001")
    assert code == 1 and "Traceback" not in err, err
    (line,) = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    assert line["status"] == "failed" and "not a usable scene description" in line["error"], line
    assert sorted(files_state(out)) == ["results.jsonl", "results.jsonl.lock"]
