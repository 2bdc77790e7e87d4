"""A pairwise MRF over discrete states and its minimisation by MCMC (paper section 5.2).

The paper minimises E = E_D + beta E_S + gamma E_C (equation 4) over one
state per node with MCMC (UGM), stopping once the energy has been stable for
a number of samples, and lets the user pick among the samples. Here:

    E(x) = sum_i U_i[x_i] + sum_(i,j) W_ij[x_i, x_j]

with the unary energies U_i (S_i,) and pairwise matrices W_ij (S_i, S_j)
precomputed (core/scheme_model.py builds them), so sampling is array lookups.

sample() runs Gibbs sampling with parallel tempering: R replicas at a
geometric ladder of temperatures each resample every node from its exact
conditional (all S_i states at once: the row of U_i plus one row of every
neighbour's matrix), and neighbouring temperatures swap configurations by
the Metropolis rule. The hot replicas cross energy barriers, the cold one
polishes what they find. Nodes with one state space (the chairs of a dining
room) also get a tied move, all of them to one state, because their pair
terms favour equal states and single-site moves then cannot leave a matching
set. Every distinct configuration seen is kept; the top K by energy come
back, the best polished by greedy descent.

Chosen by measurement against annealing (method="anneal", the same moves
with one cooling schedule for all replicas): both reach the exact optimum
of every 6-node x 10-state problem built from database categories; on
random spin-glass-like 6 x 10 problems (N(0, 1) unaries, N(0, 1.5^2) pair
terms, complete graph) 16 replicas with a patience of 30 sweeps reached 100
of 100 optima, annealing 96-99 in the same time, and on an 18-object scene
with 4-322 states per node both always found the best known configuration.

contract() joins groups of nodes that must take one state (the copies of
one model in one room) into one node each, with the same energies; the
sampler and the enumeration then see fewer nodes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .errors import ColorizerError

EXACT_LIMIT = 1_000_000
REPLICAS = 16
PATIENCE = 30        # sweeps without a better best energy before stopping
MAX_SWEEPS = 2000
ANNEAL_SWEEPS = 20   # method="anneal": sweeps of the cooling schedule
# Temperature ladder in units of the typical spread of one node's
# conditional energies: the hottest replica accepts a one-spread worse state
# about one time in e, the coldest is all but greedy.
T_HOT = 1.0
T_COLD = 0.02


class MRFError(ColorizerError):
    """A problem that cannot be sampled: no nodes, empty or non-finite energies, bad locks."""


@dataclass(frozen=True)
class Result:
    configs: np.ndarray   # (K, n) state of every node, best first
    energies: np.ndarray  # (K,) their energies, ascending
    sweeps: int           # sweeps run (each resamples every free node of every replica)
    distinct: int         # distinct configurations seen
    stopped: str          # "stable" | "max_sweeps" | "cancelled" | "exact" | "fixed"

    @property
    def best(self) -> np.ndarray:
        return self.configs[0]

    @property
    def best_energy(self) -> float:
        return float(self.energies[0])


class Problem:
    """Unary energies (one 1-D array per node) and pairwise matrices (i, j, W (S_i, S_j)).

    Several edges may share one matrix object; the sampler then gathers from
    it once for all of them. `ties` are groups of nodes with one state space
    (two chairs of a room): besides single-site moves the sampler proposes
    setting a whole group to one state, which single-site moves cannot reach
    when the group's pair terms favour equal states (the chairs match).
    """

    def __init__(self, unary: Sequence, edges: Sequence = (), ties: Sequence = ()):
        self.unary = [np.asarray(u, dtype=np.float64) for u in unary]
        if not self.unary:
            raise MRFError("the problem has no nodes")
        for i, u in enumerate(self.unary):
            if u.ndim != 1 or len(u) == 0:
                raise MRFError(f"node {i} has no states")
            if not np.all(np.isfinite(u)):
                raise MRFError(f"node {i} has energies that are not finite")
        self.sizes = np.array([len(u) for u in self.unary])
        n = len(self.unary)
        self.edges = []
        finite = set()  # ids of the matrices checked: edges that share one (the chairs') check it once
        for i, j, w in edges:
            if not (0 <= i < n and 0 <= j < n) or i == j:
                raise MRFError(f"edge ({i}, {j}) does not join two different nodes of {n}")
            w = w if isinstance(w, np.ndarray) and w.dtype == np.float64 else np.asarray(w, dtype=np.float64)
            if w.shape != (self.sizes[i], self.sizes[j]):
                raise MRFError(f"edge ({i}, {j}) has a {w.shape} matrix for {self.sizes[i]} x {self.sizes[j]} states")
            if id(w) not in finite:
                if not np.all(np.isfinite(w)):
                    raise MRFError(f"edge ({i}, {j}) has energies that are not finite")
                finite.add(id(w))
            self.edges.append((int(i), int(j), w))
        self.ties = []
        for group in ties:
            group = sorted({int(g) for g in group})
            if any(not 0 <= g < n for g in group) or len({int(self.sizes[g]) for g in group}) > 1:
                raise MRFError(f"tied nodes {group} are not nodes with one number of states")
            if len(group) > 1:
                self.ties.append(group)
        self._groups = None
        self._terms = None

    @property
    def n_nodes(self) -> int:
        return len(self.unary)

    def energy(self, config) -> float:
        return float(self.energies(np.asarray(config)[None])[0])

    def energies(self, configs: np.ndarray) -> np.ndarray:
        """E of each row of configs (M, n): the unary terms in node order, then the edges' in edge order.

        Every term is gathered in a few calls (all unaries from one flat array, the edges of each matrix
        together) into one row per configuration, and the row is summed by a running sum, which adds
        the terms one after another: the same float64 sums as a loop of += over them.
        """
        c = np.asarray(configs, dtype=np.intp)
        if self._terms is None:
            offsets = np.concatenate([[0], np.cumsum(self.sizes)[:-1]])
            by_matrix = {}
            for col, (i, j, w) in enumerate(self.edges, start=1 + len(self.unary)):
                entry = by_matrix.setdefault(id(w), (w, [], [], []))
                for values, item in zip(entry[1:], (i, j, col)):
                    values.append(item)
            self._terms = (np.concatenate(self.unary), offsets,
                           [(w, np.array(i), np.array(j), np.array(cols)) for w, i, j, cols in by_matrix.values()])
        flat, offsets, edges = self._terms
        terms = np.zeros((len(c), 1 + len(self.unary) + len(self.edges)))  # column 0: the sum's start, 0
        terms[:, 1:1 + len(self.unary)] = flat[c + offsets]
        for w, i, j, cols in edges:
            terms[:, cols] = w[c[:, i], c[:, j]]
        return np.cumsum(terms, axis=1)[:, -1] if len(c) else np.zeros(0)

    def _rows(self, w: np.ndarray, transpose: bool) -> np.ndarray:
        """W (or W.T) as a contiguous float32 array whose rows the sampler gathers, one copy per matrix.

        float32 halves the memory traffic of the gathers; energies that are
        reported are recomputed exactly in float64.
        """
        key = (id(w), transpose)
        if key not in self._copies:
            self._copies[key] = np.ascontiguousarray(w.T if transpose else w, dtype=np.float32)
        return self._copies[key]

    def groups(self) -> list:
        """Per node, [(M (S_nb, S_i), neighbour indices)]: its conditional adds the rows M[x_nb].

        Edges that share a matrix are one group, so a node with three chair
        neighbours gathers three rows of one array in one call.
        """
        if self._groups is None:
            self._copies = {}
            groups = [dict() for _ in self.unary]
            for i, j, w in self.edges:
                for node, other, transpose in ((i, j, True), (j, i, False)):
                    m = self._rows(w, transpose)
                    groups[node].setdefault(id(m), (m, []))[1].append(other)
            self._groups = [[(m, np.array(nb)) for m, nb in g.values()] for g in groups]
            self._unary32 = [u.astype(np.float32) for u in self.unary]
            # What conditional() gathers per group: one neighbour's row (its index), or the rows of several
            # (an index array), summed over them.
            self._gathers = [[(m, int(nb[0]) if len(nb) == 1 else nb) for m, nb in g] for g in self._groups]
        return self._groups

    def conditional(self, node: int, x: np.ndarray) -> np.ndarray:
        """Energies (float32) of every state of `node`, (R, S), given the rest of each configuration x (R, n).

        The unary row plus each group's rows, added in the groups' order. The sampler's inner loop:
        take() and a broadcast add are the same sums as indexing into a copy of the row per replica,
        at less cost.
        """
        if self._groups is None:
            self.groups()
        out = None
        for m, nb in self._gathers[node]:
            rows = m.take(x[:, nb], axis=0)
            if type(nb) is not int:
                rows = np.add.reduce(rows, axis=1)
            if out is None:
                out = self._unary32[node] + rows
            else:
                out += rows
        return np.repeat(self._unary32[node][None], len(x), axis=0) if out is None else out

    def tie(self, group: Sequence[int]) -> "_Tie":
        """The precomputed terms of moving `group` (nodes with one state space) together."""
        self.groups()
        inside = set(group)
        base = np.zeros(self.sizes[group[0]])
        for i in group:
            base += self.unary[i]
        intra, outside = [], {}
        for i, j, w in self.edges:
            if i in inside and j in inside:
                base += np.diagonal(w)
                intra.append((i, j, self._rows(w, False)))
            elif i in inside or j in inside:
                member, other, m = (i, j, self._rows(w, True)) if i in inside else (j, i, self._rows(w, False))
                entry = outside.setdefault(id(m), (m, [], []))
                entry[1].append(other)
                entry[2].append(member)
        return _Tie(list(group), base.astype(np.float32), intra,
                    [(m, np.array(o), np.array(g)) for m, o, g in outside.values()], self._unary32)


@dataclass(frozen=True)
class _Tie:
    group: list
    base: np.ndarray     # (S,) unary terms of the members + pair terms among them, all at one state
    intra: list          # edges among the members
    outside: list        # (M, outside nodes, members): M[x_outside] is the member's row
    unary32: list

    def __post_init__(self):
        # The terms of `now` gathered in a few calls: the members' unary rows stacked, the edges among
        # them by matrix (one fancy index each), and the column of each term in the order they are added.
        group = np.array(self.group)
        by_matrix = {}
        for col, (i, j, w) in enumerate(self.intra, start=len(group)):
            entry = by_matrix.setdefault(id(w), (w, [], [], []))
            entry[1].append(i)
            entry[2].append(j)
            entry[3].append(col)
        object.__setattr__(self, "_members", group)
        object.__setattr__(self, "_unary_rows", np.stack([self.unary32[i] for i in self.group]))
        object.__setattr__(self, "_intra", [(w, np.array(i), np.array(j), np.array(c))
                                            for w, i, j, c in by_matrix.values()])
        object.__setattr__(self, "_outside", [(m, others, members, np.arange(len(others)))
                                              for m, others, members in self.outside])

    def energies(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(R, S) energy of the terms touching the group with all of it at state s, and (R,) those terms now.

        Their difference is the exact change of the total energy.
        """
        r = len(x)
        terms = np.empty((r, len(self.group) + len(self.intra)), dtype=np.float32)
        terms[:, :len(self.group)] = self._unary_rows[np.arange(len(self.group)), x[:, self._members]]
        for w, i, j, cols in self._intra:
            terms[:, cols] = w[x[:, i], x[:, j]]
        # A running sum adds the terms one after another, in their order: float32 sums as a loop of += gives.
        now = np.cumsum(terms, axis=1)[:, -1]
        tied = None
        rows_r = np.arange(r)[:, None]
        for m, others, members, k in self._outside:
            rows = m.take(x[:, others], axis=0)  # (R, k, S)
            summed = np.add.reduce(rows, axis=1)
            if tied is None:
                tied = self.base + summed
            else:
                tied += summed
            now += rows[rows_r, k, x[:, members]].sum(axis=1)
        return (np.repeat(self.base[None], r, axis=0) if tied is None else tied), now


