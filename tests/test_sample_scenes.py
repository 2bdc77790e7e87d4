"""The five sample scenes (samples/scenes) build, have the paper's sizes, use only CC0 models, and render."""

import hashlib
import json
import re
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from dev import paths  # noqa: E402
from furniture_colorizer.bridge import mesh, render, scene_builder  # noqa: E402
from furniture_colorizer.core import roles  # noqa: E402

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "samples" / "scenes"
SCENE_TYPES = ("living_room", "bedroom", "dining_room", "office", "meeting_room")
MANIFEST = json.loads((SCENES / "models.json").read_text(encoding="utf-8"))
MODELS = {m["folder"]: m for m in MANIFEST["models"]}
ATTRIBUTION = (ROOT / "samples" / "ATTRIBUTION.md").read_text(encoding="utf-8")
INDEX = paths.MODELS / "index.json"
SH3D = paths.SH3D
# The paper's table of scenes, floor and walls counted as objects.
OBJECTS = (7, 18)
COMPONENTS = (43, 309)
TOLERANCE = 0.01  # metres


def description(scene_type):
    return json.loads((SCENES / scene_type / "scene.json").read_text(encoding="utf-8"))


def model_folder(item) -> str:
    return Path(item["model"]).parent.name


def build(scene_type):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return scene_builder.build_room(SCENES / scene_type / "scene.json")


def footprint(obj):
    """World xy corners of the bottom of the object's bounding box, in order round it."""
    matrix = np.array(obj.matrix_world)
    corners = np.array([obj.bound_box[i][:] for i in (0, 3, 7, 4)], dtype=float)
    world = np.c_[corners, np.ones(4)] @ matrix.T
    return world[:, :2]


def separated(a, b, tolerance=TOLERANCE) -> bool:
    for poly in (a, b):
        for i in range(4):
            edge = poly[(i + 1) % 4] - poly[i]
            normal = np.array([edge[1], -edge[0]]) / np.linalg.norm(edge)
            pa, pb = a @ normal, b @ normal
            if pa.max() <= pb.min() + tolerance or pb.max() <= pa.min() + tolerance:
                return True
    return False


def z_range(obj):
    co = np.empty(len(obj.data.vertices) * 3)
    obj.data.vertices.foreach_get("co", co)
    world = np.c_[co.reshape(-1, 3), np.ones(len(obj.data.vertices))] @ np.array(obj.matrix_world).T
    z = world[:, 2]
    return float(z.min()), float(z.max())


@pytest.mark.parametrize("scene_type", SCENE_TYPES)
def test_scene_builds_with_the_papers_counts_and_categories(scene_type):
    data = description(scene_type)
    objects = build(scene_type)
    assert OBJECTS[0] <= len(objects) <= OBJECTS[1]
    assert len(objects) == len(data["objects"]) + 4  # a floor and three walls
    components = sum(int(mesh.polygon_components(obj).max()) + 1 for obj in objects)
    assert COMPONENTS[0] <= components <= COMPONENTS[1]
    assert all(obj["fcol_category"] in roles.NAMES for obj in objects)
    assert sorted(obj["fcol_category"] for obj in objects if obj["fcol_category"] in ("floor", "wall")) == [
        "floor", "wall", "wall", "wall"]


@pytest.mark.parametrize("scene_type", SCENE_TYPES)
def test_furniture_stands_inside_the_room_without_overlapping(scene_type):
    room = description(scene_type)["room"]
    furniture = [obj for obj in build(scene_type) if not roles.category(obj["fcol_category"]).surface]
    spans = {}
    for obj in furniture:
        xy = footprint(obj)
        assert xy[:, 0].min() >= -TOLERANCE and xy[:, 0].max() <= room["width"] + TOLERANCE, obj.name
        assert xy[:, 1].min() >= -TOLERANCE and xy[:, 1].max() <= room["depth"] + TOLERANCE, obj.name
        low, high = z_range(obj)
        assert low == pytest.approx(obj.location.z, abs=TOLERANCE) and high <= room["height"], obj.name
        spans[obj.name] = (xy, low, high)
    names = sorted(spans)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            (xa, la, ha), (xb, lb, hb) = spans[a], spans[b]
            if ha <= lb + TOLERANCE or hb <= la + TOLERANCE:
                continue  # one stands on the other
            assert separated(xa, xb), f"{a} and {b} overlap"


