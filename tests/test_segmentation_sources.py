"""Segmentation on furniture from anywhere: designer structure, units and axes, bad input, reproducibility."""

import json
import time
from pathlib import Path

import numpy as np
import pytest

from furniture_colorizer.core import obj as objreader
from furniture_colorizer.core import segmentation as seg
from furniture_colorizer.core import units

ROOT = Path(__file__).resolve().parents[1]
CLASSIFIERS = ROOT / "database" / "segmentation"
ARMCHAIR = ROOT / "samples" / "room" / "models" / "modernArmchair" / "modernArmchair.obj"
SOFA = ROOT / "samples" / "room" / "models" / "sofa2" / "sofa2.obj"
MODELS = ROOT / ".cache" / "fcol-database" / "models"
OUTSIDE = ROOT / ".cache" / "fcol-database" / "outside"


@pytest.fixture(scope="module")
def classifiers():
    return seg.ClassifierSet.load(CLASSIFIERS)


@pytest.fixture(scope="module")
def armchair():
    """The sample armchair as Sweet Home 3D writes it: centimetres, Y up."""
    mesh = objreader.read_obj(ARMCHAIR)
    return mesh


# --- the designer's structure ------------------------------------------------------------------------------

def test_structure_components_never_cross_a_material_or_an_object():
    # Two triangles sharing an edge: one piece by geometry, two by material, and by object.
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [5, 5, 5], [6, 5, 5], [5, 6, 5]], float)
    triangles = np.array([[0, 1, 2], [1, 3, 2], [4, 5, 6]])
    plain, _, _ = seg.structure_components(vertices, triangles)
    assert plain.tolist() == [0, 0, 1]
    by_material, material, group = seg.structure_components(vertices, triangles, [3, 7, 3], [0, 0, 0])
    assert by_material.tolist() == [0, 1, 2]
    assert material.tolist() == [3, 7, 3] and group.tolist() == [0, 0, 0]
    by_object, _, group = seg.structure_components(vertices, triangles, [0, 0, 0], [0, 1, 1])
    assert by_object.tolist() == [0, 1, 2] and group.tolist() == [0, 1, 1]
    with pytest.raises(seg.SegmentationError, match="one entry per face"):
        seg.structure_components(vertices, triangles, [0, 1])


def test_the_same_material_prior_pulls_a_group_together_and_leaves_others():
    scores = np.array([[0.9, 0.1], [0.4, 0.6], [0.2, 0.8]])
    area = np.array([3.0, 1.0, 1.0])
    smoothed = seg.smooth_over_groups(scores, [0, 0, 1], area, 1.0)
    # The small component of material 0 follows its larger sibling; material 1 keeps its own vote.
    assert smoothed.argmax(axis=1).tolist() == [0, 0, 1]
    assert np.allclose(smoothed[2], scores[2])
    assert np.allclose(seg.smooth_over_groups(scores, [0, 0, 1], area, 0.0), scores)
    assert seg.smooth_over_groups(scores, None, area, 1.0) is scores
    half = seg.smooth_over_groups(scores, [0, 0, 1], area, 0.5)
    assert np.allclose(half[1], 0.5 * scores[1] + 0.5 * smoothed[1])


def test_segment_takes_the_obj_materials_and_groups(armchair, classifiers):
    vertices = seg.z_up(armchair.vertices, "y")
    tri_component, material, _ = seg.structure_components(vertices, armchair.triangles,
                                                          armchair.tri_material, armchair.tri_group)
    result = seg.segment(vertices, armchair.triangles, "armchair", classifiers,
                         tri_component=tri_component, component_group=material)
    assert result.tri_component.tolist() == tri_component.tolist()
    # Every face of one component has one material.
    assert all(len(set(armchair.tri_material[tri_component == c])) == 1 for c in range(int(tri_component.max()) + 1))
    with pytest.raises(seg.SegmentationError, match="one entry per component"):
        seg.segment(vertices, armchair.triangles, "armchair", classifiers,
                    tri_component=tri_component, component_group=material[:-1])


