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
