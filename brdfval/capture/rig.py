"""Goniometer model: named axes, kinematics, limits, forbidden zones and motion profiles.

The default rig follows the paper's device (Filip & Vavra 2014, Section 3): a light arm and a
camera arm positioned independently over a rotating sample platform, all rotation axes meeting
at the sample surface, positioning accuracy 0.03 degrees. Four axes, all in degrees:

``platform``
    rotation of the specimen about its normal (counter-clockwise seen from above).
``light_elevation``
    zenith angle of the light arm (0 = above the sample).
``light_azimuth``
    azimuth of the light arm's plane about the vertical, relative to the camera arm's plane.
``camera_elevation``
    zenith angle of the camera arm, which moves in a fixed vertical plane (world azimuth 0).

Kinematics: a direction of world azimuth ``w`` has specimen azimuth ``w - platform``, so the
camera (world azimuth 0) sees ``phi_v = -platform`` and the light ``phi_i = light_azimuth -
platform``. Hence ``platform = -phi_v`` and ``light_azimuth = phi_i - phi_v``, both wrapped into
their axis ranges. At ``theta_v = 0`` the platform angle is free and set to 0; at ``theta_i = 0``
the light azimuth is free and set to 0.

Forbidden zone: the light arm shadows (or hits) the camera arm when the angle between the light
and camera directions is below ``min_separation_deg``. Such a pair is measured with both arms
turned apart about their bisector to exactly the minimum separation (`Rig.nudge`; the nominal
grid position keeps its label, the plan and journal record the nudge and the angles reached).
"""

from __future__ import annotations

import json
import math
import numbers
import os
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import tomllib
from numpy.typing import ArrayLike, NDArray

from brdfval.errors import BRDFFormatError, BRDFValueError

__all__ = ["Axis", "Rig", "travel_time", "profile_fraction", "separation_deg", "DEFAULT_AXES"]


def travel_time(distance: ArrayLike, max_speed: ArrayLike, accel: ArrayLike) -> NDArray:
    """Time of a point-to-point move with a trapezoidal velocity profile (vectorised).

    A move of length ``d`` accelerates at ``a`` up to ``v`` and decelerates symmetrically:
    ``t = 2 sqrt(d / a)`` when ``d < v^2 / a`` (a triangular profile), else ``d / v + v / a``.
    """
    d = np.abs(np.asarray(distance, dtype=np.float64))
    v = np.asarray(max_speed, dtype=np.float64)
    a = np.asarray(accel, dtype=np.float64)
    # triangular profile below d = v^2 / a, trapezoidal above; one sqrt over the clipped distance
    d_tri = np.minimum(d, v * v / a)
    return 2.0 * np.sqrt(d_tri / a) + (d - d_tri) / v


def profile_fraction(d: ArrayLike, v: ArrayLike, a: ArrayLike, t: ArrayLike) -> NDArray:
    """Fraction of a trapezoidal move of length ``d`` covered after ``t`` seconds (vectorised).

    The profile of `travel_time`; a simulated axis follows it, and a sweep's host computes where
    its axes are at every capture from it (`brdfval.capture.run`).
    """
    d, v, a, t = (np.asarray(x, dtype=np.float64) for x in (d, v, a, t))
    T = travel_time(d, v, a)
    with np.errstate(divide="ignore", invalid="ignore"):
        tri = d < v * v / a
        vp = np.where(tri, np.sqrt(d * a), v)  # peak speed
        ta = vp / a
        s = np.where(
            t <= ta,
            0.5 * a * t * t,
            np.where(t <= T - ta, 0.5 * a * ta * ta + vp * (t - ta), d - 0.5 * a * np.maximum(T - t, 0) ** 2),
        )
        f = np.where(d > 0, np.clip(s / d, 0, 1), 1.0)
    return np.where(t >= T, 1.0, f)


def separation_deg(theta_i: ArrayLike, light_azimuth: ArrayLike, theta_v: ArrayLike) -> NDArray:
    """Angle (degrees) between the light and camera directions given zenith angles and relative azimuth."""
    ti, a, tv = (np.radians(np.asarray(x, dtype=np.float64)) for x in (theta_i, light_azimuth, theta_v))
    c = np.cos(ti) * np.cos(tv) + np.sin(ti) * np.sin(tv) * np.cos(a)
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


