"""The MRF sampler of "Recommend scheme" (core/mrf.py) against exact enumeration."""

import numpy as np
import pytest

from furniture_colorizer.core import mrf
from furniture_colorizer.core.errors import ColorizerError


def _random_problem(seed, nodes=6, states=10, pair_scale=1.0, density=1.0):
    rng = np.random.default_rng(seed)
    unary = [rng.normal(size=states) for _ in range(nodes)]
    edges = [(i, j, pair_scale * rng.normal(size=(states, states)))
             for i in range(nodes) for j in range(i + 1, nodes) if rng.random() < density]
    return mrf.Problem(unary, edges)


def test_sampler_reaches_the_exact_optimum_of_random_small_problems():
    hits = 0
    for seed in range(50):
        problem = _random_problem(1000 + seed, pair_scale=1.5, density=0.8)
        exact = mrf.enumerate_exact(problem, top_k=1)
        got = mrf.sample(problem, seed=seed, top_k=1)
        assert got.best_energy >= exact.best_energy - 1e-9  # nothing beats the enumeration
        hits += got.best_energy <= exact.best_energy + 1e-9
    assert hits / 50 >= 0.99


def test_annealing_is_the_alternative_and_also_works():
    problem = _random_problem(7)
    exact = mrf.enumerate_exact(problem, top_k=1)
    got = mrf.sample(problem, seed=1, method="anneal")
    assert got.best_energy == pytest.approx(exact.best_energy)
    with pytest.raises(mrf.MRFError, match="unknown method"):
        mrf.sample(problem, method="greedy")


def test_enumeration_ranks_every_configuration():
    problem = _random_problem(3, nodes=3, states=4)
    exact = mrf.enumerate_exact(problem, top_k=100)
    assert len(exact.configs) == 64
    assert np.all(np.diff(exact.energies) >= 0)
    np.testing.assert_allclose(problem.energies(exact.configs), exact.energies)


def test_sampler_is_deterministic_under_a_seed():
    problem = _random_problem(11, nodes=8, states=12)
    a = mrf.sample(problem, seed=5, top_k=20)
    b = mrf.sample(problem, seed=5, top_k=20)
    np.testing.assert_array_equal(a.configs, b.configs)
    np.testing.assert_array_equal(a.energies, b.energies)
    assert a.sweeps == b.sweeps


def test_samples_are_distinct_and_ranked_by_their_exact_energy():
    problem = _random_problem(12, nodes=7, states=9)
    result = mrf.sample(problem, seed=0, top_k=25)
    assert len(result.configs) == 25
    assert len({c.tobytes() for c in result.configs}) == 25
    assert np.all(np.diff(result.energies) >= 0)
    np.testing.assert_allclose(problem.energies(result.configs), result.energies)
    assert result.stopped == "stable" and result.distinct >= 25


def test_locks_hold_and_the_rest_is_optimal_given_them():
    problem = _random_problem(21)
    locks = {0: 3, 4: 9}
    result = mrf.sample(problem, seed=2, top_k=10, locks=locks)
    assert np.all(result.configs[:, 0] == 3) and np.all(result.configs[:, 4] == 9)
    exact = mrf.enumerate_exact(problem, top_k=1, locks=locks)
    assert result.best_energy == pytest.approx(exact.best_energy)
    np.testing.assert_array_equal(exact.best[[0, 4]], [3, 9])


def test_every_node_locked_returns_the_locked_configuration():
    problem = _random_problem(4, nodes=3, states=5)
    locks = {0: 1, 1: 2, 2: 4}
    result = mrf.sample(problem, seed=0, locks=locks)
    np.testing.assert_array_equal(result.best, [1, 2, 4])
    assert result.stopped == "fixed" and len(result.configs) == 1
    assert result.best_energy == pytest.approx(problem.energy([1, 2, 4]))
    single = mrf.Problem([[2.0], [1.0]], [(0, 1, [[0.5]])])  # nothing to choose either
    assert mrf.sample(single).best_energy == pytest.approx(3.5)


def test_progress_reports_fractions_and_stops_when_told():
    problem = _random_problem(5, nodes=6, states=10)
    seen = []
    full = mrf.sample(problem, seed=0, progress=lambda f: seen.append(f), progress_every=2)
    assert seen and all(0 <= f <= 1 for f in seen) and seen == sorted(seen)
    calls = []

    def cancel(fraction):
        calls.append(fraction)
        return False

    stopped = mrf.sample(problem, seed=0, progress=cancel, progress_every=3)
    assert stopped.stopped == "cancelled" and stopped.sweeps == 3 and len(calls) == 1
    assert stopped.sweeps < full.sweeps
    assert len(stopped.configs) >= 1 and np.isfinite(stopped.best_energy)


