"""uavswarm.physics.radio.kernels: the batched kernels over batch-last rows.

:func:`kernel_unrolled` (lists of rows per UAV, pair and link; fastest for small swarms),
:func:`kernel_dense` (link tensors and a batched min-plus Floyd-Warshall; from ``DENSE_FROM_N``
UAVs and in 3-D) and :func:`kernel_array` (adaptive arrays with per-link weights); :func:`kernel_for`
picks one by swarm size. ``DENSE_FROM_N`` is read at call time (a benchmark may move it).
"""

from __future__ import annotations

import math

import torch

from uavswarm.physics.radio.budget import (
    DB_TO_LN,
    Budget,
    PairIndex,
    capacity,
    count_links,
    elevation,
    jammer_at,
    jammer_lobes,
    jammer_terms,
    pair_list,
    pair_signal,
    pairs,
    with_noise,
)
from uavswarm.physics.radio.config import RAD2DEG, RadioConfig


def kernel_unrolled(x, y, th, jx, jy, cfg: RadioConfig, routed: bool, shadow_uav, shadow_jam, keep_links: bool = True):
    """x, y, th: [N, B] (th None: every null at the UAV's strongest jammer); jx, jy: [J, B]; shadow_uav
    [2P, B] / shadow_jam [J, N, B] or None.

    Returns capacity rows [2P, B], used rows [2P, B] (0/1 floats), interference_dbm [N, B], and
    c_avg, c_min, fitness [B] (the first three None with ``keep_links=False``).
    """
    bud = Budget(cfg)
    n = x.shape[0]
    pairs = pair_list(n)
    n_pairs = len(pairs)
    xs, ys, jxs, jys = x.unbind(0), y.unbind(0), jx.unbind(0), jy.unbind(0)
    lobes = None if bud.omni else jammer_lobes(xs, ys, jxs, jys)
    # ---- jammer k -> UAV j: bearing, path loss, both antenna gains; the nulls at the strongest jammer when th is None
    ths, interf, in_db = [], [], []
    for j in range(n):
        null, i_dbm, noise_j = jammer_at(
            bud,
            xs[j],
            ys[j],
            None if th is None else th[j],
            jxs,
            jys,
            lobes,
            None if shadow_jam is None else shadow_jam[:, j],
        )
        ths.append(null)
        interf.append(i_dbm)
        in_db.append(noise_j)

    # ---- UAV <-> UAV: one received power per unordered pair (symmetric), two capacities
    cap: dict[tuple[int, int], torch.Tensor] = {}
    for r, (a, b) in enumerate(pairs):
        s = pair_signal(bud, xs[a], ys[a], xs[b], ys[b], ths[a], ths[b])
        for row, (i, j) in ((r, (a, b)), (r + n_pairs, (b, a))):
            sig = s if shadow_uav is None else s - shadow_uav[row]
            cap[(i, j)] = capacity(bud, sig, in_db[j] if bud.at_rx else in_db[i])
    order = [(a, b) for a, b in pairs] + [(b, a) for a, b in pairs]

    # ---- counted links
    used_pair, c_avg, c_min = count_links(cap, n, routed, x.dtype)
    fitness = fitness_of(c_avg, c_min, cfg)
    if not keep_links:  # nothing per link leaves the kernel (a compiled graph then never writes them out)
        return None, None, None, c_avg, c_min, fitness
    cap_rows = torch.stack([cap[key] for key in order])
    used_rows = torch.ones_like(cap_rows) if used_pair is None else torch.stack(used_pair + used_pair)
    return cap_rows, used_rows, torch.stack(interf), c_avg, c_min, fitness


