"""Writing a calibration set: the parameter files ``dropkit calibrate`` writes.

:func:`write_calibrated_params` writes the reference file, the treated file beside it and the
summary (``<stem>.calibration.json``) as one set, each file naming the set's id (a hash of both
parameter files), so :func:`dropkit.store._paramfiles.check_calibration_set` can refuse a file
of a set that was edited, mixed with another or left half-written. Split from
:mod:`dropkit.studies._calibrate` (the fit) to keep each module to one subject and under 600
lines.
"""

from __future__ import annotations

from collections.abc import Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from dropkit.errors import CalibrationError, CalibrationOptionError
from dropkit.sim import load_params
from dropkit.store._files import publish, write_temp
from dropkit.store._paramfiles import (
    POSTERIOR_CAMPAIGN_KEY,
    POSTERIOR_SET_KEY,
    SET_LINE,
    SET_ROLES,
    calibration_set_id,
    posterior_path_of,
    summary_path_of,
    text_sha256,
    treated_path_of,
)
from dropkit.studies._calibration_stack import SITE_KEYS, site_target
from dropkit.studies._calresult import CalibrationResult


def shipped_values(params_path: str | None) -> dict[str, Any]:
    return flat_values(load_params(params_path))


def flat_values(params: Any) -> dict[str, Any]:
    """``section.key → value`` of a parameter set."""
    return {f"{s}.{k}": v for s, d in params.to_dict().items() for k, v in d.items()}


def tie_shear(overrides: Mapping[str, float], shipped: Mapping[str, Any]) -> dict[str, float]:
    """Shear stiffness tied to the ballast: scaled by the ballast stiffness (or modulus) against
    the parameter set's, keeping Table 1's shear/normal ratio (Hou et al. §2.2.3), unless the
    shear stiffness is given itself."""
    out = dict(overrides)
    if "shear.stiffness_n_m" in out or shipped.get("shear.stiffness_n_m") is None:
        return out
    for bk in ("ballast.stiffness_n_m", "ballast.modulus_pa"):
        if bk in out and shipped.get(bk):
            out["shear.stiffness_n_m"] = float(shipped["shear.stiffness_n_m"]) * (
                out[bk] / float(shipped[bk]))
            break
    return out


def section_overrides(values: Mapping[str, float], shipped: Mapping[str, Any]
                      ) -> tuple[dict[str, float], dict[str, float]]:
    """Both sections' overrides of calibration values (site factors among them, applied to the
    treated section only): each section's shear tied to its own ballast, the treated one's
    after its site factor, as the fit simulates them."""
    site = {k: v for k, v in values.items() if k in SITE_KEYS}
    plain = {k: v for k, v in values.items() if k not in site}
    ref = tie_shear(plain, shipped)
    treated = treated_overrides(ref, site, shipped)
    if "shear.stiffness_n_m" not in plain:  # tied: it follows the treated ballast
        treated = tie_shear({k: v for k, v in treated.items() if k != "shear.stiffness_n_m"},
                            {**shipped, **ref})
    return ref, treated


def treated_overrides(base: Mapping[str, float], stage2: Mapping[str, float],
                      shipped: Mapping[str, Any]) -> dict[str, float]:
    """Overrides of the treated section: stage 1 and fixed values, the mat values, and the
    site factors applied to the stiffness each scales (ballast, subgrade, deck bearing, deck
    bed: :func:`~dropkit.studies._calibration_stack.site_target`)."""
    out = dict(base)
    values = {**shipped, **base}
    for k, v in stage2.items():
        if k in SITE_KEYS:
            target = site_target(k, values)
            out[target] = float(values[target]) * v
        else:
            out[k] = v
    return out


def _source_raw(params_path: str | None) -> dict[str, Any]:
    from dropkit.sim.params import read_params_table

    return read_params_table(params_path)  # its `extends` resolved: the output stands alone


def _comment(key: str, value: Any) -> list[str]:
    """TOML comment lines for one header entry (a list gives one line per item)."""
    items = value if isinstance(value, list | tuple) else [value]
    flat = [" ".join(str(v).split()) for v in items]  # no line breaks inside a comment
    if len(flat) == 1:
        return [f"# {key}: {flat[0]}"]
    return [f"# {key}:", *(f"#   {v}" for v in flat)]


def output_paths(out: str | Path, params_path: str | None) -> tuple[Path, Path]:
    """``out`` and the treated file beside it; refuses paths that would overwrite the
    parameter file the calibration starts from."""
    out, treated = Path(out), treated_path_of(out)
    if params_path is not None and Path(params_path).resolve() in (out.resolve(),
                                                                     treated.resolve()):
        raise CalibrationOptionError("out", f" {out}: would overwrite the parameter file "
                                     "it starts from")
    return out, treated


def _temp_paths(out: Path) -> list[Path]:
    return [p.with_name(p.name + ".tmp") for p in (out, treated_path_of(out),
                                                   summary_path_of(out), posterior_path_of(out))]


