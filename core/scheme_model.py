"""The learned energy of "Recommend scheme" (paper section 5.2, equations 4-7).

Every object of a scene is a node of an MRF whose states are the database's
image objects of its category; a configuration costs (the paper maximises
E = sum log G - ...; this is the same objective with the signs flipped)

    E = E_D + beta * E_S + gamma * E_C,   beta = 1, gamma = 10      (eq. 4)

- E_D (eq. 5): per category five GMMs of 16 kernels, one per palette entry
  (entry k of every palette of the category, CIELAB, largest bin first),
  accumulated by summing their log-likelihoods: E_D(i) = -sum_k log p_k(C_Mi,k).
  A category with fewer than 16 * 10 image objects gets one kernel per 10.
  The paper's palettes are RGB vectors; CIELAB is the space the rest of the
  extension measures palettes in (core/palette.DEFAULT_SPACE).
- E_S (eq. 6): five GMMs of 8 kernels over the joint entries (C_Mi,k, C_Mj,k),
  6-D each, accumulated the same way: the paper splits the data term per
  entry because its instances are few for the feature space, and pairs are
  fewer still. An edge joins two nodes only if their categories co-occur in
  a scene record (two of one category included). Co-occurring pairs number
  1-125 per category pair here, too few for pair-specific mixtures: on scene
  records held out by id, GMMs fit on one pair's co-occurrences alone score
  64 nats per pair below the alternatives. E_S therefore uses one set of pair
  GMMs pooled over every category pair's co-occurrences (both orders), the
  full shrinkage of each pair toward the pooled model. It beats the product
  of the two data GMMs (kind "independent": no pairwise information) by 1.7
  nats per held-out pair, and prefers true partners to swapped ones by 6.7
  nats more than independence does; MAP adaptation toward each pair's own
  pairs (kind "adapted", relevance 1-64) scores 0.05-1.4 nats below pooled.
  `make scheme-model` (python -m dev.train.scheme_model) measures all of these and ships the best
  (database/scheme_model/index.json, "measurement").
- E_C (eq. 7): (1/Z) sum_i sum_k min_j ||C_U,k - C_Mi,j||, CIELAB distances.
  E_D is a log-density, so only its differences between states mean
  anything: Z makes the spread of one node's E_C over its states (themes
  drawn from the database's palettes) equal to the spread of its E_D (both
  as interquartile ranges), "the same magnitude as the first term".

Precomputed per scene (build_problem): every node's unary energies over its
states and every edge's matrix of E_S, so the sampler (core/mrf.py) does
only lookups. The mixtures are stored as plain arrays (NPZ read with
allow_pickle=False) and evaluated here in numpy; scikit-learn only fits them.
"""

from __future__ import annotations

import json
import math
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import mrf
from .errors import ColorizerError, PaletteError
from .jsonfile import read_versioned
from .palette import PALETTE_SIZE, srgb_to_lab

SCHEMA = "furniture_colorizer.scheme_model"
SCHEMA_VERSION = 1
INDEX = "index.json"

BETA = 1.0
GAMMA = 10.0
DATA_KERNELS = 16
PAIR_KERNELS = 8
# Kernels for a small category: one per this many samples (a full-covariance
# kernel has 10 free numbers in 3-D, 28 in 6-D). With REG_COVAR, chosen by the
# held-out log-likelihood of palettes (5 folds, the renders of one model in
# one fold) over 3/5/10/20 samples and 1/4/16/36/64: 10 and 16 were best or
# within 1% of best on chair, sofa and coffee table; the smallest categories
# (12-20 objects) wanted even more smoothing.
SAMPLES_PER_DATA_KERNEL = 10
SAMPLES_PER_PAIR_KERNEL = 10
# How E_S models a co-occurring category pair (dev/train/scheme_model.py
# measures every option on held-out scene records and ships the best):
# "pooled": one set of pair GMMs over the co-occurrences of all categories;
# "adapted_r<r>": those MAP-adapted to the pair's own co-occurrences with
# relevance r; "independent": the product of the two data GMMs.
PAIR_MODEL = "pooled"
# Added to every covariance diagonal, in CIELAB units squared: a standard
# deviation floor of 4 (about two just noticeable differences), so no kernel
# collapses onto the near-identical palettes of one model's renders.
REG_COVAR = 16.0
THEME_SAMPLES = 256
_LOG_2PI = math.log(2 * math.pi)


class SchemeModelError(ColorizerError):
    """The scheme model is missing, corrupt, or cannot serve the scene asked for."""


# ------------------------------------------------------------------ mixtures

