"""Work where it is needed: which rank computes which RVE, and the exchange that makes it so.

A point stays owned by the rank of its DOLFINx cell (its strain comes from there, its stress goes
back there); the rank that *computes* its RVE, its host, may be another. The cost of a point is
the DEM steps its RVE took in the last load step (trials, probes and the relaxation of every
attempt: deterministic, unlike CPU seconds, so the decision is the same on every run). After
every commit the ranks compare their hosted cost; when the largest is above ``1 + threshold``
times the mean (``rebalance_threshold`` of the ``dem`` material, 0 = off), the points are assigned anew
(:func:`assign`, a pure function of the costs) and the RVEs whose host changes move: the
committed state of a point is a flat dict of arrays (:meth:`rve.cell.Cell.state_arrays`) plus its
committed response, pending strain, peak friction angle and secant, sent with mpi4py.

An RVE is a deterministic function of its packing and its strain path, and a moved RVE is loaded
exactly as a restart loads it, so the stresses, the load curve and the Newton iterations do not
change with the assignment nor with the rank count (tests/mpi/test_rebalance_parallel.py).

:class:`Exchange` routes one model update: the strain increments of points hosted elsewhere go to
their host, the jobs a rank hosts are computed by one call (the model's ``_compute_jobs``), the
stress and tangent go back to the owner.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Exchange", "assign", "imbalance", "rank_loads", "GRAHAM_BOUND"]


def GRAHAM_BOUND(n_ranks: int) -> float:
    """Graham's bound for longest-processing-time-first: makespan <= (4/3 - 1/(3m)) x optimum."""
    return 4.0 / 3.0 - 1.0 / (3.0 * n_ranks)


def rank_loads(costs, host, n_ranks: int) -> np.ndarray:
    """Sum of the costs hosted by each rank."""
    return np.bincount(np.asarray(host, dtype=np.int64), weights=np.asarray(costs, float), minlength=n_ranks)


def imbalance(loads) -> float:
    """max / mean of the per-rank loads (1.0 when balanced or when there is no load)."""
    loads = np.asarray(loads, dtype=float)
    mean = float(loads.mean()) if loads.size else 0.0
    return float(loads.max()) / mean if mean > 0 else 1.0


def _improve(costs, host, loads, movable, capable, max_rounds: int):
    """Moves and pairwise swaps off the most loaded rank while they lower it (deterministic:
    the lowest index among equals)."""
    host, loads = host.copy(), loads.copy()
    ranks = np.flatnonzero(capable)
    for _ in range(max_rounds):
        a = int(ranks[np.argmax(loads[ranks])])
        top = loads[a]
        on_a = [i for i in np.flatnonzero(host == a) if movable[i]]
        best = None  # (new max of the two ranks, i, j or -1, b)
        for b in ranks:
            if b == a:
                continue
            for i in on_a:
                m = max(top - costs[i], loads[b] + costs[i])
                if m < top and (best is None or m < best[0]):
                    best = (m, i, -1, b)
            for j in np.flatnonzero(host == b):
                if not movable[j]:
                    continue
                for i in on_a:
                    d = costs[i] - costs[j]
                    if d <= 0:
                        continue
                    m = max(top - d, loads[b] + d)
                    if m < top and (best is None or m < best[0]):
                        best = (m, i, j, b)
        if best is None:
            break
        _, i, j, b = best
        host[i] = b
        loads[a] -= costs[i]
        loads[b] += costs[i]
        if j >= 0:
            host[j] = a
            loads[b] -= costs[j]
            loads[a] += costs[j]
    return host, loads


def _lpt(costs, home, n_ranks: int, movable, capable):
    """Longest processing time first: pinned points at home, then the movable ones by decreasing
    cost, each to the least loaded rank (its home among equals, else the lowest rank)."""
    host = np.array(home, dtype=np.int64)
    loads = rank_loads(np.where(movable, 0.0, costs), host, n_ranks)
    ranks = np.flatnonzero(capable)
    for i in sorted(np.flatnonzero(movable), key=lambda i: (-costs[i], i)):
        least = loads[ranks].min()
        cands = ranks[loads[ranks] == least]
        r = int(home[i]) if home[i] in cands else int(cands[0])
        host[i] = r
        loads[r] += costs[i]
    return host, loads


