"""``vibroseed reproduce``: a tiny plan end to end through the sweep engine, the report
self-contained and rendered in headless Chromium, resume, and the findings' verdicts on
hand-built results."""

import base64
import csv
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from vibroseed.studies.findings import findings
from vibroseed.studies.reproduce import (
    ReproduceError,
    estimate_seconds,
    reproduce,
    stage_cases,
)
from vibroseed.studies.reproduce_plan import FULL, QUICK, Plan, SweepStage

from .test_metering import SMALL as SMALL_METERING
from .test_sweep import TINY

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
METERING_TINY = (*SMALL_METERING[:-2], "suction.holes_scored=2", "suction.clearance=0.0102")
TINY_PLAN = Plan(
    mode="tiny",
    contact_phases=2,
    impact_kv=(1.0, 2.0, 0.25),
    impact_methods=("theory", "event"),
    impact_dem_periods=20,
    sweeps=(
        SweepStage("transient", "simulate", (), tuple(TINY), 1, "transient"),
        SweepStage("frequency", "simulate", ("vibration.frequency=10,12,14",), tuple(TINY), 1, "frequency"),
        SweepStage("layers", "simulate", ("bed.seeds=30,40,50",), tuple(TINY[1:]), 1, "layers"),
        SweepStage("metering", "meter", ("vibration.frequency=10.5,13",), METERING_TINY, 1, "metering"),
        SweepStage(
            "air",
            "meter",
            ("vibration.frequency=10.5", "suction.air_model=law,law_fitted,cfd_field"),
            (*METERING_TINY, 'suction.airflow_file="builtin"'),
            1,
            "air",
        ),
    ),
    notes=("a tiny plan for the tests",),
)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce") / "out"
    res = reproduce(out, TINY_PLAN, workers=1)
    return out, res


def test_tiny_plan_runs_every_stage_and_writes_the_report(tiny_run):
    out, res = tiny_run
    assert res.stages_run == ["contact", "impact", "transient", "frequency", "layers", "metering", "air"]
    assert not res.failed and not res.interrupted
    for name in ("transient", "frequency", "layers", "metering", "air"):
        rows = list(csv.DictReader(open(out / name / "results.csv")))
        assert rows and all(r["status"] == "complete" for r in rows), name
    fnd = json.loads((out / "findings.json").read_text())
    assert {f["verdict"] for f in fnd} <= {"agrees", "partly", "differs", "not run"}
    assert not any(f["verdict"] == "not run" for f in fnd)  # every stage ran, so every statement is tested
    assert (out / "report.html").is_file()


def test_tiny_plan_finds_what_the_paper_states_and_where_it_errs(tiny_run):
    """The findings that do not depend on the bed's size: the paper's threshold trends hold
    (closed form and event-driven map), its seed-seed damping does not give its e = 0.5 (e = 0.366
    with the pair's effective mass m/2), and its seed-tray e = 0.5 holds only with ~8 steps per
    contact."""
    out, _ = tiny_run
    verdicts = {f["topic"]: f["verdict"] for f in json.loads((out / "findings.json").read_text())}
    assert verdicts["threshold against e"] == "agrees"
    assert verdicts["threshold against μ"] == "agrees"
    assert verdicts["seed–seed restitution"] == "differs"
    assert verdicts["seed–tray restitution and the step"] == "partly"


def _images(html_text: str) -> list[str]:
    return re.findall(r"<img[^>]*\ssrc=\"([^\"]*)\"", html_text)


def test_report_is_self_contained_and_every_image_is_a_png(tiny_run):
    out, _ = tiny_run
    text = (out / "report.html").read_text()
    srcs = _images(text)
    assert len(srcs) >= 8  # Figs. 3, 4, 5-6, bifurcation, 7-8, series, spectra, sweeps, 9
    for src in srcs:
        assert src.startswith("data:image/png;base64,"), src[:60]
        raw = base64.b64decode(src.split(",", 1)[1], validate=True)
        assert raw[:8] == PNG_SIGNATURE
    # nothing fetched from anywhere: no scripts, style sheets, frames or remote references
    assert not re.search(r"<(script|link|iframe)\b", text)
    assert not re.search(r"(src|href)=\"(?!data:)", text)
    for heading in (
        "The paper against this run",
        "Figs. 3–6",
        "Figs. 7–8",
        "Fig. 9",
        "contact parameters",
        "Metering with the air from CFD",
    ):
        assert heading in text
    # the contact report's warnings are in it (the paper's seed-seed damping)
    assert "with the true effective mass m/2 it gives e = 0.366" in text


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")


PROBE = (
    "<script>window.addEventListener('load',()=>{const im=[...document.images];"
    "const bad=im.filter(i=>!(i.complete&&i.naturalWidth>0));"
    "document.body.setAttribute('data-images',im.length+':'+bad.length);});</script>"
)


