"""uavswarm.problems.worlds: scenes beyond the paper (swarms of any size, several and moving jammers), as
one-epoch problems every planner and baseline solves.

A :class:`WorldConfig` describes a world: the swarm size N, where each of the J jammers starts
(a region per jammer, drawn uniformly), how the jammers move (a :mod:`uavswarm.physics.jammers` motion
model, the same for each), how many test scenes to draw, and whether the cells grow with N
(``GeometryConfig.for_swarm``: the paper's area per UAV). :meth:`WorldConfig.problems` draws the
test scenes for a seed (the same for every rule and every algorithm): starts uniform over the
formations with every pair at least the minimum separation apart, jammers, and the jammers' paths
when the motion is random.

``python evaluate.py scenario=swarm8_two_jammers`` (a preset of ``conf/scenario/``) scores the
planners and baselines on one (``uavswarm.workflows.scenarios.world``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import torch

from uavswarm.physics.geometry import START_SAMPLERS, Cell, GeometryConfig
from uavswarm.physics.jammers import Motion, Power, motion_from_dict, power_from_dict
from uavswarm.physics.radio import RadioConfig
from uavswarm.problems.epoch import EpochProblem, jammer_velocity

__all__ = [
    "WorldConfig",
    "world_features",
    "feature_names",
    "target_names",
    "canonical_order",
    "HELDOUT_SETS",
    "heldout_problem",
]


def _regions(regions) -> tuple[tuple[Cell, tuple[float, float]], ...]:
    """Each jammer's start region: (its cell, its altitude range; (0, 0) for 4 values)."""
    if not isinstance(regions, (list, tuple)) or not regions:
        raise ValueError(
            f"jammers: expected a non-empty list of regions [x_min, x_max, y_min, y_max] (m), one per "
            f"jammer, got {regions!r}"
        )
    out = []
    for k, r in enumerate(regions):
        if not isinstance(r, (list, tuple)) or len(r) not in (4, 6):
            raise ValueError(
                f"jammers[{k}]: expected [x_min, x_max, y_min, y_max] or, in 3-D, [x_min, x_max, y_min, "
                f"y_max, z_min, z_max] in metres, got {r!r}"
            )
        try:
            v = [float(c) for c in r]
            z = (v[4], v[5]) if len(v) == 6 else (0.0, 0.0)
            if not (math.isfinite(z[0]) and math.isfinite(z[1]) and z[0] <= z[1]):
                raise ValueError(f"z_min <= z_max must be finite, got {z}")
            out.append((Cell(*v[:4]), z))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"jammers[{k}]: {exc}") from None
    return tuple(out)