def assign(costs, home, n_ranks: int, current=None, movable=None, capable=None) -> np.ndarray:
    """The rank that computes each point: a pure function of the costs.

    ``costs`` (n,) per point (in a fixed order, e.g. by global id), ``home`` (n,) the owner ranks,
    ``current`` (n,) the hosts now (default: home), ``movable`` (n,) bool (False pins a point to
    its home), ``capable`` (n_ranks,) bool (False: a rank that can host no foreign point).
    Two candidates are improved by single moves and pairwise swaps off the most loaded rank:
    the current assignment and the longest-processing-time-first one (Graham's bound
    :func:`GRAHAM_BOUND` holds for it); the one with the smaller largest load wins, the one that
    moves fewer points on a tie. Returns the hosts (n,) int64."""
    costs = np.asarray(costs, dtype=float)
    n = costs.size
    home = np.asarray(home, dtype=np.int64)
    current = home.copy() if current is None else np.asarray(current, dtype=np.int64)
    movable = np.ones(n, bool) if movable is None else np.asarray(movable, bool)
    capable = np.ones(n_ranks, bool) if capable is None else np.asarray(capable, bool).copy()
    capable[np.unique(home)] = True  # an owner can always compute its own points
    if n == 0 or n_ranks <= 1:
        return home.copy()
    rounds = 4 * n + 4
    out = []
    for h0 in (current, _lpt(costs, home, n_ranks, movable, capable)[0]):
        h0 = np.where(movable, h0, home)
        out.append(_improve(costs, h0, rank_loads(costs, h0, n_ranks), movable, capable, rounds))
    (h1, l1), (h2, l2) = out
    if l2.max() < l1.max() or (l2.max() == l1.max() and np.sum(h2 != current) < np.sum(h1 != current)):
        return h2
    return h1


