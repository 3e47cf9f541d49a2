"""``report.md``: every figure of a report beside its numbers and the paper's.

:func:`report_markdown` turns a report summary (the dict that ``summary.json`` holds, see
:func:`mcsflow.plotting.report.write_report`) into Markdown: a "beside the paper" table with the
signed difference of every quantity the paper prints, then one section per figure (Fig 5
stress-strain, eq 22 crack growth, Fig 6 force chains, Fig 8 Mw histogram and the b-value,
Fig 7 cloud maps) with the figure and, right below it, its numbers next to the paper's. The
paper's values come from :mod:`mcsflow.analysis.reference` (the paper's section 4). Missing
numbers (no events, a failed fit: ``None`` in the summary) print as "n/a", never as a number.

Differences: relative for Table 3 ((run - paper) / paper against the paper's numerical model),
in Mw units for magnitudes (run - paper), and for the most likely bin the shift of its centre.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from mcsflow.analysis import reference

#: Paper's figure for each report figure stem.
FIGURE_TITLES: dict[str, str] = {
    "stress_strain": "Fig 5: axial stress and cumulative cracks against axial strain",
    "crack_growth": "Eq 22: cumulative cracks against time step, fitted law",
    "force_chains": "Fig 6: contact force chains",
    "mw_histogram": "Fig 8: probability of Mw with the Gaussian fit",
    "gutenberg_richter": "Gutenberg-Richter: log10 N(>= Mw) (not in the paper)",
    "mw_cloud": "Fig 7: Mw cloud map",
}


def _num(v: Any) -> float | None:
    """A finite float, or None (missing, NaN, not a number)."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return None
    return float(v) if math.isfinite(v) else None


def fmt(v: Any, scale: float = 1.0, digits: int = 3, unit: str = "") -> str:
    """``v * scale`` to ``digits`` significant digits with ``unit``; "n/a" if not a number."""
    x = _num(v)
    if x is None:
        return "n/a"
    text = f"{x * scale:.{digits}g}"
    return f"{text} {unit}" if unit else text


def fixed(v: Any, decimals: int = 2) -> str:
    """``v`` with a fixed number of decimals (magnitudes, R²); "n/a" if not a number."""
    x = _num(v)
    return "n/a" if x is None else f"{x:.{decimals}f}"


def rel_diff(run: Any, paper: Any) -> str:
    """Signed relative difference (run - paper) / paper in per cent, e.g. "-15.6 %"."""
    r, p = _num(run), _num(paper)
    if r is None or p is None or p == 0:
        return "n/a"
    return f"{100.0 * (r - p) / p:+.1f} %"


def abs_diff(run: Any, paper: Any, decimals: int = 2) -> str:
    """Signed difference run - paper (magnitudes), e.g. "-0.20"."""
    r, p = _num(run), _num(paper)
    return "n/a" if r is None or p is None else f"{r - p:+.{decimals}f}"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out


def _figure(figures: set[str], name: str, title: str, figure_dir: str) -> list[str]:
    if name not in figures:
        return [f"*{title}: no figure (`{name}` was not written; see the notes)*", ""]
    path = f"{figure_dir.rstrip('/')}/{name}" if figure_dir not in ("", ".") else name
    return [f"![{title}]({path})", ""]