def _render(browser: str, page: Path) -> tuple[int, int]:
    """(images, images that failed to load) as Chromium sees the page after its load event."""
    res = subprocess.run(
        [
            browser,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--virtual-time-budget=10000",
            "--dump-dom",
            page.as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    m = re.search(r'data-images="(\d+):(\d+)"', res.stdout)
    assert m, f"chromium did not render the page: {res.stderr[-1500:]}"
    return int(m.group(1)), int(m.group(2))


@pytest.mark.skipif(_chromium() is None, reason="Chromium is not installed (.ci/run installs Debian's chromium)")
def test_report_renders_in_headless_chromium_with_every_image(tiny_run, tmp_path):
    out, _ = tiny_run
    browser = _chromium()
    text = (out / "report.html").read_text()
    n_img = len(_images(text))
    page = tmp_path / "probe.html"  # the report plus a probe script; the report itself has none
    page.write_text(text.replace("</body>", PROBE + "</body>"))
    assert _render(browser, page) == (n_img, 0)
    # the probe can fail: a broken image is counted
    broken = text.replace("</body>", '<img src="data:image/png;base64,AAAA">' + PROBE + "</body>")
    page.write_text(broken)
    assert _render(browser, page) == (n_img + 1, 1)
    shot = tmp_path / "shot.png"
    subprocess.run(
        [
            browser,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            f"--screenshot={shot}",
            "--window-size=1200,1600",
            (out / "report.html").as_uri(),
        ],
        capture_output=True,
        timeout=120,
    )
    import matplotlib.image as mpimg

    pixels = mpimg.imread(shot)
    assert pixels.shape[0] == 1600 and np.std(pixels[..., :3]) > 0.05  # text and tables, not a blank page


def test_rerun_skips_every_finished_stage_and_another_plan_is_refused(tiny_run):
    out, _ = tiny_run
    before = (out / "impact" / "impact.csv").stat().st_mtime_ns
    res = reproduce(out, TINY_PLAN, workers=1)
    assert res.stages_run == [] and len(res.stages_skipped) == 7
    assert (out / "impact" / "impact.csv").stat().st_mtime_ns == before  # nothing recomputed
    with pytest.raises(ReproduceError, match="another plan"):
        reproduce(out, QUICK)


def test_documented_plans_validate_and_the_quick_one_is_cheaper():
    assert len(stage_cases(QUICK)) < len(stage_cases(FULL))
    assert estimate_seconds(QUICK, cores=2) < estimate_seconds(FULL, cores=2)
    assert estimate_seconds(QUICK, cores=2) < estimate_seconds(QUICK, cores=1)
    with pytest.raises(ReproduceError, match=r"(?s)stage transient, case \(base\): .*suction.holes"):
        stage_cases(QUICK, None, ["suction.holes=0"])


# ---------------------------------------------------------------- findings on hand-built results


def _write_sweep(folder: Path, rows: list[dict]) -> None:
    folder.mkdir(parents=True)
    with open(folder / "results.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def _metering_row(f, p, lo, hi, holes=100):
    return {
        "case": f"c{f}",
        "vibration.frequency": f,
        "status": "complete",
        "pass_index": p,
        "pass_index_lo": lo,
        "pass_index_hi": hi,
        "holes_scored": holes,
    }


def _verdict(out, topic):
    return next(f for f in findings(out, QUICK) if f.topic == topic).verdict


def test_metering_verdicts_follow_the_numbers(tmp_path):
    good = tmp_path / "good"
    _write_sweep(
        good / "metering",
        [
            _metering_row(10, 0.80, 0.7, 0.88),
            _metering_row(10.5, 0.97, 0.92, 0.99),
            _metering_row(12, 0.85, 0.77, 0.91),
            _metering_row(14, 0.7, 0.6, 0.79),
        ],
    )
    assert _verdict(good, "pass index against frequency") == "agrees"
    flat = tmp_path / "flat"
    _write_sweep(
        flat / "metering",
        [_metering_row(10, 0.5, 0.4, 0.6), _metering_row(12, 0.45, 0.35, 0.55), _metering_row(14, 0.4, 0.3, 0.5)],
    )
    assert _verdict(flat, "pass index against frequency") == "differs"
    assert _verdict(tmp_path / "none", "pass index against frequency") == "not run"


def test_frequency_and_layer_verdicts_use_the_trend(tmp_path):
    def rows(key, xs, h0):
        return [
            {"case": f"c{x}", key: x, "status": "complete", "H0": h, "G0": 0.005, "kv": 1 + x / 10, "h_s": 3 + x / 1000}
            for x, h in zip(xs, h0)
        ]

    _write_sweep(tmp_path / "up" / "frequency", rows("vibration.frequency", [10, 12, 14], [1.0, 1.2, 1.5]))
    _write_sweep(tmp_path / "down" / "frequency", rows("vibration.frequency", [10, 12, 14], [1.5, 1.2, 1.0]))
    assert _verdict(tmp_path / "up", "expansion against frequency") == "agrees"
    assert _verdict(tmp_path / "down", "expansion against frequency") == "differs"
    _write_sweep(tmp_path / "thin" / "layers", rows("bed.seeds", [400, 800, 1200], [1.3, 1.1, 1.05]))
    assert _verdict(tmp_path / "thin", "layer thickness") == "agrees"