@dataclass(frozen=True)
class Axis:
    """One motorised rotation axis.

    Parameters
    ----------
    name
        Axis name used in plans and journals.
    min_deg, max_deg
        Software limits in degrees (moves outside are refused before anything is sent).
    max_speed
        Top speed, degrees per second.
    accel
        Acceleration (and deceleration), degrees per second squared.
    steps_per_degree
        Controller units per degree (Zaber microsteps; GRBL uses degrees directly).
    address
        Zaber axis number on the controller (1-based).
    letter
        GRBL axis letter (X, Y, Z, A).
    encoder
        The axis has an encoder the controller reads (Zaber ``encoder.pos``): its readback is a
        measurement, so lost steps are detected. Without one the readback is the controller's own
        step count (open loop).
    home_deg
        The axis angle where homing leaves it (default ``min_deg``). Zaber counts microsteps from
        there; on GRBL the driver sets the work coordinates to it after ``$H`` (``G10 L20 P1``).
    """

    name: str
    min_deg: float
    max_deg: float
    max_speed: float
    accel: float
    steps_per_degree: float = 1.0 / 0.000234375
    address: int = 1
    letter: str = "X"
    encoder: bool = False
    home_deg: float | None = None

    @property
    def home(self) -> float:
        """The angle homing leaves the axis at."""
        return self.min_deg if self.home_deg is None else float(self.home_deg)

    def check(self, value: ArrayLike) -> None:
        """Raise `BRDFValueError` naming the axis when a target is outside its software limits."""
        v = np.asarray(value, dtype=np.float64)
        bad = (v < self.min_deg - 1e-9) | (v > self.max_deg + 1e-9)
        if np.any(bad):
            raise BRDFValueError(
                f"axis {self.name!r}: target {float(np.ravel(v[bad])[0]):.4f} deg is outside its "
                f"software limits [{self.min_deg}, {self.max_deg}]"
            )