def beside_paper(s: Mapping[str, Any]) -> list[tuple[str, str, str, str]]:
    """Rows (quantity, this run, paper, difference) of every number the paper prints."""
    t = s.get("table3", {})
    t3 = reference.TABLE3
    rows: list[tuple[str, str, str, str]] = [
        (
            "σ_p, peak stress (Table 3)",
            fmt(t.get("peak_stress"), 1e-6, 3, "MPa"),
            f"{t3['peak_stress']['numerical'] / 1e6:.2f} MPa "
            f"(physical {t3['peak_stress']['physical'] / 1e6:.2f})",
            _vs_numerical(t, "peak_stress", "peak_stress"),
        ),
        (
            "E, secant at 50 % σ_p (Table 3)",
            fmt(t.get("modulus_secant"), 1e-9, 3, "GPa"),
            f"{t3['modulus']['numerical'] / 1e9:.2f} GPa "
            f"(physical {t3['modulus']['physical'] / 1e9:.2f})",
            _vs_numerical(t, "modulus_secant", "modulus"),
        ),
        (
            "ε_p, peak strain (Table 3)",
            fmt(t.get("peak_strain"), 1e3, 3, "‰"),
            f"{t3['peak_strain']['numerical'] * 1e3:.1f} ‰ "
            f"(physical {t3['peak_strain']['physical'] * 1e3:.1f})",
            _vs_numerical(t, "peak_strain", "peak_strain"),
        ),
    ]
    c = s.get("cracks", {})
    ten, she = c.get("tensile"), c.get("shear")
    if isinstance(ten, int) and isinstance(she, int) and ten + she > 0:
        share = f"{ten} tensile + {she} shear ({100.0 * ten / (ten + she):.0f} % tensile)"
    else:
        share = f"{ten} tensile + {she} shear"
    rows.append(("cracks (failure mode)", share, "combined tension-shear (no counts)", "-"))
    g = s.get("crack_growth", {})
    eq = reference.EQ22
    rows.append(
        (
            "eq 22 fit R²",
            fixed(g.get("r2"), 3),
            f"{eq['r2']:.3f}",
            abs_diff(g.get("r2"), eq["r2"], 3),
        )
    )
    rows.append(
        (
            "eq 22 growth scale d",
            fmt(g.get("d"), 1, 4, "steps"),
            f"{eq['d']:.6g} steps (PFC's own time step)",
            "ratio " + fmt(_ratio(g.get("d"), eq["d"]), 1, 3),
        )
    )
    m = s.get("mw")
    paper_mw = reference.MW
    if m is not None:
        lo, hi = m.get("mw_min"), m.get("mw_max")
        rows.append(
            (
                "Mw range (Fig 7)",
                f"{fixed(lo)} … {fixed(hi)} ({m.get('n', 0)} events)",
                f"{paper_mw['range_low']:.1f} … {paper_mw['range_high']:.1f}",
                f"low end {abs_diff(lo, paper_mw['range_low'])}, "
                f"high end {abs_diff(hi, paper_mw['range_high'])}",
            )
        )
        ml, mh = m.get("mode_low"), m.get("mode_high")
        centre = None if _num(ml) is None or _num(mh) is None else 0.5 * (ml + mh)
        paper_centre = 0.5 * (paper_mw["most_likely_low"] + paper_mw["most_likely_high"])
        rows.append(
            (
                "most likely Mw bin (Fig 8)",
                f"{fixed(ml)} … {fixed(mh)}",
                f"{paper_mw['most_likely_low']:.1f} … {paper_mw['most_likely_high']:.1f}",
                f"centre {abs_diff(centre, paper_centre)}",
            )
        )
        rows.append(
            (
                "Gaussian fit of Mw (Fig 8)",
                f"μ {fixed(m.get('mu'))}, σ {fixed(m.get('sigma'))}, R² {fixed(m.get('r2'), 3)}",
                f"Gaussian; μ not printed (most likely bin centre {paper_centre:.1f})",
                f"μ {abs_diff(m.get('mu'), paper_centre)} from that centre",
            )
        )
    else:
        rows.append(("Mw (Figs 7-8)", "n/a (no events group)", "-", "-"))
    rows.extend(_force_rows(s))
    return rows


def _ratio(a: Any, b: Any) -> float | None:
    x, y = _num(a), _num(b)
    return None if x is None or y is None or y == 0 else x / y


