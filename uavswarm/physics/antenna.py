"""Antenna patterns: gain in dB as a function of the angle off a reference direction.

Every pattern is a small frozen dataclass with one method, ``gain_db(delta_deg)``, where
``delta_deg`` is the absolute wrapped angle in [0, 180] degrees between a direction and the
pattern's reference direction (the null for a UAV antenna, the main lobe for the jammer).
Patterns are pure torch functions of that angle, so they broadcast over any batch shape and run
on any device. To add a new antenna, write a dataclass with ``gain_db`` and put it in
:class:`uavswarm.physics.radio.RadioConfig` (``uav_antenna=`` or ``jammer_antenna=``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import torch

__all__ = [
    "AntennaPattern",
    "NullSteeringPattern",
    "TablePattern",
    "OmniPattern",
    "TwoElementNullPattern",
    "ArrayAntenna",
    "JAMMER_TABLE",
    "wrapped_angle_deg",
    "pattern_from_name",
    "needs_grad",
    "pattern_to_dict",
    "pattern_from_dict",
]


@runtime_checkable
class AntennaPattern(Protocol):
    """Anything with ``gain_db(delta_deg: Tensor) -> Tensor`` (delta in [0, 180] degrees)."""

    def gain_db(self, delta_deg: torch.Tensor) -> torch.Tensor: ...


def needs_grad(*xs) -> bool:
    """Whether autograd records these tensors: the kernel then takes its out-of-place path (the
    in-place one is faster and allocates less, but autograd cannot differentiate through it)."""
    return torch.is_grad_enabled() and any(isinstance(x, torch.Tensor) and x.requires_grad for x in xs)


def wrapped_angle_deg(direction_deg: torch.Tensor, reference_deg: torch.Tensor) -> torch.Tensor:
    """Absolute angle in [0, 180] degrees between two directions given in degrees."""
    d = direction_deg - reference_deg
    if needs_grad(d):
        return torch.abs(d - torch.round(d * (1.0 / 360.0)) * 360.0)
    return d.sub_(torch.round(d * (1.0 / 360.0)).mul_(360.0)).abs_()


@dataclass(frozen=True)
class NullSteeringPattern:
    """The paper's null-steering pattern (released ``antenna_null.py``).

    G(D) = null_db + (knee_db - null_db) * D / knee_deg               for D <= knee_deg
    G(D) = knee_db + tanh_amplitude_db * tanh((D - knee_deg) / tanh_scale_deg)   otherwise

    With the defaults: -30 dB in the null, -15 dB at 40 degrees, about +9.8 dB at 180 degrees.
    """

    null_db: float = -30.0
    knee_deg: float = 40.0
    knee_db: float = -15.0
    tanh_amplitude_db: float = 25.0
    tanh_scale_deg: float = 50.0

    def __post_init__(self) -> None:
        if not (0.0 < self.knee_deg < 180.0):
            raise ValueError(f"NullSteeringPattern.knee_deg must lie in (0, 180), got {self.knee_deg}")
        if self.tanh_scale_deg <= 0.0:
            raise ValueError(f"NullSteeringPattern.tanh_scale_deg must be > 0, got {self.tanh_scale_deg}")

    def gain_db(self, delta_deg: torch.Tensor) -> torch.Tensor:
        # Branch-free form of the two pieces (torch.where is slow on CPU):
        #   knee_db + slope * min(D - knee, 0) + amplitude * tanh(max(D - knee, 0) / scale),
        # with tanh(u) = (1 - e^(-2u)) / (1 + e^(-2u)) for u >= 0 (exp of a non-positive
        # argument: no overflow, and several times faster than torch.tanh on CPU).
        slope = (self.knee_db - self.null_db) / self.knee_deg
        off = delta_deg - self.knee_deg  # a fresh tensor: the steps below work in place on it
        if needs_grad(off):  # the same formula out of place, for autograd
            e = torch.exp(torch.clamp_min(off, 0.0) * (-2.0 / self.tanh_scale_deg))
            return (1.0 - e) / (1.0 + e) * self.tanh_amplitude_db + torch.clamp_max(off, 0.0) * slope + self.knee_db
        e = torch.clamp_min(off, 0.0).mul_(-2.0 / self.tanh_scale_deg).exp_()
        smooth = torch.neg(e).add_(1.0).div_(e.add_(1.0))
        return smooth.mul_(self.tanh_amplitude_db).add_(off.clamp_max_(0.0).mul_(slope)).add_(self.knee_db)


#: The jammer's directional pattern of the released code: (relative angle deg, gain dB).
JAMMER_TABLE: tuple[tuple[float, float], ...] = (
    (0.0, 10.0),
    (45.0, 5.94),
    (90.0, -22.5),
    (135.0, -10.315),
    (150.0, -14.38),
    (180.0, -7.0),
)


@dataclass(frozen=True)
class TablePattern:
    """Gain linearly interpolated in a table of (angle deg, gain dB) over [0, 180] degrees.

    The pattern is symmetric (mirrored about 180 degrees) because the argument is already the
    absolute wrapped angle. The default is the jammer's table. Evaluated as a sum of ramps
    (``g0 + s0*D + sum_k (s_k - s_{k-1}) * relu(D - a_k)``), which is exact linear
    interpolation and costs a handful of fused elementwise ops, no search.
    """

    table: tuple[tuple[float, float], ...] = JAMMER_TABLE

    def __post_init__(self) -> None:
        angles = [a for a, _ in self.table]
        if len(self.table) < 2:
            raise ValueError(f"TablePattern needs at least 2 points, got {len(self.table)}")
        if angles[0] != 0.0 or angles[-1] != 180.0:
            raise ValueError(f"TablePattern angles must run from 0 to 180 degrees, got {angles}")
        if any(b <= a for a, b in zip(angles, angles[1:])):
            raise ValueError(f"TablePattern angles must be strictly increasing, got {angles}")

    def _ramps(self) -> tuple[float, float, list[tuple[float, float]]]:
        slopes = [(g1 - g0) / (a1 - a0) for (a0, g0), (a1, g1) in zip(self.table, self.table[1:])]
        kinks = [(self.table[k][0], slopes[k] - slopes[k - 1]) for k in range(1, len(slopes))]
        return self.table[0][1], slopes[0], kinks

    def gain_db(self, delta_deg: torch.Tensor) -> torch.Tensor:
        g0, s0, kinks = self._ramps()
        out = g0 + s0 * delta_deg
        for angle, ds in kinks:
            out = out + ds * torch.relu(delta_deg - angle)
        return out


@dataclass(frozen=True)
class OmniPattern:
    """Isotropic antenna with a constant gain (0 dBi by default)."""

    gain: float = 0.0

    def gain_db(self, delta_deg: torch.Tensor) -> torch.Tensor:
        return torch.full_like(delta_deg, self.gain)


@dataclass(frozen=True)
class TwoElementNullPattern:
    """A physical null-steering antenna: a 2-element endfire array steered to a null.

    Two isotropic elements spaced ``spacing_wavelengths`` apart along the null direction, fed
    with the progressive phase that cancels a plane wave from the null direction. The array
    factor is |AF(D)| = 2 |sin(pi * s * (1 - cos D))| (s = spacing in wavelengths); the gain is
    its power normalised to the array's directivity, floored at ``floor_db`` (a real array's
    null depth is finite). For s = 1/4 the peak is at 180 degrees with directivity 2 (+3.01 dBi).
    """

    spacing_wavelengths: float = 0.25
    floor_db: float = -40.0

    def __post_init__(self) -> None:
        if not (0.0 < self.spacing_wavelengths <= 0.5):
            raise ValueError(
                f"TwoElementNullPattern.spacing_wavelengths must lie in (0, 0.5], got {self.spacing_wavelengths}"
            )

    def _peak_af2(self) -> float:
        # max over D of 4 sin^2(a (1 - cos D)); the argument runs over [0, 2a]
        two_a = 2.0 * math.pi * self.spacing_wavelengths
        return 4.0 * math.sin(two_a) ** 2 if two_a <= math.pi / 2 else 4.0

    def directivity(self) -> float:
        """Peak power gain over isotropic: max|AF|^2 / (sphere mean of |AF|^2).

        With u = cos D uniform on [-1, 1] over the sphere, mean = 2 - sin(4a) / (2a), a = pi s.
        """
        a = math.pi * self.spacing_wavelengths
        return self._peak_af2() / (2.0 - math.sin(4.0 * a) / (2.0 * a))

    def gain_db(self, delta_deg: torch.Tensor) -> torch.Tensor:
        a = math.pi * self.spacing_wavelengths
        af2 = 4.0 * torch.sin(a * (1.0 - torch.cos(torch.deg2rad(delta_deg)))) ** 2
        rel = af2 * (1.0 / self._peak_af2())  # 1 at the main lobe
        g = 10.0 * torch.log10(rel.clamp_min(1e-30)) + 10.0 * math.log10(self.directivity())
        return g.clamp_min(self.floor_db)


ARRAY_LAYOUTS = ("ula", "uca")


@dataclass(frozen=True)
class ArrayAntenna:
    """An adaptive array of ``elements`` isotropic elements in the horizontal plane: a uniform
    linear array (``ula``, spacing ``spacing_wavelengths`` along the axis at ``orientation_deg``)
    or a uniform circular one (``uca``, adjacent elements ``spacing_wavelengths`` apart, the
    first at bearing ``orientation_deg``), fixed in the world frame.

    Its weights are not one pattern: for every link the kernel steers toward the partner and
    places nulls toward the ``elements - 1`` strongest jammers (or all of them, if fewer),
    w = P a(phi), P the projection onto the orthogonal complement of the jammers' steering
    vectors (:func:`uavswarm.physics.radio.link_metrics`). The gain toward a direction u with weights w
    is |w^H a(u)|^2 / |w|^2 (an unconstrained beam's peak is ``elements``, 10 log10 M dBi),
    floored at ``floor_db`` (a real array's null depth is finite). Steering vector:
    a_m(phi) = exp(j 2 pi p_m . (cos phi, sin phi)), p_m the element positions in wavelengths.
    In 3-D a direction at elevation el has the horizontal part cos(el) (cos phi, sin phi), so
    a_m(phi, el) = exp(j 2 pi cos(el) p_m . (cos phi, sin phi)): a horizontal array sees el and
    -el alike, and a jammer straight above or below (cos el = 0) is in every beam at once.
    """

    layout: str = "ula"
    elements: int = 4
    spacing_wavelengths: float = 0.5
    orientation_deg: float = 0.0
    floor_db: float = -40.0

    def __post_init__(self) -> None:
        if self.layout not in ARRAY_LAYOUTS:
            raise ValueError(f"ArrayAntenna.layout must be one of {list(ARRAY_LAYOUTS)}, got {self.layout!r}")
        if isinstance(self.elements, bool) or not isinstance(self.elements, int) or not 2 <= self.elements <= 64:
            raise ValueError(f"ArrayAntenna.elements must be an int in [2, 64], got {self.elements!r}")
        if not (isinstance(self.spacing_wavelengths, (int, float)) and 0.0 < self.spacing_wavelengths <= 4.0):
            raise ValueError(f"ArrayAntenna.spacing_wavelengths must lie in (0, 4], got {self.spacing_wavelengths!r}")
        if not (isinstance(self.orientation_deg, (int, float)) and math.isfinite(self.orientation_deg)):
            raise ValueError(f"ArrayAntenna.orientation_deg must be a finite number, got {self.orientation_deg!r}")
        if not (isinstance(self.floor_db, (int, float)) and -200.0 <= self.floor_db <= 0.0):
            raise ValueError(f"ArrayAntenna.floor_db must lie in [-200, 0] dB, got {self.floor_db!r}")

    @property
    def max_nulls(self) -> int:
        return self.elements - 1

    def positions(self) -> list[tuple[float, float]]:
        """Element positions (wavelengths), centred on the UAV."""
        m, o = self.elements, math.radians(self.orientation_deg)
        if self.layout == "ula":
            return [
                (
                    (k - (m - 1) / 2) * self.spacing_wavelengths * math.cos(o),
                    (k - (m - 1) / 2) * self.spacing_wavelengths * math.sin(o),
                )
                for k in range(m)
            ]
        r = self.spacing_wavelengths / (2.0 * math.sin(math.pi / m))  # adjacent chord = spacing
        return [(r * math.cos(o + 2 * math.pi * k / m), r * math.sin(o + 2 * math.pi * k / m)) for k in range(m)]

    def steering(self, phi_deg: torch.Tensor, el_deg: torch.Tensor | None = None) -> torch.Tensor:
        """a(phi[, el]): complex [..., M] for bearings phi [...] (degrees, world frame) and, in
        3-D, elevations el [...] (degrees; None: the plane)."""
        phi = torch.deg2rad(phi_deg)
        p = torch.tensor(self.positions(), dtype=phi.dtype, device=phi.device)  # [M, 2]
        c, s = torch.cos(phi), torch.sin(phi)
        if el_deg is not None:  # the direction's horizontal part
            h = torch.cos(torch.deg2rad(el_deg))
            c, s = c * h, s * h
        phase = 2.0 * math.pi * (c.unsqueeze(-1) * p[:, 0] + s.unsqueeze(-1) * p[:, 1])
        return torch.polar(torch.ones_like(phase), phase)

    def gain_db(self, delta_deg: torch.Tensor) -> torch.Tensor:
        raise TypeError(
            "an ArrayAntenna has no fixed pattern: its gain follows its weights, which the radio kernel "
            "computes per link (uavswarm.physics.radio.link_metrics); use ArrayAntenna.weight_gain_db"
        )

    def weight_gain_db(
        self, weights: torch.Tensor, phi_deg: torch.Tensor, el_deg: torch.Tensor | None = None
    ) -> torch.Tensor:
        """10 log10(|w^H a(phi[, el])|^2 / |w|^2), floored: weights [..., M] (complex), phi [...]
        degrees (and the elevation in 3-D)."""
        a = self.steering(phi_deg, el_deg)
        num = (weights.conj() * a).sum(-1).abs().square()
        den = weights.abs().square().sum(-1).clamp_min(1e-30)
        return (10.0 * torch.log10((num / den).clamp_min(1e-30))).clamp_min(self.floor_db)


_PATTERNS = {
    "null_steering": NullSteeringPattern,
    "table": TablePattern,
    "jammer_table": TablePattern,  # an alias: to_dict writes "table"
    "omni": OmniPattern,
    "two_element": TwoElementNullPattern,
    "array": ArrayAntenna,
}


def pattern_from_name(name: str, **params) -> AntennaPattern:
    """Build a pattern from its config name (``null_steering``, ``jammer_table``, ``omni``, ``two_element``,
    ``array``); an unknown name raises ``ValueError`` naming the known ones."""
    try:
        cls = _PATTERNS[name]
    except KeyError:
        raise ValueError(f"unknown antenna pattern {name!r}; expected one of {sorted(_PATTERNS)}") from None
    return cls(**params)


def _tuples(v):
    return tuple(_tuples(x) for x in v) if isinstance(v, (list, tuple)) else v


def pattern_to_dict(pattern) -> dict:
    """``{"pattern": name, **fields}`` of a registered pattern (the inverse of :func:`pattern_from_dict`)."""
    import dataclasses

    for name, cls in _PATTERNS.items():
        if type(pattern) is cls:
            return {"pattern": name, **{f.name: getattr(pattern, f.name) for f in dataclasses.fields(cls)}}
    raise TypeError(
        f"antenna pattern {pattern!r} is not registered in uavswarm.physics.antenna._PATTERNS, so it cannot be "
        f"stored with an artefact; register its class under a name"
    )


def pattern_from_dict(d: dict):
    d = dict(d)
    name = d.pop("pattern", None)
    return pattern_from_name(name, **{k: _tuples(v) for k, v in d.items()})