def posterior_parquet(columns: Mapping[str, Any], *, set_id: str, campaign: str) -> bytes:
    """The posterior file's bytes (:func:`dropkit.store._paramfiles.posterior_path_of`): one
    float64 column per key and ``log_posterior``, the set id and campaign as key-value
    metadata."""
    import io

    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({k: pa.array(np.asarray(v, dtype=np.float64)) for k, v in columns.items()})
    table = table.replace_schema_metadata({POSTERIOR_SET_KEY: set_id,
                                           POSTERIOR_CAMPAIGN_KEY: campaign})
    buf = io.BytesIO()
    pq.write_table(table, buf)
    return buf.getvalue()


def write_calibrated_params(result: CalibrationResult, out: str | Path, *,
                            params_path: str | None, header: Mapping[str, Any]) -> list[Path]:
    """Write the calibration set: ``out`` (reference section: fixed + stage 1 + mat values),
    ``<out>.treated.toml`` (the treated section, site factors applied) and the summary
    ``<out>.calibration.json`` (``result.to_dict()`` and ``header``).

    The three files are one set: each parameter file carries the set id (a line
    ``# calibration set: <id>``, the SHA-256 of both files' contents) and the summary the id and
    both files' SHA-256; :func:`check_calibration_set` refuses a mixed set, as a kill between
    the three renames leaves. All are written to temporary files and fsynced, and the parameter
    files re-loaded with :func:`dropkit.sim.load_params` (they must give the calibrated sets'
    hashes), before any replaces anything; the temporary files are removed on every exit (also
    SIGTERM; after a SIGKILL the next write removes them). ``header`` entries become comments.
    With a joint posterior (``result.posterior``) its samples are written with the set as
    ``<out>.posterior.parquet`` (:func:`posterior_parquet`), the set id and the campaign in its
    metadata and its SHA-256 in the summary. Returns the parameter files' paths (and the
    posterior file's, when written).
    """
    import hashlib
    import json
    import signal
    import threading

    import tomli_w

    from dropkit import __version__
    from dropkit.sim import load_params
    from dropkit.sim.params import _apply_overrides

    out, treated_path = output_paths(out, params_path)
    summary = summary_path_of(out)
    shipped = shipped_values(params_path)
    ref_over, tr_over = section_overrides({**result.fixed, **result.values}, shipped)
    lines = [line for k, v in header.items() for line in _comment(k, v)]
    texts: dict[Path, str] = {}
    for path, over, what in ((out, ref_over, "reference section (and mat values)"),
                             (treated_path, tr_over, "treated section (site factors applied)")):
        raw = _apply_overrides(_source_raw(params_path), over)
        texts[path] = "\n".join([
            "# dropkit calibrated parameter set: " + what,
            f"# written {datetime.now(UTC).isoformat(timespec='seconds')} by dropkit "
            f"{__version__}",
            *lines, "", tomli_w.dumps(raw)])
    set_id = calibration_set_id(texts[out], texts[treated_path])
    for path, text in texts.items():
        first, rest = text.split("\n", 1)
        texts[path] = f"{first}\n{SET_LINE}{set_id}\n{rest}"
    doc = {"header": {k: v for k, v in header.items()}, **result.to_dict(),
           "out": str(out), "out_treated": str(treated_path),
           "calibration_set": {"id": set_id, "sha256": {
               role: text_sha256(texts[p]) for role, p in zip(SET_ROLES, texts, strict=True)}}}
    blobs: dict[Path, bytes] = {}
    draws = getattr(result, "posterior", None)  # a result of the stage fits alone has none
    if draws is not None:
        posterior = posterior_path_of(out)
        blobs[posterior] = posterior_parquet(draws.samples(), set_id=set_id,
                                             campaign=str(header.get("campaign", "not stated")))
        doc["calibration_set"]["sha256"]["posterior"] = hashlib.sha256(
            blobs[posterior]).hexdigest()
        doc["out_posterior"] = str(posterior)
    texts[summary] = json.dumps(doc, indent=1, allow_nan=False)
    overs = {out: ref_over, treated_path: tr_over}

    def on_term(signum: int, _frame: Any) -> None:
        raise SystemExit(128 + signum)

    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, on_term) if main else None
    tmps = _temp_paths(out)
    try:
        for tmp in tmps:
            tmp.unlink(missing_ok=True)  # left by a run killed outright
        payloads = {p: t.encode("utf-8") for p, t in texts.items()} | blobs
        for tmp, (path, data) in zip(tmps, payloads.items(), strict=False):
            write_temp(path, data, tmp=tmp)
            if path in overs and load_params(tmp).params_hash() != load_params(
                    params_path, overrides=overs[path]).params_hash():
                raise CalibrationError(f"{path}: the written parameter file does not reload "
                                       "as the calibrated set")
        for tmp, path in zip(tmps, payloads, strict=False):
            publish(tmp, path)
    finally:
        for tmp in tmps:
            tmp.unlink(missing_ok=True)
        if main:
            signal.signal(signal.SIGTERM, previous)
    return [out, treated_path, *blobs]
