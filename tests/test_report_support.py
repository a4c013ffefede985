"""A small, hand-made report data set (no pipeline involved) shared by the report tests.

The insertion loss mimics the shape Hou et al. report (Section 3.3: amplification below 40 Hz,
≈ +15 dB in 40–125 Hz, a few dB above), on IEC 61260-1 base-10 bands computed here from the
standard's formula (fm = 1000·G^(x/3), G = 10^(3/10), edges fm·G^(±1/6)). Nothing in it comes
from dropkit's own output, so tests that compare the PDF with it check the template and renderer.
"""

from __future__ import annotations

import tomllib

import numpy as np

from dropkit.plot import _figures as fg
from dropkit.report import _criteria as crit
from dropkit.report import _data as rd

G = 10 ** (3 / 10)
#: nominal labels 4 … 630 Hz (IEC 61260-1 Annex E), x = -24 … 8
NOMINAL = [4, 5, 6.3, 8, 10, 12.5, 16, 20, 25, 31.5, 40, 50, 63, 80, 100, 125, 160, 200,
           250, 315, 400, 500, 630]
X = np.arange(-24, -24 + len(NOMINAL))
CENTRE = 1000.0 * G ** (X / 3)
POSITIONS = ("rail", "sleeper", "ballast")


def il_dict(shift_db: float = 0.0, *, spread_db: float = 2.0, seed: int = 1) -> dict:
    """An ``InsertionLoss.to_dict()``-shaped dict (the fields ``dropkit il --json`` promises)."""
    rng = np.random.default_rng(seed)
    fc = CENTRE
    positions = {}
    for k, pos in enumerate(POSITIONS):
        base = np.where(fc < 40, -5.0 - 5 * k, np.where(fc <= 125, 15.0 + k, 3.5))
        il = np.round(base + shift_db + rng.normal(0, 0.8, fc.size), 3)
        half = spread_db + 0.5 * (fc < 10)
        positions[pos] = {
            "il_db": il.tolist(),
            "low_db": np.round(il - half, 3).tolist(),
            "high_db": np.round(il + half, 3).tolist(),
            "reliable": (fc >= 6).tolist(),
        }
    return {
        "bands": [
            {"nominal_hz": n, "centre_hz": c, "lower_hz": c * G ** (-1 / 6),
             "upper_hz": c * G ** (1 / 6)}
            for n, c in zip(NOMINAL, fc, strict=True)
        ],
        "positions": positions,
        "n_drops": {"nomat": 5, "mat": 5},
    }


CRITERIA_TOML = """
[[criteria]]
id = "IL-mid"
kind = "min_il"
position = "all"
band_min_hz = 50
band_max_hz = 100
limit_db = 10
statistic = "mean"

[[criteria]]
id = "AGR"
kind = "max_abs_difference"
position = "all"
band_min_hz = 10
band_max_hz = 200
limit_db = 6
"""


def figures() -> dict[str, bytes]:
    """Small synthetic figures: a decaying 50 Hz + 1 kHz impact response, a PSD, levels, IL."""
    t = np.arange(0, 0.05, 1e-4)
    y = 2900 * np.exp(-t / 0.004) * np.sin(2 * np.pi * 1000 * t) + 300 * np.exp(
        -t / 0.02) * np.sin(2 * np.pi * 50 * t)
    tp = [fg.TimePanel(p, fg.Trace(t, y / (1 + 10 * k)), fg.Trace(t, 0.8 * y / (1 + 10 * k)))
          for k, p in enumerate(POSITIONS)]
    f = np.linspace(0, 2000, 401)
    psd = 1.0 / (1 + ((f - 50) / 20) ** 2) + 1e-3
    pp = [fg.PsdPanel(p, f, psd, psd * 0.1) for p in POSITIONS]
    m = il_dict()
    lp = [fg.LevelsPanel(p, CENTRE, 120 - 0 * CENTRE, 120 - np.array(m["positions"][p]["il_db"]))
          for p in POSITIONS]
    pr = il_dict(2.0, seed=2)
    ip = [fg.IlPanel(p, CENTRE[:-1], CENTRE[:-1] * G ** (-1 / 6), CENTRE[:-1] * G ** (1 / 6),
                     np.array(m["positions"][p]["il_db"][:-1]),
                     np.array(m["positions"][p]["low_db"][:-1]),
                     np.array(m["positions"][p]["high_db"][:-1]),
                     np.array(m["positions"][p]["reliable"][:-1]),
                     np.array(pr["positions"][p]["il_db"][:-1])) for p in POSITIONS]
    return {
        "time.svg": fg.time_history_figure(tp, reference_label="nomat", treated_label="mat"),
        "psd.svg": fg.psd_figure(pp, reference_label="nomat", treated_label="mat"),
        "levels.svg": fg.levels_figure(lp, reference_label="nomat", treated_label="mat"),
        "il.svg": fg.il_figure(ip, fmax_hz=600.0, interval_label="95 % interval"),
    }


