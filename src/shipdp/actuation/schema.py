"""Scenario tables for real actuators: ``[[thruster]]`` and ``[allocation]``.

A thruster table describes one propeller in the body frame (x forward, y to
starboard, origin at the vessel's reference point, as everywhere in shipdp):

* ``type = "tunnel"``: a fixed transverse thruster (``angle_deg`` 90 unless given);
* ``type = "fixed"``: a fixed-direction propeller, e.g. a main propeller
  (``angle_deg`` 0 unless given);
* ``type = "azimuth"``: a rotatable thruster, turning at most ``max_turn_rate_deg``
  (deg/s); ``angle_deg`` is its initial angle.

Angles are measured from the bow towards starboard (deg, as typed); the force
of a thruster at angle ``a`` is ``f (cos a, sin a)``.

The DNV-ST-0111 Level 1 fields (``diameter``, ``power``, ``height_above_keel``,
``propeller``, ``drive``, ``inlet``, ``reverse``, ``forbidden_sectors_deg``) are
optional here and read by the capability analysis; the time-domain model reads
only ``forbidden_sectors_deg`` (azimuths never point into such a sector).
Where ``max_thrust`` is left out, :func:`nominal_thrust` must provide it from
the diameter and power (DNV-ST-0111 [3.9.2]).

``group = "NAME"`` (optional) names the thruster's redundancy group, e.g. the
switchboard that feeds it: a single failure loses a whole group (DNV-ST-0111,
2016 edition, [2.1.5.4]). Group names are compared after :func:`name_key`
(case and blanks do not matter) and shown as first written. A thruster without
a group is a group of its own. A group may hold one thruster; a group named as
a thruster must hold that thruster only (else ``--fail NAME`` could mean either).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from ..schema_types import Name, Num, Pair, Section, name_key

__all__ = [
    "THRUSTER_TYPES",
    "AllocationSection",
    "ThrusterEntry",
    "check_actuation",
    "check_attainable",
    "check_thrusters",
    "check_power_groups",
    "PowerGroupEntry",
    "nominal_thrust",
]

#: Thruster types known to shipdp.
THRUSTER_TYPES = ("tunnel", "azimuth", "fixed")


def nominal_thrust(entry: ThrusterEntry) -> float | None:
    """Nominal thrust (N) of a thruster from its ``diameter`` and ``power``, DNV-ST-0111 [3.9.2].

    ``T_nom = eta1 eta2 (D P_B eta_M)^(2/3)``, computed by the capability
    analysis (:func:`shipdp.capability.schema.entry_nominal_thrust`).
    """
    from ..capability.schema import entry_nominal_thrust  # lazy: capability is the heavier package

    return entry_nominal_thrust(entry)


class ThrusterEntry(Section):
    """One ``[[thruster]]`` table (SI units; angles in degrees where the key says so)."""

    name: Annotated[Name, Field(min_length=1, max_length=100)]
    type: str
    position: Pair
    angle_deg: Num | None = None
    max_thrust: Num | None = None
    min_thrust: Num | None = None
    max_turn_rate_deg: Num | None = None
    deadzone_plus: Num = 0.0
    deadzone_minus: Num = 0.0
    time_constant: Num = 0.0
    weight: Num = 1.0
    group: Annotated[Name, Field(min_length=1, max_length=100)] | None = None
    # DNV-ST-0111 Level 1 (read by the capability analysis)
    diameter: Num | None = None
    power: Num | None = None
    height_above_keel: Num | None = None
    propeller: Literal["open", "ducted", "contra-rotating", "tunnel", "cycloidal"] | None = None
    drive: Literal["tunnel-or-azimuth", "shaft", "pod", "cycloidal", "pm-cycloidal", "rim"] | None = None
    inlet: Literal["broken", "rounded", "other"] | None = None
    reverse: Literal["none", "fpp", "cpp"] | None = None
    forbidden_sectors_deg: list[Pair] = []

    @field_validator("type")
    @classmethod
    def _known(cls, v):
        if v not in THRUSTER_TYPES:
            raise ValueError(f"unknown thruster type {v!r} (known: {', '.join(sorted(THRUSTER_TYPES))})")
        return v

    @model_validator(mode="after")
    def _check(self):
        for name in ("diameter", "power"):
            v = getattr(self, name)
            if v is not None and v <= 0:
                raise ValueError(f"{name}: must be > 0")
        if self.max_thrust is None:
            if self.diameter is None or self.power is None:
                raise ValueError("max_thrust: missing (give it, or diameter and power)")
            if nominal_thrust(self) is None:
                raise ValueError("max_thrust: missing (the nominal thrust from diameter and power is not available)")
        top = self.thrust_max
        if not top > 0:
            raise ValueError(f"max_thrust: must be > 0, got {top:g}")
        low = self.thrust_min
        if low > top:
            raise ValueError(f"min_thrust: must be <= max_thrust ({low:g} > {top:g})")
        if low > 0:
            raise ValueError(f"min_thrust: must be <= 0 (a thruster can be idle), got {low:g}")
        if self.type == "azimuth":
            if self.max_turn_rate_deg is None:
                raise ValueError("max_turn_rate_deg: missing (an azimuth thruster needs its turn rate, deg/s)")
            if not self.max_turn_rate_deg > 0:
                raise ValueError("max_turn_rate_deg: must be > 0")
        elif self.max_turn_rate_deg is not None:
            raise ValueError(f"max_turn_rate_deg: only an azimuth thruster turns (this one is {self.type!r})")
        if self.forbidden_sectors_deg and self.type != "azimuth":
            raise ValueError("forbidden_sectors_deg: only an azimuth thruster has forbidden sectors")
        for j, (a, b) in enumerate(self.forbidden_sectors_deg):
            if not 0 < (b - a) % 360.0 < 360.0 or abs(b - a) >= 360.0:
                raise ValueError(f"forbidden_sectors_deg[{j}]: need a sector [from, to] narrower than 360 deg")
        if self.type == "azimuth" and self.forbidden_sectors_deg:
            a0 = self.angle_rad
            if any(_in_sector(a0, a, b) for a, b in self.forbidden_sectors_deg):
                raise ValueError("angle_deg: the initial angle lies in a forbidden sector")
        if self.inlet is not None and self.type != "tunnel":
            raise ValueError("inlet: only a tunnel thruster has an inlet")
        for name in ("deadzone_plus", "deadzone_minus", "time_constant"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name}: must be >= 0")
        if self.deadzone_plus >= top:
            raise ValueError(f"deadzone_plus: must be below max_thrust ({self.deadzone_plus:g} >= {top:g})")
        if low < 0 and self.deadzone_minus >= -low:
            raise ValueError(f"deadzone_minus: must be below -min_thrust ({self.deadzone_minus:g} >= {-low:g})")
        if not self.weight > 0:
            raise ValueError("weight: must be > 0")
        return self

    @property
    def thrust_max(self) -> float:
        """Largest forward thrust (N): ``max_thrust``, else the nominal thrust."""
        if self.max_thrust is not None:
            return float(self.max_thrust)
        t = nominal_thrust(self)
        return float("nan") if t is None else float(t)

    @property
    def thrust_min(self) -> float:
        """Most negative thrust (N): ``min_thrust``; by default ``-max_thrust`` for tunnels and
        fixed propellers, 0 for azimuths (which turn rather than reverse)."""
        if self.min_thrust is not None:
            return float(self.min_thrust)
        return 0.0 if self.type == "azimuth" else -self.thrust_max

    @property
    def angle_rad(self) -> float:
        """Thrust direction (initial, for an azimuth), rad from the bow towards starboard."""
        if self.angle_deg is not None:
            return math.radians(self.angle_deg)
        return math.pi / 2 if self.type == "tunnel" else 0.0


def _in_sector(angle: float, a_deg: float, b_deg: float) -> bool:
    """Whether ``angle`` (rad) lies strictly inside the sector from ``a_deg`` to ``b_deg`` (counted positive)."""
    width = (b_deg - a_deg) % 360.0
    rel = (math.degrees(angle) - a_deg) % 360.0
    return 0.0 < rel < width


class PowerGroupEntry(Section):
    """One ``[[power_group]]`` table: a switchboard ``name`` and its ``available_power`` (kW generated),
    feeding the thrusters whose ``group`` names it (:mod:`shipdp.actuation.power`)."""

    name: Annotated[Name, Field(min_length=1, max_length=100)]
    available_power: Num

    @model_validator(mode="after")
    def _check(self):
        if not self.available_power > 0:
            raise ValueError(f"available_power: must be > 0 kW, got {self.available_power:g}")
        return self


def check_power_groups(groups: list[PowerGroupEntry], thrusters: list[ThrusterEntry]) -> None:
    """Each power group feeds at least one thruster (by ``group``), each fed thruster has its ``power``,
    names are unique; raises ValueError("power_group[i].key: ...") on one line."""
    if groups and not thrusters:
        raise ValueError("power_group: needs [[thruster]] tables to feed")
    seen: set[str] = set()
    for i, g in enumerate(groups):
        key = name_key(g.name)
        if key in seen:
            raise ValueError(f"power_group[{i}].name: duplicate power group {g.name!r}")
        seen.add(key)
        fed = [j for j, t in enumerate(thrusters) if t.group is not None and name_key(t.group) == key]
        if not fed:
            raise ValueError(f"power_group[{i}].name: no thruster has group {g.name!r} (it feeds no thruster)")
        for j in fed:
            if thrusters[j].power is None:
                raise ValueError(f"thruster[{j}].power: missing (its group {g.name!r} is a power group; "
                                 "give the rated power, kW)")


class AllocationSection(Section):
    """``[allocation]``: how the demanded force is shared among the thrusters.

    ``method = "qp"`` (default) solves the constrained quadratic programme of
    :mod:`shipdp.actuation.allocation`; ``"pseudo-inverse"`` is the weighted
    pseudo-inverse with saturation handling (Fossen 2021, section 11.2.2).
    ``slack_weight`` weighs the squared force error against the squared
    thrusts (both scaled to per-unit, so it is dimensionless); ``turn_weight``
    weighs the squared azimuth turn per period (per radian squared).
    """

    method: Literal["qp", "pseudo-inverse"] = "qp"
    slack_weight: Num = 1.0e8
    turn_weight: Num = 1.0e-3
    # power groups (shipdp.actuation.power): the share of each group's generated power held back for
    # hotel loads (DNV-ST-0111 (2016) [3.1.12.3]: 10 %), and the power limitation of the control system
    # on what is left (1: none; typically 0.90-0.95 of installed, [6.1.15.2])
    power_reserve: Num = 0.1
    power_limitation: Num = 1.0

    @model_validator(mode="after")
    def _check(self):
        if not 0 <= self.power_reserve < 1:
            raise ValueError("power_reserve: must be >= 0 and < 1")
        if not 0 < self.power_limitation <= 1:
            raise ValueError("power_limitation: must be > 0 and <= 1")
        if not self.slack_weight > 0:
            raise ValueError("slack_weight: must be > 0")
        if self.turn_weight < 0:
            raise ValueError("turn_weight: must be >= 0")
        return self


def configuration_columns(entries: list[ThrusterEntry]) -> np.ndarray:
    """Columns ``[cos a, sin a, x sin a - y cos a]`` a thruster set can use, shape (3, k).

    Azimuths contribute two columns (angles 0 and 90 deg), since they may point anywhere.
    """
    cols = []
    for e in entries:
        x, y = e.position
        angles = (0.0, math.pi / 2) if e.type == "azimuth" else (e.angle_rad,)
        for a in angles:
            c, s = math.cos(a), math.sin(a)
            cols.append((c, s, x * s - y * c))
    return np.array(cols, dtype=float).T


def check_thrusters(entries: list[ThrusterEntry]) -> None:
    """Whole-set checks: unique names, and forces in surge, sway and yaw all producible.

    Raises
    ------
    ValueError
        ``"thruster: ..."`` or ``"thruster[i].name: ..."``, one line.
    """
    seen: dict[str, str] = {}
    for i, e in enumerate(entries):
        key = name_key(e.name)
        if key in seen:
            raise ValueError(f"thruster[{i}].name: duplicate thruster name {e.name!r} (the same as {seen[key]!r}: "
                             "names are compared ignoring case and spaces)")
        seen[key] = e.name
    _check_groups(entries)
    cols = configuration_columns(entries)
    scale = max(1.0, float(np.max(np.abs(cols[2]))))
    if np.all(np.abs(cols[2]) <= 1e-9 * scale):
        raise ValueError("thruster: no thruster can produce a yaw moment (every thrust line passes through the origin)")
    for axis, label in ((0, "surge"), (1, "sway")):
        if np.all(np.abs(cols[axis]) <= 1e-12):
            raise ValueError(f"thruster: no thruster can produce a {label} force")
    if np.linalg.matrix_rank(cols / np.array([[1.0], [1.0], [scale]]), tol=1e-9) < 3:
        raise ValueError("thruster: the thrusters cannot produce surge, sway and yaw independently "
                         "(their configuration matrix has rank < 3)")


#: The thrusters must give every axis's pure force and moment, in both directions, at least this
#: fraction of the hull's scale (:func:`check_attainable`).
ATTAINABLE_FRACTION = 1.0e-6
#: ... and lie within this many radii of gyration sqrt(M_33 / M_11) of the origin (about 2.5 to 3
#: ship lengths: a ship's radius of gyration in yaw is about a quarter of its length).
REACH_RADII = 10.0
GRAVITY = 9.80665  # m/s^2, standard gravity


def check_attainable(entries: list[ThrusterEntry], mass: np.ndarray) -> None:
    """Refuse a thruster set that cannot hold the hull it is fitted to.

    The hull's scale is its weight-like force ``M_ii g`` in surge and sway
    (N, with ``M`` the mass matrix including added mass and ``g`` standard
    gravity) and ``M_11 g r`` in yaw (N m, ``r = sqrt(M_33 / M_11)`` the
    radius of gyration). Each axis's largest pure force or moment, in the
    weaker of its two directions (:func:`~shipdp.actuation.thrusters.attainable_limits`,
    every azimuth free to point anywhere), must reach
    :data:`ATTAINABLE_FRACTION` of it: real DP vessels deliver about 1e-3 to
    3e-2 of their weight, so only a set that can give next to nothing fails.
    Every thruster must also lie within :data:`REACH_RADII` radii of gyration
    of the origin.

    Raises
    ------
    ValueError
        One line naming the key.
    """
    from .thrusters import attainable_limits, from_entries

    m = np.asarray(mass, dtype=float)
    radius = math.sqrt(m[2, 2] / m[0, 0])
    for i, e in enumerate(entries):
        dist = math.hypot(*e.position)
        if not dist <= REACH_RADII * radius:
            raise ValueError(f"thruster[{i}].position: {dist:.4g} m from the origin, beyond {REACH_RADII:g} radii "
                             f"of gyration of the hull ({REACH_RADII * radius:.4g} m): not a thruster of this vessel")
    lim = attainable_limits(from_entries(entries))[0]
    scale = np.array([m[0, 0] * GRAVITY, m[1, 1] * GRAVITY, m[0, 0] * GRAVITY * radius])
    for axis, (what, unit) in enumerate((("surge force", "N"), ("sway force", "N"), ("yaw moment", "N m"))):
        if not lim[axis] >= ATTAINABLE_FRACTION * scale[axis]:
            got = max(float(lim[axis]), 0.0) + 0.0  # + 0.0: no "-0 N"
            raise ValueError(f"thruster: the thrusters' largest pure {what} (in its weaker direction) is "
                             f"{got:.3g} {unit}, below {ATTAINABLE_FRACTION:g} of the hull's scale "
                             f"({scale[axis]:.3g} {unit}); they cannot hold this vessel")


def _check_groups(entries: list[ThrusterEntry]) -> None:
    """A group named as a thruster holds that thruster only: ``--fail NAME`` must mean one set."""
    members: dict[str, list[int]] = {}
    for i, e in enumerate(entries):
        if e.group is not None:
            members.setdefault(name_key(e.group), []).append(i)
    for i, e in enumerate(entries):
        held = members.get(name_key(e.name))
        if held is not None and held != [i]:
            j = held[0] if held[0] != i else held[1]
            raise ValueError(f"thruster[{j}].group: {entries[j].group!r} is also the name of thruster[{i}] "
                             f"({e.name!r}), which is not its only member; --fail could mean either")


def check_actuation(actuator, thrusters: list[ThrusterEntry] | None, allocation_given: bool = False) -> None:
    """A scenario gives either ``[actuator]`` (generalized-force box) or ``[[thruster]]`` tables, not both.

    Raises
    ------
    ValueError
        One line naming the key.
    """
    if thrusters:
        if actuator is not None:
            raise ValueError("actuator: give either [actuator] or [[thruster]] tables, not both "
                             "(with thrusters the force limits follow from the thrusters)")
        check_thrusters(thrusters)
    elif actuator is None:
        raise ValueError("actuator: missing (give [actuator] limits or [[thruster]] tables)")
    elif allocation_given:
        raise ValueError("allocation: thrust allocation needs [[thruster]] tables")