def _draw(energies: np.ndarray, inv_t: np.ndarray, rng) -> np.ndarray:
    """One state per row drawn with probability proportional to exp(-E / T) (inverse CDF)."""
    # The sampler's hottest lines: the ufuncs called directly, in place where they can be.
    weights = np.subtract(np.minimum.reduce(energies, axis=1, keepdims=True), energies)
    np.multiply(weights, inv_t, out=weights)
    np.exp(weights, out=weights)
    cdf = weights.cumsum(axis=1)
    u = rng.random(len(energies)) * cdf[:, -1]
    return np.minimum(np.add.reduce(np.less(cdf, u[:, None]), axis=1), energies.shape[1] - 1)


def _check_locks(problem: Problem, locks) -> dict:
    out = {}
    for node, state in (locks or {}).items():
        if not (isinstance(node, (int, np.integer)) and 0 <= node < problem.n_nodes):
            raise MRFError(f"lock on node {node!r}: there are nodes 0..{problem.n_nodes - 1}")
        if not (isinstance(state, (int, np.integer)) and 0 <= state < problem.sizes[node]):
            raise MRFError(f"lock of node {node} to state {state!r}: it has states 0..{problem.sizes[node] - 1}")
        out[int(node)] = int(state)
    return out


def _ranked(problem: Problem, seen: dict, top_k: int, sweeps: int, stopped: str) -> Result:
    configs = np.array(list(seen.values()), dtype=np.intp)
    energies = problem.energies(configs)  # exact, not the sampler's running sums
    order = np.argsort(energies, kind="stable")[:max(1, top_k)]
    return Result(configs[order], energies[order], sweeps, len(configs), stopped)


