"""The template data layout as a JSON Schema (draft 2020-12), and its Markdown table.

``schema.json`` next to this module is generated from :data:`SCHEMA`
(``python -m dropkit.report.schema > src/dropkit/report/schema.json``; a test keeps them equal),
and the table of ``docs/guide/report-data.md`` from :func:`markdown_table`
(``python -m dropkit.report.schema --markdown``).
Units are in the field names (``_hz``, ``_db``, ``_m_s2``, ``_kg``, ``_mm``, ``_s``).
"""

from __future__ import annotations

import json
import sys
from typing import Any

S: dict[str, Any] = {"type": "string"}
N: dict[str, Any] = {"type": "number"}
I: dict[str, Any] = {"type": "integer"}
B: dict[str, Any] = {"type": "boolean"}


def nul(t: dict[str, Any]) -> dict[str, Any]:
    """``t`` or null (JSON null = the input lacks the information)."""
    base = t["type"]
    return {**t, "type": [base, "null"] if isinstance(base, str) else [*base, "null"]}


def d(t: dict[str, Any], text: str) -> dict[str, Any]:
    return {**t, "description": text}


def arr(items: dict[str, Any], text: str) -> dict[str, Any]:
    return {"type": "array", "items": items, "description": text}


def obj(text: str, **props: dict[str, Any]) -> dict[str, Any]:
    return {
        "type": "object",
        "description": text,
        "properties": props,
        "required": list(props),
    }


VERDICT = nul({"type": "string", "enum": ["PASS", "FAIL", "INCONCLUSIVE", None]})
SECTION_REF = obj(
    "A track section compared in the report.",
    section=d(S, "section name in the store"),
    label=d(nul(S), "description from the manifest"),
    has_mat=d(nul(B), "whether the section has the treatment (ballast mat)"),
    n_drops=d(I, "drops used in the averages"),
)
PEAK = obj("First acceleration peak of the first and second impact (mean over drops).",
           first_m_s2=d(nul(N), "m/s²"), second_m_s2=d(nul(N), "m/s²"),
           ratio=d(nul(N), "first / second"))

SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "$id": "https://dropkit.invalid/report-data.schema.json",
    "title": "dropkit report template data",
    **obj(
        "Everything the report template receives as /data.json. Numbers are SI or named units; "
        "null means the input lacks the value.",
        schema_version=d(I, "layout version (1)"),
        report=obj(
            "Identification (cover, running header and footer).",
            title=S, subtitle=nul(S), number=d(S, "report number"), revision=S,
            status={"type": "string", "enum": ["draft", "final"]},
            issue_date=d(S, "YYYY-MM-DD"), test_dates=arr(S, "YYYY-MM-DD, sorted"),
            site=S, campaign_id=nul(S), laboratory=nul(S), client=nul(S),
        ),
        summary=obj(
            "Acceptance criteria, decision rule and verdicts.",
            criteria_supplied=B,
            criteria_source=d(nul(S), "e.g. 'criteria file x.toml' or 'the campaign manifest'"),
            decision_rule=d(S, "the rule, printed verbatim"),
            criteria=arr(obj(
                "One criterion at one position, with its verdict.",
                id=S, kind={"type": "string", "enum": ["min_il", "max_abs_difference"]},
                position=S, band_min_hz=N, band_max_hz=N, limit_db=N,
                statistic={"type": "string", "enum": ["each", "mean"]},
                description=S, verdict=VERDICT,
                value_db=d(nul(N), "judged value (worst band, band mean or max difference)"),
                low_db=d(nul(N), "its interval, lower bound"),
                high_db=d(nul(N), "its interval, upper bound"),
                reason=d(S, "why, when not PASS (empty otherwise)"),
            ), "criteria in file order ('all' expanded per position)"),
            positions=arr(obj("Verdict of one position.", position=S, verdict=VERDICT),
                          "measured positions in order"),
            overall=VERDICT, statement=d(S, "one-line summary of the verdicts"),
            notes=arr(S, "remarks shown under the summary"),
        ),
        test_object=obj(
            "Test object and site.",
            site=S, description=nul(S), reference=SECTION_REF, treated=SECTION_REF,
            extras=arr(obj("A manifest key the schema does not know.", key=S, value=S),
                       "further manifest keys"),
        ),
        procedure=obj(
            "How the test was done and analysed.",
            wheelset_mass_kg=nul(N), drop_height_mm=nul(N),
            drops_per_section=arr(obj("Drops of one section.", section=S, n_drops=I), ""),
            positions=arr(S, "positions compared"),
            window=S, bands=S, levels=S, averaging=S, il_formula=S, interval=S, reliability=S,
            deviations=arr(S, "deviations from the procedure"),
        ),
        instrumentation=obj(
            "Channels as recorded.",
            channels=arr(obj("One channel name in one section.",
                             section=S, name=S, position=S, quantity=S, unit_in=S,
                             sensor_range_g=d(nul(N), "full scale, g"), fs_hz=N,
                             n_recordings=I,
                             model=d(nul(S), "sensor model (manifest)"),
                             serial=d(nul(S), "sensor serial number (manifest)"),
                             sensitivity=d(nul(S), "sensor sensitivity with its unit (manifest)"),
                             calibration_date=d(nul(S), "last calibration (manifest)")), ""),
            daq=obj("Data acquisition system ([instrumentation.daq] of the manifest).",
                    model=nul(S), serial=nul(S),
                    settings=arr(obj("One further DAQ key.", key=S, value=S), "")),
            notes=arr(S, ""),
        ),
        quality=obj(
            "Data quality.",
            clipped=arr(obj("A clipped channel.", section=S, drop=nul(I), recording=S,
                            channel=S, position=S, n_clipped=I), ""),
            salvaged=arr(obj("A salvaged source file.", section=S, drop=nul(I), recording=S,
                             source=S), ""),
            excluded=arr(obj("An excluded drop.", section=S, drop=nul(I), recording=S,
                             reason=S), ""),
            unit_assumed=arr(obj("A channel whose unit was assumed at ingest.", section=S,
                                 drop=nul(I), recording=S, channel=S, position=S, unit_in=S),
                             ""),
            snr_threshold_db=N,
            snr=arr(obj("SNR summary of one position and section.", position=S, section=S,
                        min_snr_db=d(nul(N), "lowest known band SNR"),
                        unreliable_nominal_hz=arr(N, ""),
                        unresolved_nominal_hz=arr(N, "bands whose noise the pre-trigger cannot "
                                                     "estimate"),
                        pre_trigger_needed_s=d(nul(N), "pre-trigger that would resolve them"),
                        reason=d(S, "why bands are unreliable (empty when none is)")), ""),
            repeatability_threshold_db=N,
            repeatability=arr(obj("One drop's deviation from its section median.", section=S,
                                  drop=nul(I), recording=S, deviation_db=nul(N), flagged=B), ""),
        ),
        results=obj(
            "Results.",
            figures=obj(
                "Figures (SVG, text as paths); each null when the input lacks the data.",
                **{k: nul({"type": "object", "description": f"{k}: {{file, caption}}",
                           "properties": {"file": S, "caption": S},
                           "required": ["file", "caption"]})
                   for k in ("time", "psd", "levels", "il")},
            ),
            peaks=arr(obj("Table 2 style peaks of one position.", position=S, reference=PEAK,
                          treated=PEAK), ""),
            levels=obj("One-third-octave levels.", kind=S,
                       nominal_hz=arr(N, "nominal band frequencies, Hz"),
                       rows=arr(obj("One position and section.", position=S, section=S,
                                    level_db=arr(nul(N), "dB re 1e-6 m/s², per band"),
                                    reliable=arr(B, "per band, in this section")), "")),
            predicted_source=d(S, "where the prediction comes from"),
            il=obj(
                "Insertion loss 0–fmax: measured values exactly as `dropkit il --json`.",
                fmax_hz=N, interval_label=S,
                valid_range=obj(
                    "Where a drop-test IL holds (DIN SPEC 45673-3): a relative comparison.",
                    reliable_hz=arr(N, "[low, high], reliable (shaded in the IL figure), Hz"),
                    at_most_hz=arr(N, "[low, high], the widest range, Hz"),
                    statement=d(S, "the sentence the first page, summary and IL section print"),
                ),
                bands=arr(obj("One band.", nominal_hz=N, centre_hz=N, lower_hz=N, upper_hz=N),
                          "bands with centre ≤ fmax"),
                positions=arr(obj(
                    "One position, arrays aligned with bands.",
                    position=S, il_db=arr(nul(N), ""), low_db=arr(nul(N), ""),
                    high_db=arr(nul(N), ""), reliable=arr(B, ""),
                    predicted_db=arr(nul(N), ""), difference_db=arr(nul(N), "measured − predicted"),
                ), ""),
            ),
        ),
        agreement=obj(
            "Measured vs predicted.",
            fmax_hz=N, predicted_available=B, note=d(S, "the DIN SPEC 45673-3 note"),
            positions=arr(obj(
                "One position.", position=S, n_bands=d(I, "reliable bands compared"),
                mean_abs_db=nul(N), max_abs_db=nul(N), tolerance_db=nul(N),
                tolerance_range_hz=nul({"type": "array", "items": N}),
                criterion=d(nul(S), "id of the max_abs_difference criterion judged"),
                verdict=d(VERDICT, "that criterion's verdict (as in the summary)"),
                reason=d(nul(S), "why, when not PASS"),
            ), ""),
        ),
        model=obj(
            "The model behind the prediction.",
            simulated_here=d(B, "true when the report ran the simulator itself"),
            source=S, sections=obj("Predicted sections.", reference=S, treated=S),
            params=arr(obj("One parameter.", name=S, value={"type": ["number", "string",
                                                                     "boolean", "null"]},
                           unit=S), ""),
            params_sha256=nul(S), n_modes=nul(I), dt_s=nul(N),
            receptance_peaks_hz=arr(N, "model"), paper_peaks_hz=arr(N, "Hou et al."),
            validation=S,
        ),
        calibration=nul(obj(
            "The model calibration behind the prediction (dropkit calibrate), or null.",
            file=d(S, "the calibrated parameter file (reference section)"), sha256=S,
            treated_file=d(nul(S), "its treated-section twin"),
            summary_found=d(B, "whether the calibration summary was found beside the file"),
            params=arr(obj("One fitted parameter.", key=S, stage=nul(S), unit=nul(S),
                           initial=nul(N), value=nul(N), low_95=nul(N), high_95=nul(N),
                           verdict=nul(S)), "fitted parameters with 95 % intervals"),
            rms_db=arr(obj("Agreement of one section and position.", section=S, position=S,
                           before_db=nul(N), after_db=nul(N)),
                       "rms level difference over the fitted bands, dB"),
            trade_offs=arr(S, "parameter pairs that trade off"),
            leave_one_out_stable=nul(B), leave_one_out_max_shift_in_se=nul(N),
            statement=d(S, "that agreement on the fitted data is not validation"),
        )),
        provenance=obj(
            "Where everything came from.",
            inputs=arr(obj("One input file.", path=S, sha256=S, section=S, drop=nul(I)), ""),
            dropkit_version=S, git_commit=nul(S), python=S,
            dependencies=arr(obj("One package.", name=S, version=S), ""),
            command=S, store=S, generated=d(S, "YYYY-MM-DD"),
        ),
        signoff=arr(obj("One sign-off row (signature always left blank).",
                        action={"type": "string", "enum": ["Prepared", "Checked", "Approved"]},
                        name=nul(S), role=nul(S), date=nul(S)), "prepared / checked / approved"),
    ),
}


