"""A plain per-sample Python implementation of the radio model (MODEL.md section 1).

It is the simple reference that ``benchmarks/kernel.py`` times against the batched kernel, and
an independent oracle for the tests: scalar ``math`` only, explicit loops over links, and the
routed links found the way the released code does it (a shortest path per ordered pair, here by
Dijkstra with path reconstruction, then every edge on a path and its reverse marked), not by
the closed form the kernel uses. It reads the constants from a ``RadioConfig`` but none of the
kernel's code.
"""

from __future__ import annotations

import heapq
import math


def null_gain_db(delta: float) -> float:
    """The null-steering pattern of MODEL.md, delta in [0, 180] degrees."""
    if delta <= 40.0:
        return -30.0 + 15.0 * delta / 40.0
    return -15.0 + 25.0 * math.tanh((delta - 40.0) / 50.0)


JAMMER_TABLE = [(0.0, 10.0), (45.0, 5.94), (90.0, -22.5), (135.0, -10.315), (150.0, -14.38), (180.0, -7.0)]


def jammer_gain_db(delta: float) -> float:
    for (a0, g0), (a1, g1) in zip(JAMMER_TABLE, JAMMER_TABLE[1:]):
        if delta <= a1:
            return g0 + (g1 - g0) * (delta - a0) / (a1 - a0)
    return JAMMER_TABLE[-1][1]


def angle_between(direction: float, reference: float) -> float:
    d = (direction - reference) % 360.0
    return min(d, 360.0 - d)


def bearing(src, dst) -> float:
    return math.degrees(math.atan2(dst[1] - src[1], dst[0] - src[0]))


def received_dbm(power, g_tx, g_rx, d, cfg) -> float:
    d = max(d, cfg.floor_m())
    loss = cfg.pl_d0_db + 10.0 * cfg.pl_exponent * math.log10(d / cfg.d0_m)
    p = power + g_tx + g_rx - loss
    if cfg.released_friis:
        p += -cfg.friis_db - 20.0 * math.log10(cfg.wavelength_m / d)
    return p


def shortest_path(w, s, t):
    n = len(w)
    dist = [math.inf] * n
    prev = [-1] * n
    dist[s] = 0.0
    heap = [(0.0, s)]
    while heap:
        d, u = heapq.heappop(heap)
        if d > dist[u]:
            continue
        for v in range(n):
            if v != u and d + w[u][v] < dist[v]:
                dist[v] = d + w[u][v]
                prev[v] = u
                heapq.heappush(heap, (dist[v], v))
    path = [t]
    while path[-1] != s:
        path.append(prev[path[-1]])
    return path[::-1]


def uav_gain_db(delta: float, cfg) -> float:
    """The UAV antenna of the config: the paper's null-steering pattern (its defaults) or an
    isotropic one; any other pattern is not modelled here."""
    if isinstance(cfg.uav_antenna, OmniPattern):
        return cfg.uav_antenna.gain
    if cfg.uav_antenna != _PAPER_PATTERN:
        raise NotImplementedError(f"the reference models the paper's pattern and omni, not {cfg.uav_antenna!r}")
    return null_gain_db(delta)


from uavswarm.physics.antenna import NullSteeringPattern, OmniPattern  # noqa: E402  (types only)

_PAPER_PATTERN = NullSteeringPattern()


def _jammer_list(jammer):
    """(x, y) -> [(x, y)]; a list of (x, y) pairs stays as it is."""
    return [tuple(jammer)] if not hasattr(jammer[0], "__len__") else [tuple(j) for j in jammer]


def _jammer_terms(positions, jammers, cfg, directional_jammer):
    """Per UAV j and jammer k: the bearing UAV -> jammer and the received power before the UAV's antenna."""
    n = len(positions)
    cx = sum(p[0] for p in positions) / n
    cy = sum(p[1] for p in positions) / n
    out = []
    for pj in positions:
        row = []
        for jam in jammers:
            lobe = bearing(jam, (cx, cy))
            g_j = jammer_gain_db(angle_between(bearing(jam, pj), lobe)) if directional_jammer else 0.0
            row.append((bearing(pj, jam), received_dbm(cfg.jammer_power_dbm, g_j, 0.0, math.dist(jam, pj), cfg)))
        out.append(row)
    return out


