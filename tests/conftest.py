import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vibroseed.engine import params as P

R = 1.4e-3  # m, the paper's seed radius
M = 2.0e-5  # kg, the paper's seed mass
PAPER_SS = (15000.0, 0.236, 10000.0, 0.1927, 0.2)
PAPER_SW = (30000.0, 0.3338, 20000.0, 0.2725, 0.3)


def make_params(
    dt=1e-6,
    gravity=0.0,
    periodic=True,
    lx=0.02,
    ly=0.02,
    clamp=False,
    seed_seed=PAPER_SS,
    seed_wall=PAPER_SW,
    skin=0.3 * R,
    **kw,
):
    return P.pack(
        dt=dt,
        gravity=gravity,
        lx=lx,
        ly=ly,
        periodic=periodic,
        clamp=clamp,
        max_overlap=kw.pop("max_overlap", 0.2),
        skin=skin,
        seed_seed=seed_seed,
        seed_wall=seed_wall,
        **kw,
    )


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


# -- compiling on the second core -----------------------------------------------------------------
#: One quick test per compiled chain of kernels (the time loop for each records type and force
#: provider, the two-pass reference, the event logger), in the order this suite first needs them
#: after the short-records time loop it compiles itself. A fresh clone compiles every kernel once
#: (numba's cache is keyed by the files' times), some ten minutes on one core; the suite's own
#: runs leave the second core idle while they compile.
WARM_TESTS = (
    "tests/test_engine.py::test_one_sweep_equals_the_two_passes[1-overrides5]",
    "tests/test_metering.py::test_metering_run_without_vacuum_picks_nothing",
    "tests/test_engine.py::test_one_sweep_equals_the_two_passes[1-overrides0]",
    "tests/test_plate_body.py::test_a_seed_held_by_a_mesh_drum_moves_at_the_drums_speed",
    "tests/test_mesh_walls.py::test_a_mesh_floor_on_the_tray_bounces_a_seed_as_the_analytic_floor[True]",
    "tests/test_external.py::test_a_provider_written_outside_the_engine_drives_a_seed_by_the_closed_form",
    "tests/test_impact.py::test_cli_impact_dem_column",
)
#: the fewest tests a run must hold to start the warming (a run of a few tests compiles only theirs)
WARM_FROM_TESTS = 100
_warm: subprocess.Popen | None = None


def pytest_collection_finish(session):
    """For a run of at least ``WARM_FROM_TESTS`` tests, run ``WARM_TESTS`` in a second process at
    the lowest priority (``nice 19``: it takes only the time the suite leaves idle, so the suite's
    threaded runs are not slowed), filling numba's on-disk cache that the suite then loads from.
    Off with ``VIBROSEED_WARM=0``, on one core, and in that process itself; its output is in
    ``$TMPDIR/vibroseed-warm.log``."""
    global _warm
    if os.environ.get("VIBROSEED_WARM", "1") == "0" or (os.cpu_count() or 1) < 2:
        return
    if len(session.items) < WARM_FROM_TESTS:
        return
    root = Path(__file__).resolve().parent.parent
    log = open(Path(os.environ.get("TMPDIR", "/tmp")) / "vibroseed-warm.log", "w")
    _warm = subprocess.Popen(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *WARM_TESTS],
        cwd=root,
        env={**os.environ, "VIBROSEED_WARM": "0"},
        stdout=log,
        stderr=subprocess.STDOUT,
        preexec_fn=lambda: os.nice(19),
    )


def pytest_sessionfinish(session, exitstatus):
    if _warm is not None and _warm.poll() is None:
        _warm.terminate()
        _warm.wait()
