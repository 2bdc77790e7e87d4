"""JointBoost: multiclass GentleBoost with regression stumps shared across classes.

Torralba, Murphy and Freeman, "Sharing visual features for multiclass and
multiview object detection", IEEE PAMI 29(5), 2007; the classifier Kalogerakis,
Hertzmann and Singh ("Learning 3D mesh segmentation and labeling", SIGGRAPH
2010) train on per-face features. scikit-learn has no equivalent.

Each class c has a score H(x, c), built up one stump per round. A round's stump
is fitted by weighted least squares to the targets z = +1 (class c) / -1 of a
*subset* S of the classes at once:

    h(x, c) = a    if x_f > theta and c in S
              b    if x_f <= theta and c in S
              k_c  if c not in S           (a per-class constant)

What is shared is the feature, the threshold and the two values a, b: one
split serves every class in S. Sharing is why JointBoost and not one-vs-all:
a cue common to several labels (say, height separating seat and back from
legs) is found once, so the model needs fewer rounds, and a label with few
training faces borrows the split its neighbours justify. Searching all 2^C
subsets is replaced by Torralba's greedy forward search: start from the best
single class, keep adding the class that lowers the error most, and keep the
best subset seen (C steps of at most C candidates).

Thresholds come from B quantile bins per feature, fixed once at fit time; each
round histograms the weights per (class, feature, bin) with np.bincount and a
cumulative sum scores every threshold of every feature in one array operation.

Probabilities are the softmax of H over classes (Kalogerakis normalise exp(H)
the same way). Classes with no training weight get probability 0. At predict
time a NaN feature compares as "not above" the threshold, i.e. goes to the
<= branch (fit refuses NaN/inf).
"""

from __future__ import annotations

import numpy as np

# Stop once the best split lowers the weighted squared error (weights sum to
# 1) by no more than this over per-class constants alone: no feature helps.
_TOLERANCE = 1e-10
# Cap on the boolean temporary used to bin the training data (elements).
_BIN_CHUNK = 1 << 22
_FIELDS = ("features", "thresholds", "a", "b", "k", "subsets", "seen", "bin_edges")