def strongest_nulls(positions, jammer, cfg, directional_jammer=None) -> list:
    """Each UAV's null at the jammer it receives most strongly before its own antenna (degrees)."""
    if directional_jammer is None:
        directional_jammer = hasattr(cfg.jammer_antenna, "table")
    terms = _jammer_terms(positions, _jammer_list(jammer), cfg, directional_jammer)
    return [max(row, key=lambda t: t[1])[0] for row in terms]


def link_metrics(positions, nulls, jammer, cfg, links="routed", directional_jammer=None):
    """One swarm: positions [(x, y)] * N, nulls [deg] * N, jammer (x, y) or several [(x, y)] * J
    (their powers summed in mW; each jammer's main lobe at the swarm's centroid).

    Returns (capacity N x N list, used N x N list of bool, c_avg, c_min, fitness).
    ``directional_jammer``: defaults to "the config's jammer is not isotropic" (the two presets).
    """
    n = len(positions)
    if directional_jammer is None:
        directional_jammer = hasattr(cfg.jammer_antenna, "table")  # the table pattern; omni otherwise
    terms = _jammer_terms(positions, _jammer_list(jammer), cfg, directional_jammer)
    interf = [
        _interference_dbm(terms[j], lambda b, j=j: uav_gain_db(angle_between(b, nulls[j]), cfg), cfg) for j in range(n)
    ]

    def gain(u, v):  # UAV u's pattern toward UAV v
        return uav_gain_db(angle_between(bearing(positions[u], positions[v]), nulls[u]), cfg)

    cap = _link_capacities(positions, cfg, gain, lambda i, j: interf[j if cfg.interference_at == "receiver" else i])
    return _count(cap, n, links, cfg)


def _interference_dbm(terms, gain_of_bearing, cfg) -> float:
    """The jammers' power at one UAV through its antenna (dBm): ``terms`` its (bearing, received
    power) per jammer, ``gain_of_bearing`` its antenna gain (dB) toward a bearing; powers summed in mW."""
    i_dbm = 10.0 * math.log10(sum(10.0 ** ((p + gain_of_bearing(b)) / 10.0) for b, p in terms))
    return float(math.trunc(i_dbm)) if cfg.truncate_interference else i_dbm


def _link_capacities(positions, cfg, gain, interference) -> list:
    """Shannon capacity of every directed link i -> j (N x N, 0 on the diagonal): ``gain(u, v)``
    UAV u's antenna gain (dB) toward UAV v on that link, ``interference(i, j)`` the interference
    (dBm) the link i -> j suffers."""
    n = len(positions)
    noise = 10.0 ** (cfg.noise_dbm / 10.0)
    cap = [[0.0] * n for _ in range(n)]
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            s = received_dbm(cfg.uav_power_dbm, gain(i, j), gain(j, i), math.dist(positions[i], positions[j]), cfg)
            sinr = 10.0 ** (s / 10.0) / (10.0 ** (interference(i, j) / 10.0) + noise)
            cap[i][j] = cfg.bandwidth_hz * math.log1p(sinr) / math.log(2.0)  # log2(1 + sinr), exact for tiny sinr
    return cap


# ----------------------------------------------------------------------------------------------
# the plain eager torch kernel over all links (the baseline of benchmarks/kernel.py --scaling)


