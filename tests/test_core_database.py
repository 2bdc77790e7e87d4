"""The shipped default database loads, and the loader refuses every kind of bad file."""

import json
import shutil
from pathlib import Path

import pytest

from furniture_colorizer.core import roles
from furniture_colorizer.core.database import Database, DatabaseError

DATABASE = Path(__file__).resolve().parents[1] / "database"
FILES = ("manifest.json", "image_objects.json", "scene_records.json", "models.json")


@pytest.fixture(scope="module")
def shipped():
    return Database.load(DATABASE)


def test_shipped_database_meets_its_targets(shipped):
    report = json.loads((DATABASE.parent / "reports" / "database.json").read_text())
    models = list(shipped.models.values())
    assert len(models) == report["models"]["train"] + report["models"]["test"]
    assert len({m.category for m in models}) >= 12
    assert len(models) >= 250
    assert len(shipped.image_objects) >= 1500
    assert len(shipped.scene_records) >= 140
    assert {o.source for o in shipped.image_objects.values()} == {"render", "photo"}
    # The train/test split is by catalog: no catalog has models on both sides.
    sides = {}
    for m in models:
        sides.setdefault(m.catalog, set()).add(m.split)
    assert all(len(s) == 1 for s in sides.values())
    assert report["size_mb"] <= 60


def test_render_parts_are_groups_of_the_categorys_roles(shipped):
    renders = [o for o in shipped.image_objects.values() if o.source == "render"]
    for obj in renders[::25]:
        vocabulary = roles.category(obj.category).roles
        seen = [r for part in obj.parts for r in part.roles]
        assert set(seen) <= set(vocabulary)
        assert len(seen) == len(set(seen))  # a role belongs to one part only
        assert obj.thumbnail is not None and obj.thumbnail.is_file()
        assert sum(p.area for p in obj.parts) == pytest.approx(1.0, abs=0.05)


def test_photo_objects_keep_no_photo(shipped):
    photos = [o for o in shipped.image_objects.values() if o.source == "photo"]
    assert photos
    shipped_files = {p.name for p in DATABASE.rglob("*")}
    for obj in photos[::40]:
        assert Path(obj.origin.get("photo") or "x").name not in shipped_files


def test_every_rendered_model_is_credited_and_the_outside_rugs_have_a_border(shipped):
    credits = (DATABASE / "ATTRIBUTION.md").read_text()
    renders = [o for o in shipped.image_objects.values() if o.source == "render"]
    assert all(f"| {o.origin['model']} |" in credits for o in renders)
    # The rugs from outside Sweet Home 3D have no library model and no split, and a field and a border.
    outside = [o for o in renders if o.origin["model"] not in shipped.models]
    assert outside and all(o.category == "rug" and o.split is None and o.licence == "CC0-1.0" for o in outside)
    assert all([p.roles for p in o.parts] == [("rug",), ("border",)] for o in outside)


@pytest.fixture
def copy(tmp_path):
    for name in FILES:
        shutil.copyfile(DATABASE / name, tmp_path / name)
    shutil.copytree(DATABASE / "thumbs", tmp_path / "thumbs")
    return tmp_path


def _edit(path: Path, change):
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))


def test_copy_loads(copy):
    assert len(Database.load(copy).image_objects) > 0


@pytest.mark.parametrize("name", FILES)
def test_truncated_files_are_refused(copy, name):
    text = (copy / name).read_text()
    (copy / name).write_text(text[: len(text) // 2])
    with pytest.raises(DatabaseError, match="corrupt or truncated"):
        Database.load(copy)


def test_missing_database_and_wrong_version(copy, tmp_path):
    with pytest.raises(DatabaseError, match="no database"):
        Database.load(tmp_path / "nowhere")
    _edit(copy / "manifest.json", lambda d: d.update(schema_version=99))
    with pytest.raises(DatabaseError, match="schema version 99"):
        Database.load(copy)


def _first_object(change):
    return lambda d: change(d["image_objects"][0])


@pytest.mark.parametrize("change,message", [
    (_first_object(lambda o: o.update(category="spaceship")), "unknown category"),
    (_first_object(lambda o: o.update(source="dream")), "unknown source"),
    (_first_object(lambda o: o["palette"].update(colors=["#000000"])), "bad palette"),
    (_first_object(lambda o: o["parts"][0].update(area=7.0)), "not within 0..1"),
    (_first_object(lambda o: o["parts"][0].update(area=float("nan"))), "finite"),
    (_first_object(lambda o: o.update(parts=[])), "at least one part"),
    (_first_object(lambda o: o.update(thumbnail="../../../etc/passwd")), "inside the database"),
    (_first_object(lambda o: o.pop("licence")), "missing 'licence'"),
    (lambda d: d["image_objects"].append(d["image_objects"][0]), "appears twice"),
])
def test_bad_image_objects_are_refused(copy, change, message):
    _edit(copy / "image_objects.json", change)
    with pytest.raises(DatabaseError, match=message):
        Database.load(copy)


def test_scene_records_must_refer_to_known_objects(copy):
    _edit(copy / "scene_records.json", lambda d: d["scene_records"][0]["objects"].append("render-ghost"))
    with pytest.raises(DatabaseError, match="unknown image objects"):
        Database.load(copy)


def test_manifest_cannot_point_outside(copy):
    _edit(copy / "manifest.json", lambda d: d["files"].update(models="../../secrets.json"))
    with pytest.raises(DatabaseError, match="outside the database"):
        Database.load(copy)


def test_a_pickle_in_place_of_json_is_refused_not_run(copy, tmp_path):
    marker = tmp_path / "executed"
    # A protocol-0 pickle that would call os.system if anything unpickled it.
    payload = f"cos\nsystem\n(S'touch {marker}'\ntR.".encode()
    (copy / "models.json").write_bytes(payload)
    with pytest.raises(DatabaseError, match="corrupt"):
        Database.load(copy)
    assert not marker.exists()
