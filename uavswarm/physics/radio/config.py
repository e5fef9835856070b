"""uavswarm.physics.radio.config: the radio model's constants and presets (:class:`RadioConfig`).

Every number of MODEL.md section 1 lives here, never as a literal in the kernel; ``standard`` is
the paper's equations and ``released`` the authors' code with its four quirks.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Literal

from uavswarm._checks import check_keys
from uavswarm._fingerprint import fingerprint
from uavswarm.physics.antenna import (
    AntennaPattern,
    NullSteeringPattern,
    OmniPattern,
    TablePattern,
    pattern_from_dict,
    pattern_to_dict,
)

LINK_MODES = ("routed", "all")
#: computed nulls: ``"jammer"`` (the one jammer) or ``"strongest"`` (per UAV, the jammer it receives
#: most strongly before its own antenna: path loss, jammer antenna gain, shadowing; the same as
#: ``"jammer"`` with one jammer)
NULL_POLICIES = ("jammer", "strongest")
LN2 = math.log(2.0)
RAD2DEG = 180.0 / math.pi


@dataclass(frozen=True)
class RadioConfig:
    """Every constant of the radio model (MODEL.md section 1), plus the switches of ``released``.

    Use ``RadioConfig.preset("standard")`` (the paper's equations) or
    ``RadioConfig.preset("released")`` (the authors' notebooks, quirks included), and
    ``dataclasses.replace(cfg, ...)`` (or ``cfg.replace(...)``) to change a value.
    """

    wavelength_m: float = 0.125
    bandwidth_hz: float = 20e6
    uav_power_dbm: float = 20.0
    jammer_power_dbm: float = 100.0
    noise_dbm: float = -100.0
    d0_m: float = 1.0
    #: distances are clamped to at least this before the path loss; None: d0_m (``standard``, as
    #: MODEL.md writes L(d)); ``released`` takes the true distance with a 1e-6 m floor so that d = 0
    #: stays finite (MODEL.md 1(d): the released code takes log10 of the unclamped distance)
    distance_floor_m: float | None = None
    pl_d0_db: float = 30.0
    pl_exponent: float = 2.7
    min_separation_m: float = 20.0
    n_uavs: int = 4
    alpha: float = 1.0
    beta: float = 1.0
    shadowing_sigma_db: float = 0.0
    uav_antenna: AntennaPattern = field(default_factory=NullSteeringPattern)
    jammer_antenna: AntennaPattern = field(default_factory=TablePattern)
    # --- the switches of the released code (all off in ``standard``; quirk (d) is distance_floor_m) ----
    #: (a) add the released Friis term: P + G_tx + G_rx - friis_db - 20 log10(lambda / d) - L(d)
    released_friis: bool = False
    friis_db: float = 21.98
    #: (b) interference used for link i->j: "receiver" (j, physical) or "transmitter" (i, released)
    interference_at: Literal["receiver", "transmitter"] = "receiver"
    #: (c) truncate each UAV's interference in dBm toward zero to an integer before use
    truncate_interference: bool = False
    name: str = "custom"

    def __post_init__(self) -> None:
        positive = ("wavelength_m", "bandwidth_hz", "d0_m", "pl_exponent")
        for key in positive:
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"RadioConfig.{key} must be a finite number > 0, got {value!r}")
        for key in ("uav_power_dbm", "jammer_power_dbm", "noise_dbm", "pl_d0_db", "alpha", "beta", "friis_db"):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"RadioConfig.{key} must be a finite number, got {value!r}")
        if self.distance_floor_m is not None and not (
            isinstance(self.distance_floor_m, (int, float))
            and math.isfinite(self.distance_floor_m)
            and self.distance_floor_m > 0
        ):
            raise ValueError(
                f"RadioConfig.distance_floor_m must be a finite number > 0 or None, got {self.distance_floor_m!r}"
            )
        if not (math.isfinite(self.shadowing_sigma_db) and self.shadowing_sigma_db >= 0):
            raise ValueError(f"RadioConfig.shadowing_sigma_db must be >= 0, got {self.shadowing_sigma_db!r}")
        if self.min_separation_m < 0:
            raise ValueError(f"RadioConfig.min_separation_m must be >= 0, got {self.min_separation_m!r}")
        if not (isinstance(self.n_uavs, int) and self.n_uavs >= 2):
            raise ValueError(f"RadioConfig.n_uavs must be an int >= 2, got {self.n_uavs!r}")
        if self.interference_at not in ("receiver", "transmitter"):
            raise ValueError(
                f"RadioConfig.interference_at must be 'receiver' or 'transmitter', got {self.interference_at!r}"
            )
        for key in ("uav_antenna", "jammer_antenna"):
            if not callable(getattr(getattr(self, key), "gain_db", None)):
                raise TypeError(f"RadioConfig.{key} must have a gain_db(delta_deg) method, got {getattr(self, key)!r}")

    PRESETS = ("standard", "released")

    @classmethod
    def preset(cls, name: str, **overrides) -> RadioConfig:
        """``standard``: the paper's link budget with the directional jammer.

        ``released``: the authors' code: isotropic 0 dB jammer, (a) the released Friis term,
        (b) interference taken at the transmitter, (c) interference truncated to integer dBm,
        (d) no clamp of the distance at d0 (a 1e-6 m floor keeps d = 0 finite).
        """
        if name == "standard":
            base = cls(name="standard")
        elif name == "released":
            base = cls(
                name="released",
                jammer_antenna=OmniPattern(0.0),
                released_friis=True,
                interference_at="transmitter",
                truncate_interference=True,
                distance_floor_m=1e-6,
            )
        else:
            raise ValueError(f"unknown radio preset {name!r}; expected one of {list(cls.PRESETS)}")
        return dataclasses.replace(base, **overrides) if overrides else base

    def replace(self, **changes) -> RadioConfig:
        return dataclasses.replace(self, **changes)

    # derived constants, in one place
    def noise_mw(self) -> float:
        return 10.0 ** (self.noise_dbm / 10.0)

    def floor_m(self) -> float:
        """The distance below which the path loss is held constant."""
        return self.d0_m if self.distance_floor_m is None else self.distance_floor_m

    # serialisation: every artefact stores the configuration that made it
    def to_dict(self) -> dict:
        """A JSON-able dict of every field (antennas as ``{"pattern": name, ...}``); the inverse
        of :meth:`from_dict`."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["uav_antenna"], d["jammer_antenna"] = pattern_to_dict(self.uav_antenna), pattern_to_dict(self.jammer_antenna)
        return d

    @classmethod
    def from_dict(cls, d) -> RadioConfig:
        """A RadioConfig from :meth:`to_dict`'s output, or a preset name (the shorthand)."""
        if isinstance(d, RadioConfig):
            return d
        if isinstance(d, str):
            return cls.preset(d)
        if not isinstance(d, dict):
            raise TypeError(
                f"a radio configuration must be a RadioConfig, a preset name or a dict, got {type(d).__name__}"
            )
        d = dict(d)
        check_keys(cls, d)
        for key in ("uav_antenna", "jammer_antenna"):
            if isinstance(d.get(key), dict):
                d[key] = pattern_from_dict(d[key])
        return cls(**d)

    def fingerprint(self) -> str:
        """A short hash of every field: equal configurations, equal fingerprints."""
        return fingerprint(self.to_dict())

    def describe(self) -> str:
        """``name`` plus the fields that differ from that preset (for messages)."""
        base = RadioConfig.preset(self.name) if self.name in self.PRESETS else RadioConfig()
        diff = [f"{k}={v}" for k, v in self.to_dict().items() if base.to_dict()[k] != v and k != "name"]
        return f"radio={self.name}" + (f" ({', '.join(diff)})" if diff else "") + f" [fingerprint {self.fingerprint()}]"