def template_data(*, with_criteria: bool = True, fmax_hz: float = 600.0) -> dict:
    """The full template data for the hand-made campaign (measured, predicted, criteria)."""
    measured = il_dict()
    predicted = il_dict(2.0, seed=2)
    cset = None
    if with_criteria:
        cset = crit.parse_criteria(tomllib.loads(CRITERIA_TOML)["criteria"],
                                   source="criteria file test.toml", fmax_hz=fmax_hz)
    assessment = crit.evaluate(cset, measured=measured, predicted=predicted)
    il = rd.il_results(measured, predicted, fmax_hz=fmax_hz, interval_label="95 % interval")
    meta = rd.ReportMeta(
        title="Ballast mat insertion loss — wheelset drop test",
        subtitle="Measured and predicted insertion loss, 0–600 Hz",
        number="DK-2026-017", revision="B", status="draft", issue_date="2026-03-20",
        site="Test line km 12.4", test_dates=("2026-03-11", "2026-03-12"),
        campaign_id="site-2026-03", laboratory="Example Vibration Laboratory", client=None,
    )
    sec = {"nomat": "ballasted track without mat", "mat": "ballasted track with ballast mat"}
    return {
        "schema_version": rd.SCHEMA_VERSION,
        "report": meta.to_dict(),
        "summary": rd.summary(assessment),
        "test_object": {
            "site": meta.site,
            "description": "Ballasted track, CHN60 rail, type III concrete sleepers",
            "reference": {"section": "nomat", "label": sec["nomat"], "has_mat": False,
                          "n_drops": 5},
            "treated": {"section": "mat", "label": sec["mat"], "has_mat": True, "n_drops": 5},
            "extras": [{"key": "operator", "value": "A. Tester"}],
        },
        "procedure": {
            "wheelset_mass_kg": 1200.0, "drop_height_mm": 25.0,
            "drops_per_section": [{"section": "nomat", "n_drops": 5},
                                  {"section": "mat", "n_drops": 5}],
            "positions": list(POSITIONS),
            "window": "0.05 s pre-trigger + 1.0 s from the first impact onset, DC removed",
            "bands": "IEC 61260-1:2014 one-third-octave, base 10, FFT band summation",
            "levels": "energy level L_E, dB re 1e-6 m/s²",
            "averaging": "energy mean over drops",
            "il_formula": "IL = L_reference − L_treated (positive = reduction)",
            "interval": "95 % interval, bootstrap over drops",
            "reliability": "bands with SNR < 10 dB are unreliable (greyed)",
            "deviations": [],
        },
        "instrumentation": {
            "channels": [
                {"section": s, "name": f"ch{k + 1}", "position": p, "quantity": "acceleration",
                 "unit_in": "g", "sensor_range_g": [1000.0, 100.0, None][k], "fs_hz": 10000.0,
                 "n_recordings": 5, "model": ["PCB 350D02", "PCB 393B04", None][k],
                 "serial": [f"LW{k + 101}", None, None][k], "sensitivity": ["0.05 mV/g", None,
                                                                          None][k],
                 "calibration_date": ["2026-01-10", None, None][k]}
                for s in ("nomat", "mat") for k, p in enumerate(POSITIONS)
            ],
            "daq": {"model": "Example DAQ 8", "serial": None,
                    "settings": [{"key": "anti alias filter", "value": "4 kHz"}]},
            "notes": [],
        },
        "quality": {
            "clipped": [], "salvaged": [], "excluded": [
                {"section": "mat", "drop": 6, "recording": "mat-0006", "reason": "double drop"}],
            "unit_assumed": [{"section": "mat", "drop": 2, "recording": "mat-0002",
                              "channel": "ch3", "position": "ballast", "unit_in": "m/s^2"}],
            "snr_threshold_db": 10.0,
            "snr": [{"position": p, "section": s, "min_snr_db": 3.5,
                     "unreliable_nominal_hz": [4, 5], "unresolved_nominal_hz": [4],
                     "pre_trigger_needed_s": 2.3,
                     "reason": "4 Hz: SNR unknown (≥ 2.3 s would resolve it); 5 Hz: SNR below "
                               "10 dB"} for p in POSITIONS for s in sec],
            "repeatability_threshold_db": 3.0,
            "repeatability": [{"section": s, "drop": d, "recording": f"{s}-{d:04d}",
                               "deviation_db": 0.1 * d, "flagged": False}
                              for s in sec for d in range(1, 6)],
        },
        "results": {
            "figures": {k: {"file": f"figures/{k}.svg", "caption": f"Figure {k}."}
                        for k in ("time", "psd", "levels", "il")},
            "peaks": [{"position": p,
                       "reference": {"first_m_s2": 2960.3 / (1 + 10 * k),
                                     "second_m_s2": 1644.2 / (1 + 10 * k), "ratio": 1.80},
                       "treated": {"first_m_s2": 2919.0 / (1 + 10 * k),
                                   "second_m_s2": 1281.8 / (1 + 10 * k), "ratio": 2.28}}
                      for k, p in enumerate(POSITIONS)],
            "levels": {
                "kind": "energy level", "nominal_hz": NOMINAL[:-1],
                "rows": [{"position": p, "section": s,
                          "level_db": [100.0 + i for i in range(len(NOMINAL) - 1)],
                          "reliable": [i > 2 for i in range(len(NOMINAL) - 1)]}
                         for p in POSITIONS for s in sec],
            },
            "predicted_source": "simulated by dropkit with the shipped parameter set",
            "il": il,
        },
        "agreement": rd.agreement(il, cset, predicted_available=True, assessment=assessment),
        "calibration": None,
        "sensitivity": None,
        "model": {
            "simulated_here": True,
            "source": "The prediction was simulated for this report (no predicted sections given).",
            "sections": {"reference": "sim-nomat", "treated": "sim-mat"},
            "params": [{"name": "rail.E_pa", "value": 2.059e11, "unit": "Pa"},
                       {"name": "wheel.mass_kg", "value": 600.0, "unit": "kg"}],
            "params_sha256": "0" * 64, "n_modes": 800, "dt_s": 2e-5,
            "receptance_peaks_hz": [52.0, 150.1, 1075.0],
            "paper_peaks_hz": [51.7, 149.3, 1570.8],
            "validation": "Receptance verified against the direct FE solution.",
        },
        "provenance": {
            "inputs": [{"path": f"sample_data/{s}_drop{d}.csv", "sha256": f"{d:064x}",
                        "section": s, "drop": d} for s in sec for d in range(1, 3)],
            "dropkit_version": "0.1.0", "git_commit": None, "python": "3.11",
            "dependencies": [{"name": "numpy", "version": "2"}],
            "command": "dropkit report --out x.pdf", "store": "demo-store",
            "generated": "2026-03-20",
        },
        "signoff": rd.signoff(prepared="A. Engineer", checked=None, approved=None),
    }