def test_every_model_file_is_there_unchanged_and_cc0():
    used = {model_folder(item) for t in SCENE_TYPES for item in description(t)["objects"]}
    assert used == set(MODELS), "models.json lists exactly the models the scenes use"
    assert sorted(p.name for p in (SCENES / "models").iterdir()) == sorted(used)
    for folder in used:
        model = MODELS[folder]
        assert model["licence"] == "CC0-1.0" and model["catalog"] == "BlendSwap-CC-0", folder
        directory = SCENES / "models" / folder
        assert sorted(p.name for p in directory.iterdir()) == sorted(model["files"]), folder
        for name in model["files"]:
            digest = hashlib.sha256((directory / name).read_bytes()).hexdigest()
            assert digest == model["sha256"][name], f"{folder}/{name} differs from the catalog's"
        # Every texture the MTL names was copied with it.
        for mtl in (n for n in model["files"] if n.endswith(".mtl")):
            for line in (directory / mtl).read_text(encoding="utf-8", errors="replace").splitlines():
                if line.lower().startswith("map_"):
                    assert (directory / line.split()[-1]).is_file(), f"{folder}: {line}"
        # And ATTRIBUTION.md credits it, as CC0.
        rows = [line for line in ATTRIBUTION.splitlines() if line.startswith(f"| `{folder}` |")]
        assert any("CC0" in row and model["creator"] in row for row in rows), folder
    for scene_type in SCENE_TYPES:
        for item in description(scene_type)["objects"]:
            assert (SCENES / scene_type / item["model"]).resolve().is_file(), item["model"]
            assert item["model"] == f"../models/{model_folder(item)}/{MODELS[model_folder(item)]['obj']}"


@pytest.mark.library
def test_the_index_and_licence_files_say_cc0():
    index = json.loads(INDEX.read_text(encoding="utf-8"))
    by_id = {m["id"]: m for m in index["models"]}
    assert index["licences"]["BlendSwap-CC-0"] == "CC0-1.0"
    for folder, model in MODELS.items():
        if model["index_id"] is not None:
            assert by_id[model["index_id"]]["licence"] == "CC0-1.0", folder
        source = (SH3D / model["source"]).parent
        for licence in (p for p in source.iterdir() if "licen" in p.name.lower()):
            text = re.sub(r"<[^>]*>", " ", licence.read_text(encoding="utf-8", errors="replace"))
            assert "Creative Commons Zero" in text and "Attribution" not in text, folder


def test_a_tiny_render_of_a_scene_shows_something(tmp_path):
    build("bedroom")
    out = render.render_still(tmp_path / "bedroom.png", resolution=(64, 48), samples=4)
    from PIL import Image

    pixels = np.asarray(Image.open(out).convert("L"), dtype=float)
    assert pixels.shape == (48, 64)
    assert pixels.std() > 10, "the render is (nearly) one flat colour"


# --- the apartment: six rooms of the same models -------------------------------------------------------

APARTMENT = SCENES / "apartment" / "scene.json"


def test_the_apartment_builds_six_rooms_of_about_150_objects_from_the_shipped_models():
    data = json.loads(APARTMENT.read_text(encoding="utf-8"))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    objects = scene_builder.build_room(APARTMENT)
    rooms = {room["name"]: room for room in data["rooms"]}
    assert sorted(rooms) == ["Bedroom 1", "Bedroom 2", "Hall", "Kitchen", "Living room", "Office"]
    assert 140 <= len(objects) <= 160
    assert len(objects) == sum(len(r["objects"]) + 4 for r in data["rooms"])
    for room in data["rooms"]:
        for item in room["objects"]:
            assert model_folder(item) in MODELS, f"{item['name']}: a model no sample room ships"
    by_room = {}
    for obj in objects:
        (collection,) = obj.users_collection
        by_room.setdefault(collection.name, []).append(obj)
    assert sorted(by_room) == sorted(rooms)
    for name, members in by_room.items():
        room, (x0, y0) = rooms[name]["room"], rooms[name]["origin"]
        surfaces = sorted(o["fcol_category"] for o in members if roles.category(o["fcol_category"]).surface)
        assert surfaces == ["floor", "wall", "wall", "wall"], name
        spans = {}
        for obj in (o for o in members if not roles.category(o["fcol_category"]).surface):
            xy = footprint(obj) - (x0, y0)
            assert xy[:, 0].min() >= -TOLERANCE and xy[:, 0].max() <= room["width"] + TOLERANCE, obj.name
            assert xy[:, 1].min() >= -TOLERANCE and xy[:, 1].max() <= room["depth"] + TOLERANCE, obj.name
            spans[obj.name] = (xy, *z_range(obj))
        names = sorted(spans)
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                (xa, la, ha), (xb, lb, hb) = spans[a], spans[b]
                if not (ha <= lb + TOLERANCE or hb <= la + TOLERANCE):
                    assert separated(xa, xb), f"{a} and {b} overlap"
    # The repeated models the apartment is for: six dining chairs of one model, two nightstands per bedroom.
    kitchen = rooms["Kitchen"]["objects"]
    dining = [model_folder(i) for i in kitchen if i["name"].startswith("Kitchen Dining chair")]
    assert len(dining) == 6 and len(set(dining)) == 1
    for bedroom in ("Bedroom 1", "Bedroom 2"):
        stands = [model_folder(i) for i in rooms[bedroom]["objects"] if i["category"] == "nightstand"]
        assert len(stands) == 2 and len(set(stands)) == 1
