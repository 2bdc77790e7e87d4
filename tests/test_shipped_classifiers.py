"""The shipped classifiers, loaded as the product loads them, are usable on today's features.

The product falls back quietly when they are not (bridge/segment.py: no face classifiers, or every
component its category's first role), so a change to core/mesh_features.py without retraining
(`make segmentation`, `make face-labels`) has to fail here.
"""

import numpy as np
import pytest

pytest.importorskip("bpy")

from furniture_colorizer.bridge import segment  # noqa: E402
from furniture_colorizer.core import face_labels as fl  # noqa: E402
from furniture_colorizer.core import roles  # noqa: E402
from furniture_colorizer.core import segmentation as seg  # noqa: E402
from single_piece_mesh import SOFA, joined, read  # noqa: E402

FURNITURE = set(roles.FURNITURE)


@pytest.fixture(scope="module")
def classifiers():
    try:
        return segment.get_classifiers()
    except seg.SegmentationError as exc:
        pytest.fail(f"the product would label every component its first role: {exc}")


@pytest.fixture(scope="module")
def face_classifiers():
    found = segment.get_face_classifiers()
    if found is None:
        try:  # the product only gets None: the loader itself says why
            segment.load_face_classifiers(segment.BUNDLED_FACES)
        except fl.FaceLabelError as exc:
            pytest.fail(f"the product would label single pieces by component only: {exc}")
        pytest.fail("the product gets no face classifiers, though they load")
    return found


@pytest.fixture(scope="module")
def one_piece_sofa():
    vertices, triangles = read(SOFA)
    return joined(vertices, triangles), triangles


def test_shipped_classifiers_are_for_the_features_of_today(classifiers, face_classifiers):
    digest = seg.feature_digest()
    assert classifiers.meta.get("features", digest) == digest
    assert face_classifiers.meta["features"] == digest
    assert set(classifiers.categories) == FURNITURE  # every furniture category has its own or a shared one
    assert set(face_classifiers.categories) == FURNITURE


def test_every_shipped_face_classifier_labels_real_faces(face_classifiers, one_piece_sofa):
    vertices, triangles = one_piece_sofa
    features = seg.extract_features(vertices, triangles)
    faces, local = features.sample.faces, features.local
    for category in sorted(FURNITURE):
        classifier = face_classifiers.for_category(category)
        rows = fl.with_position(vertices, triangles, faces, local) if classifier.uses_position else local
        proba = classifier.predict_proba(rows)
        assert proba.shape == (len(faces), len(roles.category(category).roles)), category
        assert np.isfinite(proba).all() and np.allclose(proba.sum(axis=1), 1.0), category


def test_a_real_one_piece_sofa_is_labelled_face_by_face(classifiers, face_classifiers, one_piece_sofa):
    vertices, triangles = one_piece_sofa
    result = seg.segment(vertices, triangles, "sofa", classifiers, face_classifiers=face_classifiers)
    assert "labelled face by face" in result.note
    assert len(np.unique(result.component_role)) >= 2  # the frame told from the cushions, not one role