@dataclass(frozen=True)
class WorldConfig:
    """A world beyond the paper (the ``world`` scenario's parameters; presets in ``conf/scenario/``)."""

    #: names the results folder (``<out_dir>/worlds/<label>``)
    label: str = "world"
    n_uavs: int = 8
    #: where each jammer starts: one region [x_min, x_max, y_min, y_max] (m) per jammer, drawn uniformly
    jammers: tuple = ((0.0, 170.0, 500.0, 500.0),)
    #: how every jammer moves: {"model": static | constant_velocity | patrol | random_walk | reactive, ...}
    motion: Any = field(default_factory=lambda: {"model": "static"})
    #: test scenes drawn with the run's seed
    scenes: int = 50
    #: cells, corridor and jammer x range stretched by sqrt(N / 4) (the paper's area per UAV)
    scale_cells: bool = True
    #: 3-D flight: the altitude band [z_min, z_max] (m) the UAVs start and plan in (starts 20 m apart
    #: in 3-D; jammer regions may then give [x_min, x_max, y_min, y_max, z_min, z_max]); null: the plane
    altitude_m: tuple | None = None
    #: scenes in a world data set (the supervised learners' training rows: drawn, taught by a planner)
    train_scenes: int = 2000
    #: how an environment (and PPO) observes the jammers: "position" (relative position and velocity)
    #: or "bearing" (each UAV's bearing to each jammer, with Gaussian noise of bearing_noise_deg)
    jammer_obs: str = "position"
    bearing_noise_deg: float = 5.0
    #: the scenes from a csv of test inputs instead of drawn (header jammer_x, jammer_y, start_x1, ...;
    #: one jammer): "paper" (the authors' 100, assets/paper_test_inputs.csv) or a path; its first ``scenes`` rows
    inputs: str | None = None
    #: the UAVs' nulls: "strongest" (each at its strongest jammer) or "optimised" (the planners choose
    #: one offset per UAV from that bearing, held over the epoch: EpochProblem.optimise_nulls; pattern
    #: antennas in the plane; PPO and the learners plan the finals, their nulls at the strongest jammer)
    nulls: str = "strongest"
    #: how the starts are drawn (``geometry.START_SAMPLERS``): "uniform" (exact rejection: uniform over
    #: the separated formations) or "sequential" (random sequential addition: dense planar swarms, such
    #: as 16 UAVs or more in the plane, that exact rejection cannot place)
    start_sampler: str = "uniform"
    #: how every jammer's power changes: {"model": constant | ramp | duty | reactive, ...}
    #: (``uavswarm.physics.jammers.POWERS``); the planners face it as an oracle, as they face a path
    power: Any = field(default_factory=lambda: {"model": "constant"})

    def __post_init__(self) -> None:
        if not isinstance(self.label, str) or not self.label or any(c in self.label for c in "/\\ "):
            raise ValueError(f"label: expected a folder name (no spaces or slashes), got {self.label!r}")
        for key, low in (("n_uavs", 2), ("scenes", 1), ("train_scenes", 1)):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ValueError(f"{key}: expected an int >= {low}, got {v!r}")
        if not isinstance(self.scale_cells, bool):
            raise ValueError(f"scale_cells: expected true or false, got {self.scale_cells!r}")
        if self.start_sampler not in START_SAMPLERS:
            raise ValueError(f"start_sampler: expected one of {list(START_SAMPLERS)}, got {self.start_sampler!r}")
        if self.nulls not in ("strongest", "optimised"):
            raise ValueError(f"nulls: expected 'strongest' or 'optimised', got {self.nulls!r}")
        if self.nulls == "optimised" and self.altitude_m is not None:
            raise ValueError(
                "nulls: 'optimised' turns azimuth nulls in the plane; a 3-D world's nulls point at the "
                "strongest jammer in elevation too"
            )
        if self.jammer_obs not in ("position", "bearing"):
            raise ValueError(f"jammer_obs: expected 'position' or 'bearing', got {self.jammer_obs!r}")
        if (
            isinstance(self.bearing_noise_deg, bool)
            or not isinstance(self.bearing_noise_deg, (int, float))
            or not 0.0 <= self.bearing_noise_deg <= 180.0
        ):
            raise ValueError(f"bearing_noise_deg: expected a number in [0, 180], got {self.bearing_noise_deg!r}")
        regions = _regions(self.jammers)
        if self.altitude_m is not None:
            GeometryConfig(altitude_m=self.altitude_m)  # validates
            object.__setattr__(self, "altitude_m", tuple(float(v) for v in self.altitude_m))
        elif any(z != (0.0, 0.0) for _, z in regions):
            raise ValueError("jammers: a jammer altitude range needs a 3-D world (altitude_m = [z_min, z_max])")
        if self.inputs is not None and not (isinstance(self.inputs, str) and self.inputs):
            raise ValueError(f"inputs: expected 'paper', a csv path or null, got {self.inputs!r}")
        try:
            motion_from_dict(self.motion if not isinstance(self.motion, Motion) else self.motion)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"motion: {exc}") from None
        try:
            power_from_dict(self.power)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"power: {exc}") from None

    @classmethod
    def paper(cls, geometry: GeometryConfig | None = None, **kw) -> WorldConfig:
        """The paper's own world as a world: 4 UAVs, one static jammer drawn on the jammer line
        (``geometry.jammer_x_range_m`` at ``jammer_y_m``), the paper's cells. Drawn scenes follow
        the paper environment's distribution (starts 20 m apart in the start cell, the jammer
        uniform on its line), so its data sets teach the paper's PPO (``algo.bc_drawn_rules``)."""
        g = geometry or GeometryConfig()
        (x0, x1), y = g.jammer_x_range_m, g.jammer_y_m
        return cls(
            **{
                "label": "paper",
                "n_uavs": 4,
                "jammers": ((float(x0), float(x1), float(y), float(y)),),
                "scale_cells": False,
                **kw,
            }
        )

    @property
    def n_jammers(self) -> int:
        return len(self.jammers)

    def jammer_motion(self) -> Motion:
        return motion_from_dict(self.motion)

    def jammer_power(self) -> Power | None:
        """The power schedule, or None for the paper's jammer (0 dB all along)."""
        p = power_from_dict(self.power)
        return None if p.constant_zero else p

    def draw_powers(self, k: int, geometry: GeometryConfig, generator: torch.Generator, slots: int | None = None):
        """The jammers' power offsets [k, T, J] dB when the schedule is drawn at random (drawn now,
        so every planner faces the same), else None (computed from the schedule when scored)."""
        p = self.jammer_power()
        if p is None or not p.random:
            return None
        return p.offsets(k, self.n_jammers, slots or geometry.timeslots, geometry.timeslot_s, generator=generator)

    def geometry(self, base: GeometryConfig | None = None) -> GeometryConfig:
        base = base or GeometryConfig()
        geo = base.for_swarm(self.n_uavs) if self.scale_cells else base
        return geo if self.altitude_m is None else dataclasses.replace(geo, altitude_m=self.altitude_m)

    def problems(
        self,
        rule: int,
        radio: RadioConfig | None = None,
        geometry: GeometryConfig | None = None,
        *,
        seed: int = 0,
        dtype=torch.float32,
        links: str = "routed",
        continuous_rule3: bool = True,
        min_separation_m: float | None = None,
    ) -> EpochProblem:
        """The world's ``scenes`` test problems under ``rule``: the same scenes for every rule
        (they depend on the seed only). ``geometry``: the base geometry (scaled with N unless
        ``scale_cells`` is false)."""
        radio = radio or RadioConfig.preset("standard")
        geo = self.geometry(geometry)
        g = torch.Generator().manual_seed(seed)
        sep = radio.min_separation_m if min_separation_m is None else min_separation_m
        if self.inputs is not None:
            starts, jam = self._read_inputs()
            path = self.draw_paths(jam, geo, g)
        else:
            starts, jam, path = self.draw(self.scenes, geo, sep, generator=g, dtype=torch.float64)
        power = self.draw_powers(starts.shape[0], geo, g)
        return EpochProblem(
            starts.to(dtype),
            jam.to(dtype),
            rule,
            radio,
            geo,
            continuous_rule3=continuous_rule3,
            links=links,
            jammer_motion=self.jammer_motion(),
            jammer_path=None if path is None else path.to(dtype),
            optimise_nulls=self.nulls == "optimised",
            jammer_power=self.jammer_power(),
            power_path=None if power is None else power.to(dtype),
        )

    def draw(
        self,
        k: int,
        geometry: GeometryConfig,
        min_separation_m: float,
        *,
        generator: torch.Generator,
        dtype=torch.float32,
        device=None,
    ):
        """k scenes of this world under ``geometry`` (this world's, :meth:`geometry`): starts
        [k, N, D] ``min_separation_m`` apart (drawn by ``start_sampler``), jammers [k, J, D] from
        their regions, and the jammers' paths [k, T, J, D] when the motion is random (else None)."""
        lo, hi = geometry.bounds(geometry.start_cell)
        starts = START_SAMPLERS[self.start_sampler](
            k,
            self.n_uavs,
            lo,
            hi,
            min_separation_m,
            generator=generator,
            dtype=dtype,
            device=device,
            where=f"the start cell {geometry.start_cell} and altitudes {geometry.altitude_m}",
        )
        jam = []
        for cell, (z0, z1) in _regions(self.jammers):
            xy = cell.sample(k, generator=generator, dtype=dtype, device=device)
            if geometry.dims == 3:
                z = torch.rand(k, 1, generator=generator, dtype=dtype, device=device)
                xy = torch.cat([xy, z0 + (z1 - z0) * z], -1)
            jam.append(xy)
        jam = torch.stack(jam, 1)
        return starts, jam, self.draw_paths(jam, geometry, generator)

    def draw_paths(self, jam: torch.Tensor, geometry: GeometryConfig, generator: torch.Generator):
        """The jammers' paths [k, T, J, D] when the motion is random (drawn now, so every planner
        faces the same), else None (computed from the motion when scored)."""
        motion = self.jammer_motion()
        return motion.path(jam, geometry.timeslots, geometry.timeslot_s, generator=generator) if motion.random else None

    def _read_inputs(self):
        from uavswarm.problems.inputs import default_test_inputs_path, load_paper_test_inputs

        path = default_test_inputs_path() if self.inputs == "paper" else self.inputs
        starts, jam = load_paper_test_inputs(path, dtype=torch.float64, geometry=self.geometry())
        if starts.shape[1] != self.n_uavs or self.n_jammers != 1 or self.altitude_m is not None:
            raise ValueError(
                f"inputs: {path!r} holds {starts.shape[1]} UAVs and one jammer per scene; this world has "
                f"n_uavs={self.n_uavs}, {self.n_jammers} jammer region(s) and altitude_m={self.altitude_m}"
            )
        if starts.shape[0] < self.scenes:
            raise ValueError(f"scenes: {path!r} holds {starts.shape[0]} scenes, fewer than scenes={self.scenes}")
        return starts[: self.scenes], jam[: self.scenes].unsqueeze(1)

    def describe(self) -> str:
        m = self.jammer_motion()
        extra = {k: v for k, v in m.to_dict().items() if k != "model"}
        return (
            f"{self.n_uavs} UAVs"
            + (f" in 3-D at {self.altitude_m[0]:g}-{self.altitude_m[1]:g} m" if self.altitude_m else "")
            + f", {self.n_jammers} jammer(s), motion {m.name}"
            + (f" {extra}" if extra else "")
            + (f", power {self.jammer_power().to_dict()}" if self.jammer_power() is not None else "")
            + f", {self.scenes} scenes"
            + (f" from {self.inputs}" if self.inputs else "")
        )

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["jammers"] = [list(r) for r in self.jammers]
        d["altitude_m"] = None if self.altitude_m is None else list(self.altitude_m)
        d["motion"] = self.jammer_motion().to_dict()
        if self.nulls == "strongest":  # the default, left out: the keys made before the option stay
            d.pop("nulls")
        if self.start_sampler == "uniform":  # likewise
            d.pop("start_sampler")
        d["power"] = power_from_dict(self.power).to_dict()
        if self.jammer_power() is None:  # likewise
            d.pop("power")
        return d


