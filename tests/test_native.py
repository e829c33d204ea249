"""The C passive callback against the readable Python one, and the pitfalls it guards against."""

from __future__ import annotations

import ctypes

import mujoco
import numpy as np
import pytest

from sheetmj import load_scenario
from sheetmj.callback import installed, report_passive
from sheetmj.engines.mujoco_engine import passive_callback, simulate_mujoco
from sheetmj.model import build_model

native = pytest.importorskip("sheetmj.native")

SCENARIOS = {
    "report": [],
    "card_in_a_side_wind": ["sheet.width=0.089", "sheet.height=0.064", "sheet.thickness=0.0003",
                            "sheet.mass=0.0018", "environment.wind=[0.4,-1.1,0.2]",
                            "initial.euler_deg=[-40,65,130]", "initial.omega=[-1,4,0.5]",
                            "sim.dt=0.004", "aero.lift_offset=0.004"],
}


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_native_and_python_callbacks_agree_to_round_off_over_whole_drops(name, integrator):
    sc = load_scenario("report", SCENARIOS[name])
    a = simulate_mujoco(sc, integrator, callback="python")
    b = simulate_mujoco(sc, integrator, callback="native")
    assert a.meta["callback_kind"] == "python" and b.meta["callback_kind"] == "native"
    assert len(a) == len(b) > 50
    # the same kernels (forces.KERNELS) and the same mj_applyFT: equal to the last bit
    # today; 1e-12 leaves room for a compiler that contracts a*b+c into one rounding
    for column in a.data:
        assert np.allclose(a[column], b[column], rtol=0, atol=1e-12), column


def test_the_native_callback_is_the_default_for_the_mujoco_engine():
    assert passive_callback(None) is native.native_passive()
    assert passive_callback("python") is report_passive


def test_the_native_callback_only_adds_and_ignores_models_without_its_coefficients():
    plain = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body name="sheet"><freejoint/><geom type="box" size=".1 .1 .01"/>'
        "</body></worldbody></mujoco>")
    d = mujoco.MjData(plain)
    d.qvel[:3] = [3, 0, -2]
    with installed(native.native_passive()):
        mujoco.mj_forward(plain, d)
    assert not d.qfrc_passive.any()
    m = build_model(load_scenario("report"))
    forces = {}
    for kind, cb in (("none", None), ("python", report_passive), ("native", native.native_passive())):
        d = mujoco.MjData(m)
        d.qvel[:] = [0.3, -0.2, -2, 1, -2, 0.5]
        d.qpos[3:7] = [0.9, 0.1, -0.3, 0.2]
        with installed(cb):
            mujoco.mj_forward(m, d)
        forces[kind] = d.qfrc_passive.copy()
    assert not forces["none"].any()
    assert np.array_equal(forces["native"], forces["python"]) and forces["native"][2] > 0


def test_the_callback_slot_is_restored_and_the_ctypes_object_stays_alive():
    before = mujoco.get_mjcb_passive()
    cb = native.native_passive()
    assert cb is native.native_passive()  # one module-level object: MuJoCo keeps a raw pointer
    with installed(cb):
        assert mujoco.get_mjcb_passive() is not None
    assert mujoco.get_mjcb_passive() is before


def test_the_compiled_code_holds_the_offsets_a_fresh_lookup_finds():
    assert native._constants_of(native._CFUNC) == native._frozen_constants()
    # struct layout, not model data: the report's model gives the probe model's offsets
    assert native.lookup_offsets(build_model(load_scenario("report"))) == native.lookup_offsets()


def test_of_equal_neighbouring_pointers_the_last_is_the_arrays_own():
    target = np.zeros(4)
    address = target.ctypes.data
    # a struct whose words 1-3 point at the array: two zero-size arrays, then the array
    struct = (ctypes.c_uint64 * 1024)(7, address, address, address, 9)
    assert native.struct_offsets(ctypes.addressof(struct), {"a": target}) == {"a": 24}


def test_a_python_callback_is_refused_by_batch_but_the_native_one_runs_there():
    from mujoco import batch

    m = build_model(load_scenario("report"))
    b = batch.Batch(m, 4, 2)
    b.qvel[:, 2] = -2
    with installed(report_passive), pytest.raises(ValueError, match="mjcb_passive"):
        b.step()
    with installed(native.native_passive()):
        b.step()
    free_fall = -9.81 * m.opt.timestep - 2
    assert np.all(b.qvel[:, 2] > free_fall + 1e-4)  # drag and buoyancy acted on every thread
