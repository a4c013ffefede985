"""The file names of a calibrated parameter set: ``dropkit calibrate --out p.toml`` writes
``p.toml`` (the reference section), ``p.treated.toml`` (the treated section) and
``p.calibration.json`` (the summary) and ``p.posterior.parquet`` (the posterior samples), and
``dropkit report --params p.toml`` and ``dropkit montecarlo --posterior p.toml`` read them back.
Pure functions of file names and contents, below both the studies that write the set and the
report that reads it; the three files name their set (:func:`check_calibration_set`).

Examples
--------
>>> from dropkit.store._paramfiles import posterior_path_of, summary_path_of, treated_path_of
>>> treated_path_of("out/p.toml").as_posix(), summary_path_of("out/p.toml").as_posix()
('out/p.treated.toml', 'out/p.calibration.json')
>>> posterior_path_of("out/p.toml").as_posix()
'out/p.posterior.parquet'
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dropkit.errors import CalibrationError


def treated_path_of(out: str | Path) -> Path:
    """The treated section's parameter file beside ``out`` (``<stem>.treated<suffix>``)."""
    out = Path(out)
    return out.with_name(out.stem + ".treated" + (out.suffix or ".toml"))


def summary_path_of(out: str | Path) -> Path:
    """The calibration summary beside ``out`` (``<stem>.calibration.json``): the intervals,
    verdicts and agreement ``dropkit report --params`` shows."""
    out = Path(out)
    return out.with_name(out.stem + ".calibration.json")


def posterior_path_of(out: str | Path) -> Path:
    """The posterior samples beside ``out`` (``<stem>.posterior.parquet``): one row per draw of
    the joint posterior of both calibration stages, one float64 column per calibration key
    (canonical key, SI value as the parameter files state it) and ``log_posterior``; the file's
    key-value metadata ``dropkit.calibration_set`` names its set (see
    :func:`check_calibration_set`)."""
    out = Path(out)
    return out.with_name(out.stem + ".posterior.parquet")


#: the posterior file's key-value metadata: its set id and campaign
POSTERIOR_SET_KEY = "dropkit.calibration_set"
POSTERIOR_CAMPAIGN_KEY = "dropkit.campaign"


def posterior_metadata(path: str | Path) -> dict[str, str]:
    """The key-value metadata of a posterior file (:func:`posterior_path_of`), decoded.

    Raises
    ------
    CalibrationError
        The file is not readable Parquet.
    """
    import pyarrow.parquet as pq

    try:
        meta = pq.read_schema(str(path)).metadata or {}
    except (OSError, ValueError) as exc:
        raise CalibrationError(f"{path}: not a readable posterior file ({exc})") from None
    return {k.decode("utf-8", "replace"): v.decode("utf-8", "replace") for k, v in meta.items()}


#: the comment line of each calibrated parameter file naming its set (see
#: :func:`check_calibration_set`)
SET_LINE = "# calibration set: "
#: the summary's names of the two parameter files' SHA-256 (roles, not file names: a set
#: renamed as a whole stays whole)
SET_ROLES = ("params", "treated")


def _set_body(text: str) -> str:
    """A parameter file's text without its set line (what the set id hashes)."""
    return "".join(line for line in text.splitlines(keepends=True)
                   if not line.startswith(SET_LINE))


def calibration_set_id(ref_text: str, treated_text: str) -> str:
    """The set id: SHA-256 of the two parameter files' SHA-256 (of their text without the set
    line), so each file names its twin's content and an edit of either breaks the set."""
    digests = [hashlib.sha256(_set_body(t).encode("utf-8")).digest()
               for t in (ref_text, treated_text)]
    return hashlib.sha256(b"".join(digests)).hexdigest()


