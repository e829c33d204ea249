"""The report's aerodynamics as a C ``mjcb_passive``: the callback ``mujoco.batch`` can run.

:func:`native_passive` returns a ctypes function pointer to a numba ``@cfunc`` that does
what :func:`sheetmj.callback.report_passive` does — read the ``sheetmj_aero`` numeric,
evaluate the shared force model at the sheet's free-joint velocity and normal, and *add*
the force and torque at the centre of mass into ``qfrc_passive`` with ``mj_applyFT`` — but
in machine code that never takes the GIL, so ``mujoco.batch.Batch`` runs it on all its
threads (a Python callback makes Batch raise). The force formulas are not written here:
numba compiles the very scalar kernels of :mod:`sheetmj.forces` (``forces.KERNELS``) that
numpy runs, so both callbacks agree bit for bit.

    import mujoco
    from sheetmj.callback import installed
    from sheetmj.native import native_passive
    with installed(native_passive()):   # process-wide: every model stepped inside sees it
        mujoco.mj_step(m, d)            # or mujoco.batch.Batch(m, nsim).step()

Why a C callback and not the forces written into ``xfrc_applied`` between Batch steps
(both were measured; ``python scripts/bench.py callback sweep`` repeats it): on this
repository's 2-core machine (shared) one drop costs 1.55 us/step with this callback,
1.62 with MuJoCo's ellipsoid model, 1.37 with no fluid at all and 67 with the Python
callback; in ``sheetmj sweep`` (Batch, 2 threads, dt 0.001 s, N = 10000) 1073 ns per
sim-step against 1121 for the ellipsoid model (ratio 0.96). The ``xfrc_applied`` route,
:func:`sheetmj.forces.aero_loads` on the batch arrays between steps, cost about 1.3x the
ellipsoid model in the same probe, and it is exact only under the Euler integrator
(RK4 evaluates the forces at its intermediate stages, which a between-steps force misses).

Pitfalls, handled here:

- The callback gets raw ``mjModel*`` / ``mjData*``. The arrays it needs are found at import
  as byte offsets into those structs, by matching each array's own address with the
  pointers stored in ``MjModel._address`` / ``MjData._address`` (of equal neighbours the
  last one wins: zero-size arrays share their successor's address); MuJoCo functions are
  called by symbol (``mj_name2id``, ``mj_applyFT``) from the loaded libmujoco.
- numba freezes those offsets into the compiled code, and its cache would bring back old
  ones. They are closure variables of the compiled function, so they (and a hash of the
  force kernels' source) are part of numba's cache key; and at import the compiled code is
  asked for the constants it holds (called with a null model, it writes them out) and
  compared with a fresh look-up, recompiling uncached on any difference.
- ``mjcb_passive`` is process-wide: install it with :func:`sheetmj.callback.installed`,
  which restores the previous callback (uninstall before stepping an unrelated model; on a
  model without the ``sheetmj_aero`` numeric or a body named ``sheet`` it does nothing).
- MuJoCo keeps only the raw function pointer: the ctypes object must outlive the
  installation. :func:`native_passive` returns one module-level object, alive as long as
  the module.
"""

from __future__ import annotations

import ctypes
import hashlib
import inspect
from pathlib import Path

import llvmlite.binding as llvm
import mujoco
import numba
import numpy as np
from llvmlite import ir
from numba import carray, types
from numba.core import cgutils
from numba.extending import intrinsic, register_jitable

from . import forces
from .model import AERO_LAYOUT, AERO_NUMERIC, SHEET

#: mjfGeneric: void (*)(const mjModel* m, mjData* d)
_SIGNATURE = types.void(types.voidptr, types.voidptr)
_CTYPE = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)

#: The MjModel and MjData arrays the callback reads, found by address at import.
MODEL_ARRAYS = ("numeric_adr", "numeric_size", "numeric_data", "body_jntadr", "jnt_dofadr")
DATA_ARRAYS = ("qvel", "xmat", "xipos", "qfrc_passive")

#: forces.passive_loads' parameters after (normal, velocity), as named in AERO_LAYOUT.
_PARAMETERS = ("width", "height", "thickness", "rho", "gravity", "cd", "cl", "offset",
               "wind_x", "wind_y", "wind_z")

# --------------------------------------------------------------------------- libmujoco


def _libmujoco() -> Path:
    """The MuJoCo shared library the mujoco package loaded (it ships inside it)."""
    folder = Path(mujoco.__file__).parent
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        found = sorted(folder.glob(pattern))
        if found:
            return found[0]
    raise ImportError(f"no libmujoco shared library in {folder}")


