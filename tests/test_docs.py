"""The documentation stays true to the code: the generated scenario reference is current, and
the README's links lead somewhere."""

import re
from pathlib import Path

from vibroseed.scenario import Scenario
from vibroseed.scenario.reference import reference_markdown, rows

ROOT = Path(__file__).resolve().parents[1]


def test_scenario_reference_page_is_current():
    page = ROOT / "docs" / "scenario-reference.md"
    assert page.read_text() == reference_markdown(), (
        "docs/scenario-reference.md is stale: python -m vibroseed.scenario.reference > docs/scenario-reference.md"
    )


def test_reference_lists_every_key_with_the_default_scenarios_value():
    table = {key: default for key, _typ, default, _allowed, _meaning in rows()}
    s = Scenario()
    assert table["vibration.frequency"] == f"`{s.vibration.frequency!r}`" == "`10.5`"
    assert table["contact.seed_wall.kn"] == "`30000.0`"  # the paper's, from the section's default
    assert table["run.transient"] == "`0.8`"
    for section in ("seed", "contact", "tray", "bed", "vibration", "suction", "run"):
        for name in type(getattr(s, section)).model_fields:
            assert f"{section}.{name}" in table


def test_readme_links_exist_and_readme_is_short():
    text = (ROOT / "README.md").read_text()
    links = re.findall(r"\]\(([^)#:]+)\)", text)
    assert links, "the README links to the docs"
    for link in links:
        assert (ROOT / link).exists(), f"README links to {link}, which does not exist"
    assert len(text.splitlines()) <= 200
