"""One physics source: the contact laws compiled by numba (CPU engine) and by NVIDIA Warp (GPU
engine) from :mod:`vibroseed.engine.contact_laws` give the same bits, on Warp's CPU device, and
the Warp kernels compile for the GPUs (sm_80, sm_90) without one (NVRTC)."""

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vibroseed.engine import contact_laws as cl
from vibroseed.engine import walls
from vibroseed.gpu import INSTALL_HINT, WarpUnavailableError, require_warp

warp = pytest.importorskip("warp", reason=f"NVIDIA Warp is not installed ({INSTALL_HINT})")

from vibroseed.gpu import law_check as lc  # noqa: E402
from vibroseed.gpu import laws as wl  # noqa: E402

N_CONTACTS = 20_000


def _bits(a):
    return np.ascontiguousarray(a).view(np.uint64)


def _mismatches(a, b):
    return {k: int((_bits(a[k]) != _bits(b[k])).sum()) for k in lc.OUTPUTS}


@pytest.fixture(scope="module")
def batch():
    return lc.random_contacts(np.random.default_rng(2026), N_CONTACTS)


def test_law_table_is_every_admissible_combination():
    laws = lc.law_table(np.random.default_rng(0))
    codes = {
        tuple(int(law[c]) for c in (cl.PAIR_NORMAL, cl.PAIR_DAMPING, cl.PAIR_TANGENTIAL, cl.PAIR_ROLLING))
        for law in laws
    }
    # hooke admits only velocity damping and linear history; hertz every damping and tangential model
    n_roll = len(cl.KNOWN_SUBMODELS[cl.PAIR_ROLLING])
    n_hertz = len(cl.KNOWN_SUBMODELS[cl.PAIR_DAMPING]) * len(cl.KNOWN_SUBMODELS[cl.PAIR_TANGENTIAL])
    assert len(codes) == len(laws) == (1 + n_hertz) * n_roll == 15
    for column, known in cl.KNOWN_SUBMODELS.items():
        assert {c[column] for c in codes} == set(known)


def test_every_law_bit_for_bit(batch):
    """20 000 random contacts through each of the 15 laws: forces, springs, normal force and
    rolling torque equal bit for bit (signs of zero included)."""
    for law in lc.law_table(np.random.default_rng(7)):
        ref = lc.evaluate_numba(law, batch)
        got = lc.evaluate_warp(law, batch, device="cpu")
        assert _mismatches(ref, got) == dict.fromkeys(lc.OUTPUTS, 0), law[:4]


def test_the_batch_reaches_every_branch(batch):
    """The comparison means something only if the contacts take the laws' branches: sliding
    (the Coulomb cap), clamped pulls, springs turned into the tangent plane, rolling torques
    capped and stopped, walls and pairs."""
    law = lc.law_table(np.random.default_rng(7))[1]  # hooke, rolling "constant"
    assert int(law[cl.PAIR_ROLLING]) == cl.ROLLING_CONSTANT
    out = lc.evaluate_numba(law, batch)
    fn = out["fn"]
    ft = out["f"] - fn[:, None] * batch["n"]
    sliding = np.isclose(np.linalg.norm(ft, axis=1), law[cl.PAIR_MU] * np.abs(fn), rtol=1e-12) & (fn != 0)
    assert 0.05 < sliding.mean() < 0.95
    assert ((fn == 0) & (batch["clamp"] == 1)).sum() > 100
    assert (fn < 0).sum() > 100  # unclamped pulls
    assert (np.abs(np.einsum("ij,ij->i", batch["xi"], batch["n"])) > 0).mean() > 0.5
    assert (batch["rj"] == 0).sum() > 1000 and (batch["rj"] > 0).sum() > 1000
    torque = np.linalg.norm(out["m"], axis=1)
    assert (torque == 0).sum() > 100 and (torque > 0).sum() > 1000


finite = st.floats(-1e3, 1e3, allow_nan=False, allow_subnormal=False)
small = st.one_of(st.just(0.0), st.floats(-1e-3, 1e-3, allow_nan=False))


@settings(max_examples=60, deadline=None)
@given(
    law_index=st.integers(0, 14),
    n=st.tuples(finite, finite, finite).filter(lambda v: sum(x * x for x in v) > 1e-6),
    delta=st.one_of(st.just(0.0), st.floats(0.0, 1e-4)),
    v=st.tuples(small, small, small),
    w=st.tuples(finite, finite, finite),
    xi=st.tuples(small, small, small),
    xr=st.tuples(small, small, small),
    wall=st.booleans(),
    clamp=st.booleans(),
)
def test_edge_contacts_bit_for_bit(law_index, n, delta, v, w, xi, xr, wall, clamp):
    """Single contacts at the edges: zero overlap, velocities, springs and spins, exact
    zeros and negative zeros, walls and pairs."""
    law = lc.law_table(np.random.default_rng(7))[law_index]
    nrm = np.array(n) / np.linalg.norm(n)
    one = {
        "n": nrm[None, :],
        "delta": np.array([delta]),
        "v": np.array([v]),
        "w": np.array([w]),
        "xi": np.array([xi]),
        "xr": np.array([xr]),
        "ri": np.array([1e-3]),
        "rj": np.array([0.0 if wall else 1.1e-3]),
        "i": np.array([0], dtype=np.int32),
        "j": np.array([1], dtype=np.int32),
        "inv_mass": np.array([2e5, 3e5]),
        "clamp": np.array([int(clamp)], dtype=np.int32),
        "dt_hist": np.array([1e-6]),
        "dt": np.array([1e-6]),
        "inv_inertia": np.array([1e11]),
    }
    assert _mismatches(lc.evaluate_numba(law, one), lc.evaluate_warp(law, one)) == dict.fromkeys(lc.OUTPUTS, 0)