# ----------------------------------------------------------------------------------------------
# data sets of a world: drawn scenes planned by a teacher, for the supervised learners


#: held-out scene sets of the paper's world, outside its training distribution (``eval.heldout``):
#: name -> what it changes. The learners and PPO were fitted on the jammer line at jammer_y_m
#: with x in jammer_x_range_m (the discrete data sets also on the start grid)
HELDOUT_SETS = {
    "near": "the jammer at half the distance (y = jammer_y_m / 2), x on the training range",
    "beyond": "the jammer beyond the training x range (x in [x1, 2 x1 - x0], [120, 240] m for the "
    "defaults), on the jammer line",
    "drawn": "the paper world's own draw with a fresh seed: starts anywhere in the start cell "
    "(off the discrete sets' grid), the jammer on its line",
}


def heldout_problem(
    name: str,
    rule: int,
    radio: RadioConfig,
    geometry: GeometryConfig,
    *,
    scenes: int,
    seed: int = 0,
    dtype=torch.float32,
    links: str = "routed",
    continuous_rule3: bool = True,
) -> EpochProblem:
    """``scenes`` problems of the held-out set ``name`` (:data:`HELDOUT_SETS`) under ``rule``: one
    static jammer, four UAVs whose starts are drawn as the paper world draws them (20 m apart in
    the start cell), with a seed of their own (the same scenes for every rule and algorithm)."""
    from uavswarm._fingerprint import fingerprint

    if name not in HELDOUT_SETS:
        raise ValueError(f"unknown held-out set {name!r}; expected one of {list(HELDOUT_SETS)}")
    (x0, x1), y = geometry.jammer_x_range_m, geometry.jammer_y_m
    box = {"near": (x0, x1, y / 2, y / 2), "beyond": (x1, 2 * x1 - x0, y, y), "drawn": (x0, x1, y, y)}[name]
    world = WorldConfig.paper(geometry, label=f"heldout_{name}", jammers=(tuple(float(v) for v in box),))
    g = torch.Generator().manual_seed(int(fingerprint({"heldout": name, "seed": seed}, 12), 16))
    starts, jam, _ = world.draw(scenes, geometry, radio.min_separation_m, generator=g, dtype=torch.float64)
    return EpochProblem(
        starts.to(dtype), jam[:, 0].to(dtype), rule, radio, geometry, continuous_rule3=continuous_rule3, links=links
    )


