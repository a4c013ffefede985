"""Which parameter controls which band (``dropkit report --study ID`` of a sensitivity study),
or null: the chart of the Sobol indices of the IL and, per position, the parameter of the
largest total index in each band."""

from __future__ import annotations

import time
from typing import Any

from dropkit.report._section import Section
from dropkit.report.context import ReportContext
from dropkit.report.schema import I, N, S, arr, d, nul, obj

#: the JSON schema of ``data["sensitivity"]``
SCHEMA = nul(obj(
    "Sobol indices of a sensitivity study (dropkit sensitivity), or null.",
    study_id=S, n=d(I, "samples"), base_n=d(I, "Saltelli base sample N"),
    params=arr(obj("One varied parameter.", key=S, low=N, high=N, spacing=S), ""),
    figure=obj("The chart.", file=S, caption=S),
    dominant=arr(obj("The parameter of the largest total index of the IL per band.",
                     position=S, bands=arr(obj("One band.", nominal_hz=N, key=nul(S),
                                               total=nul(N), first_order=nul(N)), "")), ""),
))


def build(ctx: ReportContext) -> dict[str, Any] | None:
    """The study's chart into ``ctx.figures`` and its table; None unless ``--study`` names a
    sensitivity study."""
    req = ctx.request
    if not req.study:
        return None
    from dropkit.studies.band import study_kind

    if study_kind(req.store, req.study) != "sensitivity":
        return None
    import io

    from dropkit.plot._sensitivity import save_figure, sensitivity_figure
    from dropkit.studies._run import StudyRun
    from dropkit.studies._sensitivity import PRINTED_POSITIONS, result_of
    from dropkit.studies.band import find_study

    t0 = time.perf_counter()
    info, table, meta = find_study(req.store, req.study, kinds=("sensitivity",))
    res = result_of(StudyRun(info.id, info, table, meta, computed=0, resumed=0,
                             runtime_s=float(info.runtime_s or 0), compute_s=0.0,
                             workers=int(info.workers or 0)), _spec_of(info.spec))
    positions = [p for p in PRINTED_POSITIONS if p in res.indices["il"]]
    fig = sensitivity_figure([b["centre_hz"] for b in res.bands],
                             {p: res.indices["il"][p] for p in positions},
                             title=f"sensitivity study {info.id}")
    buf = io.BytesIO()
    save_figure(fig, buf, "svg")
    ctx.figures["sensitivity.svg"] = buf.getvalue()
    ctx.timings_s["sensitivity"] = time.perf_counter() - t0
    dominant = []
    for p in positions:
        keys = res.dominant(p)
        dominant.append({"position": p, "bands": [
            {"nominal_hz": b["nominal_hz"], "key": k,
             "total": None if k is None else res.indices["il"][p][k]["ST"][i],
             "first_order": None if k is None else res.indices["il"][p][k]["S1"][i]}
            for i, (b, k) in enumerate(zip(res.bands, keys, strict=True))]})
    return {
        "study_id": info.id, "n": res.spec.n, "base_n": res.spec.base_n,
        "params": [{"key": f.key, "low": f.low, "high": f.high,
                    "spacing": "log" if f.log else "linear"} for f in res.spec.factors],
        "figure": {"file": "figures/sensitivity.svg", "caption": (
            f"Sobol indices of the insertion loss per band (study {info.id}, Saltelli design, "
            f"N = {res.spec.base_n}, {res.spec.n} simulated pairs of drops): total index "
            "(solid) and first-order index (dashed) of each parameter over its range.")},
        "dominant": dominant,
    }


def _spec_of(stored: dict[str, Any]) -> Any:
    """The spec of a stored sensitivity study from its catalog row."""
    from dropkit.studies._sensitivity import Factor, SensitivitySpec
    from dropkit.studies.spec import SimSettings

    return SensitivitySpec(factors=tuple(Factor(**f) for f in stored["factors"]),
                           base_n=int(stored["base_n"]), seed=int(stored["seed"]),
                           overrides=tuple(sorted(stored["overrides"].items())),
                           sim=SimSettings(**stored["sim"]))


SECTION = Section("sensitivity", build=build, schema=SCHEMA)
