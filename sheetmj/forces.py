"""The report's aerodynamic force model, written once for every engine.

Small pure functions of (orientation, velocity, parameters), exactly as the report's
published code computes them (shared/report-algorithm.md, steps 2-8), ``+1e-6``
regularisations included. Every vector argument may carry leading batch axes
(shape ``(..., 3)``); scalars broadcast. All quantities are SI and world-frame.

    from sheetmj import forces
    p = forces.AeroParams.from_scenario(scenario)
    loads = forces.aero_loads(normal, vel, p)     # normal = R[:, 2]
    total = loads.drag + loads.lift + loads.buoyancy   # [N], gravity excluded
    loads.torque                                  # r x F_lift [N m], world frame
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from .scenario import Scenario

Array = NDArray[np.float64]

#: Added to |v_rel| [m/s] and to |lift direction| in the report's code, so that a sheet at
#: rest in still air, or moving edge-on, never divides by zero.
EPS = 1e-6


def _dot(a: Array, b: Array) -> Array:
    return np.sum(a * b, axis=-1)


def relative_velocity(vel: ArrayLike, wind: ArrayLike) -> Array:
    """v_rel = vel - wind [m/s]."""
    return np.asarray(vel, dtype=float) - np.asarray(wind, dtype=float)


def regularized_speed(v_rel: ArrayLike) -> Array:
    """v_mag = |v_rel| + 1e-6 [m/s] (the report's regularised speed)."""
    return np.linalg.norm(v_rel, axis=-1) + EPS


def projected_area(normal: ArrayLike, v_rel: ArrayLike, width: ArrayLike, height: ArrayLike) -> Array:
    """A = w h |n . v_rel / v_mag| [m^2]: the face area seen by the relative wind."""
    v_rel = np.asarray(v_rel, dtype=float)
    cos = _dot(np.asarray(normal, dtype=float), v_rel) / regularized_speed(v_rel)
    return np.asarray(width) * np.asarray(height) * np.abs(cos)


def drag_force(v_rel: ArrayLike, area: ArrayLike, rho: ArrayLike, cd: ArrayLike) -> Array:
    """F_d = -1/2 rho cd A v_mag v_rel [N], opposite to the relative velocity."""
    v_rel = np.asarray(v_rel, dtype=float)
    scale = -0.5 * np.asarray(rho) * np.asarray(cd) * np.asarray(area) * regularized_speed(v_rel)
    return scale[..., None] * v_rel


def lift_direction(v_rel: ArrayLike, normal: ArrayLike) -> Array:
    """l = ((v_rel x n) x v_rel) / (|.| + 1e-6): unit-ish, perpendicular to v_rel, in its plane with n."""
    v_rel = np.asarray(v_rel, dtype=float)
    raw = np.cross(np.cross(v_rel, np.asarray(normal, dtype=float)), v_rel)
    return raw / (np.linalg.norm(raw, axis=-1, keepdims=True) + EPS)


def lift_force(
    v_rel: ArrayLike, normal: ArrayLike, area: ArrayLike, rho: ArrayLike, cl: ArrayLike
) -> Array:
    """F_l = 1/2 rho cl A v_mag^2 l [N], along :func:`lift_direction` (same A as the drag)."""
    v_rel = np.asarray(v_rel, dtype=float)
    scale = 0.5 * np.asarray(rho) * np.asarray(cl) * np.asarray(area) * regularized_speed(v_rel) ** 2
    return scale[..., None] * lift_direction(v_rel, normal)


def buoyancy_force(rho: ArrayLike, volume: ArrayLike, gravity: ArrayLike) -> Array:
    """F_b = (0, 0, rho V g) [N]: the weight of the displaced air, upward."""
    up = np.asarray(rho) * np.asarray(volume) * np.asarray(gravity)
    zero = np.zeros_like(up, dtype=float)
    return np.stack([zero, zero, up], axis=-1).astype(float)


def gravity_force(mass: ArrayLike, gravity: ArrayLike) -> Array:
    """F_g = (0, 0, -m g) [N]."""
    down = -np.asarray(mass) * np.asarray(gravity)
    zero = np.zeros_like(down, dtype=float)
    return np.stack([zero, zero, down], axis=-1).astype(float)


def lift_torque(normal: ArrayLike, lift: ArrayLike, offset: ArrayLike) -> Array:
    """tau = r x F_l with r = offset n [N m], world frame: the lift acts off-centre along the normal."""
    r = np.asarray(offset)[..., None] * np.asarray(normal, dtype=float)
    return np.cross(r, np.asarray(lift, dtype=float))


def reynolds_number(v_rel: ArrayLike, rho: ArrayLike, length: ArrayLike, mu: ArrayLike) -> Array:
    """Re = rho v_mag L / mu [-], with the width as L (inf where mu = 0)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(rho) * regularized_speed(v_rel) * np.asarray(length) / np.asarray(mu)


@dataclass(frozen=True)
class AeroParams:
    """What the force model needs; each field a scalar or an array over the batch axis.

    width, height, thickness [m]; rho [kg/m^3]; gravity [m/s^2]; mu [Pa s]; cd, cl [-];
    offset [m] (the lift's lever along the normal); wind [m/s] (shape (3,) or (..., 3)).
    """

    width: ArrayLike
    height: ArrayLike
    thickness: ArrayLike
    rho: ArrayLike
    gravity: ArrayLike
    mu: ArrayLike
    cd: ArrayLike
    cl: ArrayLike
    offset: ArrayLike
    wind: ArrayLike

    @classmethod
    def from_scenario(cls, sc: Scenario) -> AeroParams:
        """The parameters of one scenario."""
        s, e, a = sc.sheet, sc.environment, sc.aero
        return cls(
            width=s.width, height=s.height, thickness=s.thickness, rho=e.air_density,
            gravity=e.gravity, mu=e.air_viscosity, cd=a.cd, cl=a.cl, offset=a.lift_offset,
            wind=np.asarray(e.wind, dtype=float),
        )  # fmt: skip

    @property
    def volume(self) -> ArrayLike:
        """w h t [m^3]."""
        return np.asarray(self.width) * np.asarray(self.height) * np.asarray(self.thickness)


@dataclass(frozen=True)
class AeroLoads:
    """The model evaluated at one state (or a batch): every force in N, world frame."""

    v_rel: Array  # (..., 3) [m/s]
    area: Array  # (...) [m^2]
    drag: Array  # (..., 3) [N]
    lift: Array  # (..., 3) [N]
    buoyancy: Array  # (..., 3) [N]
    torque: Array  # (..., 3) [N m], world frame, about the centre
    reynolds: Array  # (...) [-]

    @property
    def force(self) -> Array:
        """Drag + lift + buoyancy [N] (gravity is the engine's business)."""
        return self.drag + self.lift + self.buoyancy


def aero_loads(normal: ArrayLike, vel: ArrayLike, p: AeroParams) -> AeroLoads:
    """Evaluate the whole model: the sheet's unit normal n = R[:, 2] and centre velocity [m/s]."""
    v_rel = relative_velocity(vel, p.wind)
    area = projected_area(normal, v_rel, p.width, p.height)
    drag = drag_force(v_rel, area, p.rho, p.cd)
    lift = lift_force(v_rel, normal, area, p.rho, p.cl)
    buoy = np.broadcast_to(buoyancy_force(p.rho, p.volume, p.gravity), drag.shape)
    torque = lift_torque(normal, lift, p.offset)
    reynolds = reynolds_number(v_rel, p.rho, p.width, p.mu)
    return AeroLoads(v_rel, area, drag, lift, buoy, torque, reynolds)