def kernel_dense(
    x, y, th, jx, jy, cfg: RadioConfig, routed: bool, shadow_uav, shadow_jam, keep_links: bool = True, z=None, jz=None
):
    """The same computation as :func:`kernel_unrolled`, tensorized over the UAVs and pairs instead of
    unrolled in Python: link tensors ``[P, B]`` and a batched min-plus Floyd-Warshall over
    ``[N, N, B]`` (N passes). Its graph does not grow with N, so it is the path for large
    swarms (``DENSE_FROM_N``) and for 3-D flight (``z`` [N, B], ``jz`` [J, B]); same
    arguments and results as :func:`kernel_unrolled`."""
    bud = Budget(cfg)
    n = x.shape[0]
    idx = pairs(n, x.device)
    a, b = idx.a, idx.b
    three = z is not None
    jzs = list(jz.unsqueeze(1).unbind(0)) if three else None
    lobes = (
        None
        if bud.omni
        else jammer_lobes(
            [x.mean(0)],
            [y.mean(0)],
            list(jx.unbind(0)),
            list(jy.unbind(0)),
            [z.mean(0)] if three else None,
            list(jz.unbind(0)) if three else None,
        )
    )
    if lobes is not None:
        lobes = [tuple(c.unsqueeze(0) for c in lo) if three else lo.unsqueeze(0) for lo in lobes]
    shadow = None if shadow_jam is None else list(shadow_jam.unbind(0))  # per jammer, [N, B]
    ths, interf, in_db = jammer_at(
        bud, x, y, th, list(jx.unsqueeze(1).unbind(0)), list(jy.unsqueeze(1).unbind(0)), lobes, shadow, z, jzs
    )  # [N, B]
    if isinstance(ths, tuple):  # 3-D nulls at the jammer: (azimuth, elevation)
        th_a, th_b = (ths[0][a], ths[1][a]), (ths[0][b], ths[1][b])
    else:
        th_a, th_b = ths[a], ths[b]
    s = pair_signal(bud, x[a], y[a], x[b], y[b], th_a, th_b, z[a] if three else None, z[b] if three else None)
    sig = torch.cat([s, s]) if shadow_uav is None else torch.cat([s, s]) - shadow_uav  # directed rows a->b, then b->a
    src, dst = idx.src, idx.dst
    cap_rows = capacity(bud, sig, in_db[dst] if bud.at_rx else in_db[src])  # [2P, B]
    used, c_avg, c_min = route_dense(cap_rows, idx, routed)
    fitness = fitness_of(c_avg, c_min, cfg)
    if not keep_links:
        return None, None, None, c_avg, c_min, fitness
    used_rows = torch.ones_like(cap_rows) if used is None else torch.cat([used, used])
    return cap_rows, used_rows, interf, c_avg, c_min, fitness


def route_dense(cap_rows, idx: PairIndex, routed: bool):
    """(used per unordered pair [P, B] as 0/1 floats or None, C_avg, C_min) of the directed
    capacity rows [2P, B]: a batched min-plus Floyd-Warshall over [N, N, B] on weights 1/C."""
    n, n_pairs, dtype, device = idx.n, idx.a.numel(), cap_rows.dtype, cap_rows.device
    c_ab, c_ba = cap_rows[:n_pairs], cap_rows[n_pairs:]
    if not routed:
        return None, cap_rows.mean(0), cap_rows.amin(0)
    big = torch.finfo(dtype).max
    w = torch.full((n * n, cap_rows.shape[1]), math.inf, dtype=dtype, device=device)
    w[idx.flat] = torch.reciprocal(cap_rows)
    w = w.view(n, n, -1)
    dist = w.clone()
    diag = torch.arange(n, device=device)
    dist[diag, diag] = 0.0
    needs_grad = torch.is_grad_enabled() and dist.requires_grad
    for k in range(n):  # min-plus relaxation through node k, all pairs at once (row and column k stay)
        via = dist[:, k : k + 1] + dist[k : k + 1]
        dist = torch.minimum(dist, via) if needs_grad else torch.minimum(dist, via, out=dist)
    on_path = torch.ge(dist.view(n * n, -1)[idx.flat], w.view(n * n, -1)[idx.flat]).to(dtype)  # [2P, B]
    used = torch.maximum(on_path[:n_pairs], on_path[n_pairs:])  # [P, B]
    c_avg = (used * (c_ab + c_ba)).sum(0) / (used.sum(0) * 2.0)
    c_min = (torch.minimum(c_ab, c_ba) + (1.0 - used) * big).amin(0)
    return used, c_avg, c_min