def icm(problem: Problem, config: np.ndarray, free: Sequence[int], ties: Sequence = ()) -> np.ndarray:
    """Greedy descent to a local minimum of single-site and tied-group moves."""
    x = np.array(config, dtype=np.intp)[None]
    changed = True
    while changed:
        changed = False
        for i in free:
            cond = problem.conditional(i, x)[0]
            best = int(np.argmin(cond))
            if cond[best] < cond[x[0, i]]:
                x[0, i], changed = best, True
        for tie in ties:
            tied, now = tie.energies(x)
            best = int(np.argmin(tied[0]))
            if tied[0, best] < now[0] - 1e-4 * max(1.0, abs(float(now[0]))):
                x[0, tie.group], changed = best, True
    return x[0]


def sample(problem: Problem, *, seed: int = 0, top_k: int = 10, locks: dict | None = None,
           method: str = "tempering", replicas: int = REPLICAS, patience: int = PATIENCE,
           max_sweeps: int = MAX_SWEEPS, anneal_sweeps: int = ANNEAL_SWEEPS,
           progress: Callable[[float], bool | None] | None = None, progress_every: int = 10) -> Result:
    """The top_k distinct configurations of lowest energy that MCMC finds, deterministic under `seed`.

    locks {node: state} fix nodes; the rest is sampled conditioned on them.
    Stops when the best energy of the configurations seen has not improved
    for `patience` sweeps, after `max_sweeps`, or when `progress(fraction)`
    returns False (called every `progress_every` sweeps); the result then
    holds what was found so far.
    method: "tempering" (the default) or "anneal" (every replica cools on
    one geometric schedule over `anneal_sweeps`, then stays cold and the
    patience count starts).
    """
    if method not in ("tempering", "anneal"):
        raise MRFError(f"unknown method {method!r}; use 'tempering' or 'anneal'")
    if replicas < 1 or patience < 1 or max_sweeps < 1 or progress_every < 1:
        raise MRFError("replicas, patience, max_sweeps and progress_every must be at least 1")
    locks = _check_locks(problem, locks)
    rng = np.random.default_rng(seed)
    n = problem.n_nodes
    free = [i for i in range(n) if i not in locks and problem.sizes[i] > 1]
    ties = [problem.tie(t) for t in ([g for g in group if g in free] for group in problem.ties) if len(t) > 1]
    x = np.zeros((replicas, n), dtype=np.intp)
    for i in range(n):
        x[:, i] = locks[i] if i in locks else rng.integers(problem.sizes[i], size=replicas)
    if not free:
        return _ranked(problem, {x[0].tobytes(): x[0]}, top_k, 0, "fixed")

    # The energy scale: the spread of each free node's conditional at the start.
    cond0 = [problem.conditional(i, x[:1])[0] for i in free]
    scale = float(np.median([c.std() for c in cond0])) or 1.0
    ladder = scale * T_COLD * (T_HOT / T_COLD) ** (np.arange(replicas) / max(1, replicas - 1))
    temps = ladder if method == "tempering" else np.full(replicas, scale * T_HOT)

    energy = problem.energies(x)
    rows = np.arange(replicas)
    seen = {}
    best, stable, sweeps, stopped, done = math.inf, 0, 0, "max_sweeps", 0.0
    inv_t = (1.0 / temps).astype(np.float32)[:, None]
    for sweeps in range(1, max_sweeps + 1):
        if method == "anneal":
            t = min(1.0, (sweeps - 1) / anneal_sweeps)
            temps = np.full(replicas, scale * T_HOT * (T_COLD / T_HOT) ** t)
            inv_t = (1.0 / temps).astype(np.float32)[:, None]
        for i in free:
            cond = problem.conditional(i, x)
            new = _draw(cond, inv_t, rng)  # Gibbs: all states of node i at once
            energy += cond[rows, new] - cond[rows, x[:, i]]
            x[:, i] = new
        for tie in ties:
            # Metropolis on a tied proposal: the group's state drawn from its
            # tied conditional, accepted by the change of the total energy.
            tied, now = tie.energies(x)
            pick = _draw(tied, inv_t, rng)
            delta = tied[rows, pick] - now
            take = np.log(rng.random(replicas)) < -delta * inv_t[:, 0]
            x[np.ix_(take, tie.group)] = pick[take, None]
            energy[take] += delta[take]
        if method == "tempering" and replicas > 1:
            lo = np.arange(sweeps % 2, replicas - 1, 2)
            accept = np.log(rng.random(len(lo))) < (1 / temps[lo] - 1 / temps[lo + 1]) * (energy[lo] - energy[lo + 1])
            a, b = lo[accept], lo[accept] + 1
            x[a], x[b] = x[b].copy(), x[a].copy()
            energy[a], energy[b] = energy[b], energy[a].copy()
        data = x.tobytes()  # one copy of every row's bytes, sliced: the keys x[r].tobytes() would give
        width = len(data) // replicas
        fresh = []
        for r in range(replicas):
            key = data[r * width:(r + 1) * width]
            if key not in seen:
                seen[key] = x[r].copy()
                fresh.append(r)
        # The best energy of the configurations seen, computed exactly: only one not seen before can lower
        # it. (The replicas' running energies add float32 differences, whose rounding drifts by up to about
        # one unit over a hundred sweeps of a large scene: that drift must not count as an improvement.)
        low = float(problem.energies(x[fresh]).min()) if fresh else math.inf
        if best == math.inf or low < best - 1e-6 * max(1.0, abs(best)):
            best, stable = low, 0
        else:
            stable += 1
        if method == "anneal" and sweeps <= anneal_sweeps:
            stable = 0  # the schedule has to run its course before stability means anything
        if stable >= patience:
            stopped = "stable"
            break
        if progress is not None and sweeps % progress_every == 0:
            done = max(done, sweeps / max_sweeps, stable / patience)
            if progress(min(1.0, done)) is False:
                stopped = "cancelled"
                break
    # The best seen, polished to a single-site local minimum.
    ranked = _ranked(problem, seen, 1, sweeps, stopped)
    polished = icm(problem, ranked.best, free, ties)
    seen.setdefault(polished.tobytes(), polished)
    return _ranked(problem, seen, top_k, sweeps, stopped)