# -- reading the PDF back (pypdf) ---------------------------------------------------------------
def pdf_pages(path) -> list[str]:  # noqa: ANN001
    """Text of every page (pypdf); typographic minus → "-", no-break space → " "."""
    import pypdf

    pages = pypdf.PdfReader(path).pages
    return [p.extract_text().replace("\u2212", "-").replace("\xa0", " ") for p in pages]


def parse_il_tables(pages: list[str]) -> dict[str, list[list[float]]]:
    """Rows ``[nominal, centre, il, low, high, predicted, difference]`` of each position's IL
    band table, found after its caption "Insertion loss, <position>:" (tables may span pages)."""
    import re

    out: dict[str, list[list[float]]] = {}
    current = None
    num = r"-?\d+(?:\.\d+)?"
    row = re.compile(rf"^({num}) ({num}) ({num}) ({num}) … ({num}) ({num}|–) ({num}|–)$")
    for line in "\n".join(pages).splitlines():
        m = re.match(r"Table \d+: Insertion loss, (\w+):", line)
        if m:
            current = m.group(1)
            out[current] = []
            continue
        if current and (r := row.match(line.strip())):
            out[current].append([float("nan") if g == "–" else float(g) for g in r.groups()])
        elif current and line.startswith(("Table ", "7 Agreement")):
            current = None
    return out


