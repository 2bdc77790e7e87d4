"""Which way a model stands and faces (core/orientation.py), on real models turned every way.

The sample scenes' models are library models (Sweet Home 3D OBJ: centimetres,
Y-up, facing +Z). Each is scaled to a unit box, so the category's usual size
says nothing, and written as an OBJ turned to each of the 24 (up, front)
pairs; what fcol_segment reads of it must be what it reads of the upright
unit-box file: the same orientation (turned back), the same label on every
face. The photo test does the same through fcol_colorize --photo.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from furniture_colorizer.core import obj as objreader
from furniture_colorizer.core import orientation

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "samples" / "scenes" / "models"
RUN = ROOT / "cli" / "run.py"
# Models whose every turn is found (python -m dev.eval.orientation measures the rest of the library).
TURNED = (("sofa2", "sofa"), ("plasticChair", "chair"), ("bed3", "bed"))


def upright_unit_box(name: str) -> tuple:
    """(vertices Z up facing -Y, longest side 1; triangles) of a sample model."""
    mesh = objreader.read_obj(MODELS / name / f"{name}.obj")
    x, y, z = np.asarray(mesh.vertices, dtype=np.float64).T
    v = np.stack([x, -z, y], axis=1)  # Y-up facing +Z -> Z-up facing -Y
    lo, hi = v.min(axis=0), v.max(axis=0)
    return (v - (lo + hi) / 2) / float((hi - lo).max()), mesh.triangles


def write_obj(path: Path, vertices, triangles) -> Path:
    lines = [f"v {a:.9g} {b:.9g} {c:.9g}" for a, b, c in vertices]
    lines += [f"f {i + 1} {j + 1} {k + 1}" for i, j, k in triangles]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def as_file(vertices, up: str, front: str):
    """The upright vertices as a file whose up axis is `up` and front `front` holds them."""
    return vertices @ orientation.rotation(up, front)


def segment(capfd, path: Path, category: str, *extra, json_out: bool = True) -> tuple:
    from furniture_colorizer import cli

    code = cli.HANDLERS["fcol_segment"]([str(path), "--category", category, *(["--json"] if json_out else []),
                                         *map(str, extra)])
    out, err = capfd.readouterr()
    return code, out, err


def test_every_turn_is_a_turn_of_a_box_onto_itself():
    assert len(orientation.turns()) == 24
    assert np.array_equal(orientation.rotation("+z", "-y"), np.eye(3))
    for up, front in orientation.turns():
        r = orientation.rotation(up, front)
        assert np.isclose(np.linalg.det(r), 1.0)
        assert np.array_equal(r @ orientation.AXES[up], [0, 0, 1]) and np.array_equal(r @ orientation.AXES[front],
                                                                                      [0, -1, 0])


def test_bad_axes_are_refused():
    assert orientation.parse_axis("Y", "up") == "+y" and orientation.parse_axis(" -x", "front") == "-x"
    for bad in ("w", "+", "xy", "", "++z"):
        with pytest.raises(orientation.OrientationError, match="unknown up axis"):
            orientation.parse_axis(bad, "up")
    with pytest.raises(orientation.OrientationError, match="cannot lie along"):
        orientation.rotation("+z", "-z")


@pytest.mark.parametrize("name,category", TURNED)
def test_a_unit_box_model_turned_every_way_gets_its_orientation_back(name, category):
    vertices, triangles = upright_unit_box(name)
    for up, front in orientation.turns():
        found = orientation.find(as_file(vertices, up, front), triangles, category)
        assert (found.up, found.front) == (up, front), (name, up, front, found.reason)
        assert np.allclose(orientation.upright(as_file(vertices, up, front), found), vertices)


def sample_categories() -> dict:
    """{model name: category} of the sample scenes' models."""
    found = {}
    for scene in sorted((ROOT / "samples" / "scenes").glob("*/scene.json")):
        for item in json.loads(scene.read_text(encoding="utf-8")).get("objects", []):
            if "model" in item:
                found[Path(item["model"]).stem] = item["category"]
    return found


def test_files_that_are_already_right_keep_their_convention():
    """Every sample model as written (Sweet Home 3D: cm, Y-up, facing +Z) is read as that, with its unit."""
    categories = sample_categories()
    assert len(categories) >= 20
    for path in sorted(MODELS.glob("*/*.obj")):
        mesh = objreader.read_obj(path)
        found, guess = orientation.read_pose(mesh.vertices, mesh.triangles, categories[path.stem],
                                             convention=("+y", "+z"))
        assert guess.unit == "cm" and guess.up == "y", (path.name, guess.reason)
        assert (found.up, found.front, found.source) == ("+y", "+z", "convention"), (path.name, found.reason)