class JointBoost:
    """A trained model: R stumps as parallel arrays (build it with JointBoost.fit).

    features (R,) int, thresholds (R,), a (R,), b (R,), k (R, C), subsets (R, C) bool
    (the classes S each stump is shared by), seen (C,) bool (classes with training
    weight), bin_edges (D, bins - 1) (the candidate thresholds, +inf where unused).
    A constant stump (fitted when no split helps) has an empty subset.
    """

    n_classes: int
    n_features: int

    def __init__(self, features, thresholds, a, b, k, subsets, seen, bin_edges):
        self.bin_edges = np.asarray(bin_edges, dtype=np.float64)
        self.seen = np.asarray(seen)
        if self.bin_edges.ndim != 2 or self.bin_edges.shape[0] < 1:
            raise ValueError("bin_edges must be a (n_features, bins - 1) array")
        if self.seen.ndim != 1 or self.seen.dtype != np.bool_ or not self.seen.any():
            raise ValueError("seen must be a bool array, one entry per class, with some class seen")
        self.n_features, self.n_classes = self.bin_edges.shape[0], self.seen.size
        self.features = np.asarray(features)
        if self.features.ndim != 1 or self.features.dtype.kind not in "iu":
            raise ValueError("features must be a 1-D integer array")
        self.features = self.features.astype(np.int64)
        r, c = self.features.size, self.n_classes
        self.thresholds, self.a, self.b, self.k = (np.asarray(v, dtype=np.float64) for v in (thresholds, a, b, k))
        self.subsets = np.asarray(subsets)
        for name, shape in (("thresholds", (r,)), ("a", (r,)), ("b", (r,)), ("k", (r, c)), ("subsets", (r, c))):
            if getattr(self, name).shape != shape:
                raise ValueError(f"{name} has shape {getattr(self, name).shape}, expected {shape}")
        if self.subsets.dtype != np.bool_:
            raise ValueError("subsets must be a bool array")
        if np.any((self.features < 0) | (self.features >= self.n_features)):
            raise ValueError("a stump uses a feature index out of range")
        if np.isnan(self.thresholds).any() or not all(np.isfinite(v).all() for v in (self.a, self.b, self.k)):
            raise ValueError("stump thresholds and values must not be NaN (values must be finite)")
        # H(x) = sum_r [x_f > theta_r] * S_r (a_r - b_r) + sum_r (S_r b_r + ~S_r k_r): one matmul.
        # Boosting reuses the same (feature, threshold) many times, so those stumps merge into one
        # column, and constant stumps drop out: fewer columns to gather, compare and multiply.
        self._offset = np.where(self.subsets, self.b[:, None], self.k).sum(axis=0)
        slope = self.subsets * (self.a - self.b)[:, None]
        pairs, which = np.unique(np.column_stack([self.features, self.thresholds]), axis=0, return_inverse=True)
        merged = np.zeros((len(pairs), c))
        np.add.at(merged, which.reshape(-1), slope)
        keep = np.any(merged != 0, axis=1)
        self._columns, self._cuts, self._slope = pairs[keep, 0].astype(np.intp), pairs[keep, 1], merged[keep]

    # ----------------------------------------------------------------- fit
    @classmethod
    def fit(cls, X, y, n_classes, sample_weight=None, rounds=300, bins=32, seed=0) -> "JointBoost":
        """Train on X (N, D) and labels y in [0, n_classes), weighted by sample_weight (N,).

        Stops after `rounds` stumps or once no split improves on per-class
        constants. The fit is deterministic; ties go to the lowest feature,
        threshold and class index, so `seed` (kept for a stable signature)
        changes nothing.
        """
        X, y, sw = _check_training(X, y, n_classes, sample_weight)
        if int(rounds) != rounds or rounds < 1:
            raise ValueError(f"rounds must be a positive integer, got {rounds!r}")
        if int(bins) != bins or bins < 2:
            raise ValueError(f"bins must be an integer >= 2, got {bins!r}")
        bins, C = int(bins), int(n_classes)
        seen = np.bincount(y, weights=sw, minlength=C) > 0
        # Sorted by class, each class's positive samples are one contiguous slice.
        order = np.argsort(y, kind="stable")
        X, y, sw = X[order], y[order], sw[order]
        starts = np.searchsorted(y, np.arange(C + 1))
        N, D = X.shape
        # Zero-weight samples must not move the thresholds either: they do not exist for the fit.
        edges = _bin_edges(X[sw > 0], bins)
        valid = np.isfinite(edges)
        binned = _digitize(X, edges)
        flat = (binned + np.arange(D) * bins).ravel()
        z = np.where(y[:, None] == np.arange(C), 1.0, -1.0)
        with np.errstate(divide="ignore"):
            log_sw = np.log(sw)[:, None]  # zero weights become -inf: they never count
        H = np.zeros((N, C))
        stumps = []
        for _ in range(int(rounds)):
            # w = sw * exp(-z H), in logs so long runs cannot overflow; the scale is irrelevant.
            log_w = log_sw - z * H
            w = np.exp(log_w - log_w.max())
            w /= w.sum()
            W, Z = (h.reshape(C, D, bins) for h in _histograms(flat, w, starts, D * bins))
            stats = _split_sums(W, Z)
            # Every feature's bins cover all samples: feature 0 gives the class totals.
            total_w, total_z = W[:, 0].sum(axis=1), Z[:, 0].sum(axis=1)
            k = _safe_ratio(total_z, total_w)
            gain, f, j, S = _greedy_subset(*stats, k * total_z, valid)
            if gain <= _TOLERANCE:
                # No split helps: one last constant step fits the class biases, then stop.
                stumps.append((0, np.inf, 0.0, 0.0, k, np.zeros(C, bool)))
                H += k
                break
            wle, zle, wgt, zgt = (s[S, f, j].sum() for s in stats)
            # |a|, |b| <= 1 exactly; the clip only guards a side whose sums are rounding noise.
            a, b = np.clip([_safe_ratio(zgt, wgt), _safe_ratio(zle, wle)], -1.0, 1.0)
            k = np.where(S, 0.0, k)
            stumps.append((f, edges[f, j], a, b, k, S))
            H += np.where(S, np.where(binned[:, f] > j, a, b)[:, None], k)
        f, t, a, b, k, S = zip(*stumps)
        return cls(np.array(f, np.int64), t, a, b, np.array(k), np.array(S), seen, edges)

    # ------------------------------------------------------------- predict
    def decision_function(self, X) -> np.ndarray:
        """H(x, c) for every sample and class, (N, C) float64."""
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != self.n_features:
            raise ValueError(f"X must have shape (n_samples, {self.n_features}), got {X.shape}")
        above = np.take(X, self._columns, axis=1) > self._cuts  # NaN compares False: the <= branch
        return above.astype(np.float64) @ self._slope + self._offset

    def predict_proba(self, X) -> np.ndarray:
        """Softmax of H over classes, (N, C); classes never seen in training get 0."""
        H = np.where(self.seen, self.decision_function(X), -np.inf)
        H -= H.max(axis=1, keepdims=True)
        p = np.exp(H)
        return p / p.sum(axis=1, keepdims=True)

    def predict(self, X) -> np.ndarray:
        """Most probable class per sample, (N,) int64."""
        return np.argmax(np.where(self.seen, self.decision_function(X), -np.inf), axis=1)

    # --------------------------------------------------------- persistence
    def to_arrays(self, prefix="") -> dict[str, np.ndarray]:
        """Plain numeric arrays (no objects) for np.savez; n_classes/n_features follow from shapes."""
        return {prefix + name: np.array(getattr(self, name)) for name in _FIELDS}

    @classmethod
    def from_arrays(cls, arrays: dict, prefix="") -> "JointBoost":
        values = []
        for name in _FIELDS:
            if prefix + name not in arrays:
                raise ValueError(f"JointBoost arrays lack {prefix + name!r}")
            value = np.asarray(arrays[prefix + name])
            if value.dtype.kind not in "biuf":
                raise ValueError(f"JointBoost array {prefix + name!r} is not numeric ({value.dtype})")
            values.append(value)
        return cls(*values)


