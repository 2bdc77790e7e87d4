"""Single-piece meshes: the largest component labelled face by face, on real library meshes made one piece."""

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from furniture_colorizer.core import components, roles, single_piece
from furniture_colorizer.core import face_labels as fl
from furniture_colorizer.core import segmentation as seg
from single_piece_mesh import ARMCHAIR, SOFA, joined, read

ROOT = Path(__file__).resolve().parents[1]
FACES = ROOT / "database" / "face_labels"


@pytest.fixture(scope="module")
def classifiers():
    return seg.ClassifierSet.load(ROOT / "database" / "segmentation")


@pytest.fixture(scope="module")
def faces():
    return single_piece.FaceClassifierSet.load(FACES, seg.feature_digest(), lambda c: roles.category(c).roles)


@pytest.fixture(scope="module")
def sofa():
    """The sample room's sofa (17 pieces: frame, seat cushions, back cushions, legs) welded into one piece."""
    vertices, triangles = read(SOFA)
    return vertices, joined(vertices, triangles), triangles


def area_agreement(vertices, triangles, a, b):
    areas = seg.component_areas(vertices, triangles, np.arange(len(triangles)), len(triangles))
    return float(areas[np.asarray(a) == np.asarray(b)].sum() / areas.sum())


def face_roles(result):
    return result.component_role[result.tri_component]


def test_shipped_face_classifiers_match_the_features_and_cover_the_segmented_categories(faces, classifiers):
    # A change to core/mesh_features.py without `make face-labels` fails here (and the product falls back
    # to components only).
    covered = {c for c in roles.FURNITURE if classifiers.for_category(c) is not None}
    assert covered <= set(faces.categories)
    for category in covered:
        assert faces.for_category(category).labels == roles.category(category).roles
        assert faces.for_category(category).uses_position
    size = sum(p.stat().st_size for p in FACES.iterdir())
    assert size < 3_000_000  # of the 60 MB the shipped database may take


def test_a_real_sofa_welded_into_one_piece_gets_its_parts(sofa, classifiers, faces):
    original, welded, triangles = sofa
    assert components.triangle_components(welded, triangles).max() == 0  # one piece indeed
    before = seg.segment(welded, triangles, "sofa", classifiers)
    assert len(set(before.component_labels())) == 1  # components alone: one part for everything
    result = seg.segment(welded, triangles, "sofa", classifiers, face_classifiers=faces)
    assert "labelled face by face" in result.note
    assert set(result.component_labels()) >= {"frame", "seat", "back"}
    assert len(result.face_labels()) == len(triangles)
    n = int(result.tri_component.max()) + 1
    assert result.role_scores.shape == (n, len(roles.category("sofa").roles))
    assert len(result.component_area) == n and np.isclose(result.component_area.sum(), before.component_area.sum())
    assert np.all((result.confidence > 0) & (result.confidence <= 1))
    # The parts agree with what the component vote gives the same sofa in its separate pieces (0.88 when
    # measured), far more than one part for everything does.
    reference = seg.segment(original, triangles, "sofa", classifiers)
    agreement = area_agreement(original, triangles, face_roles(result), face_roles(reference))
    assert agreement > 0.8
    assert agreement > area_agreement(original, triangles, face_roles(before), face_roles(reference)) + 0.3


def test_a_one_piece_armchair_body_stays_its_frame(classifiers, faces):
    # The library's convention: an armchair's one-piece upholstered body is its frame. Welded into one piece,
    # the armchair is labelled as its separate pieces are (frame, and the arms the vote gives), not torn up.
    vertices, triangles = read(ARMCHAIR)
    welded = joined(vertices, triangles)
    result = seg.segment(welded, triangles, "armchair", classifiers, face_classifiers=faces)
    reference = seg.segment(vertices, triangles, "armchair", classifiers)
    assert "labelled face by face" in result.note
    assert area_agreement(vertices, triangles, face_roles(result), face_roles(reference)) > 0.85


def test_image_parts_cut_the_piece_between_what_the_image_tells_apart(sofa, classifiers, faces):
    _, welded, triangles = sofa
    parts = [("frame", "legs", "arms"), ("seat", "back", "cushion", "pillow")]
    result = seg.segment(welded, triangles, "sofa", classifiers, parts=parts, face_classifiers=faces)
    assert set(result.component_labels()) == {"+".join(p) for p in parts}
    for c, p in enumerate(result.component_part):
        assert result.roles[result.component_role[c]] in parts[p]  # each piece's role lies in its part