def test_wall_laws_and_minimum_image_bit_for_bit():
    """The floor and wall overlaps (the tray's box, lifted by the tray, and a fixed sloping
    plane) and the minimum image, for 5000 seeds in and around a 20 mm x 30 mm tray."""
    rng = np.random.default_rng(3)
    lx, ly = 0.02, 0.03
    slope = walls.PlaneWall((0.6, 0.0, 0.8), 0.001, "slope", moves_with_tray=False)
    table = walls.wall_table(walls.tray_walls(lx, ly, periodic=False) + [slope])
    n = 5000
    pos = np.column_stack(
        [rng.uniform(-0.5 * lx, 1.5 * lx, n), rng.uniform(-0.5 * ly, 1.5 * ly, n), rng.uniform(-1e-3, 5e-3, n)]
    )
    radius = rng.uniform(0.8e-3, 1.2e-3, n)
    ref = lc.evaluate_walls_numba(table, pos, radius, 1.3e-3, -0.2, lx, ly)
    got = lc.evaluate_walls_warp(table, pos, radius, 1.3e-3, -0.2, lx, ly)
    assert int((_bits(ref) != _bits(got)).sum()) == 0
    delta = ref[:, :, 3]
    assert 0.1 < (delta > 0).mean() < 0.9  # in contact and not, with every wall
    assert (ref[:, :, 7] != pos[:, None, 0]).any() and (ref[:, :, 7] == pos[:, None, 0]).any()  # imaged and not


def test_neg_keeps_the_sign_of_zero():
    """Warp's own unary minus is ``0 - x`` (so -(+0) is +0); the laws write ``neg``, which flips
    the sign bit under both compilers."""
    wp = require_warp()
    L = wl.compile_laws()

    def negate(x: wp.array(dtype=wp.float64), own: wp.array(dtype=wp.float64), law: wp.array(dtype=wp.float64)):
        i = wp.tid()
        own[i] = -x[i]
        law[i] = L.neg(x[i])

    kernel = wp.kernel(negate, module="unique")
    x = wp.array([0.0, -0.0, 1.5], dtype=wp.float64)
    own, law = wp.zeros(3, dtype=wp.float64), wp.zeros(3, dtype=wp.float64)
    wp.launch(kernel, dim=3, inputs=[x, own, law])
    assert list(np.signbit(own.numpy())) == [False, False, True]
    assert list(np.signbit(law.numpy())) == [True, False, True]
    assert [np.signbit(cl.neg(v)) for v in (0.0, -0.0, 1.5)] == [True, False, True]


def test_strict_options_contract_no_multiply_add(tmp_path):
    """With the laws' module options, Warp's CUDA code has no FMA the source did not write: a
    kernel ``c = a b + c`` compiles to a multiply and an add, and with ``fuse_fp`` on to an FMA."""
    wp = require_warp()

    def mad(a: wp.array(dtype=wp.float64), b: wp.array(dtype=wp.float64), c: wp.array(dtype=wp.float64)):
        i = wp.tid()
        c[i] = a[i] * b[i] + c[i]

    def fmas(options, where):
        kernel = wp.kernel(mad, module="unique")
        kernel.module.options.update(options)
        wp.compile_aot_module(kernel.module, arch=90, module_dir=where, use_ptx=True)
        ptx = next(where.glob("*.ptx")).read_text()
        return len(re.findall(r"\bfma\.rn\.f64\b", ptx))

    (tmp_path / "strict").mkdir()
    (tmp_path / "fused").mkdir()
    assert fmas(wl.MODULE_OPTIONS, tmp_path / "strict") == 0
    assert fmas({"fuse_fp": True}, tmp_path / "fused") > 0


def test_law_kernels_compile_for_sm80_and_sm90(tmp_path):
    """The laws' kernel compiles to CUDA binaries for the A100 (sm_80) and H100 (sm_90) here,
    with no GPU (Warp's NVRTC)."""
    wp = require_warp()
    kernel = lc._build_warp_kernel()
    paths = wp.compile_aot_module(kernel.module, arch=[80, 90], module_dir=tmp_path)
    assert [p.suffixes[-2:] for p in paths] == [[".sm80", ".cubin"], [".sm90", ".cubin"]]
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_missing_warp_is_a_clear_error(monkeypatch):
    import importlib

    real = importlib.import_module

    def no_warp(name, *a, **k):
        if name == "warp":
            raise ImportError("No module named 'warp'")
        return real(name, *a, **k)

    monkeypatch.setattr(importlib, "import_module", no_warp)
    with pytest.raises(WarpUnavailableError, match=re.escape("pip install -e '.[gpu]'")):
        require_warp()
