"""The reproduction's ``report.html``: one self-contained file (figures embedded as base64 PNG,
styles inline, no script, no server), built from what the stages left on disk."""

from __future__ import annotations

import base64
import html
import json
import time
from pathlib import Path

import numpy as np

from vibroseed.scenario import Scenario, dump_scenario
from vibroseed.studies.findings import Finding, num, read_rows
from vibroseed.studies.reproduce_plan import Plan

VERDICT_COLOURS = {"agrees": "#d9f2d9", "partly": "#fff2cc", "differs": "#f8d7da", "not run": "#e9ecef"}

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:.8em 0;font-size:.9em}
th,td{border:1px solid #bbb;padding:.3em .5em;vertical-align:top;text-align:left}
th{background:#f0f0f0}td.n{text-align:right;font-variant-numeric:tabular-nums}
img{max-width:100%;border:1px solid #ddd;margin:.5em 0}
.warn{background:#fff3cd;border-left:4px solid #e0a800;padding:.4em .8em;margin:.3em 0}
pre{background:#f6f8fa;padding:.8em;overflow-x:auto;font-size:.85em}
.small{color:#555;font-size:.9em}.tw{overflow-x:auto}
"""


def esc(x) -> str:
    return html.escape(str(x))


def img_tag(path: Path, alt: str) -> str:
    """An <img> with the PNG embedded as a data URI (empty when the file is missing)."""
    if not path.is_file():
        return ""
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (
        f'<figure><img alt="{esc(alt)}" src="data:image/png;base64,{data}"><figcaption class="small">'
        f"{esc(alt)}</figcaption></figure>"
    )


def fmt(x, digits: int = 4) -> str:
    v = num(x)
    if v != v:
        return esc(x if x not in (None, "") else "–")
    if v == 0 or 1e-3 <= abs(v) < 1e5:
        return f"{v:.{digits}g}"
    return f"{v:.3e}"


def table(rows: list[dict], columns: list[tuple[str, str]]) -> str:
    """An HTML table of ``rows`` with (key, heading) ``columns``; numbers right-aligned."""
    if not rows:
        return "<p class='small'>no rows</p>"
    head = "".join(f"<th>{esc(h)}</th>" for _, h in columns)
    body = []
    for r in rows:
        cells = []
        for k, _ in columns:
            v = r.get(k, "")
            cls = " class='n'" if num(v) == num(v) else ""
            cells.append(f"<td{cls}>{fmt(v)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<div class='tw'><table><tr>{head}</tr>{''.join(body)}</table></div>"


# ---------------------------------------------------------------- figures made for the report


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out: Path, name: str) -> Path:
    """Write a report figure to ``out/figures/name`` and close it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    path = out / "figures" / name
    path.parent.mkdir(exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def figure_transient(out: Path) -> Path | None:
    """Figs. 7–8: G and H against vibration periods from rest, the detected onset of the periodic
    state marked, the paper's 5–8 periods shaded."""
    folder = out / "transient"
    rows = [r for r in read_rows(folder / "results.csv") if r.get("status") == "complete"]
    if not rows:
        return None
    plt = _plt()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for i, r in enumerate(rows):
        sm = json.loads((folder / r["case"] / "summary.json").read_text())
        d = np.genfromtxt(folder / r["case"] / "series.csv", delimiter=",", names=True)
        per = d["t"] * sm["frequency"]
        col = f"C{i % 10}"
        lab = f"random seed {r.get('run.random_seed') or 1}"
        a1.plot(per, d["G"] * 1e3, lw=0.8, color=col, label=lab)
        a2.plot(per, d["H"], lw=0.8, color=col)
        if i == 0:
            a1.plot(per, d["tray_z"] * 1e3, lw=0.6, color="0.6", label="tray z")
        tp = sm.get("transient_periods")
        if tp is not None:
            for ax in (a1, a2):
                ax.axvline(tp, color=col, ls="--", lw=0.8)
    for ax in (a1, a2):
        ax.axvspan(5, 8, color="C2", alpha=0.12, label="paper: 5–8 periods" if ax is a1 else None)
        ax.grid(alpha=0.3)
    a1.set_ylabel("G [mm]")
    a2.set_ylabel("H")
    a2.set_xlabel("time since the vibration started [periods]")
    a1.set_title(
        "Figs. 7–8: centre of gravity G and volume expansion H from rest (dashed: periodic state detected)", fontsize=9
    )
    a1.legend(fontsize=7, loc="upper right")
    return _save(fig, out, "fig7_8_transient.png")


def _index_axes(ax, rows: list[dict], group_key: str, group_label) -> None:
    """Pass, multiple and miss index against frequency with their Wilson 95 % intervals, one
    set of curves per value of ``group_key`` (offset a little along the frequency so that the
    intervals of one frequency do not hide each other)."""
    groups = sorted({r.get(group_key, "") for r in rows}, key=str)
    styles = {"pass_index": ("o-", "pass"), "multiple_index": ("^--", "multiple"), "miss_index": ("s:", "miss")}
    for gi, g in enumerate(groups):
        sel = sorted([r for r in rows if r.get(group_key, "") == g], key=lambda r: num(r["vibration.frequency"]))
        f = np.array([num(r["vibration.frequency"]) for r in sel]) + 0.06 * (gi - 0.5 * (len(groups) - 1))
        for mi, (metric, (style, name)) in enumerate(styles.items()):
            y = np.array([num(r[metric]) for r in sel])
            lo = np.array([num(r.get(f"{metric}_lo")) for r in sel])
            hi = np.array([num(r.get(f"{metric}_hi")) for r in sel])
            ax.errorbar(
                f,
                y,
                yerr=np.vstack([np.maximum(0, y - lo), np.maximum(0, hi - y)]),
                fmt=style,
                color=f"C{mi + 3 * gi}",
                capsize=3,
                lw=1,
                ms=4,
                label=name + (f" ({group_label(g)})" if g != "" else ""),
            )


def _index_figure(out: Path, stage: str, group_key: str, group_label, title: str, name: str, paper: bool):
    """The indices of a metering stage's complete cases against frequency (:func:`_index_axes`),
    saved as ``name``; ``paper``: the paper's stated optimum drawn as a statement, not as data."""
    rows = [r for r in read_rows(out / stage / "results.csv") if r.get("status") == "complete"]
    if not rows:
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.8))
    _index_axes(ax, rows, group_key, group_label)
    freqs = [num(r["vibration.frequency"]) for r in rows]
    if max(freqs) - min(freqs) < 0.5:  # one operating point: room for the groups side by side
        ax.set_xlim(np.mean(freqs) - 0.5, np.mean(freqs) + 0.5)
    if paper:
        ax.plot([10.5], [0.96], "k*", ms=12, label="paper's statement: > 96 % at 10.5 Hz (3 kPa)")
    ax.set_xlabel("vibration frequency [Hz] (amplitude 4 mm)")
    ax.set_ylabel("index")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(title, fontsize=9)
    return _save(fig, out, name)


def figure_metering(out: Path) -> Path | None:
    """Fig. 9: pass, multiple and miss index against frequency with their Wilson 95 % intervals."""
    return _index_figure(
        out,
        "metering",
        "suction.vacuum",
        lambda v: f"{num(v) / 1000:g} kPa",
        "Fig. 9: metering quality against frequency (Wilson 95 % intervals)",
        "fig9_metering.png",
        True,
    )


#: the suction's air models as the report names them
AIR_MODEL_LABELS = {
    "law": "law, default coefficients",
    "law_fitted": "law fitted to CFD",
    "cfd_field": "fitted law + CFD field",
}


def figure_air_models(out: Path) -> Path | None:
    """The metering indices with each air model (``suction.air_model``) side by side."""
    return _index_figure(
        out,
        "air",
        "suction.air_model",
        lambda m: AIR_MODEL_LABELS.get(m, m),
        "Metering with the suction law, the law fitted to CFD and the CFD field (Wilson 95 %)",
        "air_models_metering.png",
        False,
    )


# ---------------------------------------------------------------- sections


def _findings_html(fnd: list[Finding]) -> str:
    rows = []
    for f in fnd:
        colour = VERDICT_COLOURS.get(f.verdict, "#fff")
        rows.append(
            f"<tr><td>{esc(f.topic)}</td><td>{esc(f.paper)}</td><td>{esc(f.run)}</td>"
            f"<td style='background:{colour}'><b>{esc(f.verdict)}</b></td><td>{esc(f.why)}</td></tr>"
        )
    counts = {v: sum(f.verdict == v for f in fnd) for v in VERDICT_COLOURS}
    summary = ", ".join(f"{n} {v}" for v, n in counts.items() if n)
    return (
        f"<p>{len(fnd)} statements of the paper tested: {esc(summary)}.</p><table><tr><th>topic</th>"
        "<th>the paper</th><th>this run</th><th>verdict</th><th>why they differ</th></tr>" + "".join(rows) + "</table>"
    )


def _contact_html(out: Path) -> str:
    f = out / "contact" / "contact.json"
    if not f.is_file():
        return "<p>not run</p>"
    data = json.loads(f.read_text())
    rows = []
    warnings = []
    for p in data["pairs"]:
        m = p.get("measured", {})
        rows.append(
            {
                "pair": p["pair"],
                "mass": p["mass_convention"],
                "kn": p["kn"],
                "cn": p["cn"],
                "kt": p["kt"],
                "ct": p["ct"],
                "mu": p["friction"],
                "e": p["restitution"],
                "e_m": p["restitution_whole_seed_mass"],
                "e_meas": m.get("restitution_mean"),
                "e_range": f"{fmt(m.get('restitution_min'))}–{fmt(m.get('restitution_max'))}" if m else "",
                "tc": p["contact_time"] * 1e6,
                "steps": p["steps_per_contact"],
                "adv": p["advised_timestep"] * 1e6,
            }
        )
        warnings += p["warnings"]
    cols = [
        ("pair", "pair"),
        ("mass", "mass in the oscillator"),
        ("kn", "kn [N/m]"),
        ("cn", "cn [N s/m]"),
        ("kt", "kt [N/m]"),
        ("ct", "ct [N s/m]"),
        ("mu", "friction"),
        ("e", "e (closed form)"),
        ("e_m", "e if M = m"),
        ("e_meas", "e measured at the step"),
        ("e_range", "measured range"),
        ("tc", "contact time [µs]"),
        ("steps", "steps per contact"),
        ("adv", "advised step [µs]"),
    ]
    clamp = "clamped at zero (no pull)" if data["clamp_normal_force"] else "as written in eq. 1 (may pull at the end)"
    return (
        f"<p>Normal force {esc(clamp)}; damping mass convention <code>{esc(data['damping_mass'])}</code>.</p>"
        + table(rows, cols)
        + "".join(f"<div class='warn'>warning: {esc(w)}</div>" for w in warnings)
    )


def _impact_html(out: Path) -> str:
    d = out / "impact"
    if not (d / "impact.csv").is_file():
        return "<p>not run</p>"
    rows = read_rows(d / "impact.csv")
    sel = rows[:: max(1, len(rows) // 16)]
    cols = [
        (k, k)
        for k in (
            "kv",
            "frequency",
            "v_after_theory",
            "phase_theory_deg",
            "period_theory",
            "v_after_event",
            "phase_event_deg",
            "period_event",
            "v_after_dem",
            "phase_dem_deg",
            "period_dem",
        )
        if k in rows[0]
    ]
    thr_e = read_rows(d / "threshold_vs_restitution.csv")
    thr_mu = read_rows(d / "threshold_vs_mass_ratio.csv")
    return (
        "<p>One seed on the tray at 4 mm, Kv varied by frequency; e = 0.5, μ = 0 unless stated. "
        "Theory: the closed-form period-1 orbit; event: the exact event-driven map (impacts solved "
        "exactly, Newton's restitution law).</p>"
        + img_tag(d / "fig3_velocity_vs_kv.png", "Fig. 3: takeoff velocity after impact against Kv")
        + img_tag(d / "fig4_phase_vs_kv.png", "Fig. 4: impact phase against Kv")
        + img_tag(d / "fig5_6_thresholds.png", "Figs. 5–6: Kv for periodic collision against e and μ")
        + img_tag(d / "bifurcation.png", "Bifurcation diagram: impact phases against Kv (event map)")
        + "<h3>Numbers (every few Kv)</h3>"
        + table(sel, cols)
        + "<h3>Thresholds against e</h3>"
        + table(thr_e, [(k, k) for k in thr_e[0]] if thr_e else [])
        + "<h3>Thresholds against μ</h3>"
        + table(thr_mu, [(k, k) for k in thr_mu[0]] if thr_mu else [])
    )


SWEEP_COLUMNS = [
    ("kv", "Kv"),
    ("n_seeds", "seeds"),
    ("h_s", "h_s"),
    ("G0", "G0 [m]"),
    ("H0", "H0"),
    ("G_f", "G at f [m]"),
    ("H_f", "H at f"),
    ("H_2f", "H at 2f"),
    ("H_f/2", "H at f/2"),
    ("transient_periods", "transient periods"),
    ("regime", "regime"),
    ("bed_takeoff_phase_deg", "takeoff phase [deg]"),
    ("inelastic_takeoff_phase_deg", "inelastic takeoff [deg]"),
    ("wall_time_s", "wall [s]"),
]
METER_COLUMNS = [
    ("kv", "Kv"),
    ("holes_scored", "holes"),
    ("pass_index", "pass"),
    ("pass_index_lo", "pass lo"),
    ("pass_index_hi", "pass hi"),
    ("multiple_index", "multiple"),
    ("miss_index", "miss"),
    ("G0", "G0 [m]"),
    ("H0", "H0"),
    ("wall_time_s", "wall [s]"),
]


def _sweep_html(out: Path, name: str, figures: list[tuple[Path, str]], columns) -> str:
    d = out / name
    rows = read_rows(d / "results.csv")
    if not rows:
        return "<p>not run</p>"
    spec = json.loads((d / "sweep.json").read_text())
    varied = [k for k in rows[0] if "." in k]
    cols = [(k, k) for k in varied] + [("status", "status")] + [c for c in columns if c[0] in rows[0]]
    pending = [r for r in rows if r["status"] != "complete"]
    head = (
        f"<p class='small'>{len(rows)} cases through the sweep engine (<code>vibroseed sweep --command "
        f"{esc(spec['command'])} "
        + " ".join(f"--vary {esc(v)}" for v in spec["vary"])
        + (f" --seeds {spec['seeds']}" if spec["seeds"] > 1 else "")
        + "".join(f" --set {esc(x)}" for x in spec["set"])
        + "</code>); folder "
        f"<code>{esc(name)}/</code>.</p>"
    )
    if pending:
        head += f"<div class='warn'>{len(pending)} cases are not complete (run the command again to resume).</div>"
    figs = "".join(img_tag(f, cap) for f, cap in figures)
    return head + figs + table(rows, cols)


def _warnings(out: Path, plan: Plan) -> list[str]:
    seen: dict[str, int] = {}
    for st in plan.sweeps:
        for r in read_rows(out / st.name / "results.csv"):
            f = out / st.name / r["case"] / "summary.json"
            if f.is_file():
                for w in json.loads(f.read_text()).get("warnings", []):
                    seen[w] = seen.get(w, 0) + 1
    return [f"{w} ({n} case{'s' if n > 1 else ''})" for w, n in seen.items()]


def write_report(out: Path, plan: Plan, fnd: list[Finding], s: Scenario, timing: dict) -> Path:
    """Write ``out/report.html`` from the stage outputs; returns its path."""
    from vibroseed import __version__

    out = Path(out)
    fig78 = figure_transient(out)
    fig9 = figure_metering(out)
    tr = out / "transient"
    tr_rows = [r for r in read_rows(tr / "results.csv") if r.get("status") == "complete"]
    tr_figs = [(fig78, "Figs. 7–8: G and H from rest")] if fig78 else []
    if tr_rows:
        tr_figs += [
            (tr / tr_rows[0]["case"] / "series.png", "G(t), H(t), the analysed window shaded (first case)"),
            (tr / tr_rows[0]["case"] / "spectra.png", "Spectra of G and H over the analysed window"),
        ]
    freq_figs = [
        (out / "frequency" / f, cap)
        for f, cap in (
            ("G0_vs_frequency.png", "G0 against frequency"),
            ("H0_vs_frequency.png", "H0 against frequency"),
            ("H_f_vs_frequency.png", "H's first harmonic against frequency"),
            ("transient_periods_vs_frequency.png", "periods to the periodic state"),
            ("bed_takeoff_phase_deg_vs_frequency.png", "the bed's takeoff phase"),
            ("transients.png", "transients from rest"),
        )
    ]
    layer_figs = [
        (out / "layers" / f, cap)
        for f, cap in (
            ("H0_vs_seeds.png", "H0 against the number of seeds"),
            ("G0_vs_seeds.png", "G0 against the number of seeds"),
        )
    ]
    meter_figs = [(fig9, "Fig. 9: pass, multiple and miss index against frequency")] if fig9 else []
    fig_air = figure_air_models(out)
    air_figs = [(fig_air, "pass, multiple and miss index with each air model")] if fig_air else []
    total = sum(timing.values())
    warn = _warnings(out, plan)
    parts = [
        f"<h1>vibroseed {esc(__version__)}: reproduction of the paper ({esc(plan.mode)} plan)</h1>",
        "<p>“Analysis of the Population Collision Process of Seeder Based on Linear Viscoelastic Model”: "
        "every analysis of the paper run with vibroseed's built-in scenario. Nothing is tuned towards the "
        "paper's figures; where the run differs, the table says so and why.</p>",
        f"<p class='small'>Written {esc(time.strftime('%Y-%m-%d %H:%M:%S'))}; compute time of the stages "
        f"{total / 60:.1f} min ({', '.join(f'{k} {v:.0f} s' for k, v in timing.items())}).</p>",
        "<ul>" + "".join(f"<li>{esc(n)}</li>" for n in plan.notes) + "</ul>",
        "<h2>The paper against this run</h2>",
        _findings_html(fnd),
        "<h2>Scenario and contact parameters</h2>",
        _contact_html(out),
        "<details><summary>resolved scenario (TOML)</summary><pre>" + esc(dump_scenario(s)) + "</pre></details>",
        "<h2>Single seed: Figs. 3–6</h2>",
        _impact_html(out),
        "<h2>Transient from rest: Figs. 7–8</h2>",
        _sweep_html(out, "transient", tr_figs, SWEEP_COLUMNS),
        "<h2>G0 and H0 against frequency</h2>",
        _sweep_html(out, "frequency", freq_figs, SWEEP_COLUMNS),
        "<h2>Layer thickness</h2>",
        _sweep_html(out, "layers", layer_figs, SWEEP_COLUMNS),
        "<h2>Metering: Fig. 9</h2>",
        _sweep_html(out, "metering", meter_figs, METER_COLUMNS),
        "<h2>Metering with the air from CFD</h2>",
        "<p class='small'>The suction law with its default coefficients, with the coefficients fitted to "
        'OpenFOAM runs of the paper\'s hole (<code>suction.air_model = "law_fitted"</code>), and with those and '
        'the CFD field of the open hole for the drag (<code>"cfd_field"</code>); the CFD run is vibroseed\'s '
        'reference run of the paper\'s hole (<code>suction.airflow_file = "builtin"</code>, '
        "<code>vibroseed airflow</code>).</p>",
        _sweep_html(out, "air", air_figs, METER_COLUMNS),
        "<h2>Warnings of the runs</h2>",
        "".join(f"<div class='warn'>{esc(w)}</div>" for w in warn) or "<p>none</p>",
    ]
    doc = (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>vibroseed reproduction</title>"
        f"<style>{CSS}</style></head><body>" + "\n".join(parts) + "</body></html>\n"
    )
    path = out / "report.html"
    tmp = path.with_suffix(".html.tmp")
    tmp.write_text(doc, encoding="utf-8")
    tmp.replace(path)
    return path