def _force_rows(s: Mapping[str, Any]) -> list[tuple[str, str, str, str]]:
    forces = s.get("forces", {})
    paper = reference.FORCES
    rows = []
    if "A" in forces:
        a = forces["A"]
        rows.append(
            (
                "mean contact force at A, before cracking (Fig 6)",
                fmt(a.get("mean"), 1e-3, 3, "kN"),
                f"about {paper['before_cracking'] / 1e3:.1f} kN",
                rel_diff(a.get("mean"), paper["before_cracking"]),
            )
        )
    for name in ("D", "E"):
        if name in forces:
            f = forces[name]
            rows.append(
                (
                    f"contacts with 0.5-2.5 kN at {name}, unstable growth (Fig 6)",
                    fmt(f.get("share_band"), 100, 3, "%") + f", max {fmt(f.get('max'), 1e-3)} kN",
                    f"forces {paper['band_low'] / 1e3:.1f}-{paper['band_high'] / 1e3:.1f} kN",
                    "-",
                )
            )
    return rows


#: Table 3 rows of the stress-strain section: label, key in the summary's ``table3``, key in
#: ``reference.TABLE3``, scale to the unit, unit, paper numerical, paper physical
TABLE3_ROWS: tuple[tuple[str, str, str, float, str, str, str], ...] = (
    ("σ_p", "peak_stress", "peak_stress", 1e-6, "MPa", "4.80 MPa", "4.61 MPa"),
    ("E (secant at 50 % σ_p)", "modulus_secant", "modulus", 1e-9, "GPa", "1.42 GPa", "1.32 GPa"),
    ("E tangent (40-60 % σ_p)", "modulus_tangent", "modulus", 1e-9, "GPa", "-", "-"),
    ("σ_p / ε_p", "modulus_peak_secant", "modulus", 1e-9, "GPa", "1.42 GPa (4.80 / 3.4 ‰)", "-"),
    ("ε_p", "peak_strain", "peak_strain", 1e3, "‰", "3.4 ‰", "3.5 ‰"),
)


def _vs_numerical(t: Mapping[str, Any], key: str, ref: str) -> str:
    """:func:`rel_diff` of the run's ``t[key]`` against the paper's numerical ``TABLE3[ref]``."""
    return rel_diff(t.get(key), reference.TABLE3[ref]["numerical"])


def _section_stress_strain(s: Mapping[str, Any], figs: set[str], fdir: str) -> list[str]:
    t = s.get("table3", {})
    out = ["## Fig 5: stress-strain and Table 3", ""]
    out += _figure(figs, "stress_strain.png", FIGURE_TITLES["stress_strain"], fdir)
    out += _table(
        ("quantity", "this run", "paper numerical", "paper physical", "run vs numerical"),
        [
            (
                label,
                fmt(t.get(key), scale, 4, unit),
                numerical,
                physical,
                _vs_numerical(t, key, ref),
            )
            for label, key, ref, scale, unit, numerical, physical in TABLE3_ROWS
        ],
    )
    out.append("")
    pts = s.get("points", [])
    if pts:
        paper_pts = reference.MONITORING_STRAINS
        out.append("Monitoring points (paper: A-E at 1.0, 2.0, 3.0, 3.4, 3.6 ‰):")
        out.append("")
        out += _table(
            ("point", "target ε", "step", "ε", "σ", "snapshot"),
            [
                (
                    str(p.get("name")),
                    fmt(p.get("target_strain", paper_pts.get(str(p.get("name")))), 1e3, 3, "‰"),
                    str(p.get("step")),
                    fmt(p.get("strain"), 1e3, 3, "‰"),
                    fmt(p.get("stress"), 1e-6, 3, "MPa"),
                    "yes" if p.get("snapshot") else "no",
                )
                for p in pts
            ],
        )
        out.append("")
    return out


