"""An action runs with one BLAS thread and gives the process its threads back after it."""

import numpy as np
import pytest

threadpoolctl = pytest.importorskip("threadpoolctl")

from furniture_colorizer.core import blas  # noqa: E402


def _blas_threads():
    return [i["num_threads"] for i in threadpoolctl.threadpool_info() if i["user_api"] == "blas"]


def test_one_thread_while_an_action_runs_then_as_before():
    np.dot(np.ones((4, 4)), np.ones((4, 4)))  # numpy's BLAS loaded
    before = _blas_threads()
    assert before

    @blas.one_thread_while
    def action(x):
        assert set(_blas_threads()) == {1}
        return x + 1

    assert action(1) == 2
    assert _blas_threads() == before
    with pytest.raises(ZeroDivisionError):
        blas.one_thread_while(lambda: 1 / 0)()
    assert _blas_threads() == before  # given back when the action fails too


def test_segmentation_scores_are_the_same_whatever_the_callers_threads():
    """Kept results (bridge/kept.py) are read back by every action: a segmentation computed under the
    caller's two BLAS threads would differ in its last bits from one computed under one."""
    from pathlib import Path

    from furniture_colorizer.core import obj, roles, segmentation, single_piece

    root = Path(__file__).resolve().parents[1]
    sofa = obj.read_obj(root / "samples" / "room" / "models" / "sofa2" / "sofa2.obj")
    vertices = sofa.vertices * 0.01  # centimetres, as the file has it
    classifiers = segmentation.ClassifierSet.load(root / "database" / "segmentation")
    faces = single_piece.FaceClassifierSet.load(root / "database" / "face_labels", segmentation.feature_digest(),
                                                lambda c: roles.category(c).roles)
    scores = []
    for threads in (1, 2):
        with threadpoolctl.threadpool_limits(threads, user_api="blas"):
            scores.append(segmentation.segment(vertices, sofa.triangles, "sofa", classifiers,
                                               face_classifiers=faces).role_scores)
    assert np.array_equal(scores[0], scores[1])