def kernel_array(
    x, y, th, jx, jy, cfg: RadioConfig, routed: bool, shadow_uav, shadow_jam, keep_links: bool = True, z=None, jz=None
):
    """The kernel for UAVs with an adaptive array (``antenna.ArrayAntenna``); same arguments and
    results as :func:`kernel_dense` (``th`` must be None: the array computes its weights; in 3-D
    ``z`` [N, B], ``jz`` [J, B]: every steering vector at its direction's elevation, the 3-D
    distances, the jammers' lobes at the swarm's 3-D centroid).

    Every UAV nulls its K = min(J, M - 1) strongest jammers (by the power received before its
    antenna): Q_i, an orthonormal basis of their steering vectors (Gram-Schmidt, strongest first).
    For the directed link i -> j it steers toward j inside their complement: w_ij = (I - Q_i Q_i^H)
    a(phi_ij), whose gain toward j is |w_ij|^2. The link's received power uses both ends' gains
    (|w_ij|^2 |w_ji|^2, symmetric); the interference of link i -> j is what the receiver j hears
    through w_ji (the transmitter i through w_ij with ``interference_at="transmitter"``): every
    jammer's power times |w^H a(beta)|^2 / |w|^2, floored at ``floor_db``. The interference per
    UAV that ``keep_links`` returns is the largest over the links it receives on."""
    bud = Budget(cfg)  # (link_metrics refuses given null angles for an array before this)
    arr = bud.uav_pat
    n, b = x.shape
    idx = pairs(n, x.device)
    src, dst, n_pairs = idx.src, idx.dst, idx.a.numel()
    n_jam = jx.shape[0]
    three = z is not None
    lobes = (
        None
        if bud.omni
        else jammer_lobes(
            [x.mean(0)],
            [y.mean(0)],
            list(jx.unbind(0)),
            list(jy.unbind(0)),
            [z.mean(0)] if three else None,
            list(jz.unbind(0)) if three else None,
        )
    )
    if lobes is not None:
        lobes = [tuple(c.unsqueeze(0) for c in lo) if three else lo.unsqueeze(0) for lo in lobes]
    psis, els, p0s = jammer_terms(
        bud,
        x,
        y,
        list(jx.unsqueeze(1).unbind(0)),
        list(jy.unsqueeze(1).unbind(0)),
        lobes,
        None if shadow_jam is None else list(shadow_jam.unbind(0)),
        z,
        list(jz.unsqueeze(1).unbind(0)) if three else None,
    )
    beta = torch.stack(psis) + 180.0  # [J, N, B]: UAV -> jammer
    beta_el = -torch.stack(els) if three else None  # [J, N, B]: its elevation seen from the UAV
    p0 = torch.stack(p0s)  # [J, N, B]
    k_null = min(n_jam, arr.max_nulls)
    order = torch.argsort(p0, dim=0, descending=True)[:k_null]
    basis = []
    for v in arr.steering(beta.gather(0, order), None if beta_el is None else beta_el.gather(0, order)).unbind(0):
        # [N, B, M] each, strongest first
        for q in basis:
            v = v - q * (q.conj() * v).sum(-1, keepdim=True)
        norm = v.abs().square().sum(-1, keepdim=True).sqrt()
        basis.append(
            torch.where(norm > 1e-6, v / norm.clamp_min(1e-30), torch.zeros_like(v))
        )  # a repeated bearing: no new null
    dx, dy = x[dst] - x[src], y[dst] - y[src]  # [2P, B]
    dz = z[dst] - z[src] if three else None
    r = arr.steering(torch.atan2(dy, dx) * RAD2DEG, elevation(dx, dy, dz) if three else None)  # [2P, B, M]
    for q in basis:
        qs = q[src]
        r = r - qs * (qs.conj() * r).sum(-1, keepdim=True)
    g_lin = r.abs().square().sum(-1)  # [2P, B]: the gain toward the partner, |w|^2
    floor = arr.floor_db
    g_db = (torch.log10(g_lin.clamp_min(1e-30)) * 10.0).clamp_min(floor)
    d2 = dx[:n_pairs] ** 2 + dy[:n_pairs] ** 2
    if three:
        d2 = d2 + dz[:n_pairs] ** 2
    base = torch.log10(torch.clamp_min(d2, bud.d0_sq)) * bud.slope + bud.const
    s = base + g_db[:n_pairs] + g_db[n_pairs:]  # [P, B], a -> b (= b -> a)
    sig = torch.cat([s, s]) if shadow_uav is None else torch.cat([s, s]) - shadow_uav
    hear = (
        (r.conj().unsqueeze(0) * arr.steering(beta[:, src], None if beta_el is None else beta_el[:, src]))
        .sum(-1)
        .abs()
        .square()
    )  # [J, 2P, B]
    g_jam = (torch.log10((hear / g_lin.clamp_min(1e-30)).clamp_min(1e-30)) * 10.0).clamp_min(floor)
    p = p0[:, src] + g_jam
    i_row = p[0] if n_jam == 1 else torch.log10(torch.exp(p * DB_TO_LN).sum(0)) * 10.0  # at each row's src
    i_row, in_row = with_noise(bud, i_row)
    flip = torch.cat([torch.arange(n_pairs, 2 * n_pairs), torch.arange(n_pairs)]).to(x.device)  # row i->j <-> j->i
    cap_rows = capacity(bud, sig, in_row[flip] if bud.at_rx else in_row)
    used, c_avg, c_min = route_dense(cap_rows, idx, routed)
    fitness = fitness_of(c_avg, c_min, cfg)
    if not keep_links:
        return None, None, None, c_avg, c_min, fitness
    heard = i_row[flip] if bud.at_rx else i_row  # the interference of each link at its receiving (or sending) end
    end = dst if bud.at_rx else src
    interf = torch.full((n, b), -math.inf, dtype=x.dtype, device=x.device).scatter_reduce_(
        0, end.unsqueeze(1).expand(-1, b), heard, reduce="amax"
    )
    used_rows = torch.ones_like(cap_rows) if used is None else torch.cat([used, used])
    return cap_rows, used_rows, interf, c_avg, c_min, fitness


