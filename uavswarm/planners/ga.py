"""uavswarm.planners.ga: a batched genetic algorithm in torch.

S independent problems evolve in lockstep: the population is one tensor [S, P, G] (scenarios,
individuals, genes), every operator is a tensor op over all of it, and randomness comes from an
explicit ``torch.Generator``. Nothing loops over scenarios or individuals.

The evaluation function maps genes [S, P, G] to a :class:`uavswarm.problems.epoch.Score`. Ranking is
feasibility-first (``Score.rank_key``): under collision rules 2-3 an infeasible individual never
outranks a feasible one, and the returned best is infeasible only if no feasible individual was
ever seen for that scenario (``GAResult.score.feasible`` says so).

Operators (``GAConfig``): tournament selection; crossover ``swap`` (the released per-gene swap,
i.e. uniform crossover), ``sbx`` (simulated binary, Deb & Agrawal) or ``blend`` (BLX-alpha);
mutation ``resample`` (the released resample-within-bounds) or ``gaussian``; elitism; optional
early stop. Genes live in a box per scenario and may be discrete (a grid step per gene).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import torch

from uavswarm import threads
from uavswarm.problems.epoch import Score

__all__ = ["GAConfig", "GeneSpace", "GAResult", "evolve", "CROSSOVERS", "MUTATIONS"]

CROSSOVERS = ("swap", "sbx", "blend")
MUTATIONS = ("resample", "gaussian")


@dataclass(frozen=True)
class GAConfig:
    """GA settings; the defaults are the released ones for the progressing swarm."""

    population: int = 50
    generations: int = 50
    cxpb: float = 0.9  # probability that a pair of parents is crossed
    mutpb: float = 0.3  # probability that an individual is mutated
    tournament_size: int = 3
    crossover: str = "swap"
    swap_prob: float = 0.5  # per-gene swap probability of the uniform crossover
    sbx_eta: float = 15.0
    blend_alpha: float = 0.5
    mutation: str = "resample"
    gene_mutpb: float = 0.25  # per-gene probability inside a mutated individual
    gaussian_sigma: float = 0.1  # as a fraction of each gene's range
    elitism: int = 1
    early_stop_patience: int | None = None  # stop when no scenario improved for this many generations
    early_stop_rtol: float = 1e-6

    def __post_init__(self) -> None:
        if not (isinstance(self.population, int) and self.population >= 2):
            raise ValueError(f"GAConfig.population must be an int >= 2, got {self.population!r}")
        if not (isinstance(self.generations, int) and self.generations >= 0):
            raise ValueError(f"GAConfig.generations must be an int >= 0, got {self.generations!r}")
        for key in ("cxpb", "mutpb", "swap_prob", "gene_mutpb"):
            v = getattr(self, key)
            if not (0.0 <= v <= 1.0):
                raise ValueError(f"GAConfig.{key} must lie in [0, 1], got {v!r}")
        if not (isinstance(self.tournament_size, int) and 1 <= self.tournament_size):
            raise ValueError(f"GAConfig.tournament_size must be an int >= 1, got {self.tournament_size!r}")
        if self.crossover not in CROSSOVERS:
            raise ValueError(f"unknown crossover {self.crossover!r}; expected one of {list(CROSSOVERS)}")
        if self.mutation not in MUTATIONS:
            raise ValueError(f"unknown mutation {self.mutation!r}; expected one of {list(MUTATIONS)}")
        if not (isinstance(self.elitism, int) and 0 <= self.elitism < self.population):
            raise ValueError(f"GAConfig.elitism must be an int in [0, population), got {self.elitism!r}")
        if self.early_stop_patience is not None and self.early_stop_patience < 1:
            raise ValueError(f"GAConfig.early_stop_patience must be >= 1 or None, got {self.early_stop_patience!r}")

    def replace(self, **changes) -> GAConfig:
        import dataclasses

        return dataclasses.replace(self, **changes)


@dataclass
class GeneSpace:
    """Bounds of the genes: low, high [G] or [S, G]; optional grid step [G] (discrete genes take
    the values low + k * step, k = 0 .. (high - low) / step)."""

    low: torch.Tensor
    high: torch.Tensor
    step: torch.Tensor | None = None

    def __post_init__(self) -> None:
        self.low, self.high = torch.broadcast_tensors(torch.as_tensor(self.low), torch.as_tensor(self.high))
        if bool((self.high < self.low).any()):
            raise ValueError("GeneSpace needs low <= high for every gene")
        if self.step is not None:
            self.step = torch.as_tensor(self.step, dtype=self.low.dtype, device=self.low.device)
            if bool((self.step <= 0).any()):
                raise ValueError("GeneSpace.step must be > 0")

    @property
    def n_genes(self) -> int:
        return self.low.shape[-1]

    def _b(self, t: torch.Tensor) -> torch.Tensor:  # [G] or [S, G] -> broadcastable to [S, P, G]
        return t.unsqueeze(-2) if t.dim() == 2 else t

    def repair(self, genes: torch.Tensor) -> torch.Tensor:
        lo, hi = self._b(self.low).to(genes), self._b(self.high).to(genes)
        if self.step is not None:
            st = self.step.to(genes)
            genes = lo + torch.round((genes - lo) / st) * st
        return torch.maximum(torch.minimum(genes, hi), lo)

    def sample(self, shape: tuple[int, int], generator, dtype, device) -> torch.Tensor:
        lo, hi = self._b(self.low).to(device, dtype), self._b(self.high).to(device, dtype)
        u = torch.rand(*shape, self.n_genes, generator=generator, dtype=dtype, device=device)
        if self.step is None:
            return lo + u * (hi - lo)
        st = self.step.to(device, dtype)
        levels = torch.floor((hi - lo) / st + 0.5) + 1  # number of grid values per gene
        return lo + torch.clamp_max(torch.floor(u * levels), levels - 1) * st


@dataclass
class GAResult:
    """best_genes [S, G] and their score ([S] fields); history: per generation (g = 0 is the
    initial population) tensors [n_gen + 1, S] of the best-so-far fitness and the population's
    mean, min and std fitness and its feasible share; evaluations: individuals scored."""

    best_genes: torch.Tensor
    score: Score
    history: dict[str, torch.Tensor]
    generations_run: int
    evaluations: int
    population: torch.Tensor | None = None  # the final population [S, P, G]
    extras: dict = field(default_factory=dict)


def take_scores(score: Score, idx: torch.Tensor) -> Score:
    """Gather individuals idx [S, K] from a score [S, P]."""
    return Score(
        *(x.gather(1, idx) for x in (score.fitness, score.c_avg, score.c_min, score.feasible, score.violation))
    )


def _put(score: Score, idx: torch.Tensor, src: Score) -> Score:
    return Score(
        *(
            x.scatter(1, idx, y)
            for x, y in zip(
                (score.fitness, score.c_avg, score.c_min, score.feasible, score.violation),
                (src.fitness, src.c_avg, src.c_min, src.feasible, src.violation),
            )
        )
    )


def where_scores(mask: torch.Tensor, a: Score, b: Score) -> Score:
    return Score(
        *(
            torch.where(mask, x, y)
            for x, y in zip(
                (a.fitness, a.c_avg, a.c_min, a.feasible, a.violation),
                (b.fitness, b.c_avg, b.c_min, b.feasible, b.violation),
            )
        )
    )


def new_history() -> dict[str, list]:
    return {k: [] for k in ("best", "mean", "min", "std", "feasible")}


def record_generation(hist: dict, best: Score, score: Score, dtype) -> None:
    """Append one generation to a history: the best-so-far fitness [S] and the population's
    mean, min, std fitness and feasible share [S] (a population of one has std 0)."""
    f = score.fitness
    hist["best"].append(best.fitness.squeeze(1).to(dtype))
    hist["mean"].append(f.mean(1).to(dtype))
    hist["min"].append(f.amin(1).to(dtype))
    hist["std"].append(f.std(1).to(dtype) if f.shape[1] > 1 else torch.zeros_like(f[:, 0], dtype=dtype))
    hist["feasible"].append(score.feasible.to(dtype).mean(1))


def gather_genes(genes: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    return genes.gather(1, idx.unsqueeze(-1).expand(-1, -1, genes.shape[-1]))


def tournament(key: torch.Tensor, k: int, n: int, generator) -> torch.Tensor:
    """Indices [S, n] of tournament winners: each picks the best key among k uniform draws."""
    s, p = key.shape
    cand = torch.randint(p, (s, n, k), generator=generator, device=key.device)
    ck = key.gather(1, cand.view(s, -1)).view(s, n, k)
    return cand.gather(2, ck.argmax(dim=-1, keepdim=True)).squeeze(-1)


def crossover(a: torch.Tensor, b: torch.Tensor, cfg: GAConfig, generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Cross pairs of parents a, b [S, Q, G]; each pair is crossed with probability cfg.cxpb."""
    s, q, g = a.shape
    dev, dt = a.device, a.dtype
    do = torch.rand(s, q, 1, generator=generator, device=dev, dtype=dt) < cfg.cxpb
    if cfg.crossover == "swap":
        m = (torch.rand(s, q, g, generator=generator, device=dev, dtype=dt) < cfg.swap_prob) & do
        return torch.where(m, b, a), torch.where(m, a, b)
    if cfg.crossover == "sbx":
        u = torch.rand(s, q, g, generator=generator, device=dev, dtype=dt)
        e = 1.0 / (cfg.sbx_eta + 1.0)
        beta = torch.where(u <= 0.5, (2.0 * u) ** e, (1.0 / (2.0 * (1.0 - u)).clamp_min(1e-12)) ** e)
        c1 = 0.5 * ((1 + beta) * a + (1 - beta) * b)
        c2 = 0.5 * ((1 - beta) * a + (1 + beta) * b)
    else:  # blend, BLX-alpha
        lo, hi = torch.minimum(a, b), torch.maximum(a, b)
        d = (hi - lo) * cfg.blend_alpha
        lo, hi = lo - d, hi + d
        c1 = lo + torch.rand(s, q, g, generator=generator, device=dev, dtype=dt) * (hi - lo)
        c2 = lo + torch.rand(s, q, g, generator=generator, device=dev, dtype=dt) * (hi - lo)
    return torch.where(do, c1, a), torch.where(do, c2, b)