# --- units and axes ----------------------------------------------------------------------------------------

def test_one_model_in_every_unit_and_up_axis_gets_the_same_labels(armchair, classifiers):
    cm_y_up = np.asarray(armchair.vertices, dtype=np.float64)
    reference = seg.segment(cm_y_up, armchair.triangles, "armchair", classifiers, up="y").face_labels()
    assert len(set(reference)) >= 2
    z_up_cm = seg.z_up(cm_y_up, "y")
    forms = {"m, Y up": (cm_y_up / 100, "y"), "inch, Y up": (cm_y_up / 2.54, "y"),
             "cm, Z up": (z_up_cm, "z"), "m, Z up": (z_up_cm / 100, "z"), "inch, Z up": (z_up_cm / 2.54, "z"),
             "mm, Z up, far from the origin": (z_up_cm * 10 + 1e5, "z")}
    for name, (vertices, up) in forms.items():
        labels = seg.segment(vertices, armchair.triangles, "armchair", classifiers, up=up).face_labels()
        assert labels == reference, name
    # The CLI's path: the unit and up axis guessed from the size, then the same labels.
    for name, (vertices, up) in forms.items():
        guess = units.guess(vertices.max(axis=0) - vertices.min(axis=0), "armchair")
        if guess.up == up:
            metres = seg.z_up(vertices * guess.scale, guess.up)
            assert seg.segment(metres, armchair.triangles, "armchair", classifiers).face_labels() == reference


def test_an_unknown_up_axis_is_refused(armchair, classifiers):
    with pytest.raises(seg.SegmentationError, match="up axis"):
        seg.segment(armchair.vertices, armchair.triangles, "armchair", classifiers, up="x")


# --- bad input -----------------------------------------------------------------------------------------------

def test_broken_meshes_are_segmented_or_refused_with_a_message(armchair, classifiers):
    vertices = seg.z_up(armchair.vertices, "y") / 100
    triangles = armchair.triangles
    reference = seg.segment(vertices, triangles, "armchair", classifiers).component_labels()
    flipped = triangles[:, ::-1]
    assert seg.segment(vertices, flipped, "armchair", classifiers).component_labels() == reference
    duplicated = np.vstack([triangles, triangles])
    result = seg.segment(vertices, duplicated, "armchair", classifiers)
    assert len(result.face_labels()) == 2 * len(triangles)
    # Non-manifold: a fin of three extra triangles on one edge of the first face.
    a, b = triangles[0, 0], triangles[0, 1]
    extra = vertices[[a, b]].mean(axis=0) + np.array([[0, 0, 0.1], [0, 0.1, 0], [0.1, 0, 0]])
    fin_vertices = np.vstack([vertices, extra])
    n = len(vertices)
    fins = np.array([[a, b, n], [a, b, n + 1], [b, a, n + 2]])
    result = seg.segment(fin_vertices, np.vstack([triangles, fins]), "armchair", classifiers)
    assert len(result.face_labels()) == len(triangles) + 3
    huge = seg.segment(vertices * 1e6, triangles, "armchair", classifiers).component_labels()
    assert huge == reference
    with pytest.raises(seg.SegmentationError, match="infinite or undefined"):
        seg.segment(np.where(vertices > 0.5, np.inf, vertices), triangles, "armchair", classifiers)
    with pytest.raises(seg.SegmentationError, match="missing vertices"):
        seg.segment(vertices, triangles + len(vertices), "armchair", classifiers)
    with pytest.raises(seg.SegmentationError, match="zero area"):
        seg.segment(np.zeros((3, 3)), np.array([[0, 1, 2]]), "armchair", classifiers)