# resolve the symbols below by name, in the library the bindings use (cache-safe: no addresses)
llvm.load_library_permanently(str(_libmujoco()))
_mj_name2id = types.ExternalFunction("mj_name2id", types.intc(types.voidptr, types.intc, types.voidptr))
_mj_apply_ft = types.ExternalFunction(
    "mj_applyFT",
    types.void(types.voidptr, types.voidptr, types.voidptr, types.voidptr, types.voidptr,
               types.intc, types.voidptr),
)  # fmt: skip

# --------------------------------------------------------------------------- pointers


@intrinsic
def _as_pointer(typingctx, address):
    """An integer address as a void pointer."""

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return types.voidptr(address), codegen


@intrinsic
def _stack_doubles6(typingctx):
    """Six doubles on the callback's own stack (no allocation, no GIL)."""

    def codegen(context, builder, signature, args):
        slot = cgutils.alloca_once(builder, ir.DoubleType(), size=6)
        return builder.bitcast(slot, cgutils.voidptr_t)

    return types.voidptr(), codegen


@intrinsic
def _as_address(typingctx, pointer):
    """A void pointer as an integer address."""

    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], cgutils.intp_t)

    return types.int64(types.voidptr), codegen


def struct_offsets(struct_address: int, arrays: dict[str, np.ndarray]) -> dict[str, int]:
    """Byte offsets of the pointers to ``arrays`` inside the C struct at ``struct_address``.

    Reads the struct's 8-byte words a memory page at a time, never past the page holding
    the last pointer found (so never outside mapped memory), until every array's address
    has turned up. Of a run of equal neighbours (zero-size arrays just before an array
    share its address) the last is the array's own.
    """
    page = 4096
    targets = {name: a.ctypes.data for name, a in arrays.items()}
    words = np.zeros(0, dtype=np.uint64)
    pos, found = struct_address, {}
    while len(found) < len(targets):
        if pos - struct_address > 1 << 22:
            missing = sorted(set(targets) - set(found))
            raise ImportError(f"cannot find MuJoCo's {', '.join(missing)} in its struct")
        end = (pos // page + 1) * page
        chunk = (ctypes.c_uint64 * ((end - pos) // 8)).from_address(pos)
        words = np.concatenate([words, np.ctypeslib.as_array(chunk).copy()])
        pos = end
        for name, target in targets.items():
            hits = np.flatnonzero(words == target)
            if name in found or not hits.size:
                continue
            last = hits[-1]
            if last + 1 < len(words):  # the run of equal neighbours is complete
                found[name] = int(8 * last)
    return found


def _probe_model() -> mujoco.MjModel:
    """A small model with non-empty arrays of every kind the callback reads."""
    return mujoco.MjModel.from_xml_string(
        f'<mujoco><custom><numeric name="{AERO_NUMERIC}" data="{" ".join(["1"] * len(AERO_LAYOUT))}"/>'
        f'</custom><worldbody><body name="{SHEET}"><freejoint/><geom type="box" size=".1 .1 .01"/>'
        "</body></worldbody></mujoco>"
    )


def lookup_offsets(m: mujoco.MjModel | None = None) -> tuple[int, ...]:
    """Byte offsets of :data:`MODEL_ARRAYS` in mjModel, then :data:`DATA_ARRAYS` in mjData."""
    m = m if m is not None else _probe_model()
    d = mujoco.MjData(m)
    in_model = struct_offsets(m._address, {name: getattr(m, name) for name in MODEL_ARRAYS})
    in_data = struct_offsets(d._address, {name: getattr(d, name) for name in DATA_ARRAYS})
    return (*(in_model[n] for n in MODEL_ARRAYS), *(in_data[n] for n in DATA_ARRAYS))


# --------------------------------------------------------------------------- the callback


def _kernels_hash() -> int:
    """A 62-bit hash of the force kernels' source: part of numba's cache key."""
    text = "\n".join(inspect.getsource(fn) for fn in forces.KERNELS)
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "little") >> 2


def _frozen_constants() -> tuple[int, ...]:
    """Everything the compiled code holds as constants, looked up now."""
    return (
        _kernels_hash(),
        *lookup_offsets(),
        int(mujoco.mjtObj.mjOBJ_NUMERIC),
        int(mujoco.mjtObj.mjOBJ_BODY),
        len(AERO_LAYOUT),
        *(AERO_LAYOUT.index(name) for name in _PARAMETERS),
    )


def _c_string(text: str) -> np.ndarray:
    return np.frombuffer(text.encode() + b"\0", dtype=np.uint8).copy()


def _compile(constants: tuple[int, ...], numeric_name: np.ndarray, body_name: np.ndarray,
             cache: bool):
    """Compile the cfunc with ``constants`` (see :func:`_frozen_constants`) frozen in."""
    k = constants
    nconst = len(k)
    # the pointers' positions as 8-byte words of mjModel (5 arrays) and mjData (4 arrays)
    w_numeric_adr, w_numeric_size, w_numeric_data, w_body_jntadr, w_jnt_dofadr = (
        o // 8 for o in k[1:6])  # fmt: skip
    w_qvel, w_xmat, w_xipos, w_qfrc_passive = (o // 8 for o in k[6:10])
    model_words, data_words = max(k[1:6]) // 8 + 1, max(k[6:10]) // 8 + 1
    obj_numeric, obj_body, naero = k[10:13]
    p0, p1, p2, p3, p4, p5, p6, p7, p8, p9, p10 = k[13:24]

    def passive(m, d):
        if _as_address(m) == 0:  # self-check: write the frozen constants to d
            out = carray(d, (nconst,), np.int64)
            for i in range(nconst):
                out[i] = k[i]
            return
        mw = carray(m, (model_words,), np.int64)  # the structs as words: their pointers
        dw = carray(d, (data_words,), np.int64)

        # the coefficients and the body, as report_passive finds them
        i = _mj_name2id(m, obj_numeric, _as_pointer(numeric_name.ctypes.data))
        b = _mj_name2id(m, obj_body, _as_pointer(body_name.ctypes.data))
        if i < 0 or b < 0:
            return
        if carray(_as_pointer(mw[w_numeric_size]), (i + 1,), np.int32)[i] < naero:
            return
        adr = carray(_as_pointer(mw[w_numeric_adr]), (i + 1,), np.int32)[i]
        jnt = carray(_as_pointer(mw[w_body_jntadr]), (b + 1,), np.int32)[b]
        if jnt < 0:
            return
        dof = carray(_as_pointer(mw[w_jnt_dofadr]), (jnt + 1,), np.int32)[jnt]
        a = carray(_as_pointer(mw[w_numeric_data] + 8 * adr), (naero,), np.float64)

        # the state: free-joint velocity (world) and normal R[:, 2]; the shared force model
        qvel = carray(_as_pointer(dw[w_qvel] + 8 * dof), (3,), np.float64)
        xmat = carray(_as_pointer(dw[w_xmat] + 72 * b), (9,), np.float64)
        fx, fy, fz, tx, ty, tz = forces.passive_loads(
            xmat[2], xmat[5], xmat[8], qvel[0], qvel[1], qvel[2],
            a[p0], a[p1], a[p2], a[p3], a[p4], a[p5], a[p6], a[p7], a[p8], a[p9], a[p10])  # fmt: skip

        # add force and torque at the centre of mass into qfrc_passive, as mj_applyFT does
        ft = _stack_doubles6()
        values = carray(ft, (6,), np.float64)
        values[0], values[1], values[2], values[3], values[4], values[5] = fx, fy, fz, tx, ty, tz
        _mj_apply_ft(m, d, ft, _as_pointer(_as_address(ft) + 24),
                     _as_pointer(dw[w_xipos] + 24 * b), b, _as_pointer(dw[w_qfrc_passive]))

    return numba.cfunc(_SIGNATURE, cache=cache, error_model="numpy")(passive)


# --------------------------------------------------------------------------- at import


def _constants_of(cb) -> tuple[int, ...]:
    """The constants a compiled callback holds (it writes them when called with a null model)."""
    out = np.zeros(len(_EXPECTED), dtype=np.int64)
    _CTYPE(cb.address)(None, out.ctypes.data)
    return tuple(int(v) for v in out)


for _fn in forces.KERNELS:
    register_jitable(_fn)
_EXPECTED = _frozen_constants()
_NAMES = (_c_string(AERO_NUMERIC), _c_string(SHEET))
try:
    _CFUNC = _compile(_EXPECTED, *_NAMES, cache=True)
except RuntimeError:  # numba found no writable cache folder: compile in memory
    _CFUNC = _compile(_EXPECTED, *_NAMES, cache=False)
if _constants_of(_CFUNC) != _EXPECTED:  # a stale cache: compile afresh, uncached
    _CFUNC = _compile(_EXPECTED, *_NAMES, cache=False)
    if _constants_of(_CFUNC) != _EXPECTED:
        raise ImportError("sheetmj.native: the compiled callback does not hold its constants")


def native_passive():
    """The ctypes function pointer of the C callback, for ``mujoco.set_mjcb_passive``.

    Always the same object, kept alive by this module (MuJoCo stores only the raw pointer).
    """
    return _CFUNC.ctypes
