"""The report's aerodynamics as a MuJoCo passive force (``mjcb_passive``).

:func:`report_passive` is the readable Python callback: it evaluates the shared force
model (:mod:`sheetmj.forces`) at the state MuJoCo hands it (at every RK4 stage too) and
*adds* the force and the lift torque at the sheet's centre of mass into ``qfrc_passive``.
It reads its coefficients from the model's custom numeric ``sheetmj_aero`` and does
nothing for a model that lacks it. :func:`installed` borrows the global callback slot and
restores whatever was there, also on error.

    with installed(report_passive):
        mujoco.mj_step(m, d)
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import Any

import mujoco
import numpy as np

from . import forces
from .model import AERO_LAYOUT, AERO_NUMERIC, SHEET


def read_aero(m: mujoco.MjModel) -> forces.AeroParams | None:
    """The force model's parameters from the model's custom numeric, or None if absent."""
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, AERO_NUMERIC)
    if i < 0 or m.numeric_size[i] < len(AERO_LAYOUT):
        return None
    adr = m.numeric_adr[i]
    v = dict(zip(AERO_LAYOUT, m.numeric_data[adr : adr + len(AERO_LAYOUT)]))
    return forces.AeroParams(
        width=v["width"], height=v["height"], thickness=v["thickness"], rho=v["rho"],
        gravity=v["gravity"], mu=v["mu"], cd=v["cd"], cl=v["cl"], offset=v["offset"],
        wind=np.array([v["wind_x"], v["wind_y"], v["wind_z"]]),
    )  # fmt: skip


def report_passive(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    """mjcb_passive: add the report's drag, lift, buoyancy and lift torque to qfrc_passive."""
    p = read_aero(m)
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, SHEET)
    if p is None or b < 0:
        return
    dof = m.jnt_dofadr[m.body_jntadr[b]]
    vel = d.qvel[dof : dof + 3]  # free joint: world-frame velocity of the centre
    normal = d.xmat[b].reshape(3, 3)[:, 2]
    loads = forces.aero_loads(normal, vel, p)
    mujoco.mj_applyFT(m, d, loads.force, loads.torque, d.xipos[b], b, d.qfrc_passive)


@contextlib.contextmanager
def installed(callback: Callable[[Any, Any], None] | Any | None) -> Iterator[None]:
    """Install a passive-force callback for the block; restore the previous one after.

    callback: a Python callable, a ctypes C function pointer, or None (no callback).
    """
    previous = mujoco.get_mjcb_passive()
    mujoco.set_mjcb_passive(callback)
    try:
        yield
    finally:
        mujoco.set_mjcb_passive(previous)
