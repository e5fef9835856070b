"""uavswarm.planners.cmaes: a batched CMA-ES in torch, with the GA's interface.

S independent problems evolve in lockstep: the state of every scenario (mean [S, G], step size
[S], covariance [S, G, G] and its eigen decomposition, the two evolution paths) lives in batched
tensors, one generation samples ``[S, lambda, G]`` candidates and calls the evaluate callback
once, and randomness comes from an explicit ``torch.Generator``. The update is the standard
(mu/mu_w, lambda)-CMA-ES with rank-one and rank-mu updates and cumulative step-size adaptation
(Hansen, "The CMA Evolution Strategy: A Tutorial", 2016, default strategy parameters).

- **Ranking** is the GA's feasibility-first key (``Score.rank_key``): under collision rules 2-3
  an infeasible candidate never outranks a feasible one, and infeasible ones rank by the smaller
  violation (the summed pair-distance shortfall), which steers the search toward feasibility.
  CMA-ES uses ranks only, so the many orders of magnitude of the fitness do not matter.
- **Bounds** are handled by a transformation, not by clipping: the search runs in an unbounded
  space and every candidate is evaluated at its mirror image in the box (reflection at the
  bounds, periodic with period 2 x range). The map is continuous and the identity inside the
  box, so the distribution is not distorted near a bound the way clipping piles it onto the
  boundary, and the optimum on a bound is reached from both sides. Discrete genes are rounded
  to their grid after the reflection (``GeneSpace.repair``).
  The mean is kept within one period of the reflection and the step size at most twice the
  range (beyond it the box is sampled uniformly anyway).
- **Active CMA-ES** (``active=True``): the worst half of the steps enter the covariance update
  with negative weights (Hansen 2016, eqs. 49-53); on a rotated ellipsoid of condition 1e6 in
  8-D it converges in 296-518 generations instead of 413-587.
- **Restarts** (``restarts="local"``): a scenario whose search has stalled (step size below
  ``tol_sigma`` of the initial one, or no improvement of its best for ``stall_generations``)
  starts again from a uniform random mean with the initial step size, its best kept. They pay
  on the multi-modal swarm problem with large budgets (benchmarks/planners.py).
  ``restarts="ipop"`` (Auger & Hansen 2005, in lockstep): the budget runs as ``IPOP_SEGMENTS``
  searches one after the other, each from a uniform random mean (the first from ``init``) with
  twice the previous population and as many generations, the best kept over all of them (every
  scenario restarts at once: the batch shares one lambda).

``cmaes(evaluate, space, cfg, S, generator=...)`` returns the GA's :class:`~uavswarm.planners.ga.GAResult`
(best genes and score per scenario, per-generation history, evaluations).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import torch

from uavswarm import threads
from uavswarm._checks import require_ints
from uavswarm.planners.ga import (
    GAResult,
    GeneSpace,
    gather_genes,
    new_history,
    record_generation,
    take_scores,
    where_scores,
)
from uavswarm.problems.epoch import Score

__all__ = ["CMAESConfig", "cmaes", "reflect"]

RESTARTS = ("none", "local", "ipop")
#: restarts="ipop": the run in this many segments, lambda doubling from one to the next
IPOP_SEGMENTS = 3


@dataclass(frozen=True)
class CMAESConfig:
    """CMA-ES settings. ``budget``: evaluations per scenario (the GA's 50 x 50 = 2,500 by
    default); ``population``: lambda (None: 4 + floor(3 ln G)); ``sigma0``: the initial step size
    as a fraction of each gene's range (0.25: 15 m on the 60 m cells)."""

    budget: int = 2500
    population: int | None = None
    sigma0: float = 0.25
    restarts: str = "local"
    tol_sigma: float = 1e-4
    stall_generations: int = 60
    #: active covariance update (negative weights for the worst half)
    active: bool = False

    def __post_init__(self) -> None:
        require_ints(self, ("budget", "stall_generations"))
        require_ints(self, ("population",), 2, allow_none=True)
        if not (isinstance(self.sigma0, (int, float)) and 0 < self.sigma0 <= 1):
            raise ValueError(f"sigma0 must lie in (0, 1] (a fraction of the gene range), got {self.sigma0!r}")
        if self.restarts not in RESTARTS:
            raise ValueError(f"restarts must be one of {list(RESTARTS)}, got {self.restarts!r}")
        if not isinstance(self.active, bool):
            raise ValueError(f"active must be true or false, got {self.active!r}")
        if not (isinstance(self.tol_sigma, (int, float)) and 0 < self.tol_sigma < 1):
            raise ValueError(f"tol_sigma must lie in (0, 1), got {self.tol_sigma!r}")

    def lam(self, n_genes: int) -> int:
        return self.population or 4 + int(3 * math.log(n_genes))

    def generations(self, n_genes: int) -> int:
        """Generations after the initial one that the budget allows (the initial mean is evaluated
        once); under ``ipop`` over all segments together."""
        if self.restarts == "ipop":
            return IPOP_SEGMENTS * self.ipop_generations(n_genes)
        return max(0, (self.budget - 1) // self.lam(n_genes))

    def ipop_generations(self, n_genes: int) -> int:
        """Generations per IPOP segment: the budget over lambda (1 + 2 + 4 + ...)."""
        return max(1, (self.budget - 1) // (self.lam(n_genes) * (2**IPOP_SEGMENTS - 1)))


def reflect(x: torch.Tensor, lo: torch.Tensor, hi: torch.Tensor) -> torch.Tensor:
    """Mirror x into [lo, hi] (periodic reflection; the identity inside the box)."""
    span = (hi - lo).clamp_min(1e-30)
    u = torch.remainder(x - lo, 2 * span)
    return lo + torch.where(u > span, 2 * span - u, u)


class _State:
    """The batched CMA-ES state of S scenarios in G dimensions."""

    def __init__(self, mean: torch.Tensor, sigma: torch.Tensor, lam: int, active: bool = False):
        s, n = mean.shape
        dt, dev = mean.dtype, mean.device
        self.n, self.lam = n, lam
        mu = lam // 2
        w = math.log((lam + 1) / 2) - torch.log(torch.arange(1, mu + 1, dtype=dt, device=dev))
        self.w = w / w.sum()
        self.mu, self.mueff = mu, float(1.0 / (self.w**2).sum())
        me = self.mueff
        self.cs = (me + 2) / (n + me + 5)
        self.ds = 1 + 2 * max(0.0, math.sqrt((me - 1) / (n + 1)) - 1) + self.cs
        self.cc = (4 + me / n) / (n + 4 + 2 * me / n)
        self.c1 = 2 / ((n + 1.3) ** 2 + me)
        self.cmu = min(1 - self.c1, 2 * (me - 2 + 1 / me) / ((n + 2) ** 2 + me))
        self.chin = math.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n * n))
        # active CMA-ES (Hansen 2016, eq. 49-53): the worst lambda - mu steps get negative weights
        # in the covariance update, which shrinks the variance along unpromising directions
        self.active = active
        if active:
            wall = math.log((lam + 1) / 2) - torch.log(torch.arange(1, lam + 1, dtype=dt, device=dev))
            neg = wall[mu:]
            mueff_neg = float(neg.sum() ** 2 / (neg**2).sum())
            scale = min(1 + self.c1 / self.cmu, 1 + 2 * mueff_neg / (me + 2), (1 - self.c1 - self.cmu) / (n * self.cmu))
            self.w_all = torch.cat([self.w, neg * (scale / neg.abs().sum())])
        self.mean, self.sigma = mean.clone(), sigma.clone()
        self.sigma0 = sigma.clone()
        self.reset(torch.ones(s, dtype=torch.bool, device=dev))

    def reset(self, which: torch.Tensor, mean: torch.Tensor | None = None) -> None:
        """Restart the scenarios in ``which`` [S] (bool): identity covariance, zero paths."""
        s, n = self.mean.shape
        eye = torch.eye(n, dtype=self.mean.dtype, device=self.mean.device).expand(s, n, n)
        w3 = which.view(-1, 1, 1)
        w2 = which.view(-1, 1)
        if not hasattr(self, "C"):
            self.C, self.B = eye.clone(), eye.clone()
            self.D = torch.ones_like(self.mean)
            self.pc, self.ps = torch.zeros_like(self.mean), torch.zeros_like(self.mean)
            self.gen = torch.zeros(s, dtype=self.mean.dtype, device=self.mean.device)
            return
        self.C = torch.where(w3, eye, self.C)
        self.B = torch.where(w3, eye, self.B)
        self.D = torch.where(w2, torch.ones_like(self.D), self.D)
        self.pc = torch.where(w2, torch.zeros_like(self.pc), self.pc)
        self.ps = torch.where(w2, torch.zeros_like(self.ps), self.ps)
        self.gen = torch.where(which, torch.zeros_like(self.gen), self.gen)
        self.sigma = torch.where(which, self.sigma0, self.sigma)
        if mean is not None:
            self.mean = torch.where(w2, mean, self.mean)

    def sample(self, generator) -> tuple[torch.Tensor, torch.Tensor]:
        """(x [S, lambda, G], y [S, lambda, G]) with y ~ N(0, C) and x = mean + sigma y."""
        s, n = self.mean.shape
        z = torch.randn(s, self.lam, n, generator=generator, dtype=self.mean.dtype, device=self.mean.device)
        y = torch.einsum("sij,skj->ski", self.B * self.D.unsqueeze(1), z)  # B diag(D) z
        return self.mean.unsqueeze(1) + self.sigma.view(-1, 1, 1) * y, y

    def update(self, y: torch.Tensor, order: torch.Tensor) -> None:
        """One generation's update from the steps y [S, lambda, G] ranked by ``order`` (best first)."""
        ysel = gather_genes(y, order[:, : self.mu])  # [S, mu, G]
        yw = torch.einsum("k,skg->sg", self.w, ysel)
        self.mean = self.mean + self.sigma.unsqueeze(-1) * yw
        inv_sqrt = torch.einsum("sij,sj,skj->sik", self.B, 1.0 / self.D, self.B)  # C^(-1/2)
        self.ps = (1 - self.cs) * self.ps + math.sqrt(self.cs * (2 - self.cs) * self.mueff) * torch.einsum(
            "sij,sj->si", inv_sqrt, yw
        )
        self.gen = self.gen + 1
        ps_norm = torch.linalg.vector_norm(self.ps, dim=-1)
        hsig = (ps_norm / torch.sqrt(1 - (1 - self.cs) ** (2 * self.gen)) / self.chin < 1.4 + 2 / (self.n + 1)).to(
            y.dtype
        )
        self.pc = (1 - self.cc) * self.pc + (hsig * math.sqrt(self.cc * (2 - self.cc) * self.mueff)).unsqueeze(-1) * yw
        if self.active:
            yall = gather_genes(y, order)  # [S, lambda, G], best first
            w = self.w_all.expand(yall.shape[0], -1)
            # negative weights act on steps normalised to the length n under C^(-1/2)
            zn2 = (torch.einsum("sij,skj->ski", inv_sqrt, yall) ** 2).sum(-1).clamp_min(1e-30)
            w = torch.where(w < 0, w * self.n / zn2, w)
            rank_mu = torch.einsum("sk,ski,skj->sij", w, yall, yall)
            wsum = float(self.w_all.sum())
        else:
            rank_mu = torch.einsum("k,ski,skj->sij", self.w, ysel, ysel)
            wsum = 1.0
        rank_one = self.pc.unsqueeze(-1) * self.pc.unsqueeze(-2)
        decay = 1 - self.c1 - self.cmu * wsum + (1 - hsig) * self.c1 * self.cc * (2 - self.cc)
        self.C = decay.view(-1, 1, 1) * self.C + self.c1 * rank_one + self.cmu * rank_mu
        self.C = 0.5 * (self.C + self.C.transpose(-1, -2))
        self.sigma = self.sigma * torch.exp((self.cs / self.ds) * (ps_norm / self.chin - 1)).clamp(max=1e6)
        evals, vecs = torch.linalg.eigh(self.C)
        self.D = torch.sqrt(evals.clamp_min(1e-20))
        self.B = vecs


