"""What the model file says of its parts (core/evidence.py, bridge/evidence.py) and fcol_segment using it."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dev import paths
from furniture_colorizer.core import evidence as ev
from furniture_colorizer.core import materials
from furniture_colorizer.core import obj as objreader
from furniture_colorizer.core import segmentation as seg

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "scenes" / "models"
BOOKCASE = ROOT / "samples" / "room" / "models" / "bookcase" / "bookcase.obj"  # a glass material, d 0.4
SOFA = ROOT / "samples" / "room" / "models" / "sofa2" / "sofa2.obj"
SH3D = ROOT / ".cache" / "sh3d" / "catalogs"
GLASS_TABLE = SH3D / "Scopia" / "scopia" / "metal_glass_table" / "metal_glass_table.obj"  # glass d 0.2
FABRICS = (SH3D / "BlendSwap-CC-0" / "blendswap-cc-0" / "couch2" / "Fabric_011_COLOR.jpg",
           SH3D / "BlendSwap-CC-0" / "blendswap-cc-0" / "chairWithCushion" / "Denim_001_COLOR.jpg")
KENNEY = paths.DATA / "models" / "kenney_furniture_kit"
KENNEY_GLASS_TABLE = KENNEY / "tableGlass.glb"  # glass.013: alpha 0.5
CLASSIFIERS = ROOT / "database" / "segmentation"


@pytest.fixture(scope="module")
def classifiers():
    return seg.ClassifierSet.load(CLASSIFIERS)


# --- the vocabulary -------------------------------------------------------------------------------------

@pytest.mark.parametrize("name, expected", [
    ("Translucent_Glass_Gray", "glass"), ("Glas klar", "glass"), ("verre_fume", "glass"), ("glas", "glass"),
    ("vetro", "glass"), ("vidrio", "glass"),
    ("OakVeneer", "wood"), ("Eiche hell", "wood"), ("chêne massif", "wood"), ("Trä", "wood"), ("ek_natur", "wood"),
    ("legno", "wood"), ("rovere", "wood"), ("madera", "wood"), ("roble", "wood"), ("Holz", "wood"),
    ("chrome", "metal"), ("Edelstahl", "metal"), ("acier", "metal"), ("stål", "metal"), ("acciaio", "metal"),
    ("acero", "metal"), ("mässing", "metal"),
    ("fabric_grey", "fabric"), ("Stoff", "fabric"), ("tissu", "fabric"), ("tyg", "fabric"), ("tessuto", "fabric"),
    ("tela", "fabric"),
    ("leather", "leather"), ("Leder", "leather"), ("cuir", "leather"), ("läder", "leather"), ("pelle", "leather"),
    ("cuero", "leather"),
    ("plastic", "plastic"), ("Kunststoff", "plastic"), ("plastique", "plastic"), ("plast", "plastic"),
    ("plastica", "plastic"), ("plástico", "plastic"),
    ("Material.001", None), ("ekonomi", None), ("tray", None),
])
def test_material_names_in_six_languages_name_their_class(name, expected):
    assert materials.guess_from_names(name) == expected


def test_the_vocabulary_is_a_file_that_says_which_classes_take_any_colour():
    data = json.loads(materials.WORDS_FILE.read_text(encoding="utf-8"))
    assert set(data["classes"]) == set(materials.NAMES)
    assert materials.RECOLOURABLE == tuple(c for c, e in data["classes"].items() if e["recolourable"])
    assert {"wood", "metal", "stone", "glass"} <= set(materials.NATURAL)
    assert {"fabric", "paint", "plastic"} <= set(materials.RECOLOURABLE)


@pytest.mark.parametrize("name, named", [("Material.001", False), ("15 - Default", False), ("", False),
                                         ("wire_088199225", False), ("Legs", True), ("Cushion", True)])
def test_exporters_default_names_say_nothing(name, named):
    material = ev.MaterialEvidence(name)
    assert material.named is named and material.says_something is named


# --- OBJ + MTL -------------------------------------------------------------------------------------------

def test_an_obj_with_its_mtl_gives_names_transparency_colour_and_textures():
    from furniture_colorizer.bridge import images

    mesh = objreader.read_obj(BOOKCASE)
    found = ev.from_obj(mesh, BOOKCASE.parent, images.read_pixels)
    by_name = {m.name: m for m in found.materials}
    glass = by_name["glass"]
    assert glass.opacity == pytest.approx(0.4) and glass.transparent and glass.material_class == "glass"
    assert glass.color == pytest.approx((0.64, 0.64, 0.64))
    wood = next(m for m in found.materials if m.texture == "wood11.jpg")
    assert not wood.named  # its name is "None"
    assert wood.texture_kind == "grain" and wood.material_class == "wood"  # a brown grain says wood
    assert found.says_something and found.notes == ()
    per_component = ev.component_evidence(found, seg.components.triangle_components(mesh.vertices, mesh.triangles))
    assert per_component.transparent.any() and not per_component.transparent.all()
    assert any("transparent (opacity 0.40)" in used for used in per_component.used)


@pytest.mark.parametrize("path, kind", [
    (SAMPLES / "oakTable" / "oak.jpg", "grain"), (SAMPLES / "bookcase" / "wood11.jpg", "grain"),
    (SAMPLES / "drawersCabinet" / "american_oak.jpg", "grain"), (SAMPLES / "drawersCabinet" / "marble_14.jpg", "weave"),
    *[pytest.param(p, "weave", marks=pytest.mark.library)  # the Sweet Home 3D textures, from `make models`
      for p in FABRICS],
])
def test_real_wood_textures_read_as_grain_fabrics_as_weave(path, kind):
    from furniture_colorizer.bridge import images

    found = ev.texture_evidence(images.read_pixels(path))
    assert found["texture_kind"] == kind and kind in ev.TEXTURE_KINDS
    palette = ev.MaterialEvidence("x", texture=path.name, **found).texture_palette
    assert palette.colors.shape == (5, 3) and 0 < palette.weights.sum() <= 1.0


def test_a_flat_image_is_flat():
    assert ev.texture_kind(np.full((64, 64, 3), 0.5)) == "flat"


# --- segmentation ----------------------------------------------------------------------------------------

def test_a_transparent_material_is_glass_wherever_the_category_has_glass(classifiers):
    mesh = objreader.read_obj(BOOKCASE)
    found = ev.from_obj(mesh, BOOKCASE.parent)
    vertices = seg.z_up(mesh.vertices * 0.01, "y")
    plain = seg.segment(vertices, mesh.triangles, "bookcase", classifiers)
    with_evidence = seg.segment(vertices, mesh.triangles, "bookcase", classifiers, evidence=found)
    glass = with_evidence.evidence.transparent
    assert glass.any()
    assert (np.asarray(with_evidence.roles)[with_evidence.component_role[glass]] == "glass").all()
    assert with_evidence.glass.tolist() == glass.tolist() and "glass" in with_evidence.note
    # The rest is labelled as without evidence.
    np.testing.assert_array_equal(with_evidence.component_role[~glass], plain.component_role[~glass])
    # A category without the role glass: the evidence changes no label.
    lamp = seg.segment(vertices, mesh.triangles, "lamp", classifiers, evidence=found)
    assert lamp.component_labels() == seg.segment(vertices, mesh.triangles, "lamp", classifiers).component_labels()


def test_with_an_image_the_glass_goes_to_its_glass_part_and_without_one_the_vote_decides(classifiers):
    mesh = objreader.read_obj(BOOKCASE)
    found = ev.from_obj(mesh, BOOKCASE.parent)
    vertices = seg.z_up(mesh.vertices * 0.01, "y")
    with_glass = [("body", "door", "shelf", "top"), ("glass",)]
    result = seg.segment(vertices, mesh.triangles, "bookcase", classifiers, parts=with_glass, evidence=found)
    assert (result.component_part[result.glass] == 1).all() and result.glass.any()
    without = [("body", "door", "shelf", "top", "handle", "legs", "drawer")]
    result = seg.segment(vertices, mesh.triangles, "bookcase", classifiers, parts=without, evidence=found)
    assert not result.glass.any() and (result.component_part == 0).all()


def test_a_file_that_says_nothing_segments_bit_for_bit_as_today(classifiers, tmp_path):
    mesh = objreader.read_obj(SOFA)
    vertices = seg.z_up(mesh.vertices * 0.01, "y")
    plain = seg.segment(vertices, mesh.triangles, "sofa", classifiers)
    grey = ev.ModelEvidence((ev.MaterialEvidence("Material.001", color=objreader.DEFAULT_KD),),
                            np.zeros(len(mesh.triangles), dtype=np.int64))
    # The same file without its materials (no mtllib, no usemtl), read as the CLI reads it.
    bare = tmp_path / "sofa2.obj"
    lines = SOFA.read_text(encoding="utf-8").splitlines()
    bare.write_text("\n".join(line for line in lines if not line.startswith(("usemtl", "mtllib"))), encoding="utf-8")
    unread = ev.from_obj(objreader.read_obj(bare), tmp_path)
    assert not grey.says_something and not unread.says_something
    for evidence in (grey, unread):
        again = seg.segment(vertices, mesh.triangles, "sofa", classifiers, evidence=evidence)
        assert again.note == plain.note and again.evidence is None and again.glass is None
        for name in ("tri_component", "component_area", "role_scores", "component_role", "confidence"):
            assert np.array_equal(getattr(again, name), getattr(plain, name)), name


def test_the_designers_material_class_wins_for_most_of_a_part():
    found = ev.ComponentEvidence(
        material=np.array([0, 1, 2]), transparent=np.array([False, False, False]), opacity=np.ones(3),
        color=np.full((3, 3), np.nan), textured=np.array([True, False, False]), texture_kind=("grain", None, None),
        material_class=("wood", None, "metal"), names=("oak", "Material.001", "chrome"), group=("", "", ""),
        used=((), (), ()))
    # Part 0: oak on 0.95 of its area; part 1: an unnamed material; part 2: no component; then chrome on 1/4,
    # and oak on 0.8 (a part that mixes classes keeps the image's).
    assert ev.part_classes(found, [0, 1, 0], np.array([9.5, 2.0, 0.5]), 3) == ["wood", None, None]
    assert ev.part_classes(found, [0, 1, 0], np.array([8.0, 2.0, 2.0]), 2) == [None, None]
    assert ev.part_classes(found, [0, 1, 1], np.array([1.0, 3.0, 1.0]), 2) == ["wood", None]


def test_an_oak_table_keeps_its_wood_when_the_image_part_is_paint(addon):
    from furniture_colorizer.bridge import colorization, library
    from furniture_colorizer.cli import scene

    obj = scene.load(SAMPLES / "oakTable" / "oakTable.obj", category="dining_table").objects[0]
    database = colorization.get_database()
    image = database.image_objects["render-sh3d-blendswap-cc0-tableWithTablecloth-v0"]
    assert [p.material_category for p in image.parts] == ["paint"]
    plan = colorization.plan_object(obj, "dining_table", image, library=library.get_library())
    assert [p.material_category for p in plan.plans] == ["wood"]  # RED_OAK with an oak grain texture


# --- fcol_segment ----------------------------------------------------------------------------------------

def segment_cli(capfd, *argv):
    from furniture_colorizer import cli

    code = cli.HANDLERS["fcol_segment"]([str(a) for a in argv])
    out, err = capfd.readouterr()
    return code, out, err


def roles_of(out: str) -> dict:
    # The last line: in-process, pytest's capture also holds the glTF importer's log lines (a real
    # run sends them to stderr, tests/test_cli.py checks that).
    report = json.loads(out.strip().splitlines()[-1])
    return {c["role"]: c for c in report["components"]}, report


def test_segment_an_obj_with_its_mtl_prints_the_glass_it_read(addon, capfd):
    code, out, err = segment_cli(capfd, BOOKCASE, "--category", "bookcase")
    assert code == 0, err
    glass_lines = [line for line in err.splitlines() if line.startswith("  component") and " glass " in line]
    assert glass_lines and all("transparent (opacity 0.40)" in line for line in glass_lines)
    assert "glass" in out.split()
    code, out, err = segment_cli(capfd, BOOKCASE, "--category", "bookcase", "--json")
    by_role, report = roles_of(out)
    assert report["evidence"]["used"] and by_role["glass"]["material"] == "glass"
    assert "role glass from the material" in by_role["glass"]["evidence"]


@pytest.mark.library  # a Sweet Home 3D model, from `make models`
def test_segment_a_real_glass_table_obj(addon, capfd):
    code, out, err = segment_cli(capfd, GLASS_TABLE, "--category", "dining_table", "--json")
    assert code == 0, err
    glass = roles_of(out)[0]["glass"]
    assert glass["material_class"] == "glass" and "transparent (opacity 0.20)" in glass["evidence"]


def _exported_fbx(glb: Path, target: Path) -> Path:
    """A real glTF model written again by Blender's FBX exporter."""
    import bpy

    from furniture_colorizer.cli import scene

    obj = scene.load(glb, category="dining_table").objects[0]
    with bpy.context.temp_override(selected_objects=[obj], active_object=obj):
        bpy.ops.export_scene.fbx(filepath=str(target), use_selection=True)
    return target