def _section_growth(s: Mapping[str, Any], figs: set[str], fdir: str) -> list[str]:
    g = s.get("crack_growth", {})
    eq = reference.EQ22
    c = s.get("cracks", {})
    out = ["## Eq 22: crack growth", ""]
    out += _figure(figs, "crack_growth.png", FIGURE_TITLES["crack_growth"], fdir)
    out += _table(
        ("parameter", "this run", "paper"),
        [
            ("a [cracks]", fmt(g.get("a"), 1, 4), f"{eq['a']}"),
            ("B = b exp(c/d) [cracks]", fmt(g.get("B"), 1, 4), f"{reference.EQ22_B:.4g}"),
            ("d [steps]", fmt(g.get("d"), 1, 5), f"{eq['d']}"),
            ("R²", fixed(g.get("r2"), 4), f"{eq['r2']}"),
            ("samples fitted", str(g.get("n_points")), "-"),
            ("status", str(g.get("status")), "-"),
            ("tensile / shear cracks", f"{c.get('tensile')} / {c.get('shear')}", "both modes"),
        ],
    )
    out += [
        "",
        "The law is fitted in its identifiable form y = a + B exp(x/d) (the printed "
        "y = a + b exp((x + c)/d) has b and c trading off). d counts this run's time steps, "
        "the paper's d counts PFC's: compare the R² and the shape, not d itself.",
        "",
    ]
    return out


def _section_forces(s: Mapping[str, Any], figs: set[str], fdir: str) -> list[str]:
    forces = s.get("forces", {})
    if not forces:
        return ["## Fig 6: force chains", "", "*No snapshots: no force chains.*", ""]
    paper = reference.FORCES
    out = [
        "## Fig 6: force chains",
        "",
        f"Paper: about {paper['before_cracking'] / 1e3:.1f} kN before cracking; "
        f"{paper['band_low'] / 1e3:.1f}-{paper['band_high'] / 1e3:.1f} kN in the unstable "
        "growth stage (forces per metre of thickness).",
        "",
    ]
    for name, f in forces.items():
        out += _figure(
            figs, f"force_chains_{name}.png", f"{FIGURE_TITLES['force_chains']} at {name}", fdir
        )
        out += _table(
            ("point", "loaded contacts", "mean", "p95", "max", "in 0.5-2.5 kN", "bonded"),
            [
                (
                    name,
                    str(f.get("n_contacts")),
                    fmt(f.get("mean"), 1e-3, 3, "kN"),
                    fmt(f.get("p95"), 1e-3, 3, "kN"),
                    fmt(f.get("max"), 1e-3, 3, "kN"),
                    fmt(f.get("share_band"), 100, 3, "%"),
                    fmt(f.get("share_bonded"), 100, 3, "%"),
                )
            ],
        )
        out.append("")
    return out


def _section_mw(s: Mapping[str, Any], figs: set[str], fdir: str) -> list[str]:
    m = s.get("mw")
    out = ["## Fig 8: Mw probability and the Gaussian fit", ""]
    if m is None:
        return [*out, f"*No AE statistics: {s.get('ae_status', 'no events group')}.*", ""]
    p = reference.MW
    out += _figure(figs, "mw_histogram.png", FIGURE_TITLES["mw_histogram"], fdir)
    out += _table(
        ("quantity", "this run", "paper"),
        [
            ("events", str(m.get("n")), "-"),
            (
                "Mw range",
                f"{fixed(m.get('mw_min'))} … {fixed(m.get('mw_max'))}",
                f"{p['range_low']} … {p['range_high']}",
            ),
            ("mean, std", f"{fixed(m.get('mean'))}, {fixed(m.get('std'))}", "-"),
            (
                "Gaussian μ, σ, R²",
                f"{fixed(m.get('mu'))}, {fixed(m.get('sigma'))}, {fixed(m.get('r2'), 3)}",
                "Gaussian (parameters not printed)",
            ),
            (
                "most likely bin",
                f"{fixed(m.get('mode_low'))} … {fixed(m.get('mode_high'))}",
                f"{p['most_likely_low']} … {p['most_likely_high']}",
            ),
            ("fit status", str(m.get("status")), "-"),
        ],
    )
    out.append("")
    gr = s.get("gutenberg_richter")
    if gr is not None:
        out += _figure(figs, "gutenberg_richter.png", FIGURE_TITLES["gutenberg_richter"], fdir)
        out += _table(
            ("b-value (Aki ML)", "b (least squares)", "Mc", "events ≥ Mc", "status"),
            [
                (
                    f"{fixed(gr.get('b'))} ± {fixed(gr.get('b_err'))}",
                    fixed(gr.get("b_lsq")),
                    fixed(gr.get("mc")),
                    str(gr.get("n_above")),
                    str(gr.get("status")),
                )
            ],
        )
        out.append("")
    return out