def cmaes(
    evaluate: Callable[[torch.Tensor], Score],
    space: GeneSpace,
    cfg: CMAESConfig,
    n_scenarios: int,
    *,
    generator: torch.Generator,
    dtype=torch.float32,
    device=None,
    init: torch.Tensor | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> GAResult:
    """CMA-ES maximising the feasibility-first rank key on S scenarios for ``cfg.budget``
    evaluations each. ``evaluate(genes [S, P, G]) -> Score [S, P]`` as for the GA. ``init``: the
    initial mean [S, G] (e.g. the formation-keeping plan) or [S, P, G] (its first individual);
    otherwise the centre of the box. The state runs in float64 (the covariance update needs it
    for tiny step sizes); candidates are evaluated in ``dtype``."""
    if not isinstance(generator, torch.Generator):
        raise TypeError(f"cmaes needs an explicit torch.Generator, got {generator!r}")
    device = torch.device(device) if device is not None else generator.device
    s, n = n_scenarios, space.n_genes
    sd = torch.float64
    # the box [G] or per scenario [S, G] (GeneSpace), as [S, G]
    lo, hi = (b.to(device, sd).expand(s, n).reshape(s, n) for b in (space.low, space.high))
    if init is None:
        mean = 0.5 * (lo + hi)
    else:
        init = init.to(device, sd)
        mean = init[:, 0] if init.dim() == 3 else init
        if tuple(mean.shape) != (s, n):
            raise ValueError(
                f"init must have shape {(s, n)} or [S, P, G] with S, G = {(s, n)}, got {tuple(init.shape)}"
            )
    lam = cfg.lam(n)
    span = (hi - lo).mean(-1)
    st = _State(mean, cfg.sigma0 * span.clamp_min(1e-12), lam, active=cfg.active)

    def ev(x: torch.Tensor):  # x [S, K, G] in the search space -> (genes in the box, score)
        genes = space.repair(reflect(x, lo.unsqueeze(1), hi.unsqueeze(1)).to(dtype))
        return genes, evaluate(genes)

    genes0, score0 = ev(st.mean.unsqueeze(1))
    best_genes, best = genes0.squeeze(1), score0
    best_key = score0.rank_key().squeeze(1)
    evaluations = s
    hist = new_history()

    def record(score: Score):
        record_generation(hist, best, score, dtype)

    record(score0)
    total = cfg.generations(n)
    stale = torch.zeros(s, dtype=torch.long, device=device)
    restarts = torch.zeros(s, dtype=torch.long, device=device)
    threads.ensure()
    gen = 0
    per_segment = cfg.ipop_generations(n) if cfg.restarts == "ipop" else total + 1
    for gen in range(1, total + 1):
        threads.rebalance()
        if gen > 1 and (gen - 1) % per_segment == 0:  # IPOP: every scenario again, twice the population
            u = torch.rand(s, n, generator=generator, dtype=sd, device=device)
            st = _State(lo + u * (hi - lo), cfg.sigma0 * span.clamp_min(1e-12), 2 * st.lam, active=cfg.active)
            stale = torch.zeros_like(stale)
            restarts = restarts + 1
        x, y = st.sample(generator)
        genes, score = ev(x)
        evaluations += s * st.lam
        key = score.rank_key()
        order = key.argsort(dim=1, descending=True)
        st.update(y, order)
        # the reflection is periodic (period 2 x range): moving the mean by whole periods changes
        # nothing and keeps it near the box; a step size beyond twice the range samples the box
        # uniformly already, so it is capped there (a random walk of sigma otherwise)
        st.mean = lo + torch.remainder(st.mean - lo, 2 * (hi - lo).clamp_min(1e-30))
        st.sigma = torch.minimum(st.sigma, 2 * span / st.D.amax(-1))
        gi = order[:, :1]
        gk = key.gather(1, gi).squeeze(1)
        better = gk > best_key
        best_genes = torch.where(better.unsqueeze(-1), gather_genes(genes, gi).squeeze(1), best_genes)
        best = where_scores(better.unsqueeze(-1), take_scores(score, gi), best)
        best_key = torch.maximum(best_key, gk)
        stale = torch.where(better, torch.zeros_like(stale), stale + 1)
        record(score)
        if cfg.restarts == "local":
            stalled = (st.sigma * st.D.amax(-1) < cfg.tol_sigma * st.sigma0) | (stale >= cfg.stall_generations)
            if bool(stalled.any()):
                u = torch.rand(s, n, generator=generator, dtype=sd, device=device)
                st.reset(stalled, lo + u * (hi - lo))
                stale = torch.where(stalled, torch.zeros_like(stale), stale)
                restarts = restarts + stalled.long()
        if progress is not None:
            progress(gen, total)
    flat = Score(*(x.squeeze(1) for x in (best.fitness, best.c_avg, best.c_min, best.feasible, best.violation)))
    history = {k: torch.stack(v) for k, v in hist.items()}
    return GAResult(best_genes, flat, history, gen, evaluations, extras={"restarts": restarts, "sigma": st.sigma})
