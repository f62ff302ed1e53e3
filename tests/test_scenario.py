"""Scenario defaults, overrides and every validation error path."""

import pytest

from vibroseed.scenario import (
    DEFAULT_SEEDS,
    Scenario,
    ScenarioError,
    dump_scenario,
    load_scenario,
    n_seeds,
    parse_override,
    with_overrides,
)


def test_defaults_are_the_paper():
    s = Scenario()
    assert s.seed.radius == 1.4e-3 and s.seed_mass == 2e-5
    assert s.pair_parameters("seed_seed") == (15000.0, 0.236, 10000.0, 0.1927, 0.2)
    assert s.pair_parameters("seed_wall") == (30000.0, 0.3338, 20000.0, 0.2725, 0.3)
    assert s.vibration.frequency == 10.5 and s.vibration.amplitude == 4e-3
    assert s.run.timestep == 1e-5 and s.run.sample == 2.0 and s.run.sample_rate == 1000.0
    assert s.vibration.vibration_intensity == pytest.approx(4e-3 * (2 * 3.141592653589793 * 10.5) ** 2 / 9.81)
    assert n_seeds(s) == DEFAULT_SEEDS


def test_toml_roundtrip(tmp_path):
    s = load_scenario(None, ["vibration.frequency=12.5", "bed.seeds=500", 'tray.sides="walls"'])
    p = tmp_path / "s.toml"
    p.write_text(dump_scenario(s))
    t = load_scenario(p)
    assert t == load_scenario(p) and t.vibration.frequency == 12.5 and n_seeds(t) == 500
    assert t.tray.sides == "walls"


def test_restitution_instead_of_damping():
    s = load_scenario(None, ["contact.seed_seed.restitution=0.5"])
    kn, cn, kt, ct, mu = s.pair_parameters("seed_seed")
    rep = {r.pair: r for r in s.contact_reports()}["seed_seed"]
    assert rep.restitution == pytest.approx(0.5)  # effective mass m/2 by default
    paper = load_scenario(None, ["contact.seed_seed.restitution=0.5", 'contact.damping_mass="seed"'])
    assert paper.pair_parameters("seed_seed")[1] == pytest.approx(0.236, rel=5e-4)
    t = with_overrides(Scenario(), ["contact.seed_wall.restitution=0.6"])
    assert {r.pair: r for r in t.contact_reports()}["seed_wall"].restitution == pytest.approx(0.6)


def test_layers():
    s = load_scenario(None, ["bed.layers=2"])
    assert n_seeds(s) == round(2 * 0.056**2 / (2 * 3**0.5 * 1.4e-3**2))


@pytest.mark.parametrize(
    "override,key,allowed",
    [
        ("seed.colour=1", "seed.colour", "allowed here: density, mass, material, preset, radius, size_distribution"),
        ('vibration.frequency="fast"', "vibration.frequency", "valid number"),
        ("contact.seed_seed.kn=-5", "contact.seed_seed.kn", "greater than 0"),
        ("contact.seed_wall.friction=-0.1", "contact.seed_wall.friction", "greater than or equal to 0"),
        ("run.timestep=0", "run.timestep", "greater than 0"),
        ("run.timestep=-1e-5", "run.timestep", "greater than 0"),
        ("bed.seeds=100000", "bed.seeds", "does not fit"),
        ('tray.sides="round"', "tray.sides", "'walls', 'periodic' or 'mesh'"),
        ("tray.length=0.005", "tray.length", "too small for periodic"),
        ("run.transient=-1", "transient", ">= 0"),
        ('run.transient="soon"', "run.transient", "auto"),
        ("contact.seed_seed.restitution=1.5", "contact.seed_seed.restitution", "less than or equal to 1"),
        ("vibration.amplitude=-0.001", "vibration.amplitude", "greater than or equal to 0"),
        ("bed.seeds=0", "bed.seeds", "greater than 0"),
        ("vibration.frequency=inf", "vibration.frequency", "finite number"),
        ("run.sample_rate=inf", "run.sample_rate", "finite number"),
        ("seed.mass=inf", "seed.mass", "finite number"),
        ("seed.radius=nan", "seed.radius", "finite number"),
        ("run.sample_rate=1e7", "run.sample_rate", "at most 100000 Hz"),
        ("vibration.frequency=2e4", "vibration.frequency", "at most 12500 Hz"),
        # an overdamped pair: the critical damping 2 sqrt(kn m / 2) = 2 sqrt(15000 x 1e-5) = 0.7746 N s/m
        ("contact.seed_seed.cn=10", "contact.seed_seed", "critical 2 sqrt(k M) = 0.7746 N s/m"),
    ],
)
def test_errors_name_key_value_and_allowed(override, key, allowed):
    with pytest.raises(ScenarioError) as err:
        load_scenario(None, [override])
    msg = str(err.value)
    assert key in msg and allowed in msg
    assert "Traceback" not in msg


def test_both_seeds_and_layers():
    with pytest.raises(ScenarioError, match="either seeds"):
        load_scenario(None, ["bed.seeds=100", "bed.layers=2"])


def test_both_mass_and_density():
    with pytest.raises(ScenarioError, match="either mass"):
        load_scenario(None, ["seed.mass=2e-5", "seed.density=1000"])


def test_restitution_and_damping_both_given():
    with pytest.raises(ScenarioError, match="either restitution"):
        load_scenario(None, ["contact.seed_seed.restitution=0.5", "contact.seed_seed.cn=0.2"])


def test_bad_override_syntax():
    with pytest.raises(ScenarioError, match="section.key=value"):
        parse_override("frequency")
    with pytest.raises(ScenarioError, match="must be section.key"):
        parse_override("frequency=3")
    assert parse_override("run.transient=auto") == (["run", "transient"], "auto")


def test_missing_and_invalid_files(tmp_path):
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[seed\nradius = 1")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(bad)


def test_size_distribution():
    s = load_scenario(None, ['seed.size_distribution.kind="normal"', "seed.size_distribution.std=1e-4"])
    assert s.seed.size_distribution.std == 1e-4
    with pytest.raises(ScenarioError, match="min_radius"):
        load_scenario(None, ["seed.size_distribution.std=1e-3"])
    with pytest.raises(ScenarioError, match="radii"):
        load_scenario(None, ['seed.size_distribution.kind="table"'])