@dataclass(frozen=True)
class GMM:
    """A Gaussian mixture as arrays: weights (K,), means (K, D), precision Cholesky (K, D, D).

    prec_chol is upper triangular with precision = prec_chol @ prec_chol.T,
    scikit-learn's `precisions_cholesky_` for covariance_type="full".
    """

    weights: np.ndarray
    means: np.ndarray
    prec_chol: np.ndarray

    @staticmethod
    def from_sklearn(gm) -> "GMM":
        if gm.covariance_type != "full":
            raise SchemeModelError(f"only full-covariance mixtures are stored, not {gm.covariance_type!r}")
        return GMM(np.array(gm.weights_, dtype=np.float64), np.array(gm.means_, dtype=np.float64),
                   np.array(gm.precisions_cholesky_, dtype=np.float64))

    @property
    def dim(self) -> int:
        return self.means.shape[1]

    def check(self, what: str) -> "GMM":
        k = self.weights.shape[0] if self.weights.ndim == 1 else -1
        if (k < 1 or self.means.ndim != 2 or self.means.shape[0] != k
                or self.prec_chol.shape != (k, self.means.shape[1], self.means.shape[1])):
            raise SchemeModelError(f"{what}: mixture arrays of inconsistent shapes")
        if not all(np.all(np.isfinite(a)) for a in (self.weights, self.means, self.prec_chol)):
            raise SchemeModelError(f"{what}: mixture arrays are not finite")
        if np.any(self.weights <= 0) or abs(self.weights.sum() - 1) > 1e-6:
            raise SchemeModelError(f"{what}: mixture weights are not a distribution")
        if np.any(np.diagonal(self.prec_chol, axis1=1, axis2=2) <= 0):
            raise SchemeModelError(f"{what}: a precision Cholesky factor is not positive definite")
        return self

    def _log_norm(self) -> np.ndarray:
        """log w_c + log |precision_c|^(1/2) - D/2 log 2 pi, per kernel."""
        log_det = np.log(np.diagonal(self.prec_chol, axis1=1, axis2=2)).sum(axis=1)
        return np.log(self.weights) + log_det - 0.5 * self.dim * _LOG_2PI

    def log_joint(self, x: np.ndarray) -> np.ndarray:
        """log w_c N(x_n | mu_c, Sigma_c), (K, N), for x (N, D)."""
        x = np.asarray(x, dtype=np.float64)
        # y = (x - mu) @ L, so ||y||^2 is the Mahalanobis distance.
        y = np.einsum("nd,kde->kne", x, self.prec_chol) - np.einsum("kd,kde->ke", self.means, self.prec_chol)[:, None]
        return self._log_norm()[:, None] - 0.5 * np.einsum("kne,kne->kn", y, y)

    def log_likelihood(self, x: np.ndarray) -> np.ndarray:
        """log p(x) for x (N, D); equals scikit-learn's score_samples."""
        return _logsumexp0(self.log_joint(x))

    def adapted(self, x: np.ndarray, relevance: float, weight: float = 1.0) -> "GMM":
        """MAP adaptation of means and weights to data x (Reynolds et al. 2000, GMM-UBM).

        Kernel c moves toward the data by alpha_c = n_c / (n_c + relevance),
        n_c its soft count, so a kernel the data hardly touch stays as it was
        and a pair with few samples keeps the pooled model. `weight` scales the
        counts (0.5 where each sample is there in both orders).
        """
        log_r = self.log_joint(x)
        resp = np.exp(log_r - _logsumexp0(log_r))  # (K, N)
        n_c = resp.sum(axis=1) * weight
        mean_c = (resp @ np.asarray(x, dtype=np.float64)) * weight / np.maximum(n_c, 1e-12)[:, None]
        alpha = n_c / (n_c + relevance)
        means = alpha[:, None] * mean_c + (1 - alpha)[:, None] * self.means
        weights = alpha * n_c / max(n_c.sum(), 1e-12) + (1 - alpha) * self.weights
        return GMM(weights / weights.sum(), means, self.prec_chol.copy())

    def cross_log_likelihood(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """log p([a_i, b_j]) for every i, j: (Na, Nb), for a (Na, Da) and b (Nb, D - Da).

        The Mahalanobis term of a concatenation splits into a row part, a
        column part and a cross product, so all Na x Nb pairs cost one matrix
        product per kernel instead of Na * Nb evaluations.
        """
        a = np.asarray(a, dtype=np.float64)
        b = np.asarray(b, dtype=np.float64)
        da = a.shape[1]
        offset = np.einsum("kd,kde->ke", self.means, self.prec_chol)
        ya = np.matmul(a[None], self.prec_chol[:, :da]) - offset[:, None]  # (K, Na, D)
        yb = np.matmul(b[None], self.prec_chol[:, da:])                    # (K, Nb, D)
        row = self._log_norm()[:, None] - 0.5 * (ya * ya).sum(axis=2)
        col = -0.5 * (yb * yb).sum(axis=2)
        # log w_c N = row_c(a) + col_c(b) - ya.yb, built and reduced in place
        # over (K, Na, Nb) in float32: four times faster than float64 here and
        # within 1e-4 nats of it (the terms are O(1e3) at most).
        t = np.matmul(ya.astype(np.float32), -yb.transpose(0, 2, 1).astype(np.float32))
        t += row.astype(np.float32)[:, :, None]
        t += col.astype(np.float32)[:, None, :]
        top = t.max(axis=0)
        t -= top
        np.exp(t, out=t)
        return top.astype(np.float64) + np.log(t.sum(axis=0), dtype=np.float64)

    def to_arrays(self, prefix: str) -> dict:
        return {f"{prefix}weights": self.weights, f"{prefix}means": self.means, f"{prefix}prec_chol": self.prec_chol}

    @staticmethod
    def from_arrays(arrays: dict, prefix: str, dim: int, what: str) -> "GMM":
        try:
            gmm = GMM(*(np.asarray(arrays[f"{prefix}{k}"], dtype=np.float64)
                        for k in ("weights", "means", "prec_chol")))
        except KeyError as exc:
            raise SchemeModelError(f"{what}: missing array {exc}") from None
        gmm.check(what)
        if gmm.dim != dim:
            raise SchemeModelError(f"{what}: mixture of dimension {gmm.dim}, expected {dim}")
        return gmm


def _logsumexp0(a: np.ndarray) -> np.ndarray:
    top = a.max(axis=0)
    return top + np.log(np.exp(a - top).sum(axis=0))


def kernel_count(n_samples: int, max_kernels: int, samples_per_kernel: int) -> int:
    """The documented rule for small categories: one kernel per `samples_per_kernel` samples, 1..max."""
    return int(min(max_kernels, max(1, n_samples // samples_per_kernel)))


def fit_gmm(x: np.ndarray, max_kernels: int, samples_per_kernel: int, *, seed: int = 0,
            n_independent: int | None = None) -> GMM:
    """A seeded full-covariance GMM of x (N, D), with kernel_count() kernels.

    `n_independent` is the number of independent samples when x holds each
    one more than once (both orders of a same-category pair).
    """
    import warnings

    from sklearn.mixture import GaussianMixture
    from threadpoolctl import threadpool_limits

    x = np.asarray(x, dtype=np.float64)
    distinct = len(np.unique(np.round(x, 6), axis=0))
    k = min(kernel_count(n_independent or len(x), max_kernels, samples_per_kernel), distinct)
    with warnings.catch_warnings(), threadpool_limits(1):
        warnings.simplefilter("ignore")  # convergence warnings on tiny categories
        gm = GaussianMixture(k, covariance_type="full", reg_covar=REG_COVAR, n_init=1, max_iter=200,
                             random_state=seed).fit(x)
    return GMM.from_sklearn(gm)


# --------------------------------------------------------------- the model

def palettes_lab(objects) -> np.ndarray:
    """(N, 5, 3) CIELAB palettes of image objects."""
    return srgb_to_lab(np.stack([o.palette.colors for o in objects])) if objects else np.zeros((0, PALETTE_SIZE, 3))


def pair_key(a: str, b: str) -> tuple:
    return (a, b) if a <= b else (b, a)


@dataclass
class PairModel:
    records: int       # scene records holding both categories
    pairs: int         # co-occurring object pairs
    kind: str          # "pooled" | "adapted" | "independent"
    gmms: list | None = None  # the adapted pair's own five 6-D GMMs


@dataclass
class SchemeModel:
    data: dict                 # category -> five 3-D GMMs (entry k of its palettes)
    counts: dict               # category -> image objects fit on
    pooled: list | None        # five 6-D GMMs over (entry k of one object, entry k of the other)
    pairs: dict                # pair_key -> PairModel, for every pair that co-occurs in a record
    theme_scale: float         # Z of equation 7
    params: dict = field(default_factory=dict)
    measurement: dict = field(default_factory=dict)
    _cache: dict = field(default_factory=dict, repr=False)

    # ---- energies
    def data_energy(self, category: str, lab: np.ndarray) -> np.ndarray:
        """E_D of each palette (N, 5, 3) as a state of `category`: -sum_k log p_k (eq. 5)."""
        if category not in self.data:
            raise SchemeModelError(f"the scheme model has no data term for category {category!r}; "
                                   "refit it on this database with `make scheme-model`")
        return -sum(g.log_likelihood(lab[:, k]) for k, g in enumerate(self.data[category]))

    def pair_gmms(self, cat_a: str, cat_b: str) -> list | None:
        """The five 6-D GMMs of E_S between two categories, ordered as pair_key; None if they are independent."""
        pm = self.pairs.get(pair_key(cat_a, cat_b))
        if pm is None or pm.kind == "independent":
            return None
        return pm.gmms if pm.kind == "adapted" else self.pooled

    def pair_energy(self, cat_a: str, lab_a: np.ndarray, cat_b: str, lab_b: np.ndarray) -> np.ndarray | None:
        """E_S (Na, Nb) between states of two categories (eq. 6); None where there is no pairwise term.

        For one category both orders are averaged, so the matrix of a node
        pair with the same states is symmetric.
        """
        gmms = self.pair_gmms(cat_a, cat_b)
        if gmms is None:
            return None
        if cat_a > cat_b:
            return self.pair_energy(cat_b, lab_b, cat_a, lab_a).T
        out = -sum(g.cross_log_likelihood(lab_a[:, k], lab_b[:, k]) for k, g in enumerate(gmms))
        if cat_a == cat_b:
            back = out.T if lab_a.shape == lab_b.shape and np.array_equal(lab_a, lab_b) else \
                -sum(g.cross_log_likelihood(lab_b[:, k], lab_a[:, k]) for k, g in enumerate(gmms)).T
            out = 0.5 * (out + back)
        return out

    def theme_distance(self, theme: np.ndarray, lab: np.ndarray) -> np.ndarray:
        """sum_k min_j ||C_U,k - C_Mi,j|| (eq. 7 before 1/Z) of palettes (N, 5, 3) to an sRGB theme (5, 3)."""
        u = srgb_to_lab(check_palette(theme))
        gaps = np.linalg.norm(u[None, :, None, :] - lab[:, None, :, :], axis=-1)
        return gaps.min(axis=2).sum(axis=1)

    def cached(self, key, compute):
        """compute(), remembered under `key`: energies of the same states are reused across runs and nodes.

        Keys name states by image object id, so one model serves one database.
        """
        if key not in self._cache:
            if len(self._cache) >= CACHE_ENTRIES:
                self._cache.pop(next(iter(self._cache)))  # the oldest
            self._cache[key] = compute()
        return self._cache[key]

    def clear_cache(self) -> None:
        self._cache.clear()

    # ---- storage
    def save(self, folder: str | Path, extra: dict | None = None) -> Path:
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        arrays = {}
        for cat, gmms in self.data.items():
            for k, g in enumerate(gmms):
                arrays.update(g.to_arrays(f"{cat}/{k}/"))
        np.savez_compressed(folder / "data.npz", **arrays)
        arrays = {}
        for k, g in enumerate(self.pooled or ()):
            arrays.update(g.to_arrays(f"pooled/{k}/"))
        for (a, b), pm in self.pairs.items():
            for k, g in enumerate(pm.gmms if pm.kind == "adapted" else ()):
                arrays.update(g.to_arrays(f"{a}|{b}/{k}/"))
        np.savez_compressed(folder / "pairs.npz", **arrays)
        kernels = lambda gmms: [len(g.weights) for g in gmms]  # noqa: E731
        index = {
            "schema": SCHEMA, "schema_version": SCHEMA_VERSION,
            "built_by": "dev/train/scheme_model.py", "colour_space": "lab", "palette_size": PALETTE_SIZE,
            "files": {"data": "data.npz", "pairs": "pairs.npz"},
            "params": self.params, "theme_scale": self.theme_scale,
            "categories": {c: {"image_objects": self.counts[c], "kernels": kernels(gmms)}
                           for c, gmms in sorted(self.data.items())},
            "pooled": {"kernels": kernels(self.pooled)} if self.pooled else None,
            "pairs": [{"categories": [a, b], "records": pm.records, "object_pairs": pm.pairs, "model": pm.kind,
                       **({"kernels": kernels(pm.gmms)} if pm.kind == "adapted" else {})}
                      for (a, b), pm in sorted(self.pairs.items())],
            "measurement": self.measurement, **(extra or {}),
        }
        path = folder / INDEX
        path.write_text(json.dumps(index, indent=1) + "\n", encoding="utf-8")
        return path

    @staticmethod
    def load(folder: str | Path) -> "SchemeModel":
        folder = Path(folder)
        index = read_versioned(folder / INDEX, SCHEMA, SCHEMA_VERSION, SchemeModelError, "scheme model")
        try:
            if index["palette_size"] != PALETTE_SIZE or index["colour_space"] != "lab":
                raise SchemeModelError("the scheme model was fit on other palettes")
            arrays = {}
            for key in ("data", "pairs"):
                with np.load(folder / Path(index["files"][key]).name, allow_pickle=False) as npz:
                    arrays[key] = {k: npz[k] for k in npz.files}
            def five(src, prefix, dim, what):
                return [GMM.from_arrays(arrays[src], f"{prefix}/{k}/", dim, what) for k in range(PALETTE_SIZE)]

            data = {c: five("data", c, 3, f"data term of {c}") for c in index["categories"]}
            counts = {c: int(e["image_objects"]) for c, e in index["categories"].items()}
            pooled = five("pairs", "pooled", 6, "pooled pair term") if index["pooled"] else None
            pairs = {}
            for entry in index["pairs"]:
                a, b = entry["categories"]
                kind = entry["model"]
                if kind not in ("pooled", "adapted", "independent") or (kind == "pooled" and pooled is None):
                    raise SchemeModelError(f"the pair {a}/{b} has an unknown model {kind!r}")
                gmms = five("pairs", f"{a}|{b}", 6, f"pair term of {a}/{b}") if kind == "adapted" else None
                pairs[pair_key(a, b)] = PairModel(int(entry["records"]), int(entry["object_pairs"]), kind, gmms)
            scale = float(index["theme_scale"])
            if not math.isfinite(scale) or scale <= 0:
                raise SchemeModelError("the scheme model's theme scale is not a positive number")
        except SchemeModelError:
            raise
        except (OSError, KeyError, TypeError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            raise SchemeModelError(f"the scheme model in {folder} is corrupt: {exc!r}") from None
        return SchemeModel(data, counts, pooled, pairs, scale, dict(index.get("params", {})),
                           dict(index.get("measurement", {})))


# Energies remembered per model: a chair-chair matrix of 322 x 322 states is 0.8 MB.
CACHE_ENTRIES = 64


def check_palette(colors, what: str = "the theme") -> np.ndarray:
    """A (5, 3) sRGB array in [0, 1], or PaletteError saying what is wrong."""
    try:
        arr = np.asarray(colors, dtype=np.float64)
    except (TypeError, ValueError):
        raise PaletteError(f"{what} is not an array of numbers") from None
    if arr.shape != (PALETTE_SIZE, 3):
        raise PaletteError(f"{what} must be {PALETTE_SIZE} sRGB colours, shape ({PALETTE_SIZE}, 3); got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise PaletteError(f"{what} has values that are not finite numbers")
    if arr.min() < -1e-6 or arr.max() > 1 + 1e-6:
        raise PaletteError(f"{what} has values outside 0..1 (sRGB colours are 0..1)")
    return np.clip(arr, 0.0, 1.0)


# ------------------------------------------------------------------ fitting

def cooccurrences(db, records=None, exclude: frozenset = frozenset()) -> dict:
    """pair_key -> (records, [(id_a, id_b)]) over scene records, ids ordered as the key.

    Every pair of objects of a record counts, two of one category included:
    six chairs round a table are 15 chair pairs and 6 chair-table pairs.
    """
    out = {}
    for rec in (db.scene_records.values() if records is None else records):
        objs = [db.image_objects[o] for o in rec.objects if o not in exclude]
        seen = set()
        for i in range(len(objs)):
            for j in range(i + 1, len(objs)):
                a, b = objs[i], objs[j]
                if a.category > b.category:
                    a, b = b, a
                key = (a.category, b.category)
                out.setdefault(key, [0, []])[1].append((a.id, b.id))
                seen.add(key)
        for key in seen:
            out[key][0] += 1
    return {k: (v[0], v[1]) for k, v in out.items()}


def fit_data(db, *, exclude: frozenset = frozenset(), seed: int = 0) -> tuple[dict, dict]:
    """Five per-entry GMMs per category over its image objects not in `exclude` (eq. 5)."""
    data, counts = {}, {}
    by_cat = {}
    for obj in sorted(db.image_objects.values(), key=lambda o: o.id):
        if obj.id not in exclude:
            by_cat.setdefault(obj.category, []).append(obj)
    for cat, objs in sorted(by_cat.items()):
        lab = palettes_lab(objs)
        data[cat] = [fit_gmm(lab[:, k], DATA_KERNELS, SAMPLES_PER_DATA_KERNEL, seed=seed) for k in range(PALETTE_SIZE)]
        counts[cat] = len(objs)
    return data, counts


def pair_samples(db, key: tuple, id_pairs: list) -> tuple[np.ndarray, float]:
    """Joint palettes (M, 5, 6) of co-occurring pairs, entries (key[0]'s k, key[1]'s k), and each one's count.

    A same-category pair has no order, so it is there in both orders at half weight.
    """
    a = palettes_lab([db.image_objects[i] for i, _ in id_pairs])
    b = palettes_lab([db.image_objects[j] for _, j in id_pairs])
    x = np.concatenate([a, b], axis=2)
    if key[0] == key[1]:
        return np.concatenate([x, np.concatenate([b, a], axis=2)]), 0.5
    return x, 1.0


def fit_pooled(db, cooc: dict, *, seed: int = 0) -> list:
    """Five 6-D GMMs (eq. 6) over the co-occurring pairs of every category pair, in both orders."""
    xs = []
    for key, (_, ids) in sorted(cooc.items()):
        x, _ = pair_samples(db, key, ids)
        xs += [x, x[:, :, [3, 4, 5, 0, 1, 2]]] if key[0] != key[1] else [x]
    x = np.concatenate(xs)
    return [fit_gmm(x[:, k], PAIR_KERNELS, SAMPLES_PER_PAIR_KERNEL, seed=seed, n_independent=len(x) // 2)
            for k in range(PALETTE_SIZE)]


def adapt_pair(pooled: list, db, key: tuple, id_pairs: list, relevance: float) -> list:
    """The pooled pair GMMs MAP-adapted to one category pair's co-occurrences."""
    x, weight = pair_samples(db, key, id_pairs)
    return [g.adapted(x[:, k], relevance, weight) for k, g in enumerate(pooled)]


def fit_theme_scale(db, data: dict, *, seed: int = 0, samples: int = THEME_SAMPLES) -> float:
    """Z of eq. 7: the robust spread of one node's theme distance over its states / that of its E_D.

    Spreads are interquartile ranges of deviations from each category's
    median, pooled over categories; themes are palettes of randomly drawn
    image objects of the database.
    """
    rng = np.random.default_rng(seed)
    objs = sorted(db.image_objects.values(), key=lambda o: o.id)
    picks = rng.choice(len(objs), min(samples, len(objs)), replace=False)
    themes = srgb_to_lab(np.stack([objs[i].palette.colors for i in picks]))
    dev_d, dev_c = [], []
    for cat, gmms in data.items():
        lab = palettes_lab([o for o in objs if o.category == cat])
        if len(lab) < 2:
            continue
        e_d = -sum(g.log_likelihood(lab[:, k]) for k, g in enumerate(gmms))
        dev_d.append(e_d - np.median(e_d))
        gaps = np.linalg.norm(themes[:, None, :, None, :] - lab[None, :, None, :, :], axis=-1)
        e_c = gaps.min(axis=3).sum(axis=2)  # (themes, objects)
        dev_c.append((e_c - np.median(e_c, axis=1, keepdims=True)).ravel())
    if not dev_d:
        raise SchemeModelError("no category has two image objects to fit the theme scale on")
    iqr = lambda v: float(np.subtract(*np.percentile(np.concatenate(v), [75, 25])))  # noqa: E731
    return iqr(dev_c) / iqr(dev_d)


def fit(db, *, pair_model: str = PAIR_MODEL, seed: int = 0, measurement: dict | None = None) -> SchemeModel:
    """The scheme model of a database: data GMMs, the pairwise term of every co-occurring pair, and Z."""
    if pair_model not in ("pooled", "independent") and not pair_model.startswith("adapted_r"):
        raise SchemeModelError(f"unknown pair model {pair_model!r}")
    data, counts = fit_data(db, seed=seed)
    if not data:
        raise SchemeModelError("the database has no image objects to fit a scheme model on")
    cooc = cooccurrences(db)
    pooled = fit_pooled(db, cooc, seed=seed) if pair_model != "independent" and cooc else None
    pairs = {}
    for key, (n_records, ids) in sorted(cooc.items()):
        if pair_model.startswith("adapted_r"):
            relevance = float(pair_model[len("adapted_r"):])
            pairs[key] = PairModel(n_records, len(ids), "adapted", adapt_pair(pooled, db, key, ids, relevance))
        else:
            pairs[key] = PairModel(n_records, len(ids), pair_model)
    params = {"beta": BETA, "gamma": GAMMA, "data_kernels": DATA_KERNELS, "pair_kernels": PAIR_KERNELS,
              "samples_per_data_kernel": SAMPLES_PER_DATA_KERNEL, "samples_per_pair_kernel": SAMPLES_PER_PAIR_KERNEL,
              "pair_model": pair_model, "reg_covar": REG_COVAR, "covariance_type": "full", "seed": seed,
              "fit_on": {"image_objects": len(db.image_objects), "scene_records": len(db.scene_records)}}
    return SchemeModel(data, counts, pooled, pairs, fit_theme_scale(db, data, seed=seed), params, measurement or {})


def record_fold(record_id: str, folds: int) -> int:
    """A record's fold by a stable hash of its id (the same on every machine and run)."""
    return zlib.crc32(record_id.encode("utf-8")) % folds


# -------------------------------------------------------- building the MRF

@dataclass
class SchemeProblem:
    """The MRF of one scene: node i is `categories[i]`, state s of it is `states[i][s]`.

    A state is an image object id, or None for a node locked to an external
    palette. `problem` holds U_i = E_D + gamma E_C (+ beta E_D of independent
    neighbours) and W_ij = beta E_S.
    """

    problem: mrf.Problem
    categories: list
    states: list          # per node, image object ids (None: the external palette)
    palettes: list        # per node, (S, 5, 3) sRGB
    data: list            # per node, E_D of every state
    theme: list           # per node, E_C of every state (eq. 7 with 1/Z), zeros without a theme
    pair_terms: list      # (i, j, E_S matrix or None where the pair is independent)
    beta: float
    gamma: float

    def terms(self, config) -> dict:
        """E_D, E_S, E_C and the total of a configuration (the total is problem.energy(config))."""
        c = np.asarray(config, dtype=np.intp)
        e_d = sum(float(d[c[i]]) for i, d in enumerate(self.data))
        e_c = sum(float(t[c[i]]) for i, t in enumerate(self.theme))
        e_s = 0.0
        for i, j, w in self.pair_terms:
            e_s += float(self.data[i][c[i]] + self.data[j][c[j]]) if w is None else float(w[c[i], c[j]])
        return {"E_D": e_d, "E_S": e_s, "E_C": e_c, "total": e_d + self.beta * e_s + self.gamma * e_c}

    def describe(self, config) -> list:
        """(category, image object id or None) of every node."""
        return [(cat, self.states[i][int(s)]) for i, (cat, s) in enumerate(zip(self.categories, config))]


def _palettes_of(db, ids) -> tuple[np.ndarray, np.ndarray]:
    """(sRGB (N, 5, 3), CIELAB (N, 5, 3)) of image objects' palettes, read-only: they are shared."""
    rgb = np.stack([db.image_objects[o].palette.colors for o in ids])
    lab = srgb_to_lab(rgb)
    rgb.setflags(write=False)
    lab.setflags(write=False)
    return rgb, lab


def build_problem(model: SchemeModel, db, categories, theme=None, *, beta: float = BETA, gamma: float = GAMMA,
                  locks: dict | None = None, states=None, theme_palettes=None, rooms=None) -> SchemeProblem:
    """The MRF of a scene of the given categories (one node each), for a user theme (5, 3) sRGB or None.

    locks {node: image object id | (5, 3) sRGB palette}: the node keeps that
    state, or the palette of its current materials, whose energies are
    computed as a state's; the other nodes are then optimised around it.
    states: per node a list of image object ids to choose from (None: every
    image object of its category).
    theme_palettes: per node None or (S, 5, 3) sRGB palettes of its states
    as they will be written when they differ from the stored ones
    (core/theme_adapt.py). E_C and E_D are measured on them: E_D so that the
    sampler prefers states that stay natural once adapted, not states that
    were natural before. E_S keeps the stored ones (its matrices are shared
    by every theme; per theme they would cost more than the whole sampling).
    rooms: per node the room it stands in (None: one room). E_S joins only
    nodes of one room: it is learned from photos of single rooms, and a home
    of several then costs in proportion to its objects, not their square.
    """
    categories = list(categories)
    if not categories:
        raise SchemeModelError("the scene has no objects with a category to recommend a scheme for")
    for name, value in (("beta", beta), ("gamma", gamma)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
            raise SchemeModelError(f"{name} must be a finite number >= 0, not {value!r}")
    if rooms is not None and len(rooms) != len(categories):
        raise SchemeModelError(f"rooms are given for {len(rooms)} nodes, the scene has {len(categories)}")
    if states is not None and len(states) != len(categories):
        raise SchemeModelError(f"states are given for {len(states)} nodes, the scene has {len(categories)}")
    locks = dict(locks or {})
    for node in locks:
        if not (isinstance(node, (int, np.integer)) and 0 <= node < len(categories)):
            raise SchemeModelError(f"a lock names node {node!r}; the scene has nodes 0..{len(categories) - 1}")
    locks = {int(k): v for k, v in locks.items()}
    theme_rgb = None if theme is None else check_palette(theme)
    by_cat = {}
    for obj in sorted(db.image_objects.values(), key=lambda o: o.id):
        by_cat.setdefault(obj.category, []).append(obj.id)

    ids, labs, keys, rgbs = [], [], [], []
    for i, cat in enumerate(categories):
        if i in locks and not isinstance(locks[i], str):
            rgb = check_palette(locks[i], f"the locked palette of node {i} ({cat})")[None]
            ids.append([None])
            keys.append(("palette", cat, rgb.tobytes()))
        else:
            if i in locks:
                chosen = [locks[i]]
            elif states is not None and states[i] is not None:
                chosen = list(states[i])
            else:
                chosen = by_cat.get(cat, [])
            if not chosen:
                raise SchemeModelError(f"the database has no image objects of category {cat!r} (node {i}), "
                                       "so there are no colour schemes to offer for it; leave it out of the "
                                       "recommendation or add images of it to the database")
            for ident in chosen:
                obj = db.image_objects.get(ident)
                if obj is None or obj.category != cat:
                    raise SchemeModelError(f"{ident!r} is not an image object of category {cat!r} (node {i})")
            ids.append(chosen)
            keys.append(("objects", cat, tuple(chosen)))
            # The states' palettes, remembered by their ids as the energies are: the chairs of a room and
            # every later run share them.
            rgb, lab = model.cached(("palettes", keys[-1]), lambda chosen=chosen: _palettes_of(db, chosen))
            rgbs.append(rgb)
            labs.append(lab)
            continue
        rgbs.append(rgb)
        labs.append(srgb_to_lab(rgb))

    data = [model.cached(("E_D", keys[i]), lambda i=i: model.data_energy(categories[i], labs[i]))
            for i in range(len(categories))]
    if theme_palettes is not None and len(theme_palettes) != len(categories):
        raise SchemeModelError(f"theme palettes are given for {len(theme_palettes)} nodes, "
                               f"the scene has {len(categories)}")
    theme_labs = list(labs)
    adapted_data, adapted_labs = {}, {}
    for i, pal in enumerate(theme_palettes or ()):
        if pal is None:
            continue
        # Nodes of one category share their states' adapted palettes (the same array): their CIELAB and
        # E_D once for them.
        key = (keys[i], id(theme_palettes[i]))
        if key not in adapted_labs:
            pal = np.asarray(pal, dtype=np.float64)
            if pal.shape != labs[i].shape or not np.all(np.isfinite(pal)):
                raise SchemeModelError(f"the theme palettes of node {i} are of shape {pal.shape}, "
                                       f"its states' palettes {labs[i].shape}")
            adapted_labs[key] = srgb_to_lab(np.clip(pal, 0.0, 1.0))
            adapted_data[key] = model.data_energy(categories[i], adapted_labs[key])
        theme_labs[i] = adapted_labs[key]
        data[i] = adapted_data[key]
    theme_terms, distances = [], {}
    for i in range(len(categories)):
        if theme_rgb is None:
            theme_terms.append(np.zeros(len(ids[i])))
            continue
        if id(theme_labs[i]) not in distances:  # once per array of palettes (shared as above)
            distances[id(theme_labs[i])] = model.theme_distance(theme_rgb, theme_labs[i]) / model.theme_scale
        theme_terms.append(distances[id(theme_labs[i])])
    unary = [d + gamma * t for d, t in zip(data, theme_terms)]

    edges, pair_terms = [], []
    n = len(categories)
    for i in range(n):
        for j in range(i + 1, n):
            if pair_key(categories[i], categories[j]) not in model.pairs:
                continue  # never seen together: no edge (paper, section 5.2)
            if rooms is not None and rooms[i] != rooms[j]:
                continue  # in two rooms: E_S was never learned across a wall
            w = model.cached(("E_S", keys[i], keys[j]),
                             lambda i=i, j=j: model.pair_energy(categories[i], labs[i], categories[j], labs[j]))
            pair_terms.append((i, j, w))
            if w is None:
                # Independence: -log p(a, b) = E_D(a) + E_D(b), no coupling.
                unary[i] = unary[i] + beta * data[i]
                unary[j] = unary[j] + beta * data[j]
            elif beta:
                # One scaled matrix per state pair, so edges that share states share it in the sampler.
                edges.append((i, j, w if beta == 1 else model.cached(("beta E_S", keys[i], keys[j], beta),
                                                                     lambda w=w: beta * w)))
    # Nodes with the same states (the chairs of a dining room) may move together.
    same = {}
    for i, key in enumerate(keys):
        same.setdefault(key, []).append(i)
    ties = [group for group in same.values() if len(group) > 1 and len(ids[group[0]]) > 1]
    return SchemeProblem(mrf.Problem(unary, edges, ties), categories, ids, rgbs, data, theme_terms, pair_terms,
                         float(beta), float(gamma))