def test_loose_pieces_keep_their_component_vote(sofa, classifiers, faces):
    _, welded, triangles = sofa
    # a loose block below the sofa: under a tenth of the area, so the welded body dominates
    box = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float) * [5.0, 5.0, 2.0]
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    cube = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    vertices = np.concatenate([welded, box + welded.min(axis=0) - [0, 0, 10.0]])
    tris = np.concatenate([triangles, cube + len(welded)])
    plain = seg.segment(vertices, tris, "sofa", classifiers)
    assert plain.tri_component.max() == 1
    result = seg.segment(vertices, tris, "sofa", classifiers, face_classifiers=faces)
    loose = np.arange(len(triangles), len(tris))
    piece = np.unique(result.tri_component[loose])
    assert len(piece) == 1 and not np.isin(piece, result.tri_component[: len(triangles)]).any()
    assert np.allclose(result.role_scores[piece[0]], plain.role_scores[plain.tri_component[loose[0]]])
    assert len(set(result.component_role[result.tri_component[: len(triangles)]])) >= 3


def test_models_of_many_pieces_are_not_touched(classifiers, faces):
    vertices, triangles = read(SOFA)
    plain = seg.segment(vertices, triangles, "sofa", classifiers)
    assert plain.component_area.max() < single_piece.DOMINANT_SHARE * plain.component_area.sum()
    result = seg.segment(vertices, triangles, "sofa", classifiers, face_classifiers=faces)
    assert np.array_equal(result.tri_component, plain.tri_component)
    assert np.array_equal(result.role_scores, plain.role_scores) and result.note == plain.note


def test_the_graph_cut_of_a_20k_face_piece_takes_under_a_second_of_cpu(classifiers, faces):
    vertices, triangles = read(SOFA)
    welded = joined(vertices, triangles)
    # two copies side by side, welded: a 21k-face single piece
    shifted = welded + [welded[:, 0].max() - welded[:, 0].min(), 0, 0]
    V = np.concatenate([welded, shifted])
    T = np.concatenate([triangles, triangles + len(welded)])
    V = joined(V, T)
    assert len(T) > 20_000 and components.triangle_components(V, T).max() == 0
    features = seg.extract_features(V, T)
    one = np.zeros(len(T), np.int64)
    clf = faces.for_category("sofa")
    cpu = []
    for _ in range(2):
        c = time.process_time()
        split = single_piece.split_component(V, T, one, 0, features.sample.faces, features.local, clf)
        cpu.append(time.process_time() - c - split.seconds["unary"])  # less the propagation, timed apart
    # CPU seconds, not wall: on the shared 2-core machine wall time is several times the CPU's
    # (0.47 s of CPU, 2.2 s of wall at a load of 8 when measured).
    assert len(split.new_components) >= 3 and min(cpu) < 1.0