def canonical_order(starts: torch.Tensor) -> torch.Tensor:
    """[S, N] indices that sort each formation's UAVs by x, ties by y: the learners see (and
    predict) UAVs in this order, so one row stands for all N! orderings of the same formation."""
    by_y = torch.argsort(starts[..., 1], dim=-1, stable=True)
    x = starts[..., 0].gather(-1, by_y)
    return by_y.gather(-1, torch.argsort(x, dim=-1, stable=True))


def world_features(problem: EpochProblem) -> tuple[torch.Tensor, torch.Tensor]:
    """(features [S, F], canonical order [S, N]) of a world's problems. Layout: every jammer's
    position (J x D), every jammer's velocity over the first timeslot (J x D, m/s; a reactive
    jammer's as if the swarm hovered), then the starts in canonical order (N x D)."""
    s, n, d = problem.n_scenarios, problem.n_uavs, problem.geometry.dims
    starts = problem.starts
    jam = problem.jammers().to(starts.dtype)
    vel = jammer_velocity(problem)
    order = canonical_order(starts)
    ordered = starts.gather(1, order.unsqueeze(-1).expand(s, n, d))
    return torch.cat([jam.reshape(s, -1), vel.reshape(s, -1), ordered.reshape(s, -1)], -1), order


def feature_names(world: WorldConfig) -> list[str]:
    axes = "xyz"[: 3 if world.altitude_m is not None else 2]
    names = [f"jammer{k + 1}_{a}" for k in range(world.n_jammers) for a in axes]
    names += [f"jammer{k + 1}_v{a}" for k in range(world.n_jammers) for a in axes]
    return names + [f"start{i + 1}_{a}" for i in range(world.n_uavs) for a in axes]


def target_names(world: WorldConfig) -> list[str]:
    axes = "xyz"[: 3 if world.altitude_m is not None else 2]
    return [f"final{i + 1}_{a}" for i in range(world.n_uavs) for a in axes]