@pytest.mark.skipif(not KENNEY_GLASS_TABLE.is_file(), reason="no shared Kenney models")
def test_segment_a_gltf_and_an_fbx_uses_their_materials(addon, capfd, tmp_path):
    fbx = _exported_fbx(KENNEY_GLASS_TABLE, tmp_path / "tableGlass.fbx")
    capfd.readouterr()
    for path in (KENNEY_GLASS_TABLE, fbx):
        code, out, err = segment_cli(capfd, path, "--category", "dining_table", "--json")
        assert code == 0, err
        by_role, report = roles_of(out)
        assert report["evidence"]["used"], path.suffix
        assert by_role["glass"]["material"].startswith("glass")
        assert any(e.startswith("transparent (opacity 0.50)") for e in by_role["glass"]["evidence"]), path.suffix
        assert by_role["glass"]["area"] > 0 and "glass" in report["faces"]


def test_segment_refuses_gltf_in_a_python_without_bpy(tmp_path):
    model = tmp_path / "table.glb"
    model.write_bytes(b"glTF")  # never opened: the refusal comes first
    script = ("import runpy, sys; sys.modules['bpy'] = None; "
              f"sys.argv = ['run.py', 'fcol_segment', {str(model)!r}, '--category', 'dining_table']; "
              f"runpy.run_path({str(ROOT / 'cli' / 'run.py')!r}, run_name='__main__')")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: table.glb: fcol_segment reads .glb files through Blender")
    assert "bpy" in lines[0] and "OBJ files need neither" in lines[0]


