"""fcol_colorize --photo on the command line: --confirm (--use-anyway), --box, and what the result says of the fit.

The photos: a render of the sample living room made here by fcol_colorize
--render (the issue's case: a whole room read as a sofa photo), a render of
the sample bookcase alone (an object inside its photo), and a real product
photo beside the repository where the other photo tests use them.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("bpy")

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[1]
RUN = ROOT / "cli" / "run.py"
ROOM = ROOT / "samples" / "room" / "room.json"
LIVING = ROOT / "samples" / "scenes" / "living_room" / "scene.json"
SOFA = ROOT / "samples" / "room" / "models" / "sofa2" / "sofa2.obj"
BOOKCASE = ROOT / "samples" / "room" / "models" / "bookcase" / "bookcase.obj"
POANG = ROOT.parent / "shared" / "data" / "photos" / "ikea" / "images" / "00000268_001.jpg"  # arms apart from the seat
ARMCHAIR = ROOT / "samples" / "room" / "models" / "modernArmchair" / "modernArmchair.obj"
ARMCHAIRS = ("145", "112", "105", "50")  # where the two armchairs are in the living room's render: no lamp's outline


def colorize(*args, timeout=240):
    return subprocess.run([sys.executable, str(RUN), "fcol_colorize", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT)


def first_image_object(category: str) -> str:
    proc = subprocess.run([sys.executable, str(RUN), "fcol_list", "image-objects", "--category", category,
                           "--source", "render", "--json"], capture_output=True, text=True, timeout=120, cwd=ROOT)
    return json.loads(proc.stdout)["image_objects"][0]["id"]


@pytest.fixture(scope="module")
def photos(tmp_path_factory):
    """{"room": the living room from its camera, "bookcase": the sample bookcase alone}, rendered by the command."""
    folder = tmp_path_factory.mktemp("photos")
    made = {"room": folder / "living_room.png", "bookcase": folder / "bookcase.png"}
    for scene, category, size, path in ((["--room", LIVING], "sofa", ("320", "264"), made["room"]),
                                        (["--model", BOOKCASE], "bookcase", ("160", "160"), made["bookcase"])):
        proc = colorize(*scene, "--category", category, "--image-object", first_image_object(category),
                        "--render", path, "--resolution", *size, "--render-samples", "4")
        assert proc.returncode == 0 and path.is_file(), proc.stderr[-2000:]
    return made


def notices(out: dict) -> dict:
    return {n["kind"]: n["text"] for n in out["notices"]}


def test_a_fit_under_the_threshold_is_refused_and_colorized_with_confirm_saying_so(photos, tmp_path):
    refused = colorize("--room", ROOM, "--category", "lamp", "--photo", photos["room"], "--box", *ARMCHAIRS,
                       "--save", tmp_path / "refused.blend")
    assert refused.returncode == 2 and refused.stdout == ""
    error = [line for line in refused.stderr.splitlines() if line.startswith("error:")]
    assert len(error) == 1 and "poorly" in error[0] and "--confirm" in error[0]
    assert not (tmp_path / "refused.blend").exists()
    for flag in ("--confirm", "--use-anyway"):
        proc = colorize("--room", ROOM, "--category", "lamp", "--photo", photos["room"], "--box", *ARMCHAIRS,
                        flag, "--json")
        assert proc.returncode == 0, proc.stderr[-2000:]
        out = json.loads(proc.stdout)
        assert out["changed"] == ["Lamp"] and out["data"]["confirmed"] is True
        assert out["data"]["box"] == [145, 112, 250, 162]  # X Y W H as the corners the app takes
        lamp = out["data"]["aligned"]["Lamp"]
        assert lamp["iou"] < 0.6 and lamp["fit_good"] is False
        assert "used as confirmed" in notices(out)["low_confidence"] and "not a sure fit" in out["message"]
    text = colorize("--room", ROOM, "--category", "lamp", "--photo", photos["room"], "--box", *ARMCHAIRS,
                    "--confirm")
    assert text.returncode == 0 and "note: Lamp's outline fits the photo's object poorly" in text.stdout


def test_a_room_render_read_as_a_sofa_is_not_a_good_fit_and_says_why(photos):
    proc = colorize("--model", SOFA, "--category", "sofa", "--photo", photos["room"], "--json")
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout)
    sofa = out["data"]["aligned"]["sofa2"]
    assert sofa["iou"] > 0.6  # the outline search alone takes the room for a sofa ...
    assert sofa["fit_good"] is False and {"left", "right"} <= set(sofa["touches_edges"])  # ... the edge check not
    assert "not a sure fit" in out["message"]
    text = notices(out)["touches_edge"]
    assert "runs along the photo's" in text and "give a box around the object" in text


def test_an_object_inside_its_photo_is_a_good_fit_without_notices(photos):
    proc = colorize("--model", BOOKCASE, "--category", "bookcase", "--photo", photos["bookcase"], "--json")
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout)
    data = out["data"]["aligned"]["bookcase"]
    assert data["fit_good"] is True and data["touches_edges"] == [] and out["data"]["pieces"] == 1
    assert not {"touches_edge", "several_pieces", "low_confidence"} & set(notices(out))
    assert "not a sure fit" not in out["message"] and out["data"]["confirmed"] is False


@pytest.mark.parametrize("box, message", [
    (("300", "10", "50", "50"), "reaches outside the 320x264 photo"),
    (("0", "0", "0", "40"), "--box: the width and height must be at least 1"),
    (("-1", "0", "10", "40"), "--box: -1 is less than 0"),
])
def test_a_bad_box_is_one_error_line_and_changes_nothing(photos, tmp_path, box, message):
    proc = colorize("--model", SOFA, "--category", "sofa", "--photo", photos["room"], "--box", *box,
                    "--save", tmp_path / "out.blend")
    assert proc.returncode == 2 and proc.stdout == ""
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and message in errors[0], proc.stderr[-2000:]
    assert not (tmp_path / "out.blend").exists()


def test_confirm_and_box_need_a_photo():
    for extra, message in ((["--confirm"], "--confirm needs --photo"), (["--box", "1", "1", "5", "5"],
                                                                       "--box needs --photo")):
        proc = colorize("--model", SOFA, "--category", "sofa", "--image-object", "x", *extra)
        assert proc.returncode == 2 and message in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.skipif(not POANG.is_file(), reason="the research photos are not beside the repository")
def test_a_photo_whose_object_is_in_pieces_says_so_unless_a_box_is_given():
    proc = colorize("--model", ARMCHAIR, "--category", "armchair", "--photo", POANG, "--confirm", "--json")
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout)
    assert out["data"]["pieces"] >= 2 and "separate pieces" in notices(out)["several_pieces"]
    boxed = colorize("--model", ARMCHAIR, "--category", "armchair", "--photo", POANG, "--confirm", "--json",
                     "--box", "0", "0", "364", "501")
    assert boxed.returncode == 0, boxed.stderr[-2000:]
    assert "several_pieces" not in notices(json.loads(boxed.stdout))