def mutate(genes: torch.Tensor, space: GeneSpace, cfg: GAConfig, generator) -> torch.Tensor:
    s, p, g = genes.shape
    dev, dt = genes.device, genes.dtype
    ind = torch.rand(s, p, 1, generator=generator, device=dev, dtype=dt) < cfg.mutpb
    m = (torch.rand(s, p, g, generator=generator, device=dev, dtype=dt) < cfg.gene_mutpb) & ind
    if cfg.mutation == "resample":
        new = space.sample((s, p), generator, dt, dev)
    else:
        span = (space._b(space.high) - space._b(space.low)).to(dev, dt)
        new = genes + torch.randn(s, p, g, generator=generator, device=dev, dtype=dt) * (cfg.gaussian_sigma * span)
    return torch.where(m, new, genes)


def evolve(
    evaluate: Callable[[torch.Tensor], Score],
    space: GeneSpace,
    cfg: GAConfig,
    n_scenarios: int,
    *,
    generator: torch.Generator,
    dtype=torch.float32,
    device=None,
    init: torch.Tensor | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> GAResult:
    """Evolve S = n_scenarios populations of cfg.population individuals for cfg.generations.

    ``evaluate(genes [S, P, G]) -> Score [S, P]``. ``init``: an initial population [S, P, G]
    (repaired into the space); otherwise uniform in the space. ``progress(gen, total)`` is
    called after every generation.
    """
    if not isinstance(generator, torch.Generator):
        raise TypeError(f"evolve needs an explicit torch.Generator, got {generator!r}")
    device = torch.device(device) if device is not None else generator.device
    s, p, g = n_scenarios, cfg.population, space.n_genes
    if space.low.dim() == 2 and space.low.shape[0] != s:
        raise ValueError(f"GeneSpace bounds are per scenario for {space.low.shape[0]} scenarios, not {s}")
    if init is None:
        pop = space.sample((s, p), generator, dtype, device)
    else:
        if tuple(init.shape) != (s, p, g):
            raise ValueError(f"init must have shape {(s, p, g)}, got {tuple(init.shape)}")
        pop = space.repair(init.to(device, dtype))
    score = evaluate(pop)
    evaluations = s * p
    key = score.rank_key()
    best_i = key.argmax(dim=1, keepdim=True)
    best_genes = gather_genes(pop, best_i).squeeze(1)
    best = take_scores(score, best_i)
    best_key = key.gather(1, best_i).squeeze(1)
    hist = new_history()

    def record():
        record_generation(hist, best, score, dtype)

    record()
    stale = 0
    gen = 0
    half = p // 2
    threads.ensure()
    for gen in range(1, cfg.generations + 1):
        threads.rebalance()
        parents = gather_genes(pop, tournament(key, cfg.tournament_size, p, generator))
        a, b = crossover(parents[:, 0 : 2 * half : 2], parents[:, 1 : 2 * half : 2], cfg, generator)
        children = torch.stack([a, b], dim=2).reshape(s, 2 * half, g)
        if p % 2:
            children = torch.cat([children, parents[:, -1:]], dim=1)
        children = space.repair(mutate(children, space, cfg, generator))
        child_score = evaluate(children)
        evaluations += s * p
        if cfg.elitism:
            elite_i = key.topk(cfg.elitism, dim=1).indices
            worst_i = child_score.rank_key().topk(cfg.elitism, dim=1, largest=False).indices
            children = children.scatter(1, worst_i.unsqueeze(-1).expand(-1, -1, g), gather_genes(pop, elite_i))
            child_score = _put(child_score, worst_i, take_scores(score, elite_i))
        pop, score = children, child_score
        key = score.rank_key()
        gi = key.argmax(dim=1, keepdim=True)
        gk = key.gather(1, gi).squeeze(1)
        better = gk > best_key
        tol = cfg.early_stop_rtol * best_key.abs().clamp_min(1e-30)
        improved = bool((gk > best_key + tol).any())
        best_genes = torch.where(better.unsqueeze(-1), gather_genes(pop, gi).squeeze(1), best_genes)
        best = where_scores(better.unsqueeze(-1), take_scores(score, gi), best)
        best_key = torch.maximum(best_key, gk)
        record()
        if progress is not None:
            progress(gen, cfg.generations)
        stale = 0 if improved else stale + 1
        if cfg.early_stop_patience is not None and stale >= cfg.early_stop_patience:
            break
    flat = Score(*(x.squeeze(1) for x in (best.fitness, best.c_avg, best.c_min, best.feasible, best.violation)))
    history = {k: torch.stack(v) for k, v in hist.items()}
    return GAResult(best_genes, flat, history, gen, evaluations, population=pop)
