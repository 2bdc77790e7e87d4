import itertools

import numpy as np
import pytest

from furniture_colorizer.core.jointboost import JointBoost


def _bands(n, seed):
    """Three classes needing splits on two different features: x0 > 0.3, else x2 > -0.2, else the rest."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, 4))
    y = np.where(X[:, 0] > 0.3, 0, np.where(X[:, 2] > -0.2, 1, 2))
    return X, y


def _quadrants(n, seed):
    """Four classes by quadrant of (x0, x1): classes 0, 1 share x0 > 0, classes 0, 2 share x1 > 0."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, 3))
    y = 2 * (X[:, 0] < 0) + (X[:, 1] < 0)
    return X, y


def _stump_error(X, y, n_classes, f, theta, subset):
    """Weighted squared error of a stump under uniform weights, from the samples directly."""
    z = np.where(y[:, None] == np.arange(n_classes), 1.0, -1.0)
    above = X[:, f] > theta
    h = np.tile(z.mean(axis=0), (len(y), 1))  # k_c for classes outside S
    if subset:
        s = list(subset)
        h[:, s] = np.where(above, z[above][:, s].mean() if above.any() else 0.0, z[~above][:, s].mean())[:, None]
    return float(((z - h) ** 2).sum())


def test_learns_axis_aligned_splits_on_different_features():
    X, y = _bands(1500, seed=0)
    Xt, yt = _bands(1500, seed=1)
    model = JointBoost.fit(X, y, 3, rounds=100)
    assert (model.predict(X) == y).mean() > 0.95
    assert (model.predict(Xt) == yt).mean() > 0.95
    # The informative features carry the early rounds; later ones may chase bin-edge residue.
    assert set(model.features[:20].tolist()) == {0, 2}


def test_classes_sharing_a_feature_share_stumps():
    X, y = _quadrants(800, seed=2)
    model = JointBoost.fit(X, y, 4, rounds=60)
    assert model.subsets.sum(axis=1).max() > 1
    # The first stump splits on a quadrant axis for the pair of classes on one side of it.
    first = set(np.flatnonzero(model.subsets[0]).tolist())
    assert model.features[0] in (0, 1)
    assert first in ({0, 1}, {2, 3}) if model.features[0] == 0 else first in ({0, 2}, {1, 3})
    assert (model.predict(X) == y).mean() > 0.95


def test_greedy_subset_beats_best_single_class_and_nearly_matches_exhaustive_search():
    X, y = _quadrants(400, seed=3)
    model = JointBoost.fit(X, y, 4, rounds=1)
    f, theta, subset = int(model.features[0]), model.thresholds[0], tuple(np.flatnonzero(model.subsets[0]))
    chosen = _stump_error(X, y, 4, f, theta, subset)
    candidates = [(g, t) for g in range(3) for t in model.bin_edges[g] if np.isfinite(t)]
    single = min(_stump_error(X, y, 4, g, t, (c,)) for g, t in candidates for c in range(4))
    subsets = [s for r in range(1, 5) for s in itertools.combinations(range(4), r)]
    exhaustive = min(_stump_error(X, y, 4, g, t, s) for g, t in candidates for s in subsets)
    assert len(subset) == 2
    assert chosen < single - 0.1 * len(y)
    # Greedy is Torralba's approximation: here it may miss the mirror pair {2, 3} by a few samples.
    assert exhaustive <= chosen <= exhaustive * 1.005
    # The stored values are the weighted means the algorithm defines.
    z = np.where(y[:, None] == np.arange(4), 1.0, -1.0)
    above = X[:, f] > theta
    assert model.a[0] == pytest.approx(z[above][:, list(subset)].mean())
    assert model.b[0] == pytest.approx(z[~above][:, list(subset)].mean())
    outside = [c for c in range(4) if c not in subset]
    np.testing.assert_allclose(model.k[0, outside], z[:, outside].mean(axis=0))