# --- bad files -------------------------------------------------------------------------------------------

def _copy_bookcase(tmp_path: Path) -> Path:
    folder = tmp_path / "bookcase"
    shutil.copytree(BOOKCASE.parent, folder)
    return folder / "bookcase.obj"


def _one_error_line(err: str) -> str:
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "Traceback" not in err, err
    return errors[0]


def test_a_missing_mtl_is_a_note_and_the_geometry_is_segmented(addon, capfd, tmp_path):
    path = _copy_bookcase(tmp_path)
    (path.parent / "bookcase.mtl").unlink()
    before = sorted(p.name for p in path.parent.iterdir())
    code, out, err = segment_cli(capfd, path, "--category", "bookcase")
    assert code == 0
    assert "note: bookcase.mtl (the OBJ's mtllib) not found" in err
    # Its usemtl names are still the designer's: the glass is glass by name, though no opacity is known.
    assert "[material 'glass'; class glass (natural); role glass from the material]" in err
    assert "(opacity" not in err
    assert sorted(p.name for p in path.parent.iterdir()) == before


def test_a_broken_mtl_or_texture_is_one_error_line(addon, capfd, tmp_path):
    path = _copy_bookcase(tmp_path)
    mtl = path.parent / "bookcase.mtl"
    good = mtl.read_bytes()
    mtl.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00garbage")
    code, out, err = segment_cli(capfd, path, "--category", "bookcase")
    assert code == 2 and out == ""
    assert "bookcase.mtl is not an MTL text file" in _one_error_line(err)
    mtl.write_bytes(good)
    (path.parent / "wood11.jpg").write_bytes(b"not a jpeg at all")
    code, out, err = segment_cli(capfd, path, "--category", "bookcase")
    assert code == 2 and out == ""
    assert "texture wood11.jpg of material 'None' does not load" in _one_error_line(err)