def test_tied_nodes_move_together_to_a_matching_optimum():
    # Four "chairs" whose pair terms reward equal states, and mismatching
    # state 7 is expensive: the optimum, all at 7, is out of reach of
    # single-site moves from any matching set; the tied move gets there.
    states = 12
    rng = np.random.default_rng(0)
    w = np.zeros((states, states))
    np.fill_diagonal(w, -5.0)
    w[7, :] = w[:, 7] = 20.0
    w[7, 7] = -5.0
    unary = []
    for _ in range(4):
        u = rng.uniform(0, 0.2, states)
        u[7] = -0.5
        unary.append(u)
    edges = [(i, j, w) for i in range(4) for j in range(i + 1, 4)]
    untied = mrf.Problem(unary, edges)
    problem = mrf.Problem(unary, edges, ties=[[0, 1, 2, 3]])
    exact = mrf.enumerate_exact(problem, top_k=1)
    np.testing.assert_array_equal(exact.best, [7, 7, 7, 7])
    assert sum(mrf.sample(untied, seed=s).best_energy > exact.best_energy + 1 for s in range(5)) >= 3
    for seed in range(5):
        assert mrf.sample(problem, seed=seed).best_energy == pytest.approx(exact.best_energy)
    # The tied move's bookkeeping is the exact change of the energy.
    x = rng.integers(states, size=(6, 4))
    tied, now = problem.tie([0, 1, 2, 3]).energies(x)
    for r in range(6):
        for s in (0, 7):
            moved = np.full(4, s)
            assert tied[r, s] - now[r] == pytest.approx(problem.energy(moved) - problem.energy(x[r]), abs=1e-4)


def test_bad_problems_are_refused_clearly():
    with pytest.raises(mrf.MRFError, match="no nodes"):
        mrf.Problem([])
    with pytest.raises(mrf.MRFError, match="no states"):
        mrf.Problem([[1.0], []])
    with pytest.raises(mrf.MRFError, match="not finite"):
        mrf.Problem([[1.0, np.nan]])
    with pytest.raises(mrf.MRFError, match="matrix"):
        mrf.Problem([[1.0, 2.0], [0.0]], [(0, 1, np.zeros((2, 2)))])
    with pytest.raises(mrf.MRFError, match="two different nodes"):
        mrf.Problem([[1.0], [0.0]], [(0, 0, np.zeros((1, 1)))])
    problem = _random_problem(0, nodes=3, states=4)
    with pytest.raises(mrf.MRFError, match="lock"):
        mrf.sample(problem, locks={0: 4})
    with pytest.raises(mrf.MRFError, match="lock"):
        mrf.sample(problem, locks={5: 0})
    with pytest.raises(mrf.MRFError, match="too many"):
        mrf.enumerate_exact(_random_problem(0, nodes=7, states=10))
    assert issubclass(mrf.MRFError, ColorizerError)


def test_the_sampler_stops_on_the_exact_best_energy_not_its_running_sums():
    # Energies of some 1e5 (a large room with a strong theme): the replicas' running float32 sums drift
    # by more than the improvement threshold, which must not keep the sampler going to its cap.
    rng = np.random.default_rng(3)
    n, states = 12, 200
    unary = [1e4 + rng.normal(0, 300, states) for _ in range(n)]
    w = rng.normal(0, 60, (states, states))
    w = 0.5 * (w + w.T)
    problem = mrf.Problem(unary, [(i, j, w) for i in range(n) for j in range(i + 1, n)], ties=[list(range(n))])
    result = mrf.sample(problem, seed=0)
    assert result.stopped == "stable" and result.sweeps < 4 * mrf.PATIENCE
    # The stop is the configurations' best energy, exact: no better one turns up by sampling much longer.
    longer = mrf.sample(problem, seed=0, patience=300)
    assert longer.best_energy >= result.best_energy - 1e-9


def test_a_contracted_problem_is_the_original_with_each_group_at_one_state():
    problem = _random_problem(11, nodes=7, states=5, density=0.8)
    groups = [[1, 4, 5], [2, 6]]
    small = mrf.contract(problem, groups)
    assert small.members == ((0,), (1, 4, 5), (2, 6), (3,))
    rng = np.random.default_rng(3)
    configs = rng.integers(5, size=(40, 4))
    full = small.expand(configs)
    assert np.all(full[:, 4] == full[:, 1]) and np.all(full[:, 6] == full[:, 2])
    np.testing.assert_allclose(small.problem.energies(configs), problem.energies(full), rtol=1e-12, atol=1e-12)
    # Its optimum is the original's best configuration among those whose groups match.
    every = mrf.enumerate_exact(problem, top_k=5 ** 7).configs
    matching = every[(every[:, 4] == every[:, 1]) & (every[:, 5] == every[:, 1]) & (every[:, 6] == every[:, 2])]
    exact = mrf.enumerate_exact(small.problem, top_k=1)
    np.testing.assert_array_equal(small.expand(exact.configs)[0], matching[0])
    got = mrf.sample(small.problem, seed=0, top_k=1)
    assert got.best_energy == pytest.approx(exact.best_energy)
    with pytest.raises(ColorizerError, match="overlap"):
        mrf.contract(problem, [[1, 2], [2, 3]])