def test_beats_the_majority_baseline_on_noisy_labels():
    rng = np.random.default_rng(4)
    X = rng.normal(size=(3000, 6))
    y = np.digitize(X[:, 1], [-0.2, 0.8])
    noisy = rng.random(len(y)) < 0.25
    y[noisy] = rng.integers(0, 3, noisy.sum())
    model = JointBoost.fit(X[:2000], y[:2000], 3, rounds=40)
    majority = np.bincount(y[2000:]).max() / 1000
    assert (model.predict(X[2000:]) == y[2000:]).mean() > majority + 0.2


def test_sample_weight_shifts_predictions_toward_the_upweighted_class():
    rng = np.random.default_rng(5)
    y = np.repeat([0, 1], 600)
    X = (rng.normal(size=1200) + y)[:, None]
    grid = np.linspace(-2, 3, 501)[:, None]
    plain = JointBoost.fit(X, y, 2, rounds=30).predict(grid).mean()
    heavy = JointBoost.fit(X, y, 2, sample_weight=np.where(y == 1, 5.0, 1.0), rounds=30).predict(grid).mean()
    assert heavy > plain + 0.15


def test_zero_weight_samples_are_ignored():
    X, y = _bands(600, seed=6)
    junk = np.random.default_rng(7).uniform(-1, 1, (200, 4))
    Xj, yj = np.vstack([X, junk]), np.concatenate([y, np.full(200, 2)])
    weights = np.concatenate([np.ones(600), np.zeros(200)])
    clean = JointBoost.fit(X, y, 3, rounds=30)
    padded = JointBoost.fit(Xj, yj, 3, sample_weight=weights, rounds=30)
    np.testing.assert_array_equal(clean.features, padded.features)
    np.testing.assert_array_equal(clean.subsets, padded.subsets)
    np.testing.assert_allclose(clean.decision_function(X), padded.decision_function(X), rtol=0, atol=1e-9)


def test_round_trip_through_npz(tmp_path):
    X, y = _bands(500, seed=8)
    model = JointBoost.fit(X, y, 3, rounds=40)
    arrays = model.to_arrays(prefix="chair_")
    assert all(key.startswith("chair_") for key in arrays)
    assert all(isinstance(v, np.ndarray) and v.dtype.kind in "biuf" for v in arrays.values())
    np.savez(tmp_path / "model.npz", **arrays, other=np.zeros(3))
    with np.load(tmp_path / "model.npz", allow_pickle=False) as data:
        loaded = JointBoost.from_arrays(dict(data), prefix="chair_")
    np.testing.assert_array_equal(loaded.decision_function(X), model.decision_function(X))
    np.testing.assert_array_equal(loaded.predict_proba(X), model.predict_proba(X))
    assert loaded.n_classes == 3 and loaded.n_features == 4


def test_from_arrays_refuses_missing_or_inconsistent_arrays():
    arrays = JointBoost.fit(*_bands(200, seed=9), 3, rounds=5).to_arrays()
    with pytest.raises(ValueError, match="lack 'm_features'"):
        JointBoost.from_arrays(arrays, prefix="m_")
    with pytest.raises(ValueError, match="not numeric"):
        JointBoost.from_arrays({**arrays, "a": np.array(["x"] * 5)})
    with pytest.raises(ValueError, match="k has shape"):
        JointBoost.from_arrays({**arrays, "k": arrays["k"][:, :2]})
    with pytest.raises(ValueError, match="out of range"):
        JointBoost.from_arrays({**arrays, "features": arrays["features"] + 10})


def test_probabilities_sum_to_one_and_unseen_classes_get_none():
    X, y = _bands(500, seed=10)
    model = JointBoost.fit(X, y, 5, rounds=3)  # classes 3 and 4 never occur; few rounds: H alone is not -inf
    p = model.predict_proba(X)
    assert p.shape == (500, 5)
    np.testing.assert_allclose(p.sum(axis=1), 1.0)
    assert p[:, 3:].max() < 1e-12
    assert set(model.predict(X).tolist()) <= {0, 1, 2}
    assert model.decision_function(X).dtype == np.float64