@pytest.mark.parametrize("name,category", TURNED[:2])
def test_fcol_segment_reads_a_turned_unit_box_file_as_the_upright_one(capfd, tmp_path, name, category):
    vertices, triangles = upright_unit_box(name)
    # the upright file as an OBJ holds it: Y-up, facing +Z
    code, out, err = segment(capfd, write_obj(tmp_path / "upright.obj", as_file(vertices, "+y", "+z"), triangles),
                             category)
    assert code == 0, err
    upright = json.loads(out)
    assert (upright["orientation"]["up"], upright["orientation"]["front"]) == ("+y", "+z")
    assert upright["units"]["up"] == "y"
    fronts = {up: orientation.fronts_of(up) for up in orientation.AXES}
    for k, up in enumerate(orientation.AXES):  # every up axis, the fronts in turn
        front = fronts[up][k % 4]
        code, out, err = segment(capfd, write_obj(tmp_path / f"turned{k}.obj", as_file(vertices, up, front),
                                                  triangles), category)
        assert code == 0, err
        turned = json.loads(out)
        assert (turned["orientation"]["up"], turned["orientation"]["front"]) == (up, front)
        assert f"up {up}" in turned["units"]["reason"]
        assert turned["faces"] == upright["faces"], (up, front)
        # a close call says so in the reason the user reads, and only then
        assert turned["orientation"]["close_call"] == (orientation.CLOSE_CALL_WORDS in turned["units"]["reason"])
        assert turned["units"]["unit"] == upright["units"]["unit"]


def test_up_and_front_given_are_taken_as_told(capfd, tmp_path):
    vertices, triangles = upright_unit_box("sofa2")
    path = write_obj(tmp_path / "sofa.obj", as_file(vertices, "+x", "-z"), triangles)
    code, out, err = segment(capfd, path, "sofa", "--up", "+x", "--front", "-z")
    assert code == 0, err
    told = json.loads(out)["orientation"]
    assert (told["up"], told["front"], told["source"]) == ("+x", "-z", "given")
    code, out, err = segment(capfd, path, "sofa", "--up", "x")  # the front found for the up told
    assert code == 0, err
    assert (json.loads(out)["orientation"]["front"], json.loads(out)["orientation"]["up"]) == ("-z", "+x")


@pytest.mark.parametrize("extra,message", [
    (("--up", "w"), "unknown axis 'w'"),
    (("--front", "+q"), "unknown axis '+q'"),
    (("--up", "+z", "--front", "-z"), "cannot lie along the up axis"),
    (("--up", "y", "--front", "y"), "cannot lie along the up axis"),
])
def test_bad_up_or_front_is_one_error_line_and_exit_2(capfd, tmp_path, extra, message):
    vertices, triangles = upright_unit_box("plasticChair")
    path = write_obj(tmp_path / "chair.obj", vertices, triangles)
    before = path.read_bytes()
    code, out, err = segment(capfd, path, "chair", *extra, json_out=False)
    assert code == 2 and out == ""
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and message in lines[0], err
    assert path.read_bytes() == before