def damaged(kind, vertices, triangles):
    """The mesh broken one way, and which of its faces are the original ones (in order)."""
    rng = np.random.default_rng(1)
    n = len(triangles)
    if kind == "flipped normals":
        flip = rng.random(n) < 0.5
        return vertices, np.where(flip[:, None], triangles[:, ::-1], triangles), n
    if kind == "duplicate faces":
        return vertices, np.concatenate([triangles, triangles[rng.choice(n, n // 10, replace=False)]]), n
    if kind == "non-manifold edges":
        pick = rng.choice(n, 300, replace=False)
        tips = vertices[triangles[pick]].mean(axis=1) + [0, 0, 1.0]
        fins = np.column_stack([triangles[pick, 0], triangles[pick, 1], len(vertices) + np.arange(300)])
        return np.concatenate([vertices, tips]), np.concatenate([triangles, fins]), n
    if kind == "huge coordinates":
        return vertices * 1e6 + 1e6, triangles, n
    raise AssertionError(kind)


@pytest.mark.parametrize("kind", ["flipped normals", "duplicate faces", "non-manifold edges"])
def test_damaged_single_pieces_are_segmented(sofa, classifiers, faces, kind):
    _, welded, triangles = sofa
    clean = face_roles(seg.segment(welded, triangles, "sofa", classifiers, face_classifiers=faces))
    vertices, tris, n = damaged(kind, welded, triangles)
    result = seg.segment(vertices, tris, "sofa", classifiers, face_classifiers=faces)
    assert "labelled face by face" in result.note
    labels = face_roles(result)
    assert len(labels) == len(tris) and len(set(labels[:n])) >= 3
    assert area_agreement(welded, triangles, labels[:n], clean) > 0.8


def test_huge_coordinates_are_segmented_and_a_piece_there_is_split_alike(sofa, classifiers, faces):
    _, welded, triangles = sofa
    vertices, tris, _ = damaged("huge coordinates", welded, triangles)
    # Welding goes by distance relative to the object's size, so at 1e6 the piece is still one piece,
    # labelled face by face as at the original coordinates.
    assert len(np.unique(components.triangle_components(vertices, tris))) == 1
    result = seg.segment(vertices, tris, "sofa", classifiers, face_classifiers=faces)
    assert "labelled face by face" in result.note
    assert len(result.face_labels()) == len(tris) and len(set(face_roles(result))) >= 3
    # As one piece, the faces get the labels they get at the original coordinates.
    one = np.zeros(len(tris), np.int64)
    labels = []
    for v in (welded, vertices):
        features = seg.extract_features(v, tris, one)
        split = single_piece.split_component(v, tris, one, 0, features.sample.faces, features.local,
                                             faces.for_category("sofa"))
        label_of = dict(zip(split.new_components.tolist(), split.label.tolist()))
        labels.append(np.array([label_of[c] for c in split.tri_component.tolist()]))
    assert len(set(labels[1])) >= 3 and area_agreement(welded, tris, labels[0], labels[1]) > 0.95


@pytest.mark.parametrize("vertices, triangles, message", [
    (np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]]), np.array([[0, 1, 2]]), "zero area"),
    (np.array([[0, 0, 0], [1, 0, np.nan], [0, 1, 0]]), np.array([[0, 1, 2]]), "infinite or undefined"),
    (np.eye(3), np.array([[0, 1, 5]]), "missing vertices"),
])
def test_single_pieces_that_cannot_be_segmented_get_a_message(classifiers, faces, vertices, triangles, message):
    with pytest.raises(seg.SegmentationError, match=message):
        seg.segment(vertices, triangles, "chair", classifiers, face_classifiers=faces)


def test_a_piece_without_a_sampled_face_is_refused_with_a_message(sofa, faces):
    _, welded, triangles = sofa
    features = seg.extract_features(welded, triangles)
    one = np.zeros(len(triangles), np.int64)
    with pytest.raises(fl.FaceLabelError, match="no sampled face"):
        single_piece.split_component(welded, triangles, one, 0, features.sample.faces[:0], features.local[:0],
                                     faces.for_category("sofa"))


def test_two_hundred_and_fifty_materials_take_bounded_time(sofa, classifiers, faces):
    _, welded, triangles = sofa
    # 250 material slots in patches along the face order, as an export with a material per face group gives
    tri_material = np.arange(len(triangles)) * 250 // len(triangles)
    t = time.perf_counter()
    tri_component, materials, _ = seg.structure_components(welded, triangles, tri_material)
    result = seg.segment(welded, triangles, "sofa", classifiers, tri_component=tri_component,
                         component_group=materials, face_classifiers=faces)
    seconds = time.perf_counter() - t
    assert tri_component.max() + 1 >= 250 and len(result.face_labels()) == len(triangles)
    assert seconds < 20  # measured about 1 s alone; generous for a loaded machine


def test_stale_or_corrupt_face_classifiers_are_refused_with_a_message(tmp_path, faces):
    def load(folder, digest=seg.feature_digest()):
        return single_piece.FaceClassifierSet.load(folder, digest, lambda c: roles.category(c).roles)

    with pytest.raises(fl.FaceLabelError, match="missing"):
        load(tmp_path)
    faces.save(tmp_path / "set", seg.feature_digest(), {})
    assert set(load(tmp_path / "set").categories) == set(faces.categories)
    with pytest.raises(fl.FaceLabelError, match="other features"):
        load(tmp_path / "set", "another-digest")
    index = json.loads((tmp_path / "set" / single_piece.INDEX).read_text())
    index["categories"]["chair"] = "sofa"
    (tmp_path / "set" / single_piece.INDEX).write_text(json.dumps(index))
    with pytest.raises(fl.FaceLabelError, match="does not match its roles"):
        load(tmp_path / "set")
    index["categories"]["chair"] = "no-such-classifier"
    (tmp_path / "set" / single_piece.INDEX).write_text(json.dumps(index))
    with pytest.raises(fl.FaceLabelError, match="corrupt"):
        load(tmp_path / "set")


def test_segment_tool_splits_a_single_piece_obj(sofa, tmp_path):
    _, welded, triangles = sofa
    path = tmp_path / "sofa_one_piece.obj"
    yz = np.column_stack([welded[:, 0], welded[:, 2], -welded[:, 1]])  # back to the file's Y up, in cm
    path.write_text("".join(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in yz)
                    + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in triangles))
    out = subprocess.run([sys.executable, str(ROOT / "cli" / "run.py"), "fcol_segment", str(path),
                          "--category", "sofa", "--unit", "cm", "--up", "y", "--json"],
                         capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert len(report["faces"]) == len(triangles) and len(set(report["faces"])) >= 3
    assert "labelled face by face" in report["note"] and len(report["components"]) >= 3


def test_a_scaled_smoothness_follows_the_face_count_and_survives_the_arrays(faces, tmp_path):
    clf = faces.for_category("sofa")
    scaled = fl.FaceClassifier(clf.labels, clf.boost, clf.columns, 8.0, 10_000.0)
    assert scaled.smoothness_for(10_000) == 8.0 and np.isclose(scaled.smoothness_for(40_000), 16.0)
    assert np.isclose(scaled.smoothness_for(100), 0.8)
    assert fl.FaceClassifier(clf.labels, clf.boost, clf.columns, 8.0).smoothness_for(100) == 8.0  # not scaled
    scaled.save(tmp_path / "scaled.npz")
    assert fl.FaceClassifier.load(tmp_path / "scaled.npz").reference_faces == 10_000.0
    with pytest.raises(fl.FaceLabelError, match="reference face count"):
        fl.FaceClassifier(clf.labels, clf.boost, clf.columns, 8.0, -1.0)