def test_a_model_with_hundreds_of_materials_takes_bounded_time(classifiers):
    # 300 separate boxes, each its own material: 300 components, each smoothed in its own group.
    rng = np.random.default_rng(3)
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    faces = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    vertices, triangles, material = [], [], []
    for k in range(300):
        vertices.append(cube * rng.uniform(0.02, 0.2, 3) + rng.uniform(0, 1, 3))
        triangles.append(faces + 8 * k)
        material.append(np.full(12, k))
    vertices, triangles, material = np.vstack(vertices), np.vstack(triangles), np.concatenate(material)
    t0 = time.perf_counter()
    tri_component, comp_material, _ = seg.structure_components(vertices, triangles, material)
    result = seg.segment(vertices, triangles, "cabinet", classifiers, tri_component=tri_component,
                         component_group=comp_material)
    assert time.perf_counter() - t0 < 30
    assert len(result.component_labels()) == 300


# --- outside sources and reproducibility ------------------------------------------------------------------

@pytest.mark.library
def test_outside_library_labels_are_in_the_role_vocabulary_and_reviewed():
    from dev.build import outside_models

    overrides = outside_models.load_overrides()
    for source in outside_models.SOURCES:
        index = json.loads((OUTSIDE / source / "index.json").read_text())
        assert index["summary"]["models"] >= 30
        ids = {r["id"] for r in index["models"]}
        for record in index["models"]:
            vocabulary = index["roles"][record["category"]]
            assert all(c["role"] in vocabulary for c in record["components"])
            assert record["split"] == "outside"
        # Every reviewed override names a model that was built (or skipped on purpose).
        assert all(key in ids or overrides[key].get("_category") == "skip"
                   for key in overrides if key.startswith(outside_models.SOURCES[source][0] + "-"))
    assert outside_models.category_of("loungeDesignSofa") == "sofa"
    assert outside_models.category_of("loungeChairRelax") == "armchair"
    assert outside_models.category_of("kitchenFridge") is None


@pytest.mark.library
def test_two_small_evaluation_runs_give_identical_reports(tmp_path):
    from dev.eval import segmentation as evaluation

    reports = []
    for k in range(2):
        report = tmp_path / f"run{k}.json"
        evaluation.main(["--limit", "12", "--rounds", "8", "--no-tune", "--report", str(report),
                         "--figure", str(tmp_path / f"run{k}.svg")])
        data = json.loads(report.read_text())
        data.pop("seconds")
        reports.append(data)
    assert reports[0] == reports[1]
    assert reports[0]["sources"]["kenney_furniture_kit"]["held_out"] is True
    assert reports[0]["sources"]["quaternius"]["held_out"] is True  # never trained on by the shipped set
    for key in ("local", "global", "local+global", "local+global+context", "one_label", "components",
                "with_evidence", "without_evidence"):
        assert "role_accuracy" in reports[0]["sources"]["sh3d"][key]
    for source in ("sh3d", "quaternius", "kenney_furniture_kit"):
        block = reports[0]["sources"][source]
        assert {"accuracy", "role_accuracy"} <= set(block["with_evidence"]) <= set(block["without_evidence"])
        for category, entry in reports[0]["by_category"][source].items():
            assert {"with_evidence", "without_evidence", "one_label"} <= set(entry), category
        for truth, shares in reports[0]["confusion"][source].items():
            assert sum(shares.values()) == pytest.approx(1.0, abs=0.01), truth


# --- label conventions and the report --------------------------------------------------------------------

@pytest.mark.library
def test_sofas_and_chairs_follow_the_reviewed_conventions():
    # database/overrides/roles.json (_sofas, _chairs): a sofa's loose cushions are its pillows, seat or back,
    # never a separate "cushion"; a chair's pedestal is its legs, its seat slats its seat.
    index = json.loads((MODELS / "index.json").read_text())
    by_id = {r["id"]: r for r in index["models"]}
    sofas = [r for r in index["models"] if r["category"] == "sofa"]
    assert sofas and all(c["role"] != "cushion" for r in sofas for c in r["components"])
    roles_of = {mid: [c["role"] for c in by_id[mid]["components"]] for mid in
                ("sh3d-blendswap-cc0-sillaBlanca", "sh3d-scopia-wood_bank") if mid in by_id}
    if "sh3d-blendswap-cc0-sillaBlanca" in roles_of:
        assert roles_of["sh3d-blendswap-cc0-sillaBlanca"][0] == "legs"
    if "sh3d-scopia-wood_bank" in roles_of:
        assert {"seat", "back"} <= set(roles_of["sh3d-scopia-wood_bank"])


