"""The file's evidence in the segmentation's unary: features per component, the evidence vote, its storage."""

import json
from dataclasses import replace

import numpy as np
import pytest

from dev.eval import segmentation as evaluation
from dev.train import segmentation as training
from furniture_colorizer.core import evidence as ev
from furniture_colorizer.core import segmentation as seg


@pytest.fixture(scope="module")
def sofas():
    """The library's Sweet Home 3D sofas, with what their files say (the training loader's reading)."""
    models = [m for m in training.load_models(log=lambda *_: None) if m.category == "sofa"]
    assert sum(m.evidence_rows is not None for m in models) >= 5
    return models


@pytest.fixture(scope="module")
def trained(sofas):
    train = [m for m in sofas if m.split == "train"]
    clf = training.train("sofa", seg.roles.category("sofa").roles, train, True, 30, 0.4, evidence=True)
    assert clf.evidence is not None
    return replace(clf, evidence_weight=1.0)


def test_a_material_that_says_nothing_gives_a_row_of_zeros():
    found = ev.ModelEvidence((ev.MaterialEvidence("Material.001"),
                              ev.MaterialEvidence("Eiche", texture="oak.jpg", texture_kind="grain"),
                              ev.MaterialEvidence("Glas klar", opacity=0.3),
                              ev.MaterialEvidence("15 - Default", metallic=0.9)),
                             np.array([0, 0, 1, 2, 3]))
    rows = ev.component_features(ev.component_evidence(found, np.array([0, 0, 1, 2, 3])), [1.0, 1.0, 3.0, 1.0])
    col = {name: k for k, name in enumerate(ev.FEATURE_NAMES)}
    assert rows.shape == (4, len(ev.FEATURE_NAMES))
    assert not rows[0].any()
    assert rows[1, col["says_something"]] and rows[1, col["textured"]] and rows[1, col["texture_grain"]]
    assert rows[1, col["class_wood"]] and not rows[1, col["transparent"]]
    assert rows[2, col["transparent"]] and rows[2, col["class_glass"]]
    assert rows[3, col["metallic"]] and rows[3, col["class_metal"]]
    # How the model uses the material: the glass covers half the area and is its main material.
    assert rows[2, col["material_area_share"]] == 0.5 and rows[2, col["main_material"]]
    assert rows[1, col["material_area_share"]] == pytest.approx(1 / 6) and not rows[1, col["main_material"]]


@pytest.mark.library  # the library's sofas and what their files say (make models)
def test_the_evidence_vote_moves_only_the_components_whose_material_says_something(sofas, trained):
    model = next(m for m in sofas if m.split == "test" and m.evidence_rows is not None
                 and (m.evidence_rows[:, 0] > 0).any())
    plain = trained.role_scores(model.features, component_group=model.component_group)
    silent = trained.role_scores(model.features, component_group=model.component_group,
                                 evidence_rows=np.zeros_like(model.evidence_rows))
    assert np.array_equal(plain, silent)
    with_evidence = trained.role_scores(model.features, evidence_rows=model.evidence_rows)
    says = model.evidence_rows[:, 0] > 0
    without = trained.role_scores(model.features)
    assert not np.allclose(with_evidence[says], without[says])
    assert np.array_equal(with_evidence[~says], without[~says])
    # Off (weight 0), the evidence changes nothing.
    off = trained.role_scores(model.features, evidence_rows=model.evidence_rows, evidence_weight=0.0)
    assert np.array_equal(off, without)


@pytest.mark.library  # the library's sofas and what their files say (make models)
def test_the_evidence_classifier_is_saved_and_loaded_and_other_features_are_refused(sofas, trained, tmp_path):
    seg.save_classifiers(tmp_path, {"sofa": trained}, {"sofa": ("sofa", "test")}, {})
    loaded = seg.ClassifierSet.load(tmp_path).for_category("sofa")
    assert loaded.evidence_weight == 1.0 and loaded.evidence is not None
    model = next(m for m in sofas if m.evidence_rows is not None)
    np.testing.assert_array_equal(loaded.evidence_vote(model.features, model.evidence_rows),
                                  trained.evidence_vote(model.features, model.evidence_rows))
    index = json.loads((tmp_path / seg.INDEX).read_text())
    index["classifiers"]["sofa"]["evidence_features"] = index["classifiers"]["sofa"]["evidence_features"][:-1]
    (tmp_path / seg.INDEX).write_text(json.dumps(index))
    with pytest.raises(seg.SegmentationError, match="other evidence features"):
        seg.ClassifierSet.load(tmp_path)


@pytest.mark.library  # the library's sofas and what their files say (make models)
def test_a_says_nothing_file_segments_as_without_it_with_an_evidence_vote_on(sofas, trained, tmp_path):
    seg.save_classifiers(tmp_path, {"sofa": trained}, {"sofa": ("sofa", "test")}, {})
    classifiers = seg.ClassifierSet.load(tmp_path)
    rng = np.random.default_rng(0)
    vertices = rng.random((40, 3))
    triangles = rng.integers(0, 40, (60, 3))
    grey = ev.ModelEvidence((ev.MaterialEvidence("Material.001"),), np.zeros(60, dtype=np.int64))
    plain = seg.segment(vertices, triangles, "sofa", classifiers)
    again = seg.segment(vertices, triangles, "sofa", classifiers, evidence=grey)
    assert np.array_equal(plain.role_scores, again.role_scores) and again.evidence is None
    named = ev.ModelEvidence((ev.MaterialEvidence("Leder schwarz"),), np.zeros(60, dtype=np.int64))
    told = seg.segment(vertices, triangles, "sofa", classifiers, evidence=named)
    assert not np.allclose(told.role_scores, plain.role_scores)


def test_the_report_keeps_the_keys_another_module_wrote(tmp_path):
    path = tmp_path / "segmentation.json"
    path.write_text(json.dumps({"orientation": {"up_accuracy": 1.0}, "sources": {}, "differences": ["x"]}))
    assert evaluation.foreign_keys(path, {"sources": {"sh3d": {}}}) == {"orientation": {"up_accuracy": 1.0}}
    assert evaluation.foreign_keys(tmp_path / "missing.json", {}) == {}


def test_the_targets_say_what_each_source_reached():
    block = {"glass_rule_only": {"accuracy": 0.96, "role_accuracy": 0.85},
             "tables": {"models": 3, "margin": 0.25}, "glass": {"found_share": 1.0}}
    found = evaluation.targets({"sh3d": {**block, "held_out": False}, "kenney_furniture_kit": {**block, "held_out": True}})
    assert found["sh3d.accuracy"] == {"value": 0.96, "target": 0.95, "met": True}
    assert found["kenney_furniture_kit.role_accuracy"]["met"] is False
    assert found["sh3d.tables_over_one_label"]["met"] and found["kenney_furniture_kit.glass_found"]["met"]
    assert "sh3d.role_accuracy" not in found and "kenney_furniture_kit.accuracy" not in found
