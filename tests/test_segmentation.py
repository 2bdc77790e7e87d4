"""Image-guided segmentation with the shipped classifiers, on real furniture meshes."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from furniture_colorizer.core import mesh_features, roles, segmentation as seg
from furniture_colorizer.core import obj as objreader

ROOT = Path(__file__).resolve().parents[1]
CLASSIFIERS = ROOT / "database" / "segmentation"
SOFA = ROOT / "samples" / "room" / "models" / "sofa2" / "sofa2.obj"
ARMCHAIR = ROOT / "samples" / "room" / "models" / "modernArmchair" / "modernArmchair.obj"


def z_up(vertices):
    x, y, z = np.asarray(vertices, dtype=np.float64).T
    return np.stack([x, -z, y], axis=1)


@pytest.fixture(scope="module")
def classifiers():
    return seg.ClassifierSet.load(CLASSIFIERS)


@pytest.fixture(scope="module")
def sofa():
    mesh = objreader.read_obj(SOFA)
    return z_up(mesh.vertices), mesh.triangles


def test_shipped_classifiers_match_the_features_and_cover_the_furniture(classifiers):
    # A change to core/mesh_features.py without retraining (make segmentation) fails here.
    covered = {c for c in roles.FURNITURE if classifiers.for_category(c) is not None}
    assert {"chair", "armchair", "sofa", "bed", "dining_table", "cabinet", "lamp"} <= covered
    for category in covered:
        assert classifiers.for_category(category).roles == roles.category(category).roles


def test_segment_labels_every_component_and_face_of_a_real_sofa(sofa, classifiers):
    vertices, triangles = sofa
    result = seg.segment(vertices, triangles, "sofa", classifiers)
    n = int(result.tri_component.max()) + 1
    assert result.role_scores.shape == (n, len(roles.category("sofa").roles))
    assert len(result.face_labels()) == len(triangles)
    assert set(result.component_labels()) <= set(roles.category("sofa").roles)
    # The sofa has distinct pieces: the classifier does not call them all one thing.
    assert len(set(result.component_labels())) >= 2
    assert np.all((result.confidence > 0) & (result.confidence <= 1))
    assert result.note == "classifier sofa"


def test_image_parts_group_the_roles_and_follow_the_image(sofa, classifiers):
    vertices, triangles = sofa
    by_role = seg.segment(vertices, triangles, "sofa", classifiers)
    parts = [("frame", "legs", "arms"), ("seat", "back", "cushion", "pillow")]
    guided = seg.segment(vertices, triangles, "sofa", classifiers, parts=parts)
    scores = by_role.role_scores
    sofa_roles = roles.category("sofa").roles
    expected = np.stack([scores[:, [sofa_roles.index(r) for r in p]].sum(axis=1) for p in parts], axis=1).argmax(1)
    assert np.array_equal(guided.component_part, expected)
    assert set(guided.component_labels()) <= {"+".join(p) for p in parts}
    one = seg.segment(vertices, triangles, "sofa", classifiers, parts=[sofa_roles])
    assert set(one.component_part) == {0}


def test_the_bed_example_two_or_three_parts_from_the_same_role_scores():
    bed = roles.category("bed").roles
    scores = np.zeros((3, len(bed)))
    scores[0, bed.index("frame")] = 1.0
    scores[1, bed.index("bedclothes")] = 0.7
    scores[1, bed.index("frame")] = 0.3
    scores[2, bed.index("pillow")] = 0.6
    scores[2, bed.index("mattress")] = 0.4
    two = seg.part_scores(scores, bed, [("frame", "headboard", "mattress", "legs"), ("bedclothes", "pillow")])
    three = seg.part_scores(scores, bed, [("frame", "headboard", "mattress", "legs"), ("bedclothes",), ("pillow",)])
    assert two.argmax(1).tolist() == [0, 1, 1]  # bed | bedclothes: the pillows go with the bedclothes
    assert three.argmax(1).tolist() == [0, 1, 2]  # bed | bedclothes | pillows
    with pytest.raises(seg.SegmentationError, match="name no role"):
        seg.part_scores(scores, bed, [("frame",), ("seat",)])


def test_features_are_cached_by_mesh_hash_in_memory_and_on_disk(sofa, tmp_path):
    vertices, triangles = sofa
    cache = seg.FeatureCache(tmp_path, capacity=2)
    first = cache.get(vertices, triangles)
    assert cache.get(vertices, triangles) is first
    assert len(list(tmp_path.glob("*.npz"))) == 1
    again = seg.FeatureCache(tmp_path).get(vertices, triangles)
    assert again.key == first.key and np.array_equal(again.local, first.local)
    moved = vertices.copy()
    moved[0] += 0.01
    assert seg.mesh_key(moved, triangles) != first.key
    (tmp_path / f"{first.key}.npz").write_bytes(b"not an npz")
    assert seg.FeatureCache(tmp_path).get(vertices, triangles).key == first.key  # damaged entry recomputed


def test_bad_meshes_give_clear_errors_or_documented_fallbacks(classifiers):
    with pytest.raises(seg.SegmentationError, match="no faces"):
        seg.segment(np.zeros((3, 3)), np.zeros((0, 3), int), "chair", classifiers)
    with pytest.raises(seg.SegmentationError, match="missing vertices"):
        seg.segment(np.zeros((3, 3)), np.array([[0, 1, 5]]), "chair", classifiers)
    with pytest.raises(seg.SegmentationError, match="zero area"):
        seg.segment(np.zeros((3, 3)), np.array([[0, 1, 2]]), "chair", classifiers)
    with pytest.raises(seg.SegmentationError, match="unknown furniture category"):
        seg.segment(np.eye(3), np.array([[0, 1, 2]]), "spaceship", classifiers)
    # One component, with duplicate vertices, a degenerate face and a zero-area sliver component.
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 0], [5, 5, 5], [5, 5, 5], [5, 5, 5]], float)
    t = np.array([[0, 1, 2], [4, 3, 2], [1, 1, 2], [5, 6, 7]])
    result = seg.segment(v, t, "chair", classifiers)
    assert len(result.component_role) == 2 and np.isfinite(result.role_scores).all()
    # No classifier: every component the bulk role, and the note says so.
    fallback = seg.segment(v, t, "chair", None)
    assert set(fallback.component_labels()) == {"frame"} and "no segmentation classifier" in fallback.note


def test_a_million_face_mesh_costs_a_bounded_sample(classifiers):
    n = 708  # a grid of 2 * 707^2 ~ 1M triangles
    xs, ys = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    vertices = np.stack([xs.ravel(), ys.ravel(), 0.1 * np.sin(6 * xs.ravel())], axis=1)
    i = (np.arange(n - 1)[:, None] * n + np.arange(n - 1)[None, :]).ravel()
    triangles = np.concatenate([np.stack([i, i + 1, i + n], 1), np.stack([i + 1, i + n + 1, i + n], 1)])
    assert len(triangles) > 990_000
    features = seg.extract_features(vertices, triangles, np.zeros(len(triangles), int))
    assert len(features.sample.faces) <= seg.SAMPLE_BUDGET + 4
    assert features.local.shape[1] == len(mesh_features.LOCAL_FEATURE_NAMES)


def test_corrupt_or_foreign_classifier_sets_are_refused(tmp_path, classifiers):
    with pytest.raises(seg.SegmentationError, match="missing"):
        seg.ClassifierSet.load(tmp_path)
    for f in CLASSIFIERS.iterdir():
        (tmp_path / f.name).write_bytes(f.read_bytes())
    index = json.loads((tmp_path / seg.INDEX).read_text())
    index["features"] = "other"
    (tmp_path / seg.INDEX).write_text(json.dumps(index))
    with pytest.raises(seg.SegmentationError, match="other features"):
        seg.ClassifierSet.load(tmp_path)
    index["features"] = seg.feature_digest()
    (tmp_path / seg.INDEX).write_text(json.dumps(index))
    chair = index["classifiers"][index["categories"]["chair"]["classifier"]]["file"]
    (tmp_path / chair).write_bytes(b"\x00" * 64)
    with pytest.raises(seg.SegmentationError, match="corrupt"):
        seg.ClassifierSet.load(tmp_path)


def segment_command(*args):
    return subprocess.run([sys.executable, str(ROOT / "cli" / "run.py"), "fcol_segment", *map(str, args)],
                          capture_output=True, text=True, timeout=120)


def test_segment_tool_prints_a_label_for_every_obj_face_in_file_order():
    out = segment_command(ARMCHAIR, "--category", "armchair", "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    n_faces = sum(1 for line in ARMCHAIR.read_text(errors="replace").splitlines() if line.startswith("f "))
    assert len(report["faces"]) == n_faces
    assert set(report["faces"]) <= set(roles.category("armchair").roles)
    assert sum(c["triangles"] for c in report["components"]) >= n_faces
    assert report["units"]["unit"] == "cm"
    bad = segment_command(ROOT / "README.md", "--category", "chair")
    assert bad.returncode == 2 and bad.stderr.startswith("error:")
    plain = segment_command(ARMCHAIR, "--category", "armchair")
    assert plain.returncode == 0, plain.stderr
    assert plain.stdout.splitlines() == report["faces"]  # without --json: one face label a line, in file order
    assert "components" in plain.stderr


def test_segment_tool_follows_an_image_object():
    db = json.loads((ROOT / "database" / "image_objects.json").read_text())["image_objects"]
    image = next(o for o in db if o["category"] == "armchair" and len(o["parts"]) >= 2)
    out = segment_command(ARMCHAIR, "--category", "armchair", "--image-object", image["id"], "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert set(report["faces"]) <= {"+".join(p["roles"]) for p in image["parts"]}
    wrong = segment_command(ARMCHAIR, "--category", "bed", "--image-object", image["id"])
    assert wrong.returncode == 2 and "not a bed" in wrong.stderr