def _finite(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def _positive(value: Any) -> bool:
    return _finite(value) and value > 0


def _axis_problem(a: Axis) -> str | None:
    """What makes an axis unusable (a value a move time, a limit or a step count cannot be
    computed from), or None."""
    for name in ("min_deg", "max_deg"):
        if not _finite(getattr(a, name)):
            return f"{name} = {getattr(a, name)!r} is not a finite number"
    if not a.max_deg > a.min_deg:
        return f"max_deg = {a.max_deg!r} is not above min_deg = {a.min_deg!r}"
    for name in ("max_speed", "accel", "steps_per_degree"):
        if not _positive(getattr(a, name)):
            return f"{name} = {getattr(a, name)!r} is not a positive finite number"
    if a.home_deg is not None and not _finite(a.home_deg):
        return f"home_deg = {a.home_deg!r} is not a finite number"
    return None


DEFAULT_AXES: tuple[Axis, ...] = (
    Axis("platform", -180.0, 180.0, 20.0, 20.0, address=1, letter="X"),
    Axis("light_elevation", 0.0, 85.0, 6.0, 4.0, address=2, letter="Y"),
    Axis("light_azimuth", -180.0, 180.0, 6.0, 4.0, address=3, letter="Z"),
    Axis("camera_elevation", 0.0, 85.0, 4.0, 3.0, address=4, letter="A"),
)


@dataclass(frozen=True)
class Rig:
    """A gonioreflectometer: its axes, accuracy, forbidden zone and timing.

    Parameters
    ----------
    axes
        The four axes, in the order platform, light elevation, light azimuth, camera elevation
        (the kinematic roles; names may differ on another rig).
    accuracy_deg
        Positioning accuracy: readback must match the target within it (0.03 deg, Section 3).
    min_separation_deg
        Smallest angle between light and camera directions (the arms' forbidden zone).
    settle_s
        Settling time after every move before a capture.
    readout_s
        Camera readout time per frame, added to each exposure.
    light_distance_m, camera_distance_m
        Arm lengths (1.1 m and 2.1 m in the paper); the light's inverse-square falloff uses the
        first.
    name
        Rig name.
    """

    axes: tuple[Axis, ...] = DEFAULT_AXES
    accuracy_deg: float = 0.03
    min_separation_deg: float = 3.0
    settle_s: float = 0.3
    readout_s: float = 0.12
    light_distance_m: float = 1.1
    camera_distance_m: float = 2.1
    name: str = "utia-like"

    def __post_init__(self) -> None:
        if len(self.axes) != 4:
            raise BRDFValueError(f"rig {self.name!r} has {len(self.axes)} axes; the kinematics need 4")
        for a in self.axes:
            problem = _axis_problem(a)
            if problem:
                raise BRDFValueError(f"rig {self.name!r}: axis {a.name!r}: {problem}")
        for name in ("accuracy_deg", "light_distance_m", "camera_distance_m"):
            if not _positive(getattr(self, name)):
                raise BRDFValueError(f"rig {self.name!r}: {name} = {getattr(self, name)!r} is not a positive "
                                     "finite number")
        for name in ("min_separation_deg", "settle_s", "readout_s"):
            value = getattr(self, name)
            if not (_finite(value) and value >= 0):
                raise BRDFValueError(f"rig {self.name!r}: {name} = {value!r} is not a finite number >= 0")

    # --- construction ----------------------------------------------------------------------
    @classmethod
    def default(cls) -> Rig:
        """The default rig, modelled on the paper's (Section 3)."""
        return cls()

    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> Rig:
        """Rig from a JSON or TOML file: top-level rig fields plus an ``axes`` list of tables.

        Fields left out take the default rig's values; an axis entry needs at least ``name``.
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise BRDFFormatError(path, f"cannot be read ({exc.strerror or exc})") from exc
        try:
            doc = tomllib.loads(text) if path.suffix.lower() == ".toml" else json.loads(text)
        except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
            raise BRDFFormatError(path, f"is not a valid rig file ({exc})") from exc
        try:
            return cls.from_dict(doc)
        except (TypeError, KeyError, BRDFValueError) as exc:
            raise BRDFFormatError(path, f"does not describe a rig ({exc})") from exc

    @classmethod
    def from_dict(cls, doc: dict[str, Any]) -> Rig:
        """Rig from a mapping (the form `to_dict` writes)."""
        doc = dict(doc)
        axes_doc = doc.pop("axes", None)
        axes = list(DEFAULT_AXES)
        if axes_doc is not None:
            # an entry naming a default axis updates it; any other entry replaces the axis in its slot
            names = [a.name for a in DEFAULT_AXES]
            named = [e.get("name") in names for e in axes_doc]
            slots = [names.index(e["name"]) if n else i
                     for i, (e, n) in enumerate(zip(axes_doc, named, strict=True))]
            displaced = any(n and slot != i for i, (n, slot) in enumerate(zip(named, slots, strict=True)))
            if not all(named) and displaced:
                # entries addressed by name out of their positions, and one by position: a misspelt
                # name would put its values on another axis (a platform's steps per degree on the
                # light elevation); entries in position order (as `to_dict` writes them) are unambiguous
                i = named.index(False)
                raise BRDFValueError(
                    f"axis entry {i} ({axes_doc[i].get('name')!r}) is not one of the rig's axes "
                    f"({', '.join(names)}) while other entries name them out of their positions: a "
                    "misspelt name? A rig with axes of its own names gives its entries in position order "
                    "(platform, light elevation, light azimuth, camera elevation)")
            for i, (entry, slot) in enumerate(zip(axes_doc, slots, strict=True)):
                if slot >= len(axes):
                    raise BRDFValueError(f"axis entry {i} ({entry.get('name')!r}) beyond the rig's 4 axes")
                if slots.index(slot) != i:
                    raise BRDFValueError(f"axis entries {slots.index(slot)} and {i} are both for axis {slot} "
                                         f"({axes[slot].name!r})")
                axes[slot] = replace(axes[slot], **entry)
        axes = tuple(axes)
        known = {f for f in cls.__dataclass_fields__ if f != "axes"}
        unknown = set(doc) - known
        if unknown:
            raise BRDFValueError(f"unknown rig fields {sorted(unknown)}")
        return cls(axes=axes, **doc)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["axes"] = [_axis_dict(a) for a in self.axes]
        return d

    # --- geometry ----------------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes)

    def axis_positions(self, directions_deg: ArrayLike) -> tuple[NDArray, NDArray]:
        """Axis positions (degrees) for directions ``(n, 4)`` = ``(theta_i, phi_i, theta_v, phi_v)``.

        Returns
        -------
        positions
            ``(n, 4)`` in the order of `axes`.
        nudged
            ``(n,)`` bool: the pair lay in the forbidden zone and was measured nudged (`nudge`).

        Raises
        ------
        BRDFValueError
            A direction no axis setting reaches (beyond an elevation limit).
        """
        d = np.asarray(directions_deg, dtype=np.float64).reshape(-1, 4)
        sep = separation_deg(d[:, 0], d[:, 1] - d[:, 3], d[:, 2])
        nudged = sep < self.min_separation_deg - 1e-9
        if np.any(nudged):
            d = d.copy()
            d[nudged] = self.nudge(d[nudged])
        ti, pi, tv, pv = d.T
        platform = np.where(tv < 1e-9, 0.0, _wrap180(-pv))
        lazim = np.where(ti < 1e-9, 0.0, _wrap180(pi + np.where(tv < 1e-9, 0.0, -pv)))
        pos = np.stack([platform, ti, lazim, tv], axis=1)
        for k, axis in enumerate(self.axes):
            axis.check(pos[:, k])
        return pos, nudged

    def nudge(self, directions_deg: ArrayLike) -> NDArray:
        """Directions moved out of the forbidden zone: same bisector, separation = the minimum.

        Light and camera turn apart symmetrically about their bisector, each by half of the
        missing separation. By reciprocity ``B(i, v) = B(v, i)`` the first-order change of the
        value cancels at retro-reflection (``i = v``) and nearly so close to it, so the nudged
        reading stays a good estimate of the nominal one. At ``i = v`` the arms part along the
        light's azimuth.
        """
        d = np.radians(np.asarray(directions_deg, dtype=np.float64).reshape(-1, 4))

        def vec(t: NDArray, p: NDArray) -> NDArray:
            return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)

        li, cv = vec(d[:, 0], d[:, 1]), vec(d[:, 2], d[:, 3])
        m = li + cv
        m /= np.linalg.norm(m, axis=1, keepdims=True)
        u = li - cv
        u -= (u * m).sum(axis=1, keepdims=True) * m
        norm = np.linalg.norm(u, axis=1, keepdims=True)
        e = np.stack([np.cos(d[:, 1]), np.sin(d[:, 1]), np.zeros(len(d))], axis=1)
        e -= (e * m).sum(axis=1, keepdims=True) * m
        u = np.where(norm > 1e-9, u / np.maximum(norm, 1e-300), e / np.linalg.norm(e, axis=1, keepdims=True))
        h = np.radians(self.min_separation_deg) / 2.0
        out = []
        for w in (np.cos(h) * m + np.sin(h) * u, np.cos(h) * m - np.sin(h) * u):
            theta = np.degrees(np.arccos(np.clip(w[:, 2], -1.0, 1.0)))
            phi = np.mod(np.degrees(np.arctan2(w[:, 1], w[:, 0])), 360.0)
            out += [theta, phi]
        return np.stack(out, axis=1)

    def directions(self, positions: ArrayLike) -> NDArray:
        """Specimen-frame directions ``(n, 4)`` in degrees seen at axis positions ``(n, 4)`` (inverse map)."""
        p = np.asarray(positions, dtype=np.float64).reshape(-1, 4)
        platform, light_el, lazim, cam_el = p.T
        phi_v = np.mod(-platform, 360.0)
        phi_i = np.mod(lazim - platform, 360.0)
        return np.stack([light_el, phi_i, cam_el, phi_v], axis=1)

    # --- timing ------------------------------------------------------------------------------
    @property
    def speeds(self) -> NDArray:
        return np.array([a.max_speed for a in self.axes])

    @property
    def accels(self) -> NDArray:
        return np.array([a.accel for a in self.axes])

    def move_time(self, start: ArrayLike, end: ArrayLike) -> NDArray:
        """Duration of simultaneous moves from ``start`` to ``end`` (``(..., 4)`` degrees).

        All axes move at once; the move lasts as long as its slowest axis plus the settling time
        (no settling when nothing moves).
        """
        d = np.abs(np.asarray(end, dtype=np.float64) - np.asarray(start, dtype=np.float64))
        t = travel_time(d, self.speeds, self.accels).max(axis=-1)
        return np.where(t > 0, t + self.settle_s, 0.0)

    def quantise(self, positions: ArrayLike) -> NDArray:
        """Positions rounded to each axis's controller units (what the hardware can reach)."""
        p = np.asarray(positions, dtype=np.float64)
        spd = np.array([a.steps_per_degree for a in self.axes])
        return np.rint(p * spd) / spd


def _axis_dict(axis: Axis) -> dict[str, Any]:
    """An axis's fields; ``encoder`` and ``home_deg`` only when set, so a plan written before
    they existed keeps its digest (a resume checks it)."""
    d = asdict(axis)
    if not d["encoder"]:
        d.pop("encoder")
    if d["home_deg"] is None:
        d.pop("home_deg")
    return d


def _wrap180(x: ArrayLike) -> NDArray:
    """Angles wrapped into [-180, 180)."""
    return np.mod(np.asarray(x, dtype=np.float64) + 180.0, 360.0) - 180.0
