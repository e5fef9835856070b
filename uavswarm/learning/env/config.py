"""uavswarm.learning.env.config: the environment's settings (:class:`EnvConfig`), checked when made.

``mode`` names the task (:data:`uavswarm.learning.env.core.TASKS`: ``epoch``, the paper's one
decision per epoch, ``timeslot``, the closed loop, or ``agents``, the closed loop with every UAV an
agent); ``world`` the scenes (None: the paper's; a :class:`~uavswarm.problems.worlds.WorldConfig`:
a world's). A bad value raises ``ValueError`` naming it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from uavswarm._checks import check_device
from uavswarm.learning.env.scenes import scenes_class
from uavswarm.physics.geometry import GeometryConfig, check_rule
from uavswarm.physics.radio import LINK_MODES, RadioConfig

__all__ = ["EnvConfig", "MODES", "REWARDS", "JAMMER_OBS", "AGENT_POSITIONS", "DEFAULT_FIXED_STARTS"]

MODES = ("epoch", "timeslot", "agents")
#: the closed loop's rewards (``EnvConfig.reward``)
REWARDS = ("timeslot", "epoch")
JAMMER_OBS = ("position", "bearing")
#: how an agent observes its own position (``EnvConfig.agent_position``)
AGENT_POSITIONS = ("corridor", "target")
DEFAULT_FIXED_STARTS = ((10.0, 10.0), (10.0, 50.0), (50.0, 10.0), (50.0, 50.0))


@dataclass
class EnvConfig:
    """Environment settings (a dataclass: rsl-rl's writers call ``asdict`` on ``env.cfg``)."""

    num_envs: int = 4096
    mode: str = "epoch"
    rule: int = 2
    #: the radio model: a RadioConfig, or a preset name as shorthand (resolved here)
    radio: RadioConfig | str = "standard"
    geometry: GeometryConfig = dataclasses.field(default_factory=GeometryConfig)
    links: str = "routed"
    continuous_rule3: bool = True
    random_starts: bool = True
    random_jammer: bool = True
    fixed_starts: tuple = DEFAULT_FIXED_STARTS
    fixed_jammer: tuple = (60.0, 500.0)
    start_min_separation: float = 20.0
    epochs_per_episode: int = 1
    control_nulls: bool = False
    #: epoch mode, rules 2-3: execute every plan through ``geometry.repair_finals`` (the safety
    #: layer the evaluation's "+repair" rows apply), so the policy learns inside it; the closed
    #: loop: correct every step (``geometry.safety.safe_step``) so it keeps the rule, the speed
    #: limit and the moving cell that reaches the target cell
    safety_layer: bool = False
    #: the closed loop without the safety layer (rule 1 by default): each step's wanted x is raised
    #: where needed so the UAV can still reach the target cell in the epoch's remaining steps (its
    #: other coordinates shortened to keep the speed limit), so no epoch misses the target cell;
    #: False: a UAV short of it at the epoch's end fails the epoch
    arrival: bool = False
    #: a world beyond the paper (uavswarm.problems.worlds.WorldConfig: N UAVs, J moving jammers, 3-D);
    #: None: the paper's (4 UAVs, one static jammer, the plane). Epoch mode.
    world: object = None
    #: with a world: how the jammers are observed, "position" (relative position and velocity)
    #: or "bearing" (each UAV's noisy bearing to each jammer: an unknown jammer position)
    jammer_obs: str = "position"
    bearing_noise_deg: float = 5.0
    #: the per-agent task (mode="agents"): how many nearest UAVs each agent observes
    neighbours: int = 4
    #: the per-agent task: how an agent observes its own position (``AGENT_POSITIONS``): "corridor",
    #: its coordinates mapped to [-1, 1] over the corridor (D values, as the central observation's);
    #: "target", its offsets to the target cell's low and high corners / 100 m (2D values: in metres,
    #: as its neighbours are, so a policy reads the same distances in a world of another size)
    agent_position: str = "corridor"
    #: the closed loop's reward (modes timeslot and agents): "timeslot", log10(1 + F_t) of every
    #: timeslot reached; "epoch", log10(1 + F) of each epoch (F: the mean of its timeslots' F_t,
    #: its start's included, as the evaluation scores a flown epoch), paid out as it accrues (each
    #: step the growth of log10(1 + the epoch's F_t so far / its timeslots), so an epoch's steps
    #: sum to log10(1 + its F)). The epoch mode's reward is the epoch's log10(1 + F) already.
    reward: str = "timeslot"
    seed: int = 0
    device: str = "cpu"

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"unknown env mode {self.mode!r}; expected one of {list(MODES)}")
        check_rule(self.rule)
        self.device = check_device(self.device, "EnvConfig.device")
        self.radio = RadioConfig.from_dict(self.radio)
        self.geometry = GeometryConfig.from_dict(self.geometry)
        if self.links not in LINK_MODES:
            raise ValueError(f"EnvConfig.links must be one of {list(LINK_MODES)}, got {self.links!r}")
        if not (isinstance(self.num_envs, int) and self.num_envs >= 1):
            raise ValueError(f"EnvConfig.num_envs must be an int >= 1, got {self.num_envs!r}")
        if not (isinstance(self.epochs_per_episode, int) and self.epochs_per_episode >= 1):
            raise ValueError(f"EnvConfig.epochs_per_episode must be an int >= 1, got {self.epochs_per_episode!r}")
        if self.control_nulls and self.mode == "epoch":
            raise ValueError(
                "control_nulls=True needs mode='timeslot' or 'agents' (the epoch mode points the nulls at the jammer)"
            )
        if isinstance(self.neighbours, bool) or not isinstance(self.neighbours, int) or self.neighbours < 0:
            raise ValueError(f"EnvConfig.neighbours must be an int >= 0, got {self.neighbours!r}")
        if self.mode != "agents" and self.neighbours != 4:
            raise ValueError(f"EnvConfig.neighbours={self.neighbours} is the per-agent task's: set mode='agents'")
        if self.agent_position not in AGENT_POSITIONS:
            raise ValueError(
                f"EnvConfig.agent_position must be one of {list(AGENT_POSITIONS)}, got {self.agent_position!r}"
            )
        if self.mode != "agents" and self.agent_position != "corridor":
            raise ValueError(
                f"EnvConfig.agent_position={self.agent_position!r} is the per-agent task's: set mode='agents'"
            )
        if not isinstance(self.arrival, bool):
            raise ValueError(f"EnvConfig.arrival must be true or false, got {self.arrival!r}")
        if self.arrival and (self.mode == "epoch" or self.safety_layer):
            raise ValueError(
                "EnvConfig.arrival=True is the closed loop's without the safety layer ("
                + (
                    "the epoch mode's finals are in the target cell already)"
                    if self.mode == "epoch"
                    else "safety_layer=True keeps the target cell within reach itself)"
                )
            )
        if self.reward not in REWARDS:
            raise ValueError(f"EnvConfig.reward must be one of {list(REWARDS)}, got {self.reward!r}")
        if self.mode == "epoch" and self.reward != "timeslot":
            raise ValueError(
                f"EnvConfig.reward={self.reward!r} is the closed loop's (mode='timeslot' or 'agents'): the epoch "
                "mode's reward is the epoch's log10(1 + F) already"
            )
        if self.jammer_obs not in JAMMER_OBS:
            raise ValueError(f"EnvConfig.jammer_obs must be one of {list(JAMMER_OBS)}, got {self.jammer_obs!r}")
        if not (isinstance(self.bearing_noise_deg, (int, float)) and 0.0 <= self.bearing_noise_deg <= 180.0):
            raise ValueError(f"EnvConfig.bearing_noise_deg must lie in [0, 180], got {self.bearing_noise_deg!r}")
        if self.world is not None:
            from uavswarm.problems.worlds import WorldConfig

            if isinstance(self.world, dict):
                self.world = WorldConfig(**self.world)
            if not isinstance(self.world, WorldConfig):
                raise TypeError(
                    "EnvConfig.world must be a uavswarm.problems.worlds.WorldConfig or None, "
                    f"got {type(self.world).__name__}"
                )
            if self.control_nulls and self.world.altitude_m is not None:
                raise ValueError(
                    "control_nulls=True: the controlled nulls are azimuths in the plane; a 3-D world's "
                    "nulls point at the strongest jammer in elevation too"
                )
            if not (self.random_starts and self.random_jammer):
                raise ValueError("a world draws its own scenes: random_starts=random_jammer=True")
        elif self.jammer_obs != "position":
            raise ValueError("jammer_obs='bearing' observes a world's jammers: set EnvConfig.world")
        if (self.safety_layer or self.arrival) and self.mode != "epoch":  # the target: the start cell moved along x
            from uavswarm.physics.geometry.safety import check_moving_cell

            check_moving_cell(self.world_geometry())

    @property
    def n_uavs(self) -> int:
        return scenes_class(self).n_uavs(self)

    def world_geometry(self) -> GeometryConfig:
        """The geometry the environment flies: the configured one, or the world's (scaled with N, 3-D)."""
        return scenes_class(self).geometry(self)

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["radio"], d["geometry"] = self.radio.to_dict(), self.geometry.to_dict()
        d["fixed_starts"], d["fixed_jammer"] = [list(p) for p in self.fixed_starts], list(self.fixed_jammer)
        if self.mode != "agents":  # the per-agent task's (left out elsewhere: the keys made before it)
            del d["neighbours"]
        if self.reward == "timeslot":  # the reward there was before the choice (the keys made before it)
            del d["reward"]
        if not self.arrival:  # (likewise)
            del d["arrival"]
        if self.agent_position == "corridor":  # (likewise)
            del d["agent_position"]
        return scenes_class(self).config_dict(self, d)