def plain_all_links(positions, nulls, jammer, cfg):
    """What a first batched torch implementation writes: batch-first ``[B, N, N]`` tensors of
    every directed link, the formulas above in textbook form (dB -> mW with ``10 ** (x / 10)``,
    ``log1p(SINR) / ln 2``), no routing (links=all). positions [B, N, 2], nulls [B, N] degrees,
    jammer [B, 2]. Returns (capacity [B, N, N] with zeros on the diagonal, c_avg, c_min,
    fitness [B]). Paper pattern (or omni) UAV antennas, as :func:`link_metrics`."""
    import torch

    def wrapped(a):  # absolute angle in [0, 180]
        d = torch.remainder(a, 360.0)
        return torch.minimum(d, 360.0 - d)

    def uav_gain(delta):
        if isinstance(cfg.uav_antenna, OmniPattern):
            return torch.full_like(delta, cfg.uav_antenna.gain)
        if cfg.uav_antenna != _PAPER_PATTERN:
            raise NotImplementedError(f"the reference models the paper's pattern and omni, not {cfg.uav_antenna!r}")
        return torch.where(delta <= 40.0, -30.0 + 15.0 * delta / 40.0, -15.0 + 25.0 * torch.tanh((delta - 40.0) / 50.0))

    def jam_gain(delta):
        if not hasattr(cfg.jammer_antenna, "table"):
            return torch.zeros_like(delta)
        xs = torch.tensor([a for a, _ in JAMMER_TABLE], dtype=delta.dtype)
        gs = torch.tensor([g for _, g in JAMMER_TABLE], dtype=delta.dtype)
        k = torch.clamp(torch.searchsorted(xs, delta.contiguous()), 1, len(xs) - 1)
        x0, x1, g0, g1 = xs[k - 1], xs[k], gs[k - 1], gs[k]
        return g0 + (g1 - g0) * (delta - x0) / (x1 - x0)

    def received(power, g, d):
        d = torch.clamp_min(d, cfg.floor_m())
        p = power + g - (cfg.pl_d0_db + 10.0 * cfg.pl_exponent * torch.log10(d / cfg.d0_m))
        if cfg.released_friis:
            p = p - cfg.friis_db - 20.0 * torch.log10(cfg.wavelength_m / d)
        return p

    pos, jam = positions, jammer
    b, n, _ = pos.shape
    diff = pos[:, None, :, :] - pos[:, :, None, :]  # [B, i, j, 2]: i -> j
    phi = torch.rad2deg(torch.atan2(diff[..., 1], diff[..., 0]))
    g = uav_gain(wrapped(phi - nulls[:, :, None])) + uav_gain(wrapped(phi + 180.0 - nulls[:, None, :]))
    s_dbm = received(cfg.uav_power_dbm, g, diff.norm(dim=-1))
    to_uav = pos - jam[:, None, :]  # jammer -> UAV
    psi = torch.rad2deg(torch.atan2(to_uav[..., 1], to_uav[..., 0]))
    centroid = pos.mean(1) - jam
    lobe = torch.rad2deg(torch.atan2(centroid[:, 1], centroid[:, 0]))
    gj = jam_gain(wrapped(psi - lobe[:, None])) + uav_gain(wrapped(psi + 180.0 - nulls))
    i_dbm = received(cfg.jammer_power_dbm, gj, to_uav.norm(dim=-1))  # [B, N]
    if cfg.truncate_interference:
        i_dbm = torch.trunc(i_dbm)
    noise = 10.0 ** (cfg.noise_dbm / 10.0)
    i_mw = 10.0 ** (i_dbm / 10.0)
    at = i_mw[:, None, :] if cfg.interference_at == "receiver" else i_mw[:, :, None]
    sinr = 10.0 ** (s_dbm / 10.0) / (at + noise)
    cap = cfg.bandwidth_hz * torch.log1p(sinr) / math.log(2.0)  # log2(1 + sinr), exact for tiny sinr
    off = ~torch.eye(n, dtype=torch.bool)
    cap = torch.where(off, cap, torch.zeros_like(cap))
    links = cap[:, off]  # [B, N (N - 1)]
    c_avg, c_min = links.mean(-1), links.amin(-1)
    return cap, c_avg, c_min, c_avg**cfg.alpha * c_min**cfg.beta


# ----------------------------------------------------------------------------------------------
# one epoch-mode environment step, per environment (the simple reference of benchmarks/env.py)


def _separated(points, min_sep) -> bool:
    return all(math.dist(p, q) >= min_sep for i, p in enumerate(points) for q in points[i + 1 :])


def _closest_on_segments(p0, p1, q0, q1) -> float:
    """Closest approach of two points moving linearly from (p0, q0) to (p1, q1)."""
    rx0, ry0 = q0[0] - p0[0], q0[1] - p0[1]
    vx, vy = (q1[0] - p1[0]) - rx0, (q1[1] - p1[1]) - ry0
    vv = vx * vx + vy * vy
    s = 0.0 if vv == 0 else min(1.0, max(0.0, -(rx0 * vx + ry0 * vy) / vv))
    return math.hypot(rx0 + s * vx, ry0 + s * vy)