class Exchange:
    """Which rank hosts which point of one ``dem`` model, and the messages between them.

    ``owned``: this rank's records (:class:`.point.PointRecord`), ``gids`` their global ids,
    ``comm`` the mesh communicator (None or one rank: nothing ever moves), ``threshold`` the
    ``rebalance_threshold``, ``pinned`` (len(owned),) bool: points that never move (RVE snapshots,
    diagnostics trackers), ``make_record()`` an empty record to load a foreign RVE into (None when
    this rank has no point of the model: it hosts none)."""

    def __init__(self, owned, gids, comm, threshold: float, pinned, make_record):
        self.owned = owned
        self.comm = comm
        self.threshold = float(threshold)
        self.make_record = make_record
        self.size = comm.size if comm is not None else 1
        self.rank = comm.rank if comm is not None else 0
        self.active = self.size > 1 and self.threshold > 0
        self.guests: dict[tuple[int, int], object] = {}  # (owner, k) -> record hosted here
        self.away: dict[int, int] = {}  # own k -> its host
        self.moved = False  # some point of the model is away from home (the same on every rank)
        self.moves = 0  # RVEs moved so far (every rank counts all)
        self.rebalances = 0
        self.last_imbalance = 1.0  # of the hosted cost in the last committed step, this model
        if not self.active:
            return
        mine = (
            np.asarray(gids, dtype=np.int64),
            np.array([not p for p in pinned], dtype=bool),
            make_record is not None,
        )
        allm = comm.allgather(mine)
        self.gid = np.concatenate([m[0] for m in allm])
        self.home = np.concatenate([np.full(len(m[0]), r, dtype=np.int64) for r, m in enumerate(allm)])
        self.local = np.concatenate([np.arange(len(m[0]), dtype=np.int64) for m in allm])
        self.movable = np.concatenate([m[1] for m in allm])
        self.capable = np.array([m[2] for m in allm], dtype=bool)
        order = np.argsort(self.gid, kind="stable")  # the assignment sees the points by global id
        self.order = order
        self.host = self.home.copy()

    # ---------------------------------------------------------------- one update
    def hosted(self):
        """(key, record) of every point this rank computes: its own at home, then its guests."""
        out = [((self.rank, k), pt) for k, pt in enumerate(self.owned) if k not in self.away]
        out += sorted(self.guests.items(), key=lambda kv: kv[0])
        return out

    def jobs(self, de):
        """[(key, record, strain increment)] this rank computes; sends the increments of its
        points away to their hosts (collective when some point is away)."""
        jobs = [((self.rank, k), pt, de[k]) for k, pt in enumerate(self.owned) if k not in self.away]
        if not self.moved:
            return jobs
        send = [[] for _ in range(self.size)]
        for k, h in self.away.items():
            send[h].append((k, np.array(de[k])))
        for owner, items in enumerate(self.comm.alltoall(send)):
            for k, d in items:
                jobs.append(((owner, k), self.guests[(owner, k)], d))
        return jobs

    def results(self, jobs, results, n_points: int, nv: int):
        """(stress (n, nv), tangent (n, nv, nv)) of the owned points from the jobs' results;
        the guests' go back to their owners (collective when some point is away)."""
        stress = np.empty((n_points, nv))
        tangent = np.empty((n_points, nv, nv))
        send = [[] for _ in range(self.size)]
        for ((owner, k), _, _), (s, t) in zip(jobs, results):
            if owner == self.rank:
                stress[k], tangent[k] = s, t
            else:
                send[owner].append((k, s, t))
        if self.moved:
            for items in self.comm.alltoall(send):
                for k, s, t in items:
                    stress[k], tangent[k] = s, t
        return stress, tangent

    def fetch(self, payload):
        """{own k: payload(record)} for the owned points away from home, from their hosts
        (collective when some point is away)."""
        if not self.moved:
            return {}
        send = [[] for _ in range(self.size)]
        for (owner, k), pt in self.guests.items():
            send[owner].append((k, payload(pt)))
        got = {}
        for items in self.comm.alltoall(send):
            for k, v in items:
                got[k] = v
        return got

    # ---------------------------------------------------------------- after a commit
    def rebalance(self, pack, unpack) -> int:
        """After a commit (collective): measure the hosted cost of the step and move RVEs when
        it is out of balance. ``pack(record)`` -> the committed state, ``unpack(record, state)``
        loads it. Returns the RVEs moved."""
        mine = [(key, pt.last_cost) for key, pt in self.hosted()]
        if not self.active:
            self.last_imbalance = 1.0
            return 0
        cost = np.zeros(self.gid.size)
        pos = {(int(o), int(k)): i for i, (o, k) in enumerate(zip(self.home, self.local))}
        for items in self.comm.allgather(mine):
            for key, c in items:
                cost[pos[key]] = c
        loads = rank_loads(cost, self.host, self.size)
        self.last_imbalance = imbalance(loads)
        if not self.last_imbalance > 1.0 + self.threshold:
            return 0
        o = self.order
        new = np.empty_like(self.host)
        new[o] = assign(cost[o], self.home[o], self.size, self.host[o], self.movable[o], self.capable)
        if not rank_loads(cost, new, self.size).max() < loads.max():
            return 0
        changed = np.flatnonzero(new != self.host)
        send = [[] for _ in range(self.size)]
        for i in changed:
            if self.host[i] == self.rank:
                owner, k = int(self.home[i]), int(self.local[i])
                pt = self.owned[k] if owner == self.rank else self.guests.pop((owner, k))
                send[int(new[i])].append((owner, k, pack(pt)))
        for items in self.comm.alltoall(send):
            for owner, k, state in items:
                if owner == self.rank:
                    pt = self.owned[k]
                else:
                    pt = self.guests[(owner, k)] = self.make_record()
                unpack(pt, state)
        self.host = new
        self.away = {
            int(self.local[i]): int(new[i])
            for i in np.flatnonzero((self.home == self.rank) & (new != self.rank))
        }
        self.moved = bool(np.any(new != self.home))
        self.moves += int(changed.size)
        self.rebalances += 1
        return int(changed.size)

    def reset(self) -> None:
        """Every point back at its owner without its state (a checkpoint is being loaded into the
        owners; collective by the callers' contract)."""
        self.guests.clear()
        self.away.clear()
        self.moved = False
        if self.active:
            self.host = self.home.copy()