# ------------------------------------------------------------------ helpers
def _check_training(X, y, n_classes, sample_weight):
    X = np.asarray(X)
    if X.ndim != 2 or X.shape[0] < 1 or X.shape[1] < 1:
        raise ValueError(f"X must be a non-empty (n_samples, n_features) array, got shape {X.shape}")
    if X.dtype.kind not in "biuf":
        raise ValueError(f"X must be numeric, got dtype {X.dtype}")
    X = X.astype(np.float64)
    if not np.isfinite(X).all():
        raise ValueError("X contains NaN or infinite values; clean or impute the features before fitting")
    if int(n_classes) != n_classes or n_classes < 1:
        raise ValueError(f"n_classes must be a positive integer, got {n_classes!r}")
    y = np.asarray(y)
    if y.shape != (X.shape[0],):
        raise ValueError(f"y must have shape ({X.shape[0]},), got {y.shape}")
    if y.dtype.kind not in "biuf" or (y.dtype.kind == "f" and not np.all(np.mod(y, 1) == 0)):
        raise ValueError("y must hold integer class labels")
    if y.min() < 0 or y.max() >= n_classes:
        raise ValueError(f"labels must lie in [0, {int(n_classes)}), got [{y.min()}, {y.max()}]")
    if sample_weight is None:
        sw = np.ones(X.shape[0])
    else:
        sw = np.asarray(sample_weight, dtype=np.float64)
        if sw.shape != y.shape:
            raise ValueError(f"sample_weight must have shape {y.shape}, got {sw.shape}")
        if not np.isfinite(sw).all() or (sw < 0).any() or sw.sum() <= 0:
            raise ValueError("sample_weight must be finite, non-negative and not all zero")
    return X, y.astype(np.int64), sw / sw.sum()