#: swarms of this many UAVs and more take the tensorized kernel (benchmarks/scaling.py: the two
#: are level at 8-12 UAVs; the unrolled one is 1.3-1.6x faster at 4, the tensorized 1.8x at 16)
DENSE_FROM_N = 16
#: samples per chunk of the tensorized kernel: N * N * chunk about this many values (1 MiB in float32)
DENSE_CHUNK_ELEMENTS = 1 << 18
#: samples per chunk of the array kernel: J * 2P * M * chunk about this many complex values (measured
#: best of 2^14 .. 2^22 on 2 cores: 2^20, 8 MiB per temporary in complex64)
ARRAY_CHUNK_ELEMENTS = 1 << 20


def rows_to_matrix(rows: torch.Tensor, n: int) -> torch.Tensor:
    """[2P, B] link rows -> [N, N, B] with zeros (False) on the diagonal."""
    idx = pairs(n, rows.device)
    full = torch.zeros(n * n, rows.shape[-1], dtype=rows.dtype, device=rows.device)
    full.index_copy_(0, idx.flat, rows)
    return full.view(n, n, -1)


def fitness_of(c_avg, c_min, cfg: RadioConfig):
    if cfg.alpha == 1.0 and cfg.beta == 1.0:
        return c_avg * c_min
    return torch.pow(c_avg, cfg.alpha) * torch.pow(c_min, cfg.beta)


def kernel_for(n: int):
    """The kernel for swarms of n UAVs: unrolled below ``DENSE_FROM_N`` (faster there), tensorized from it."""
    return kernel_dense if n >= DENSE_FROM_N else kernel_unrolled
