"""An action runs with one BLAS thread and gives the process its threads back after it."""

import numpy as np
import pytest

threadpoolctl = pytest.importorskip("threadpoolctl")

from furniture_colorizer.app import blas  # noqa: E402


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