def epoch_env_step(starts, jammer, action, cfg, rng, rule=2, timeslots=6, min_sep=20.0):
    """One epoch-mode step of one environment, then its reset and next observation's link budget.

    starts [(x, y)] * N in the start cell, action [2N] in [-1, 1] (finals in the target cell
    60..120 x 0..60 m), nulls at the jammer at every timeslot, reward log10(1 + mean_t F_t), 0 on
    a violation of the rule. ``rng``: a ``random.Random`` for the new start (exact rejection
    sampling) and jammer. Returns (reward, new starts, new jammer, capacities of the new start).
    """
    n = len(starts)
    finals = [(60.0 + (action[2 * i] + 1.0) * 30.0, (action[2 * i + 1] + 1.0) * 30.0) for i in range(n)]
    total = 0.0
    for t in range(timeslots):
        u = t / (timeslots - 1)
        pos = [(s[0] + u * (f[0] - s[0]), s[1] + u * (f[1] - s[1])) for s, f in zip(starts, finals)]
        nulls = [bearing(p, jammer) for p in pos]
        total += link_metrics(pos, nulls, jammer, cfg)[4]
    feasible = True
    if rule == 2:
        feasible = _separated(finals, min_sep * (1 - 1e-6))
    elif rule == 3:
        feasible = all(
            _closest_on_segments(starts[i], finals[i], starts[j], finals[j]) >= min_sep * (1 - 1e-6)
            for i in range(n)
            for j in range(i + 1, n)
        )
    reward = math.log10(1.0 + total / timeslots) if feasible else 0.0
    while True:
        new = [(rng.uniform(0.0, 60.0), rng.uniform(0.0, 60.0)) for _ in range(n)]
        if _separated(new, min_sep):
            break
    jam = (rng.uniform(0.0, 120.0), 500.0)
    cap = link_metrics(new, [bearing(p, jam) for p in new], jam, cfg)[0]
    return reward, new, jam, cap


# ----------------------------------------------------------------------------------------------
# an adaptive array antenna (antenna.ArrayAntenna), per link, with numpy's projection matrices


def _array_steering(arr, phi_deg):
    import numpy as np

    p = np.asarray(arr.positions())
    u = np.array([math.cos(math.radians(phi_deg)), math.sin(math.radians(phi_deg))])
    return np.exp(2j * math.pi * (p @ u))


def _array_steering_vec(arr, u):
    """a(u) for a direction vector u (2-D or 3-D, any length): the elements lie in the horizontal
    plane, so only u's horizontal part over its length enters the phase."""
    import numpy as np

    p = np.asarray(arr.positions())
    return np.exp(2j * math.pi * (p @ (np.asarray(u[:2], dtype=float) / math.sqrt(sum(c * c for c in u)))))


def _jammer_terms_3d(positions, jammers, cfg, directional_jammer):
    """:func:`_jammer_terms` in 3-D with vectors: per UAV and jammer, (the vector UAV -> jammer,
    the received power before the UAV's antenna); the jammer's lobe at the swarm's 3-D centroid,
    its gain at the angle (acos of the dot product) between that lobe and the jammer -> UAV vector."""
    n = len(positions)
    cen = [sum(p[i] for p in positions) / n for i in range(3)]

    def ang(u, v):
        c = sum(a * b for a, b in zip(u, v)) / math.sqrt(sum(a * a for a in u) * sum(b * b for b in v))
        return math.degrees(math.acos(max(-1.0, min(1.0, c))))

    out = []
    for pj in positions:
        row = []
        for jam in jammers:
            to_uav, lobe = [pj[i] - jam[i] for i in range(3)], [cen[i] - jam[i] for i in range(3)]
            g_j = jammer_gain_db(ang(to_uav, lobe)) if directional_jammer else 0.0
            row.append(([-c for c in to_uav], received_dbm(cfg.jammer_power_dbm, g_j, 0.0, math.dist(jam, pj), cfg)))
        out.append(row)
    return out