def _boxes_obj(folder: Path, names: list, opacity: dict | None = None) -> Path:
    """len(names) unit boxes in a row, box i in material names[i] (a table-sized bar of boxes)."""
    opacity = opacity or {}
    cube = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    faces = [(1, 2, 3, 4), (5, 8, 7, 6), (1, 5, 6, 2), (2, 6, 7, 3), (3, 7, 8, 4), (4, 8, 5, 1)]
    obj, mtl = ["mtllib boxes.mtl"], []
    for i, name in enumerate(names):
        for v in cube * [1.6 / len(names), 0.9, 0.05] + [1.6 * i / len(names), 0, 0.7 if i % 2 else 0.0]:
            obj.append("v %f %f %f" % tuple(v))
        obj.append(f"usemtl {name}")
        obj += ["f " + " ".join(str(8 * i + k) for k in f) for f in faces]
        mtl += [f"newmtl {name}", "Kd 0.5 0.4 0.3", f"d {opacity.get(name, 1.0)}"]
    (folder / "boxes.mtl").write_text("\n".join(mtl) + "\n", encoding="utf-8")
    path = folder / "boxes.obj"
    path.write_text("\n".join(obj) + "\n", encoding="utf-8")
    return path


def test_a_material_without_a_name_unicode_names_and_250_materials_are_read(addon, capfd, tmp_path):
    path = _boxes_obj(tmp_path, ["", "Chêne_massif", "Trä_ek", "玻璃", "Stål"], opacity={"玻璃": 0.3})
    code, out, err = segment_cli(capfd, path, "--category", "dining_table", "--unit", "m", "--up", "z", "--json")
    assert code == 0, err
    report = json.loads(out.strip().splitlines()[-1])
    classes = [c["material_class"] for c in report["components"]]
    assert classes == [None, "wood", "wood", "glass", "metal"]
    assert report["components"][3]["role"] == "glass"  # transparent, whatever its name's script
    many = _boxes_obj(tmp_path, [f"oak_{i:03d}" for i in range(250)])
    code, out, err = segment_cli(capfd, many, "--category", "dining_table", "--unit", "m", "--up", "z", "--json")
    assert code == 0, err
    report = json.loads(out.strip().splitlines()[-1])
    assert len(report["evidence"]["materials"]) == 250 and len(report["components"]) == 250
    assert {c["material_class"] for c in report["components"]} == {"wood"}


