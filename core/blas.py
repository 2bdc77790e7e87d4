"""One BLAS thread while an action computes.

Also what keeps results the same whoever computes them: a product summed by
two threads differs in its last bits from one summed by one (a sofa's role
scores by up to 5e-20), and results kept on disk (bridge/kept.py) are read
back by actions of every kind, so each action and the segmentation compute
with one thread.

An action's arrays are small (a room's palettes and a few thousand MRF
states): the BLAS library's own threads, woken for each small product and
left spinning after it, cost more than they give. On this two-core machine,
in runs of `dev.bench --only recommend_write` beside the same with
OPENBLAS_NUM_THREADS=1, they made a warm Recommend plus write take
0.09-0.14 s on the living room and 0.13-0.15 s on the meeting room against
0.085 s and 0.09-0.10 s, with the same results bit for bit. The limit is
the process's while the action runs and is put back after it.
"""

from __future__ import annotations

import contextlib
import functools


@functools.lru_cache(maxsize=1)
def _controller():
    """The process's BLAS libraries, found once (2 ms each time in Blender, which loads many libraries); by
    the first action numpy's and scipy's are loaded. None without threadpoolctl."""
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:  # not bundled: the BLAS libraries' own threads, as numpy sets them
        return None
    return ThreadpoolController()


@contextlib.contextmanager
def one_thread():
    controller = _controller()
    if controller is None:
        yield
        return
    with controller.limit(limits=1, user_api="blas"):
        yield


def one_thread_while(function):
    """`function` run under one_thread()."""
    @functools.wraps(function)
    def run(*args, **kwargs):
        with one_thread():
            return function(*args, **kwargs)

    return run