def _bin_edges(X, bins):
    """Per-feature candidate thresholds (D, bins-1), sorted, padded with +inf."""
    q = np.quantile(X, np.arange(1, bins) / bins, axis=0).T
    duplicate = np.zeros(q.shape, bool)
    duplicate[:, 1:] = q[:, 1:] == q[:, :-1]
    # A threshold at the maximum leaves nothing above it, so a constant feature has none.
    q[duplicate | (q >= X.max(axis=0)[:, None])] = np.inf
    return np.sort(q, axis=1)


def _digitize(X, edges):
    """Bin j of x is the number of edges below x, so x > edges[j] exactly when bin > j."""
    out = np.empty(X.shape, np.intp)
    step = max(1, _BIN_CHUNK // edges.size)
    for s in range(0, len(X), step):
        out[s : s + step] = (X[s : s + step, :, None] > edges).sum(axis=2)
    return out


def _histograms(flat, w, starts, size):
    """Per class, the sums of w and of w*z over each (feature, bin); flat is (N*D,)."""
    N, C = w.shape
    D = flat.size // N
    rows = flat.reshape(N, D)
    W, P = np.empty((C, size)), np.empty((C, size))
    for c in range(C):
        W[c] = np.bincount(flat, weights=np.repeat(w[:, c], D), minlength=size)
        lo, hi = starts[c], starts[c + 1]
        P[c] = np.bincount(rows[lo:hi].ravel(), weights=np.repeat(w[lo:hi, c], D), minlength=size)
    # z is +1 on the positives and -1 elsewhere: sum w z = 2 * positives - all.
    return W, 2 * P - W


def _split_sums(W, Z):
    """(w, wz) sums at or below and above every threshold, each (C, D, bins-1)."""
    cw, cz = np.cumsum(W, axis=2), np.cumsum(Z, axis=2)
    wle, zle = cw[..., :-1], cz[..., :-1]
    return wle, zle, np.maximum(cw[..., -1:] - wle, 0.0), cz[..., -1:] - zle


def _safe_ratio(num, den):
    num, den = np.asarray(num, np.float64), np.asarray(den, np.float64)
    return np.divide(num, den, out=np.zeros(np.broadcast(num, den).shape), where=den > 0)


def _greedy_subset(wle, zle, wgt, zgt, own, valid):
    """Best (gain, feature, threshold index, subset) by greedy forward selection.

    The weighted squared error of a stump is sum_c W_c - gain, where gain is
    the fit of the shared a, b (Z^2/W per side) minus what the classes in S
    give up from their own constants k_c (own[c] = Z_c^2 / W_c).
    """
    C = own.size
    in_s = np.zeros(C, bool)
    acc = [np.zeros(wle.shape[1:]) for _ in range(4)]
    acc_own = 0.0
    best = (-np.inf, 0, 0, in_s.copy())
    for _ in range(C):
        # Every remaining class as the next member, all features and thresholds at once.
        cw_le, cz_le, cw_gt, cz_gt = (a + s for a, s in zip(acc, (wle, zle, wgt, zgt)))
        gain = _safe_ratio(cz_le**2, cw_le) + _safe_ratio(cz_gt**2, cw_gt) - (acc_own + own)[:, None, None]
        gain[:, ~valid] = -np.inf
        gain[in_s] = -np.inf
        per_class = gain.reshape(C, -1).max(axis=1)
        c = int(np.argmax(per_class))
        if not np.isfinite(per_class[c]):
            break  # no valid threshold anywhere
        in_s[c] = True
        acc = [a + s[c] for a, s in zip(acc, (wle, zle, wgt, zgt))]
        acc_own += own[c]
        if per_class[c] > best[0]:
            f, j = np.unravel_index(int(np.argmax(gain[c])), valid.shape)
            best = (float(per_class[c]), int(f), int(j), in_s.copy())
    return best
