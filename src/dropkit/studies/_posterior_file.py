"""Reading a calibration's joint posterior: the one reader of ``p.posterior.parquet``.

``dropkit calibrate --out p.toml`` writes the calibration set (``p.toml``, ``p.treated.toml``,
``p.calibration.json``; :mod:`dropkit.store._paramfiles`) and the posterior samples beside it
(:func:`~dropkit.store._paramfiles.posterior_path_of`: one row per draw, one float64 column per
calibration key, canonical key and SI value, ``log_posterior``; key-value metadata
``dropkit.calibration_set`` and ``dropkit.campaign``). :func:`read_posterior` reads and checks
all of it once, before any cluster starts; a refused file is one
:class:`~dropkit.errors.StudyOptionError` line naming the setting ``posterior``.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dropkit.errors import CalibrationError, StudyOptionError

#: Parquet key-value metadata of the posterior file: its calibration set and campaign
SET_META = b"dropkit.calibration_set"
CAMPAIGN_META = b"dropkit.campaign"
#: the column of the log posterior density (not a parameter)
LOG_POSTERIOR = "log_posterior"
#: the campaign id of a store (or a calibration) that states none
NOT_STATED = "not stated"


@dataclass(frozen=True)
class PosteriorSamples:
    """The posterior samples of a calibration set and its discrepancy.

    Attributes
    ----------
    params_path, treated_path : Path
        The reference section's calibrated parameter file and its treated twin.
    keys : tuple of str
        Calibration keys (canonical ``section.key``, or a site factor such as
        ``site.ballast_factor``), in column order.
    draws : ndarray
        Posterior draws, draws × keys, SI values as the parameter files state them.
    log_posterior : ndarray
        Log posterior density of each draw.
    calibration_set : str
        The set id the file names (:func:`~dropkit.store._paramfiles.calibration_set_id`).
    campaign : str
        The campaign the calibration was fitted to.
    discrepancy : dict or None
        Per section role (``reference``, ``treated``): ``{"sigma_db", "correlation_octaves",
        "position_correlation"}`` of the summary's ``discrepancy.sections`` (each estimated on
        its section's positions, :meth:`dropkit.studies.discrepancy.Discrepancy.to_dict`); a
        role whose σ_d is 0 (no discrepancy detected) is left out; None when neither has one.
    sha256 : str
        SHA-256 of the posterior file (part of a predictive study's id).
    """

    params_path: Path
    treated_path: Path
    keys: tuple[str, ...]
    draws: np.ndarray
    log_posterior: np.ndarray
    calibration_set: str
    campaign: str
    discrepancy: dict[str, Any] | None
    sha256: str

    @property
    def n_draws(self) -> int:
        return int(self.draws.shape[0])

    def to_dict(self) -> dict[str, Any]:
        """What a predictive study reports of its posterior."""
        return {"params": str(self.params_path), "treated": str(self.treated_path),
                "keys": list(self.keys), "n_draws": self.n_draws,
                "calibration_set": self.calibration_set, "campaign": self.campaign,
                "sha256": self.sha256, "discrepancy": self.discrepancy}


def _refuse(path: Path, why: str) -> StudyOptionError:
    return StudyOptionError("posterior", f" {path}: {why}")


def store_campaign(store: str | Path) -> str:
    """The id of the store's campaign the command works on (:data:`NOT_STATED` when there is
    no store or no campaign; :class:`~dropkit.errors.CampaignError` when several and none is
    named, :meth:`dropkit.store.Store.campaign_id`)."""
    from dropkit.errors import StoreError
    from dropkit.store import Store

    try:  # any location and catalog (a folder, s3://, a PostgreSQL catalog)
        st = Store.existing(store, read_only=True)
    except StoreError:  # no store there
        return NOT_STATED
    try:
        return st.campaign_id or NOT_STATED
    finally:
        st.close()


def _set_id_of_file(path: Path) -> str | None:
    from dropkit.store._paramfiles import SET_LINE

    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith(SET_LINE):
            return line[len(SET_LINE):].strip()
    return None


def _role_discrepancy(d: Any) -> dict[str, Any] | None:
    """σ_d, ℓ, ρ of one section's discrepancy (left out when σ_d is 0 or not finite) and its
    ``noise`` (:func:`dropkit.studies._joint.drop_noise`), or None when it has neither."""
    if not isinstance(d, dict):
        return None
    out: dict[str, Any] = {}
    sigma, ell = d.get("sigma_db"), d.get("correlation_octaves")
    if (isinstance(sigma, int | float) and sigma > 0 and isinstance(ell, int | float)
            and ell > 0 and math.isfinite(sigma) and math.isfinite(ell)):
        rho = d.get("position_correlation")
        out = {"sigma_db": float(sigma), "correlation_octaves": float(ell),
               "position_correlation": float(rho) if isinstance(rho, int | float) else 0.0}
    noise = d.get("noise")
    if isinstance(noise, dict) and isinstance(noise.get("freq_hz"), list) \
            and isinstance(noise.get("n_drops"), int) and noise["n_drops"] >= 1:
        out["noise"] = noise
    return out or None


def _discrepancy(summary: Path) -> dict[str, dict[str, float]] | None:
    """The calibration's discrepancy per section role (``reference``, ``treated``): the
    summary's ``discrepancy.sections`` entries, each naming its stage (the role); a role
    without a detected discrepancy is left out, and None when neither has one."""
    try:
        doc = json.loads(summary.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    d = doc.get("discrepancy") if isinstance(doc, dict) else None
    sections = d.get("sections") if isinstance(d, dict) else None
    if not isinstance(sections, dict):
        return None
    roles = {v.get("stage"): _role_discrepancy(v) for v in sections.values()
             if isinstance(v, dict)}
    out = {r: roles[r] for r in ("reference", "treated") if roles.get(r) is not None}
    return out or None


def read_posterior(params_path: str | Path) -> PosteriorSamples:
    """Read and check the posterior of the calibration set ``params_path`` (``p.toml``).

    Parameters
    ----------
    params_path : path
        The reference section's calibrated parameter file; its treated twin, summary and
        posterior samples are found beside it (:mod:`dropkit.store._paramfiles`).

    Returns
    -------
    PosteriorSamples

    Raises
    ------
    StudyOptionError
        Setting ``posterior``: a file missing, a set that is not whole, the samples of another
        set or of no campaign, no draws, a column that is not finite and positive. (The
        campaign is checked against the store's by
        :func:`dropkit.studies._predictive.check_store`.)

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from dropkit.studies._posterior_file import read_posterior
    >>> with tempfile.TemporaryDirectory() as d:
    ...     read_posterior(Path(d) / "p.toml")
    Traceback (most recent call last):
    ...
    dropkit.errors.StudyOptionError: posterior .../p.toml: no such parameter file
    """
    import pyarrow.parquet as pq

    from dropkit.store._paramfiles import (
        check_calibration_set,
        posterior_path_of,
        summary_path_of,
        treated_path_of,
    )

    path = Path(params_path)
    if not path.is_file():
        raise _refuse(path, "no such parameter file")
    samples, twin = posterior_path_of(path), treated_path_of(path)
    for p, what in ((twin, "treated section's parameter file"),
                    (samples, "posterior samples")):
        if not p.is_file():
            raise _refuse(path, f"no {what} beside it ({p.name}); write the set with dropkit "
                                "calibrate")
    try:
        check_calibration_set(path)
    except CalibrationError as exc:
        raise StudyOptionError("posterior", f" {exc}") from None
    try:
        table = pq.read_table(samples)
    except Exception as exc:  # noqa: BLE001 - any unreadable Parquet file: one line
        raise _refuse(samples, f"not a readable Parquet file ({type(exc).__name__})") from None
    meta = table.schema.metadata or {}
    file_set = meta.get(SET_META, b"").decode("utf-8", "replace") or None
    file_campaign = meta.get(CAMPAIGN_META, b"").decode("utf-8", "replace") or None
    own_set = _set_id_of_file(path)
    if file_set is None or file_set != own_set:
        raise _refuse(samples, f"the samples of calibration set {str(file_set)[:12]}, not of "
                               f"{path.name}'s ({str(own_set)[:12]})")
    if file_campaign is None:
        raise _refuse(samples, "names no campaign (metadata dropkit.campaign)")
    keys = tuple(c for c in table.column_names if c != LOG_POSTERIOR)
    if LOG_POSTERIOR not in table.column_names or not keys or table.num_rows == 0:
        raise _refuse(samples, f"expected draws of the calibration keys and {LOG_POSTERIOR}, "
                               f"got {table.num_rows} rows of {', '.join(table.column_names)}")
    cols = []
    for c in (*keys, LOG_POSTERIOR):
        a = np.asarray(table.column(c).to_numpy(zero_copy_only=False), dtype=np.float64)
        if not np.all(np.isfinite(a)) or (c != LOG_POSTERIOR and not np.all(a > 0)):
            raise _refuse(samples, f"column {c} has a value that is not finite and positive")
        cols.append(a)
    draws = np.column_stack(cols[:-1])
    return PosteriorSamples(path, twin, keys, draws, cols[-1], file_set, str(file_campaign),
                     _discrepancy(summary_path_of(path)),
                     hashlib.sha256(samples.read_bytes()).hexdigest())