def array_link_metrics(positions, jammer, cfg, links="routed", directional_jammer=None):
    """One swarm of UAVs with ``cfg.uav_antenna`` an ArrayAntenna: positions [(x, y)] * N (or
    [(x, y, z)] * N in 3-D, the jammers then (x, y, z) too), one or several jammers. Each UAV
    projects out the steering vectors of its min(J, M - 1) strongest jammers (P = I - A pinv(A));
    link i -> j steers w = P_i a(phi_ij). In 3-D the steering vectors come from direction vectors
    (:func:`_array_steering_vec`), not from angles. Returns what :func:`link_metrics` returns."""
    import numpy as np

    arr = cfg.uav_antenna
    n = len(positions)
    if directional_jammer is None:
        directional_jammer = hasattr(cfg.jammer_antenna, "table")
    jammers = _jammer_list(jammer)
    if len(positions[0]) == 3:
        return _array_link_metrics_3d(positions, jammers, cfg, links, directional_jammer)
    terms = _jammer_terms(positions, jammers, cfg, directional_jammer)
    proj = []
    for row in terms:
        strongest = sorted(range(len(row)), key=lambda k: -row[k][1])[: arr.elements - 1]
        a = np.stack([_array_steering(arr, row[k][0]) for k in strongest], axis=1)  # [M, K]
        proj.append(np.eye(arr.elements) - a @ np.linalg.pinv(a))

    def gain_db(w, phi):
        g = abs(np.vdot(w, _array_steering(arr, phi))) ** 2 / np.vdot(w, w).real
        return max(10.0 * math.log10(max(g, 1e-30)), arr.floor_db)

    w = [
        [proj[i] @ _array_steering(arr, bearing(positions[i], positions[j])) if i != j else None for j in range(n)]
        for i in range(n)
    ]

    def interference(i, j):  # at the receiver (or transmitter) through its weights for this link
        k, wk = (j, w[j][i]) if cfg.interference_at == "receiver" else (i, w[i][j])
        return _interference_dbm(terms[k], lambda b: gain_db(wk, b), cfg)

    cap = _link_capacities(
        positions, cfg, lambda u, v: gain_db(w[u][v], bearing(positions[u], positions[v])), interference
    )
    return _count(cap, n, links, cfg)


def _array_link_metrics_3d(positions, jammers, cfg, links, directional_jammer):
    import numpy as np

    arr = cfg.uav_antenna
    n = len(positions)
    terms = _jammer_terms_3d(positions, jammers, cfg, directional_jammer)

    def vec(i, j):
        return [positions[j][c] - positions[i][c] for c in range(3)]

    proj = []
    for row in terms:
        strongest = sorted(range(len(row)), key=lambda k: -row[k][1])[: arr.elements - 1]
        a = np.stack([_array_steering_vec(arr, row[k][0]) for k in strongest], axis=1)
        proj.append(np.eye(arr.elements) - a @ np.linalg.pinv(a))

    def gain_db(w, u):
        g = abs(np.vdot(w, _array_steering_vec(arr, u))) ** 2 / np.vdot(w, w).real
        return max(10.0 * math.log10(max(g, 1e-30)), arr.floor_db)

    w = [[proj[i] @ _array_steering_vec(arr, vec(i, j)) if i != j else None for j in range(n)] for i in range(n)]

    def interference(i, j):  # the terms' "bearings" are direction vectors here
        k, wk = (j, w[j][i]) if cfg.interference_at == "receiver" else (i, w[i][j])
        return _interference_dbm(terms[k], lambda u: gain_db(wk, u), cfg)

    cap = _link_capacities(positions, cfg, lambda u, v: gain_db(w[u][v], vec(u, v)), interference)
    return _count(cap, n, links, cfg)


def _count(cap, n, links, cfg):
    used = [[False] * n for _ in range(n)]
    if links == "all":
        used = [[i != j for j in range(n)] for i in range(n)]
    else:
        w = [[(1.0 / cap[i][j] if cap[i][j] > 0 else math.inf) if i != j else 0.0 for j in range(n)] for i in range(n)]
        for s_ in range(n):
            for t in range(n):
                if s_ != t:
                    path = shortest_path(w, s_, t)
                    for u, v in zip(path, path[1:]):
                        used[u][v] = used[v][u] = True
    vals = [cap[i][j] for i in range(n) for j in range(n) if used[i][j]]
    c_avg, c_min = sum(vals) / len(vals), min(vals)
    return cap, used, c_avg, c_min, (c_avg**cfg.alpha) * (c_min**cfg.beta)