def enumerate_exact(problem: Problem, *, top_k: int = 10, locks: dict | None = None,
                    limit: int = EXACT_LIMIT) -> Result:
    """The top_k configurations by exhaustive enumeration, for problems of at most `limit` configurations."""
    locks = _check_locks(problem, locks)
    keep = [np.array([locks[i]]) if i in locks else np.arange(s) for i, s in enumerate(problem.sizes)]
    shape = tuple(len(k) for k in keep)
    total = math.prod(shape)
    if total > limit:
        raise MRFError(f"{total:.3g} configurations are too many to enumerate (limit {limit:.3g})")
    n = problem.n_nodes
    e = np.zeros(shape)
    for i, u in enumerate(problem.unary):
        e += u[keep[i]].reshape([-1 if a == i else 1 for a in range(n)])
    for i, j, w in problem.edges:
        sub = w[np.ix_(keep[i], keep[j])]
        e += (sub if i < j else sub.T).reshape([shape[a] if a in (i, j) else 1 for a in range(n)])
    flat = e.ravel()
    k = min(max(1, top_k), total)
    top = np.argpartition(flat, k - 1)[:k] if k < total else np.arange(total)
    top = top[np.argsort(flat[top], kind="stable")]
    idx = np.stack(np.unravel_index(top, shape), axis=1)
    configs = np.stack([keep[i][idx[:, i]] for i in range(n)], axis=1)
    return Result(configs, flat[top], 0, total, "exact")