def _type(t: dict[str, Any]) -> str:
    ty = t.get("type", "")
    if isinstance(ty, list):
        base = [x for x in ty if x != "null"]
        return f"{'|'.join(base)} or null"
    if ty == "array":
        return f"array of {_type(t['items'])}"
    if "enum" in t:
        return " \\| ".join(f"`{e}`" for e in t["enum"] if e is not None)
    return ty


def rows(t: dict[str, Any], path: str = "") -> list[tuple[str, str, str]]:
    """(path, type, description) of every field, depth first."""
    out = []
    props = t.get("properties")
    if t.get("type") == "array" and "properties" in t["items"]:
        props = t["items"]["properties"]
    for k, v in (props or {}).items():
        p = f"{path}.{k}" if path else k
        ty = v.get("type")
        item = v.get("items", {}) if ty == "array" else {}
        out.append((p + ("[]" if ty == "array" else ""), _type(v), v.get("description", "")))
        if ty == "object" or (isinstance(ty, list) and "object" in ty):
            out += rows(v, p)
        elif ty == "array" and "properties" in item:
            out += rows(item, p + "[]")
    return out


def markdown_table() -> str:
    lines = ["| field | type | meaning |", "| --- | --- | --- |"]
    for p, ty, text in rows(SCHEMA):
        lines.append(f"| `{p}` | {ty} | {text.replace('|', '/')} |")
    return "\n".join(lines)


def schema_json() -> str:
    return json.dumps(SCHEMA, indent=1, ensure_ascii=False) + "\n"


if __name__ == "__main__":  # pragma: no cover
    sys.stdout.write(markdown_table() + "\n" if "--markdown" in sys.argv else schema_json())
