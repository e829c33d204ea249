"""The engines: ``report`` (the replica), ``rigid`` (hand-written), ``mujoco``, ``ellipsoid``.

    from sheetmj.engines import simulate
    traj = simulate(scenario, engine="mujoco", integrator="rk4")
"""

from __future__ import annotations

from typing import Any

from ..errors import UsageError
from ..scenario import Scenario
from ..trajectory import Trajectory

#: engine -> the integrators it offers (the first is the default).
INTEGRATORS: dict[str, tuple[str, ...]] = {
    "mujoco": ("euler", "rk4", "implicitfast"),
    "rigid": ("euler", "rk4", "rk45"),
    "report": ("euler",),
    "ellipsoid": ("euler", "rk4", "implicitfast"),
}


def check_engine(engine: str, integrator: str | None = None) -> str:
    """Validate an engine/integrator pair; returns the integrator (the default if None)."""
    if engine not in INTEGRATORS:
        raise UsageError(f"unknown engine {engine!r}; valid: {', '.join(INTEGRATORS)}")
    valid = INTEGRATORS[engine]
    integrator = integrator or valid[0]
    if integrator not in valid:
        raise UsageError(
            f"engine {engine!r} has no integrator {integrator!r}; valid: {', '.join(valid)}"
        )
    return integrator


def simulate(sc: Scenario, engine: str = "mujoco", integrator: str | None = None,
             **options: Any) -> Trajectory:
    """Run one drop with the named engine; options go to that engine (see its module)."""
    integrator = check_engine(engine, integrator)
    if engine == "report":
        from .report import simulate_report

        return simulate_report(sc, **options)
    if engine == "rigid":
        from .rigid import simulate_rigid

        return simulate_rigid(sc, integrator, **options)
    if engine == "mujoco":
        from .mujoco_engine import simulate_mujoco

        return simulate_mujoco(sc, integrator, **options)
    if engine == "ellipsoid":
        from .ellipsoid import simulate_ellipsoid

        return simulate_ellipsoid(sc, integrator, **options)
    raise AssertionError(engine)