def font_report(path) -> list[tuple[str, bool]]:  # noqa: ANN001
    """(font name, embedded?) for every font resource on every page, including inside forms."""
    import pypdf

    seen: dict[str, bool] = {}

    def walk(res) -> None:  # noqa: ANN001
        res = res.get_object() if res is not None else None
        if not res:
            return
        for _, f in (res.get("/Font") or {}).items():
            f = f.get_object()
            fonts = [d.get_object() for d in f.get("/DescendantFonts", [])] or [f]
            for d in fonts:
                desc = d.get("/FontDescriptor")
                desc = desc.get_object() if desc is not None else {}
                emb = any(k in desc for k in ("/FontFile", "/FontFile2", "/FontFile3"))
                seen[str(d.get("/BaseFont", f.get("/BaseFont")))] = emb
        for _, x in (res.get("/XObject") or {}).items():
            x = x.get_object()
            if x.get("/Subtype") == "/Form":
                walk(x.get("/Resources"))

    for page in pypdf.PdfReader(path).pages:
        walk(page.get("/Resources"))
    return sorted(seen.items())


# -- a tiny campaign in a real store (dropkit.dsp.synthetic drops, stored with Store.add) ----
#: treated section: the 51.7 Hz track mode weakened and shifted down, as a mat does
TREATED_MODES = ((35.0, 0.20, 0.12), (149.3, 0.10, 0.20), (800.0, 0.05, 0.25),
                 (1570.8, 0.02, 0.15))


def campaign_store(root, *, n_drops: int = 3, positions=("rail", "sleeper", "ballast"),  # noqa: ANN001
                   sections=("nomat", "mat", "sim-nomat", "sim-mat"), treated_positions=None,
                   duration_s: float = 1.2):  # noqa: ANN201
    """A store with synthetic drops: ``nomat`` / ``sim-nomat`` with the default modes, ``mat`` /
    ``sim-mat`` with :data:`TREATED_MODES`; returns (store, {recording id: source bytes})."""
    import json

    from dropkit.dsp.synthetic import DEFAULT_GAINS, DEFAULT_MODES, synthetic_drop
    from dropkit.store import Store

    store = Store(root)
    sources = {}
    for s in sections:
        treated = s.endswith("mat") and not s.endswith("nomat")
        pos = treated_positions if (treated and treated_positions is not None) else positions
        gains = {p: DEFAULT_GAINS[p] for p in pos}
        for d in range(1, n_drops + 1):
            seed = 1000 * sections.index(s) + d
            spec = {"section": s, "drop": d, "seed": seed, "treated": treated,
                    "amplitude_scale": 1 + 0.03 * d}
            amps = [a * spec["amplitude_scale"] for a in (2960.0, 1644.0, 800.0, 400.0)]
            rec = synthetic_drop(duration_s=duration_s, seed=seed, section=s, drop=d,
                                 gains=gains, amplitudes_m_s2=amps,
                                 modes=TREATED_MODES if treated else DEFAULT_MODES)
            raw = json.dumps(spec, sort_keys=True).encode()
            res = store.add(rec, section=s, drop=d, source_name=f"{s}_drop{d}.json",
                            source_bytes=raw)
            sources[res.id] = raw
    return store, sources