def text_sha256(text: str) -> str:
    """SHA-256 (hex) of ``text`` as UTF-8."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _set_id_of(text: str) -> str | None:
    for line in text.splitlines():
        if line.startswith(SET_LINE):
            return line[len(SET_LINE):].strip()
    return None


@dataclass(frozen=True)
class CalibrationSet:
    """A parameter file, its treated twin and its summary, read once and checked whole
    (:func:`read_calibration_set`): what the report's readers of the set share.

    Attributes
    ----------
    path, treated_path, summary_path : Path
        The three files (``<stem>.toml``, ``<stem>.treated.toml``, ``<stem>.calibration.json``).
    data, treated_data, summary_data : bytes or None
        Their contents as read (None: the file is not there; ``data`` is always there).
    """

    path: Path
    treated_path: Path
    summary_path: Path
    data: bytes
    treated_data: bytes | None
    summary_data: bytes | None


def check_calibration_set(params_path: str | Path) -> None:
    """Refuse a parameter file that belongs to a calibration set which is not whole
    (:func:`read_calibration_set`, its contents not kept)."""
    read_calibration_set(params_path)


def read_calibration_set(params_path: str | Path) -> CalibrationSet:
    """Read a parameter file with its twin and summary, refusing a calibration set which is not
    whole.

    A file written by :func:`dropkit.studies._calibrate.write_calibrated_params` names its set;
    its twin (``<stem>.treated.toml``) and summary (``<stem>.calibration.json``) must be there,
    name the same set (and so must the posterior samples, ``<stem>.posterior.parquet``, when
    the summary names them or they are there: a posterior of another set or campaign is
    refused), and the set id and the summary's SHA-256 must match the files' contents
    (a kill between the writer's renames, a file edited or copied in from another calibration
    all fail). Files of no set (a hand-written parameter set, or sidecars without a set id
    beside such a file) pass.

    Returns
    -------
    CalibrationSet
        The three files' contents as read for the check.

    Raises
    ------
    CalibrationError
        One line naming the files and what does not match.
    """
    path = Path(params_path)
    twin, summary = treated_path_of(path), summary_path_of(path)
    names = f"{path}, {twin.name}, {summary.name}"
    raw = {p: p.read_bytes() if p.is_file() else None for p in (path, twin, summary)}
    read = CalibrationSet(path, twin, summary, raw[path] or b"", raw[twin], raw[summary])
    texts = {p: None if b is None else b.decode("utf-8", "replace") for p, b in raw.items()}
    ids: dict[Path, str | None] = {p: None if texts[p] is None else _set_id_of(texts[p])
                                   for p in (path, twin)}
    doc: Any = None
    if texts[summary] is not None:
        try:
            doc = json.loads(texts[summary])
        except ValueError:
            doc = None
    cal_set = (doc or {}).get("calibration_set") if isinstance(doc, dict) else None
    ids[summary] = cal_set.get("id") if isinstance(cal_set, dict) else None
    if all(v is None for v in ids.values()):
        return read

    def refuse(why: str) -> None:
        raise CalibrationError(f"{names}: not one calibration set ({why}); a calibration was "
                               "interrupted or a file replaced or edited: re-run dropkit "
                               "calibrate")

    for p in (path, twin, summary):
        if texts[p] is None:
            refuse(f"{p.name} is missing")
        if ids[p] is None:
            refuse(f"{p.name} names no set")
    if len(set(ids.values())) > 1:
        refuse("set ids " + ", ".join(f"{p.name} {str(v)[:12]}" for p, v in ids.items()))
    assert texts[path] is not None and texts[twin] is not None and isinstance(cal_set, dict)
    if calibration_set_id(texts[path], texts[twin]) != ids[path]:
        refuse("the parameter files' contents do not give the set id")
    digests = cal_set.get("sha256") or {}
    for role, p in zip(SET_ROLES, (path, twin), strict=True):
        if digests.get(role) != text_sha256(texts[p]):
            refuse(f"{p.name} is not the file the summary names (SHA-256)")
    posterior = posterior_path_of(path)
    if posterior.is_file():
        other = posterior_metadata(posterior).get(POSTERIOR_SET_KEY)
        if other != ids[path]:
            refuse(f"{posterior.name} is of set {str(other)[:12]}, not {ids[path][:12]}")
        if "posterior" in digests and digests["posterior"] != hashlib.sha256(
                posterior.read_bytes()).hexdigest():
            refuse(f"{posterior.name} is not the file the summary names (SHA-256)")
    elif "posterior" in digests:
        refuse(f"{posterior.name} is missing")
    return read
