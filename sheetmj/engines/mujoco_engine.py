"""Engine ``mujoco``: MuJoCo steps the MJCF sheet; the report's forces enter via mjcb_passive.

Integrators: ``euler`` (semi-implicit: velocity first, then position with the new
velocity), ``rk4``, and ``implicitfast``. MuJoCo's implicit integrators do not
differentiate custom passive forces (mujoco issue #2433), so under ``implicitfast`` the
callback's forces are integrated explicitly; MuJoCo's own gyroscopic term of the free body
is still treated implicitly there, so ``implicitfast`` is not ``euler``.

    traj = simulate_mujoco(load_scenario("report"), "rk4")
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import Any

import mujoco

from ..callback import installed, report_passive
from ..model import SHEET, build_model, set_initial_state
from ..scenario import Scenario
from ..trajectory import Trajectory
from .base import Recorder

#: The MuJoCo warnings that mean the simulation broke down.
_BAD = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQPOS,
)


def run_model(
    sc: Scenario,
    m: mujoco.MjModel,
    callback: Callable[[Any, Any], None] | Any | None,
    **meta: Any,
) -> Trajectory:
    """Step a compiled sheet model with a passive callback (or None) and record the rows.

    Shared by the ``mujoco`` and ``ellipsoid`` engines. The stop "contact" uses MuJoCo's
    own collision detection on each new state (:func:`touches_floor`).
    """
    d = mujoco.MjData(m)
    set_initial_state(m, d, sc)
    j = m.joint(SHEET)
    qa, va = j.qposadr[0], j.dofadr[0]
    rec = Recorder(sc, **meta)

    def record(t: float) -> bool:
        return rec.add(t, d.qpos[qa : qa + 3], d.qvel[va : va + 3],
                       d.qpos[qa + 3 : qa + 7], d.qvel[va + 3 : va + 6])

    record(0.0)
    with installed(callback), quiet_warnings() as said:
        for k in range(1, sc.sim.n_steps + 1):
            mujoco.mj_step(m, d)
            t = k * sc.sim.dt
            bad = [w for w in _BAD if d.warning[w].number > 0]
            if bad:
                text = said[-1] if said else mujoco.mjtWarning(bad[0]).name
                raise rec.diverged(t, f"MuJoCo: {text}")
            if not record(t):
                raise rec.diverged(t)
            if _stopped(sc, m, d, qa):
                break
    return rec.trajectory()


@contextlib.contextmanager
def quiet_warnings() -> Iterator[list[str]]:
    """Collect MuJoCo's warning texts instead of printing them; restore the handler after."""
    said: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda text: said.append(str(text).strip()))
    try:
        yield said
    finally:
        mujoco.set_mju_user_warning(previous)


def _stopped(sc: Scenario, m: mujoco.MjModel, d: mujoco.MjData, qa: int) -> bool:
    if sc.sim.stop == "ground":
        return bool(d.qpos[qa + 2] <= 0)
    if sc.sim.stop == "contact":
        return touches_floor(m, d)
    return False


def touches_floor(m: mujoco.MjModel, d: mujoco.MjData) -> bool:
    """MuJoCo's collision detection on the current state, contacts enabled just for it.

    The dynamics keep contacts disabled, so no contact force ever acts (not even inside
    an RK4 stage); this only asks whether the sheet touches the floor now.
    """
    flags = m.opt.disableflags
    m.opt.disableflags = flags & ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    try:
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        return bool(d.ncon > 0)
    finally:
        m.opt.disableflags = flags


def passive_callback(kind: str | None = None) -> Callable[[Any, Any], None] | Any:
    """The passive-force callback: "python" (readable reference) or "native" (C, no GIL).

    None picks native when it is available, else python.
    """
    if kind in (None, "native"):
        try:
            from ..native import native_passive  # type: ignore[attr-defined]
        except ImportError:
            if kind == "native":
                raise
        else:
            return native_passive()
    return report_passive


def simulate_mujoco(sc: Scenario, integrator: str = "euler", *,
                    callback: str | None = None) -> Trajectory:
    """Run one drop with MuJoCo and the report's aerodynamics."""
    m = build_model(sc, integrator, fluid="report")
    cb = passive_callback(callback)
    kind = "python" if cb is report_passive else "native"
    return run_model(sc, m, cb, engine="mujoco", integrator=integrator, callback_kind=kind)