# --- Blender objects --------------------------------------------------------------------------------------

def test_a_blender_object_is_read_from_the_designers_materials_even_once_colorized(addon):
    from furniture_colorizer.bridge import colorization, library, segment
    from furniture_colorizer.bridge import evidence as bridge_evidence
    from furniture_colorizer.cli import scene

    obj = scene.load(BOOKCASE, category="bookcase").objects[0]
    _, _, tri_polygon = segment.triangles_of(obj)
    before = bridge_evidence.object_evidence(obj, tri_polygon)
    glass = [m for m in before.materials if m.name.startswith("glass")]
    assert glass and glass[0].opacity == pytest.approx(0.4) and glass[0].material_class == "glass"
    wood = [m for m in before.materials if m.texture and m.texture.endswith("wood11.jpg")]
    assert wood and wood[0].texture_kind == "grain"
    seg_result, _ = segment.segment_object(obj, "bookcase")
    assert seg_result.glass is not None and seg_result.glass.any()
    image = sorted(colorization.get_database().of_category("bookcase", "render"), key=lambda o: o.id)[0]
    plan = colorization.plan_object(obj, "bookcase", image, library=library.get_library())
    colorization.write_plan(obj, plan)
    after = bridge_evidence.object_evidence(obj, segment.triangles_of(obj)[2])
    assert [m.as_json(palette=False) for m in after.materials] == [m.as_json(palette=False) for m in before.materials]
    np.testing.assert_array_equal(after.tri_material, before.tri_material)
    assert after.digest() == before.digest()


def test_the_colorizers_materials_joined_into_an_object_are_no_evidence(empty_scene):
    """A sofa colorized, then joined into the armchair (never colorized): the sofa's swatch materials are now
    the armchair's slots, yet they are not the designer's."""
    import bpy

    from furniture_colorizer.bridge import evidence as bridge_evidence
    from furniture_colorizer.bridge import materials as bridge_materials
    from furniture_colorizer.bridge import segment
    from scene_state import build_room, colorize_sofa, only

    room = build_room()
    assert colorize_sofa() == {"FINISHED"}
    armchair = room["Armchair"]
    designers = {s.material.name for s in armchair.material_slots if s.material is not None}
    only(armchair, room["Sofa"])
    assert bpy.ops.object.join() == {"FINISHED"}
    assert any(bridge_materials.MATERIAL_KEY in s.material for s in armchair.material_slots if s.material)
    read = bridge_evidence.object_evidence(armchair, segment.triangles_of(armchair)[2])
    named = {m.name for m in read.materials if m.name}
    assert named and named <= designers


def test_a_corrupt_gltf_is_one_error_line(addon, capfd, tmp_path):
    model = tmp_path / "table.glb"
    model.write_bytes(b"glTF\x02\x00\x00\x00garbage")
    code, out, err = segment_cli(capfd, model, "--category", "dining_table")
    assert code == 2 and "top" not in out  # (in-process, out holds the importer's own report)
    assert _one_error_line(err).startswith("error: table.glb cannot be imported")