def _section_maps(s: Mapping[str, Any], figs: set[str], fdir: str) -> list[str]:
    cm = s.get("cloud_maps")
    if cm is None:
        return []
    p = reference.MW
    out = [
        "## Fig 7: Mw cloud maps",
        "",
        f"Paper: Mw between {p['range_low']} and {p['range_high']} at points B-E. Events up to "
        "each point's step, interpolated on a grid of "
        f"{cm.get('grid', ['?', '?'])[0]} × {cm.get('grid', ['?', '?'])[1]} cells.",
        "",
    ]
    methods = cm.get("method", [])
    for k, name in enumerate(cm.get("points", [])):
        n = cm.get("events", [0] * (k + 1))[k]
        if not n:
            out += [f"*{name}: no events yet.*", ""]
            continue
        out += _figure(figs, f"mw_cloud_{name}.png", f"{FIGURE_TITLES['mw_cloud']} at {name}", fdir)
        how = methods[k] if k < len(methods) else "?"
        out += [f"{name}: {n} events, {how} interpolation.", ""]
    return out


def report_markdown(
    summary: Mapping[str, Any],
    *,
    figure_dir: str = ".",
    title: str | None = None,
    run_info: Mapping[str, Any] | None = None,
    level: int = 1,
) -> str:
    """Markdown of a report summary (see the module docstring).

    Parameters
    ----------
    summary:
        The report summary (``summary.json``): ``table3``, ``cracks``, ``crack_growth``,
        ``points``, ``forces``, and when the run has events ``mw``, ``gutenberg_richter``,
        ``cloud_maps``; ``figures`` lists the PNG names written.
    figure_dir:
        Folder of the PNGs relative to where the Markdown file will be (``.``: beside it).
    title:
        First heading (default: "Report: <store>").
    run_info:
        Optional ``{label: value}`` rows printed under the title (study, scale, seed, ...).
    level:
        Heading level of the title (sections are one level below); 2 nests the report.
    """
    figs = set(summary.get("figures", []))
    hashes = "#" * level
    out = [f"{hashes} {title or 'Report: ' + str(summary.get('store', 'run'))}", ""]
    if run_info:
        out += _table(("", ""), [(str(k), str(v)) for k, v in run_info.items()])
        out.append("")
    out += [f"{hashes}# Beside the paper", ""]
    out += _table(("quantity", "this run", "paper", "difference"), beside_paper(summary))
    out += [
        "",
        "Differences: Table 3 relative to the paper's numerical model; magnitudes in Mw units "
        "(run − paper).",
        "",
    ]
    body: list[str] = []
    body += _section_stress_strain(summary, figs, figure_dir)
    body += _section_growth(summary, figs, figure_dir)
    body += _section_forces(summary, figs, figure_dir)
    body += _section_mw(summary, figs, figure_dir)
    body += _section_maps(summary, figs, figure_dir)
    notes = summary.get("notes") or []
    if notes:
        body += ["## Notes", "", *[f"- {n}" for n in notes], ""]
    if level > 1:
        body = [("#" * (level - 1)) + line if line.startswith("## ") else line for line in body]
    out += body
    return "\n".join(out).rstrip() + "\n"