def test_the_report_copies_the_psb_accuracies_or_says_why_not(tmp_path):
    from dev.eval import segmentation as evaluation

    direct = tmp_path / "direct.json"
    direct.write_text(json.dumps({"chair": {"accuracy": 0.961234}, "table": {"accuracy": 0.97}}))
    assert evaluation.psb_block(direct, log=lambda *_: None)["chair"]["accuracy"] == 0.9612
    nested = tmp_path / "nested.json"
    nested.write_text(json.dumps({"categories": {"Chair": {"accuracy_by_area": {"graph_cut": 0.95}}}}))
    lines = []
    block = evaluation.psb_block(nested, log=lines.append)
    assert block["chair"]["accuracy"] == 0.95 and "table" not in block
    assert any("table" in line for line in lines)
    assert evaluation.psb_block(tmp_path / "missing.json", log=lines.append) is None
    assert "could not be read" in lines[-1]


def test_the_outside_overrides_name_components_known_roles_and_say_why():
    # An override outside the vocabulary is ignored, so a typo in the reviewed file would pass unseen.
    from dev.build import outside_models
    from furniture_colorizer.core import roles

    known = {r for c in roles.CATEGORIES for r in c.roles}
    overrides = outside_models.load_overrides()
    assert overrides, "the reviewed outside overrides file is missing"
    for model_id, entries in overrides.items():
        assert model_id.split("-")[0] in {tag for tag, _, _ in outside_models.SOURCES.values()}, model_id
        assert entries.get("_note"), f"{model_id}: every override says why"
        for key, role in entries.items():
            if key.startswith("_"):
                continue
            assert key.isdigit() or key.startswith("material:"), (model_id, key)
            assert role in known, (model_id, key, role)


@pytest.mark.library
def test_outside_beds_sofas_and_cases_follow_the_written_conventions():
    # docs/conventions.md: a cover's turned-down fold is bedclothes and the feet under a bed frame are legs;
    # a sofa's platform under the seat cushions is its frame; a case's knobs and bars are handles, not the
    # door or drawer they sit on, and a counter slab over the carcass is its top.
    roles_of = {}
    for source in ("kenney_furniture_kit", "quaternius"):
        index = json.loads((OUTSIDE / source / "index.json").read_text())
        for record in index["models"]:
            roles_of[record["id"]] = record
    bed = [c["role"] for c in roles_of["kenney-bedDouble"]["components"]]
    assert bed[7] == "bedclothes" and bed[2:6] == ["legs"] * 4
    assert "headboard" not in {c["role"] for c in roles_of["quaternius-Mar_2016-Bed"]["components"]}
    for sofa in ("Sofa", "Sofa2", "Sofa3"):
        assert roles_of[f"quaternius-March_2019-{sofa}"]["components"][0]["role"] == "frame", sofa
    assert roles_of["kenney-kitchenCabinet"]["components"][4]["role"] == "top"
    cases = {"nightstand", "cabinet", "wardrobe", "bookcase", "tv_stand"}
    for model_id, record in roles_of.items():
        if record["category"] not in cases:
            continue
        for c in record["components"]:
            group = record["groups"][c["group"]].lower()
            material = record["materials"][c["material"]]["name"].lower()
            own_part = group != record["catalog_name"].lower()  # not the root object named after the model
            if material.startswith("metal") and own_part and ("door" in group or "drawer" in group):
                assert c["role"] == "handle", (model_id, group, material, c["role"])
