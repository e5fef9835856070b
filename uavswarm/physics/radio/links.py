"""uavswarm.physics.radio.links: the kernel's front door: :func:`link_metrics`, :func:`epoch_fitness`,
the computed nulls (:func:`nulls_toward`, :func:`nulls_at_strongest`) and shadowing draws."""

from __future__ import annotations

import torch

from uavswarm.physics.antenna import (
    ArrayAntenna,
)
from uavswarm.physics.radio import kernels
from uavswarm.physics.radio.budget import Budget, jammer_lobes, jammer_terms, pairs, strongest_null
from uavswarm.physics.radio.compile import COMPILE, compiled_kernel, padded_width
from uavswarm.physics.radio.config import LINK_MODES, NULL_POLICIES, RAD2DEG, RadioConfig
from uavswarm.physics.radio.inputs import batch_last, prepare_inputs
from uavswarm.physics.radio.kernels import ARRAY_CHUNK_ELEMENTS, DENSE_CHUNK_ELEMENTS, kernel_array, kernel_dense
from uavswarm.physics.radio.metrics import EpochMetrics, LinkMetrics

# ----------------------------------------------------------------------------------------------
# public API


def draw_shadowing(
    batch_shape,
    n_uavs: int,
    cfg: RadioConfig,
    generator: torch.Generator,
    *,
    n_jammers: int = 1,
    dtype=torch.float32,
    device=None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Log-normal shadowing draws chi ~ N(0, sigma^2) dB: ([..., N, N] UAV links, [..., J, N] jammer links).

    Each directed UAV link and each jammer-UAV link has its own draw; the diagonal is zero.
    """
    if not isinstance(generator, torch.Generator):
        raise TypeError(f"shadowing needs an explicit torch.Generator, got {generator!r}")
    device = generator.device if device is None else device
    batch_shape = tuple(batch_shape)
    s_uav = torch.randn(*batch_shape, n_uavs, n_uavs, generator=generator, dtype=dtype, device=device)
    s_uav = s_uav * cfg.shadowing_sigma_db
    s_uav = s_uav * (1.0 - torch.eye(n_uavs, dtype=dtype, device=device))
    s_jam = torch.randn(*batch_shape, n_jammers, n_uavs, generator=generator, dtype=dtype, device=device)
    return s_uav, s_jam * cfg.shadowing_sigma_db


def link_metrics(
    positions,
    nulls_deg,
    jammer,
    cfg: RadioConfig | None = None,
    links: str = "routed",
    *,
    multi_jammer: bool = False,
    generator: torch.Generator | None = None,
    shadowing: tuple[torch.Tensor, torch.Tensor] | None = None,
    dtype: torch.dtype | None = None,
    chunk_size: int = 1 << 16,
    validate: bool = True,
    keep_links: bool = True,
    jammer_power_db=None,
) -> LinkMetrics:
    """Score swarms: capacities of every directed link, the counted links, C_avg, C_min, fitness.

    positions [..., N, 2] m; nulls_deg [..., N] degrees, or ``"jammer"`` (every null points at the
    single jammer) or ``"strongest"`` (each UAV's null at the jammer it receives most strongly
    before its own antenna; the same as "jammer" with one jammer): computed inside the kernel from
    the bearings it needs anyway. jammer [..., 2] m, or [..., J, 2] with ``multi_jammer=True``
    (interference of the J jammers summed in mW; each jammer's main lobe at the swarm's centroid).
    Leading dims broadcast.
    ``links``: ``"routed"`` (edges on the all-pairs shortest paths of weight 1/C, and their
    reverses) or ``"all"``. Float32 unless an input is float64 or ``dtype`` says otherwise; the
    device is the inputs'. With ``cfg.shadowing_sigma_db > 0`` pass ``generator`` (draws made by
    :func:`draw_shadowing` over the whole batch) or ``shadowing`` explicitly. ``validate=False``
    skips the NaN/inf scan (it synchronises on CUDA). ``keep_links=False`` keeps only c_avg,
    c_min and fitness (the GA's hot path: no per-link outputs are stored).
    ``jammer_power_db`` [..., J] (or [...] with one jammer): each jammer's power offset in dB from
    ``cfg.jammer_power_dbm`` (a power schedule's, ``uavswarm.physics.jammers.POWERS``), broadcast
    with the batch; it adds to the received jammer power everywhere, the choice of each UAV's
    strongest jammer included.
    """
    cfg = RadioConfig.preset("standard") if cfg is None else cfg
    if not isinstance(cfg, RadioConfig):
        raise TypeError(f"cfg must be a RadioConfig, got {type(cfg).__name__}")
    if links not in LINK_MODES:
        raise ValueError(f"unknown links mode {links!r}; expected one of {list(LINK_MODES)}")
    if not (isinstance(chunk_size, int) and chunk_size > 0):
        raise ValueError(f"chunk_size must be a positive int, got {chunk_size!r}")
    if isinstance(nulls_deg, str):
        if nulls_deg not in NULL_POLICIES:
            raise ValueError(
                f"nulls_deg must be a tensor of degrees or one of {list(NULL_POLICIES)}, got {nulls_deg!r}"
            )
        if multi_jammer and nulls_deg == "jammer":
            raise ValueError(
                "nulls_deg='jammer' is ambiguous with several jammers: pass 'strongest' (each UAV's "
                "strongest jammer) or the null angles"
            )
        nulls_deg = None
    pos, nul, jam, batch, dtype, device = prepare_inputs(positions, nulls_deg, jammer, multi_jammer, dtype, validate)
    n, n_jam = pos.shape[-2], jam.shape[-2]

    shadow_uav = shadow_jam = None
    if shadowing is None and cfg.shadowing_sigma_db > 0:
        if generator is None:
            raise ValueError(
                f"cfg.shadowing_sigma_db = {cfg.shadowing_sigma_db} > 0 needs generator=torch.Generator(...) "
                "or shadowing=draw_shadowing(...), so runs are reproducible"
            )
        shadowing = draw_shadowing(batch, n, cfg, generator, n_jammers=n_jam, dtype=dtype, device=device)
    if shadowing is not None:
        s_u, s_j = (torch.as_tensor(s, dtype=dtype, device=device) for s in shadowing)
        if s_u.shape[-2:] != (n, n) or s_j.shape[-2:] != (n_jam, n):
            raise ValueError(
                f"shadowing must be ([..., {n}, {n}], [..., {n_jam}, {n}]), got {tuple(s_u.shape)}, {tuple(s_j.shape)}"
            )
        shadow_uav = batch_last(s_u, batch, (n, n)).reshape(n * n, -1)[pairs(n, device).flat]
        shadow_jam = batch_last(s_j, batch, (n_jam, n))
    if jammer_power_db is not None:  # a louder jammer is a jammer with less loss: the shadowing's slot
        pw = torch.as_tensor(jammer_power_db, dtype=dtype, device=device)
        if not multi_jammer:
            pw = pw.unsqueeze(-1)
        if pw.shape[-1:] != (n_jam,):
            raise ValueError(f"jammer_power_db must be [..., J] with J = {n_jam}, got {tuple(pw.shape)}")
        extra = batch_last(-pw.unsqueeze(-1).expand(*pw.shape, n), batch, (n_jam, n))
        shadow_jam = extra if shadow_jam is None else shadow_jam + extra

    dims = pos.shape[-1]
    xyz = batch_last(pos.transpose(-1, -2), batch, (dims, n)).unbind(0)  # [N, B] each
    x, y = xyz[0], xyz[1]
    th = None if nul is None else batch_last(nul, batch, (n,))
    jxyz = batch_last(jam.transpose(-1, -2), batch, (dims, n_jam)).unbind(0)
    jx, jy = jxyz[0], jxyz[1]
    three = dims == 3
    b = x.shape[-1]
    routed = links == "routed"

    array = isinstance(cfg.uav_antenna, ArrayAntenna)
    if three and not array:  # 3-D flight: the tensorized kernel, eager (its graph holds the elevation terms)
        kernel = kernel_dense
    elif array:  # per-link weights: [J, 2P, chunk, M] complex temporaries (eager: not compiled; 3-D too)
        if nul is not None:
            raise ValueError(
                "an array antenna computes its own weights (steered to each partner, nulls at the "
                "strongest jammers): pass nulls_deg='strongest', not null angles"
            )
        kernel = kernel_array
        chunk_size = min(chunk_size, max(64, ARRAY_CHUNK_ELEMENTS // (n * (n - 1) * cfg.uav_antenna.elements * n_jam)))
    else:
        kernel = compiled_kernel(n) if COMPILE["enabled"] else kernels.kernel_for(n)
    if (
        n >= kernels.DENSE_FROM_N or three
    ) and not array:  # the tensorized kernel's [N, N, chunk] tensors stay in cache
        chunk_size = min(chunk_size, max(64, DENSE_CHUNK_ELEMENTS // (n * n)))
    parts = None
    for s in range(0, b, chunk_size):
        sl = slice(s, min(b, s + chunk_size))
        args = [
            x[:, sl],
            y[:, sl],
            None if th is None else th[:, sl],
            jx[:, sl],
            jy[:, sl],
            None if shadow_uav is None else shadow_uav[..., sl],
            None if shadow_jam is None else shadow_jam[..., sl],
        ]
        if three:
            args += [xyz[2][:, sl], jxyz[2][:, sl]]
        width = sl.stop - sl.start
        pad = padded_width(width, chunk_size) if COMPILE["enabled"] and not (array or three) else width
        if pad > width:  # compiled: pad to a few fixed widths, one graph per width rather than per batch size
            args = [
                None if a is None else torch.cat([a, a[..., :1].expand(*a.shape[:-1], pad - width)], -1) for a in args
            ]
        part = kernel(*args[:5], cfg, routed, args[5], args[6], keep_links, *args[7:])
        if pad == width and b == width:  # one chunk, no padding: the kernel's tensors are the result
            parts = list(part)
            break
        part = [None if p is None else p[..., :width] for p in part]
        if parts is None:
            parts = [None if p is None else torch.empty(*p.shape[:-1], b, dtype=p.dtype, device=device) for p in part]
        for o, p in zip(parts, part):
            if p is not None:
                o[..., sl] = p
    cap, used, interf, c_avg, c_min, fit = parts
    if not keep_links:
        cap = used = interf = None
    return LinkMetrics(cap, used, interf, c_avg.reshape(batch), c_min.reshape(batch), fit.reshape(batch), batch, n)


def nulls_toward(positions, target) -> torch.Tensor:
    """Null direction (degrees) of each UAV pointing at ``target``: positions [..., N, 2], target [..., 2]."""
    positions = torch.as_tensor(positions)
    target = torch.as_tensor(target, dtype=positions.dtype, device=positions.device)
    if positions.dim() < 2 or positions.shape[-1] != 2:
        raise ValueError(f"positions must have shape [..., N, 2], got {tuple(positions.shape)}")
    if target.dim() < 1 or target.shape[-1] != 2:
        raise ValueError(f"target must have shape [..., 2], got {tuple(target.shape)}")
    d = target.unsqueeze(-2) - positions
    return torch.atan2(d[..., 1], d[..., 0]) * RAD2DEG


def nulls_at_strongest(
    positions, jammer, cfg: RadioConfig | None = None, *, shadowing_jam=None, jammer_power_db=None
) -> torch.Tensor:
    """Null direction (degrees, in [-180, 180)) of each UAV pointing at its strongest jammer:
    positions [..., N, 2], jammer [..., J, 2] (leading dims broadcast), ``shadowing_jam`` [..., J, N]
    dB or None. The strongest is the largest received power before the UAV's own antenna (path
    loss, the jammer's antenna gain with its main lobe at the swarm's centroid, shadowing), the
    choice the kernel makes with ``nulls_deg="strongest"``; with one jammer, the bearing to it.
    In 3-D (positions [..., N, 3], jammer [..., J, 3]) the azimuth of the null (the kernel points
    it at the jammer in elevation too)."""
    cfg = RadioConfig.preset("standard") if cfg is None else cfg
    pos = torch.as_tensor(positions)
    jam = torch.as_tensor(jammer, dtype=pos.dtype, device=pos.device)
    if pos.dim() < 2 or pos.shape[-1] not in (2, 3):
        raise ValueError(f"positions must have shape [..., N, 2] (or [..., N, 3]), got {tuple(pos.shape)}")
    if jam.dim() < 2 or jam.shape[-1] != pos.shape[-1]:
        raise ValueError(f"jammer must have shape [..., J, {pos.shape[-1]}], got {tuple(jam.shape)}")
    bud = Budget(cfg)
    three = pos.shape[-1] == 3
    x, y = pos[..., 0], pos[..., 1]  # [..., N]
    z = pos[..., 2] if three else None
    jxs, jys = list(jam[..., 0:1].unbind(-2)), list(jam[..., 1:2].unbind(-2))  # per jammer [..., 1]
    jzs = list(jam[..., 2:3].unbind(-2)) if three else None
    lobes = (
        None
        if bud.omni
        else jammer_lobes(
            [x.mean(-1, keepdim=True)],
            [y.mean(-1, keepdim=True)],
            jxs,
            jys,
            [z.mean(-1, keepdim=True)] if three else None,
            jzs,
        )
    )
    shadow = None if shadowing_jam is None else list(torch.as_tensor(shadowing_jam, dtype=pos.dtype).unbind(-2))
    if jammer_power_db is not None:  # [..., J] dB: as link_metrics takes it, a loss the other way
        pw = list((-torch.as_tensor(jammer_power_db, dtype=pos.dtype, device=pos.device)).unsqueeze(-1).unbind(-2))
        shadow = pw if shadow is None else [a + b for a, b in zip(shadow, pw)]
    psis, els, p0s = jammer_terms(bud, x, y, jxs, jys, lobes, shadow, z, jzs)
    null = strongest_null(psis, p0s, els)
    null = null[0] if isinstance(null, tuple) else null
    return torch.remainder(null + 180.0, 360.0) - 180.0


def epoch_fitness(
    trajectory,
    nulls,
    jammer,
    cfg: RadioConfig | None = None,
    links: str = "routed",
    *,
    multi_jammer: bool = False,
    **kwargs,
) -> EpochMetrics:
    """Mean over the T timeslots of F_t (and of C_avg, C_min): trajectory [..., T, N, 2].

    ``nulls``: a tensor broadcasting to [..., T, N] (degrees; e.g. [..., T, N] per timeslot, or
    [..., 1, N] held over the epoch), or the string ``"jammer"``: every UAV points its null at
    the jammer at every timeslot (one jammer only). ``jammer``: [..., 2] (held over the epoch;
    or [..., J, 2] with ``multi_jammer=True``). Other keywords go to :func:`link_metrics`.
    """
    traj = torch.as_tensor(trajectory)
    if not traj.is_floating_point():
        traj = traj.to(torch.float32)
    if traj.dim() < 3 or traj.shape[-1] != 2:
        raise ValueError(f"trajectory must have shape [..., T, N, 2], got {tuple(traj.shape)}")
    jam = torch.as_tensor(jammer)
    jam_t = jam.unsqueeze(-3) if multi_jammer else jam.unsqueeze(-2)  # insert the timeslot axis
    if isinstance(nulls, str) and nulls != "jammer":
        raise ValueError(f"nulls must be a tensor of degrees or 'jammer', got {nulls!r}")
    m = link_metrics(traj, nulls, jam_t, cfg, links, multi_jammer=multi_jammer, **kwargs)
    return EpochMetrics(
        fitness=m.fitness.mean(dim=-1),
        c_avg=m.c_avg.mean(dim=-1),
        c_min=m.c_min.mean(dim=-1),
        fitness_t=m.fitness,
    )