@dataclass(frozen=True)
class Contracted:
    """A problem whose groups of nodes take one state each (core.mrf.contract): the copies of one model
    in one room, which must match. Its node k stands for the original nodes members[k]."""
    problem: Problem
    members: tuple   # per contracted node, the original nodes (ascending) it stands for
    n_original: int

    def expand(self, configs) -> np.ndarray:
        """Configurations (M, k) of the contracted problem as the original's (M, n): every member its group's state."""
        configs = np.asarray(configs, dtype=np.intp)
        out = np.empty((len(configs), self.n_original), dtype=np.intp)
        for k, members in enumerate(self.members):
            out[:, members] = configs[:, k:k + 1]
        return out


def contract(problem: Problem, groups: Sequence) -> Contracted:
    """The problem with each group's nodes joined into one node, all of them at one state.

    E of the contracted configuration is E of the original one with every
    member at its group's state: the members' unary rows add up, an edge
    inside a group adds its diagonal to the unary row, and the edges from the
    members to one other node add up into one matrix. Edges between two
    nodes left alone keep their matrix object, so the sampler still gathers
    the shared ones together. The problem's ties (move proposals) carry over
    to the contracted nodes.
    """
    n = problem.n_nodes
    node_of = list(range(n))
    joined = []
    for group in groups:
        group = sorted({int(g) for g in group})
        if any(not 0 <= g < n for g in group) or len({int(problem.sizes[g]) for g in group}) > 1:
            raise MRFError(f"contracted nodes {group} are not nodes with one number of states")
        if any(g in other for other in joined for g in group):
            raise MRFError(f"node groups overlap: {group}")
        if len(group) > 1:
            joined.append(group)
    for group in joined:
        for g in group:
            node_of[g] = group[0]
    heads = sorted(set(node_of))
    index = {head: k for k, head in enumerate(heads)}
    members = tuple(tuple(i for i in range(n) if node_of[i] == head) for head in heads)
    unary = [np.sum([problem.unary[i] for i in m], axis=0) for m in members]
    pairs = {}
    for i, j, w in problem.edges:
        a, b = index[node_of[i]], index[node_of[j]]
        if a == b:
            unary[a] = unary[a] + np.diagonal(w)
            continue
        pairs.setdefault((min(a, b), max(a, b)), []).append((a, b, w))
    edges = []
    for (a, b), found in pairs.items():
        if len(found) == 1:
            edges.append(found[0])  # as it was, the same object: shared matrices stay shared
        else:
            edges.append((a, b, np.sum([w if i < j else w.T for i, j, w in found], axis=0)))
    ties = [{index[node_of[g]] for g in group} for group in problem.ties]
    return Contracted(Problem(unary, edges, [sorted(t) for t in ties if len(t) > 1]), members, n)