def colorize(*args, timeout=300):
    return subprocess.run([sys.executable, str(RUN), "fcol_colorize", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT)


@pytest.mark.blender
def test_a_turned_unit_box_file_takes_the_same_photo_colours(tmp_path):
    pytest.importorskip("bpy")
    vertices, triangles = upright_unit_box("sofa2")
    upright = write_obj(tmp_path / "upright.obj", as_file(vertices, "+y", "+z"), triangles)
    photo = tmp_path / "sofa.png"
    proc = colorize("--model", MODELS / "sofa2" / "sofa2.obj", "--category", "sofa", "--image-object",
                    "render-sh3d-blendswap-cc0-couch-v0", "--render", photo, "--resolution", "160", "160",
                    "--render-samples", "4")
    assert proc.returncode == 0 and photo.is_file(), proc.stderr[-2000:]

    def colours(path):
        proc = colorize("--model", path, "--category", "sofa", "--photo", photo, "--confirm", "--json")
        assert proc.returncode == 0, proc.stderr[-2000:]
        out = json.loads(proc.stdout)
        (aligned,) = out["data"]["aligned"].values()
        (report,) = out["reports"].values()
        mean = {tuple(p["roles"]): np.mean([[int(c[k:k + 2], 16) for k in (1, 3, 5)] for c in p["reference_palette"]],
                                           axis=0) for p in report["parts"]}
        return out, aligned, mean

    _, base_view, base = colours(upright)
    for up, front in (("+x", "+y"), ("-z", "+x")):
        out, view, found = colours(write_obj(tmp_path / f"turned{up}{front}.obj", as_file(vertices, up, front),
                                             triangles))
        # the same view of the same outline, each role's pixels to within a few of the photo's (the turned
        # mesh's float32 vertices differ by 1e-7, the renders by a pixel here and there)
        assert (view["view"], round(view["iou"], 2)) == (base_view["view"], round(base_view["iou"], 2))
        for role, count in base_view["role_pixels"].items():
            assert abs(view["role_pixels"][role] - count) <= max(10, 0.01 * count), (up, front, role)
        # the same colours per part: each part's palette within 6 of 255 per channel on average (a part
        # read from another part's pixels is tens away; the K-means palettes of a pixel or two more or
        # less move by a few levels)
        assert found.keys() == base.keys()
        for roles in base:
            assert np.abs(found[roles] - base[roles]).max() <= 6.0, (up, front, roles)
        assert (out["scene"]["orientation"]["up"], out["scene"]["orientation"]["front"]) == (up, front)


@pytest.mark.blender
def test_an_objects_up_and_front_fields_turn_what_the_segmentation_and_photo_fit_see(empty_scene):
    import bpy

    from furniture_colorizer.bridge import segment as bridge_segment

    vertices, triangles = upright_unit_box("plasticChair")

    def chair(name, co):
        mesh = bpy.data.meshes.new(name)
        mesh.from_pydata(co.tolist(), [], np.asarray(triangles).tolist())
        made = bpy.data.objects.new(name, mesh)
        empty_scene.collection.objects.link(made)
        made.fcol.category = "chair"
        return made

    standing = chair("standing", vertices)
    obj = chair("turned", as_file(vertices, "+x", "+z"))
    seen, _, _ = bridge_segment.triangles_of(obj)
    assert np.allclose(seen, as_file(vertices, "+x", "+z"))  # as imported: Z up, facing -Y, nothing turned
    obj.fcol.up, obj.fcol.front = "POS_X", "POS_Z"
    seen, _, _ = bridge_segment.triangles_of(obj)
    assert np.allclose(seen, vertices, atol=1e-6)
    turned = bridge_segment.segment_object(obj, "chair")[0]
    upright = bridge_segment.segment_object(standing, "chair")[0]
    assert turned.tri_component.tolist() == upright.tri_component.tolist()
    assert turned.component_role.tolist() == upright.component_role.tolist()
    assert len(set(upright.component_role.tolist())) > 1  # a chair of several parts, not one label
    obj.fcol.front = "NEG_X"  # along the up axis: refused, with one clear message
    with pytest.raises(orientation.OrientationError, match="cannot lie along the up axis"):
        bridge_segment.triangles_of(obj)


def test_the_convention_is_kept_unless_beaten_by_its_margin():
    margins = orientation.Margins(up=1.0, flip=2.0, front=0.5)
    scores = {"+x": 0.0, "-x": 0.0, "+y": 0.0, "-y": 0.0, "+z": 3.0, "-z": 0.0}
    assert orientation.decide_up(scores, "+z", margins)[:3:2] == ("+z", True)
    # another side axis: kept on a lead of 1 or less, turned on more
    assert orientation.decide_up({**scores, "+x": 4.0}, "+z", margins)[0] == "+z"
    assert orientation.decide_up({**scores, "+x": 4.01}, "+z", margins)[:3:2] == ("+x", False)
    # upside down takes the flip margin
    assert orientation.decide_up({**scores, "-z": 4.9}, "+z", margins)[0] == "+z"
    assert orientation.decide_up({**scores, "-z": 5.01}, "+z", margins)[0] == "-z"
    # the size's misfit is taken off, and a front given rules out the axes along it
    assert orientation.decide_up({**scores, "+x": 5.0}, "+z", margins, size_misfit={"+x": 1.0})[0] == "+z"
    assert orientation.decide_up({**scores, "+x": 5.0}, "+z", margins, front="-x")[0] == "+z"
    fronts = {"-y": 1.0, "+y": 1.4, "+x": 0.0, "-x": 0.0}
    assert orientation.decide_front(fronts, "-y", margins) == ("-y", True)
    assert orientation.decide_front({**fronts, "+y": 1.6}, "-y", margins) == ("+y", False)


def test_the_shipped_scorer_holds_the_margins_its_cross_validation_chose():
    """dev.build.orientation writes the margins beside the curve they were chosen from (never by hand)."""
    data = json.loads((ROOT / "database" / "orientation" / "scorer.json").read_text(encoding="utf-8"))
    curve = data["cross_validated"]["curve"]
    best = max(curve, key=lambda r: (r["front_accuracy"] + r["upright_kept"], r["up_accuracy"]))
    assert data["margins"] == {k: best[k] for k in ("up", "flip", "front")} == {
        k: data["cross_validated"]["chosen"][k] for k in ("up", "flip", "front")}
    m = orientation.bundled().margins
    assert (m.up, m.flip, m.front) == (data["margins"]["up"], data["margins"]["flip"], data["margins"]["front"])
    assert len(curve) >= 25 and data["split"] == "train"


def test_the_shipped_close_call_is_the_one_its_cross_validation_chose():
    from dev.build.orientation import CLOSE_CALLS

    data = json.loads((ROOT / "database" / "orientation" / "scorer.json").read_text(encoding="utf-8"))
    chosen = data["close_call"]
    assert orientation.bundled().close_call == chosen["margin"] and chosen["margin"] in CLOSE_CALLS
    assert chosen["over"].endswith("out of fold") and chosen["wrong_up_flagged"] > chosen["right_up_flagged"]


def test_a_close_call_says_so_turns_nothing_and_an_up_given_never_is_one():
    from dataclasses import replace

    vertices, triangles = upright_unit_box("sofa2")
    points, normal_sq = orientation.surface_samples(vertices, triangles)
    shipped = orientation.bundled()
    found = orientation.find_in_samples(points, normal_sq, "sofa")
    assert found.close_call == (found.margin < shipped.close_call)
    for threshold, close in ((found.margin + 0.01, True), (found.margin - 0.01, False)):
        read = orientation.find_in_samples(points, normal_sq, "sofa", scorer=replace(shipped, close_call=threshold))
        assert read.close_call is close and read.as_json()["close_call"] is close
        assert (orientation.CLOSE_CALL_WORDS in read.reason) is close, read.reason
        assert (read.up, read.front, read.margin) == (found.up, found.front, found.margin)
    told = orientation.find_in_samples(points, normal_sq, "sofa", up="+z", scorer=replace(shipped, close_call=1e9))
    assert not told.close_call and orientation.CLOSE_CALL_WORDS not in told.reason


@pytest.mark.parametrize("key", ["margins", "close_call"])
def test_a_scorer_without_its_margins_is_refused(tmp_path, key):
    data = json.loads((ROOT / "database" / "orientation" / "scorer.json").read_text(encoding="utf-8"))
    del data[key]
    (tmp_path / "scorer.json").write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(orientation.OrientationError, match="no usable orientation scorer"):
        orientation.Scorer.load(tmp_path)


@pytest.mark.parametrize("name,category", (("sofa2", "sofa"), ("cupboard", "cabinet")))
def test_a_turned_files_samples_are_the_upright_samples_turned(name, category):
    """What dev.eval.orientation relies on to sample each model once: the samples of a turned file are the
    turned samples, so find on the file and find_in_samples on the turned samples agree for every turn."""
    vertices, triangles = upright_unit_box(name)
    points, normal_sq = orientation.surface_samples(vertices, triangles)
    for up, front in orientation.turns():
        r = orientation.rotation(up, front)
        on_file = orientation.find(as_file(vertices, up, front), triangles, category)
        on_samples = orientation.find_in_samples(points @ r, normal_sq @ np.abs(r), category)
        assert (on_file.up, on_file.front, on_file.source) == (on_samples.up, on_samples.front, on_samples.source)
        assert np.isclose(on_file.margin, on_samples.margin), (up, front)


@pytest.mark.parametrize("name", ("cupboard", "drawersCabinet"))
def test_a_cabinet_on_its_side_or_back_is_stood_up_and_faced(name):
    vertices, triangles = upright_unit_box(name)
    for up, front in orientation.turns():
        if up in ("+z", "-z"):
            continue
        found = orientation.find(as_file(vertices, up, front), triangles, "cabinet")
        assert (found.up, found.front) == (up, front), (name, up, front, found.reason)


@pytest.mark.xfail(strict=True, reason="the issue's sample bookcase reads the same either way up to the shape "
                                       "features: found in 4 of its 24 turns (every other turn upside down)")
def test_the_sample_bookcase_turned_every_way_gets_its_up_back():
    vertices, triangles = upright_unit_box("bookcase")
    missed = []
    for up, front in orientation.turns():
        found = orientation.find(as_file(vertices, up, front), triangles, "bookcase")
        if (found.up, found.front) != (up, front):
            missed.append((up, front, found.up, found.front))
    assert not missed, missed


def test_the_sample_bookcase_faces_its_open_side_once_its_up_is_known():
    """The issue's bookcase, read from behind before fronts were found: with its up told, every turn gets
    its front (the open side) back."""
    vertices, triangles = upright_unit_box("bookcase")
    for up, front in orientation.turns():
        found = orientation.find(as_file(vertices, up, front), triangles, "bookcase", up=up)
        assert (found.up, found.front, found.source) == (up, front, "shape" if front != orientation.conventional_front(
            (orientation.UP, orientation.FRONT), up) else "convention"), (up, front, found.reason)