def test_single_class_present():
    X = np.random.default_rng(11).normal(size=(50, 3))
    model = JointBoost.fit(X, np.full(50, 2), 3)
    assert len(model.features) == 1 and not model.subsets.any()  # nothing to split: stops at once
    assert (model.predict(X) == 2).all()
    np.testing.assert_allclose(model.predict_proba(X)[:, 2], 1.0)


def test_constant_features_are_never_selected():
    X, y = _bands(400, seed=12)
    X[:, 2] = 7.0
    model = JointBoost.fit(X, y, 3, rounds=30)
    assert 2 not in model.features
    flat = JointBoost.fit(np.ones((30, 2)), np.r_[np.zeros(20), np.ones(10)].astype(int), 2)
    assert (flat.predict(np.zeros((4, 2))) == 0).all()


def test_tiny_inputs():
    one = JointBoost.fit(np.array([[0.5, 1.0]]), np.array([1]), 2)
    assert one.predict(np.array([[9.0, 9.0]])).tolist() == [1]
    x = np.linspace(0, 1, 40)[:, None]
    line = JointBoost.fit(x, (x[:, 0] > 0.6).astype(int), 2, rounds=10)
    assert (line.predict(x) == (x[:, 0] > 0.6)).all()
    assert line.predict(np.zeros((0, 1))).shape == (0,)


def test_nan_at_predict_takes_the_lower_branch():
    X, y = _bands(300, seed=13)
    model = JointBoost.fit(X, y, 3, rounds=20)
    holes = X[:10].copy()
    holes[:, 0] = np.nan
    lowest = holes.copy()
    lowest[:, 0] = -np.inf
    np.testing.assert_array_equal(model.decision_function(holes), model.decision_function(lowest))


def test_fit_is_deterministic():
    X, y = _bands(300, seed=14)
    a = JointBoost.fit(X, y, 3, rounds=20, seed=0).to_arrays()
    b = JointBoost.fit(X, y, 3, rounds=20, seed=99).to_arrays()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])


@pytest.mark.parametrize(
    "X, y, kwargs, message",
    [
        (np.zeros(5), np.zeros(5, int), {}, "X must be"),
        (np.zeros((0, 2)), np.zeros(0, int), {}, "X must be"),
        (np.zeros((5, 2)), np.zeros(4, int), {}, "y must have shape"),
        (np.zeros((5, 2)), np.full(5, 3), {}, r"labels must lie in \[0, 2\)"),
        (np.zeros((5, 2)), np.full(5, 0.5), {}, "integer class labels"),
        (np.zeros((5, 2)), np.zeros(5, int), {"sample_weight": np.ones(4)}, "sample_weight must have shape"),
        (np.zeros((5, 2)), np.zeros(5, int), {"sample_weight": -np.ones(5)}, "non-negative"),
        (np.zeros((5, 2)), np.zeros(5, int), {"sample_weight": np.zeros(5)}, "not all zero"),
        (np.zeros((5, 2)), np.zeros(5, int), {"rounds": 0}, "rounds"),
        (np.zeros((5, 2)), np.zeros(5, int), {"bins": 1}, "bins"),
        (np.zeros((5, 2)), np.zeros(5, int), {"n_classes": 0}, "n_classes"),
        (np.array([[0.0, np.nan]] * 5), np.zeros(5, int), {}, "NaN or infinite"),
        (np.array([[0.0, np.inf]] * 5), np.zeros(5, int), {}, "NaN or infinite"),
    ],
)
def test_fit_rejects_bad_input(X, y, kwargs, message):
    kwargs = {"n_classes": 2, **kwargs}
    with pytest.raises(ValueError, match=message):
        JointBoost.fit(X, y, **kwargs)


def test_predict_rejects_wrong_shapes():
    model = JointBoost.fit(*_bands(100, seed=15), 3, rounds=5)
    for bad in (np.zeros(4), np.zeros((3, 5)), np.zeros((2, 4, 1))):
        with pytest.raises(ValueError, match=r"shape \(n_samples, 4\)"):
            model.predict(bad)
