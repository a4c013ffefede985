"""Acceptance criteria (TOML) and the verdict logic PASS / FAIL / INCONCLUSIVE.

Criteria come from ``--criteria FILE`` or from the campaign manifest (``[[criteria]]`` tables, kept
by the store as unknown keys). Two kinds::

    [[criteria]]
    id = "C1"                    # optional (default C1, C2, … in file order)
    kind = "min_il"              # measured insertion loss must reach limit_db …
    position = "rail"            # a position, or "all" (one criterion per measured position)
    band_min_hz = 40             # … in the bands whose nominal centre lies in [min, max]
    band_max_hz = 125
    limit_db = 10
    statistic = "each"           # "each" (every band, default) or "mean" (band mean)

    [[criteria]]
    kind = "max_abs_difference"  # |measured − predicted| IL must stay within limit_db
    position = "all"
    band_min_hz = 10             # defaults: 0 … --fmax
    band_max_hz = 200
    limit_db = 6

The decision rule (:data:`DECISION_RULE`, printed in the report) is guarded acceptance on the
measured interval, in the spirit of ILAC-G8:09/2019 §4.2 (binary statement with a guard band
equal to the expanded uncertainty): a verdict is given only when the whole interval lies on one
side of the limit; a straddling interval or an unreliable band makes it INCONCLUSIVE.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dropkit.errors import ManifestError

PASS, FAIL, INCONCLUSIVE = "PASS", "FAIL", "INCONCLUSIVE"
#: severity order used to combine verdicts (the worst wins)
_SEVERITY = {PASS: 0, INCONCLUSIVE: 1, FAIL: 2}

KINDS = ("min_il", "max_abs_difference")
STATISTICS = ("each", "mean")

DECISION_RULE = (
    "Guarded acceptance on the measured interval (ILAC-G8:09/2019, 4.2): a criterion is PASS "
    "when, in every band of its range, the whole measured interval meets the limit; FAIL when, "
    "in at least one reliable band, the whole interval violates it; otherwise INCONCLUSIVE "
    "(the interval straddles the limit, or a band in the range is unreliable, SNR < 10 dB). A "
    "band-mean criterion uses the mean of the band values and of the interval bounds. For "
    "|measured − predicted| the distance from the prediction to the measured interval is judged "
    "the same way. A position's verdict is the worst of its criteria, the overall verdict the "
    "worst of all (FAIL > INCONCLUSIVE > PASS)."
)


@dataclass(frozen=True)
class Criterion:
    """One acceptance criterion for one position (limits in dB, band range in Hz, nominal)."""

    id: str
    kind: str
    position: str
    band_min_hz: float
    band_max_hz: float
    limit_db: float
    statistic: str = "each"

    @property
    def description(self) -> str:
        rng = f"{self.band_min_hz:g}–{self.band_max_hz:g} Hz"
        if self.kind == "min_il":
            what = "every band" if self.statistic == "each" else "band mean"
            return f"measured IL ≥ {self.limit_db:g} dB, {what}, {rng}"
        return f"|measured − predicted| IL ≤ {self.limit_db:g} dB, every band, {rng}"

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "kind": self.kind,
            "position": self.position,
            "band_min_hz": self.band_min_hz,
            "band_max_hz": self.band_max_hz,
            "limit_db": self.limit_db,
            "statistic": self.statistic,
            "description": self.description,
        }


@dataclass(frozen=True)
class CriteriaSet:
    """Criteria as written (``position`` may be ``"all"``) and where they came from."""

    criteria: tuple[Criterion, ...]
    source: str


@dataclass(frozen=True)
class Verdict:
    """The outcome of one criterion: the judged value with its interval (dB) and why."""

    criterion: Criterion
    verdict: str
    value_db: float | None
    low_db: float | None
    high_db: float | None
    reason: str

    def to_dict(self) -> dict[str, Any]:
        return {
            **self.criterion.to_dict(),
            "verdict": self.verdict,
            "value_db": self.value_db,
            "low_db": self.low_db,
            "high_db": self.high_db,
            "reason": self.reason,
        }


@dataclass(frozen=True)
class Assessment:
    """All verdicts, per position and overall (``overall`` is ``None`` without criteria)."""

    supplied: bool
    source: str | None
    verdicts: tuple[Verdict, ...]
    positions: tuple[tuple[str, str | None], ...]
    overall: str | None

    @property
    def statement(self) -> str:
        if not self.supplied:
            return "no acceptance criteria supplied"
        n = {v: sum(x.verdict == v for x in self.verdicts) for v in (PASS, FAIL, INCONCLUSIVE)}
        return (
            f"{len(self.verdicts)} criteria: {n[PASS]} pass, {n[FAIL]} fail, "
            f"{n[INCONCLUSIVE]} inconclusive"
        )


def worst(verdicts: Sequence[str]) -> str | None:
    """Combine verdicts: FAIL > INCONCLUSIVE > PASS; ``None`` for an empty sequence."""
    if not verdicts:
        return None
    return max(verdicts, key=lambda v: _SEVERITY[v])


def reaches(overall: str | None, fail_on: str) -> bool:
    """Whether the verdict ``overall`` is at least as bad as ``fail_on`` (``"fail"`` or
    ``"inconclusive"``, :data:`dropkit.options.FailOn`); no verdict never is."""
    return _SEVERITY.get(overall or "", -1) >= _SEVERITY[fail_on.upper()]


# -- parsing -----------------------------------------------------------------------------------
def parse_criteria(entries: Any, *, source: str, fmax_hz: float) -> CriteriaSet:
    """Validate a list of criterion tables (from TOML) into a :class:`CriteriaSet`."""
    if isinstance(entries, Mapping):
        entries = [entries]
    if not isinstance(entries, list) or not entries:
        raise ManifestError(f"{source}: expected one or more [[criteria]] tables")
    out = []
    for i, e in enumerate(entries, start=1):
        if not isinstance(e, Mapping):
            raise ManifestError(f"{source}: criterion {i} is not a table")
        cid = str(e.get("id", f"C{i}"))
        kind = e.get("kind")
        if kind not in KINDS:
            raise ManifestError(f"{source}: criterion {cid}: kind {kind!r} is not one of {KINDS}")
        stat = e.get("statistic", "each")
        if stat not in STATISTICS or (kind == "max_abs_difference" and stat != "each"):
            raise ManifestError(f"{source}: criterion {cid}: statistic {stat!r} not allowed")
        if "limit_db" not in e:
            raise ManifestError(f"{source}: criterion {cid}: limit_db is required")
        if "position" not in e:
            raise ManifestError(f"{source}: criterion {cid}: position is required")
        if kind == "min_il" and not ("band_min_hz" in e and "band_max_hz" in e):
            raise ManifestError(f"{source}: criterion {cid}: band_min_hz and band_max_hz required")
        try:
            lo = float(e.get("band_min_hz", 0.0))
            hi = float(e.get("band_max_hz", fmax_hz))
            limit = float(e["limit_db"])
        except (TypeError, ValueError):
            raise ManifestError(f"{source}: criterion {cid}: limits must be numbers") from None
        if not lo <= hi:
            raise ManifestError(f"{source}: criterion {cid}: band_min_hz > band_max_hz")
        out.append(Criterion(cid, kind, str(e["position"]), lo, hi, limit, stat))
    ids = [c.id for c in out]
    if len(set(ids)) != len(ids):
        raise ManifestError(f"{source}: criterion ids are not unique: {ids}")
    return CriteriaSet(tuple(out), source)


def load_criteria(path: Path, *, fmax_hz: float) -> CriteriaSet:
    """Read a criteria TOML file (``[[criteria]]`` tables, see the module docstring)."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ManifestError(f"criteria file {path} not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise ManifestError(f"criteria file {path}: {exc}") from None
    return parse_criteria(doc.get("criteria"), source=f"criteria file {path.name}",
                          fmax_hz=fmax_hz)


def criteria_from_campaign(campaign: Mapping[str, Any] | None, *, fmax_hz: float
                           ) -> CriteriaSet | None:
    """Criteria in the manifest (top-level ``[[criteria]]`` or ``[campaign] criteria``)."""
    if not campaign:
        return None
    entries = campaign.get("criteria")
    if entries is None and isinstance(campaign.get("campaign"), Mapping):
        entries = campaign["campaign"].get("criteria")
    if entries is None:
        return None
    return parse_criteria(entries, source="the campaign manifest", fmax_hz=fmax_hz)


# -- evaluation --------------------------------------------------------------------------------
def _arr(x: Sequence[float | None]) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in x], dtype=float)


def _fmt_bands(nominal: np.ndarray) -> str:
    return ", ".join(f"{f:g}" for f in nominal)


def _f(x: float) -> float | None:
    return None if not np.isfinite(x) else float(x)


def _judge_min_il(c: Criterion, nom: np.ndarray, il: np.ndarray, lo: np.ndarray,
                  hi: np.ndarray, ok: np.ndarray) -> Verdict:
    unrel = ~ok | ~np.isfinite(il)
    no_interval = ~unrel & ~(np.isfinite(lo) & np.isfinite(hi))
    if np.any(no_interval):  # e.g. one drop per section: guarded acceptance is impossible
        k = int(np.nanargmin(np.where(unrel, np.inf, il)))
        return Verdict(c, INCONCLUSIVE, _f(il[k]), None, None,
                       f"no measured interval in {_fmt_bands(nom[no_interval])} Hz "
                       "(too few drops)")
    if c.statistic == "mean":
        m, ml, mh = (float(np.mean(a)) for a in (il, lo, hi))
        if np.any(unrel):
            return Verdict(c, INCONCLUSIVE, _f(m), _f(ml), _f(mh),
                           f"unreliable band(s) in the range: {_fmt_bands(nom[unrel])} Hz")
        if ml >= c.limit_db:
            return Verdict(c, PASS, m, ml, mh, "")
        if mh < c.limit_db:
            return Verdict(c, FAIL, m, ml, mh, "the whole interval of the band mean is below "
                           "the limit")
        return Verdict(c, INCONCLUSIVE, m, ml, mh, "the interval of the band mean straddles "
                       "the limit")
    k = int(np.nanargmin(np.where(unrel, np.inf, il))) if np.any(~unrel) else 0
    value = (_f(il[k]), _f(lo[k]), _f(hi[k]))
    fails = ~unrel & (hi < c.limit_db)
    if np.any(fails):
        where = _fmt_bands(nom[fails])
        return Verdict(c, FAIL, *value, f"whole interval below the limit in {where} Hz")
    return _pass_or_inconclusive(c, value, nom, straddle=~unrel & (lo < c.limit_db),
                                 straddle_text="interval straddles the limit", unrel=unrel)


def _judge_difference(c: Criterion, nom: np.ndarray, il: np.ndarray, lo: np.ndarray,
                      hi: np.ndarray, ok: np.ndarray, pred: np.ndarray | None) -> Verdict:
    if pred is None or not np.any(np.isfinite(pred)):
        return Verdict(c, INCONCLUSIVE, None, None, None, "no prediction available")
    unrel = ~ok | ~np.isfinite(il) | ~np.isfinite(pred)
    no_interval = ~unrel & ~(np.isfinite(lo) & np.isfinite(hi))
    if np.any(no_interval):
        return Verdict(c, INCONCLUSIVE, float(np.max(np.abs(il - pred)[~unrel])), None, None,
                       f"no measured interval in {_fmt_bands(nom[no_interval])} Hz "
                       "(too few drops)")
    d = np.abs(il - pred)
    inside = (lo <= pred) & (pred <= hi)
    d_lo = np.where(inside, 0.0, np.minimum(np.abs(lo - pred), np.abs(hi - pred)))
    d_hi = np.maximum(np.abs(lo - pred), np.abs(hi - pred))
    if np.all(unrel):
        return Verdict(c, INCONCLUSIVE, None, None, None, "every band in the range is unreliable")
    r = ~unrel
    value = (float(np.max(d[r])), float(np.max(d_lo[r])), float(np.max(d_hi[r])))
    fails = r & (d_lo > c.limit_db)
    if np.any(fails):
        return Verdict(c, FAIL, *value, f"difference beyond the tolerance in "
                       f"{_fmt_bands(nom[fails])} Hz")
    return _pass_or_inconclusive(c, value, nom, straddle=r & (d_hi > c.limit_db),
                                 straddle_text="interval reaches beyond the tolerance",
                                 unrel=unrel)


def _pass_or_inconclusive(c: Criterion, value: tuple[float, float, float], nom: np.ndarray, *,
                          straddle: np.ndarray, straddle_text: str,
                          unrel: np.ndarray) -> Verdict:
    """The decision rule's last step, once no band fails: INCONCLUSIVE where an interval
    straddles the limit or a band is unreliable, else PASS."""
    parts = []
    if np.any(straddle):
        parts.append(f"{straddle_text} in {_fmt_bands(nom[straddle])} Hz")
    if np.any(unrel):
        parts.append(f"unreliable band(s): {_fmt_bands(nom[unrel])} Hz")
    if parts:
        return Verdict(c, INCONCLUSIVE, *value, "; ".join(parts))
    return Verdict(c, PASS, *value, "")


def evaluate(
    criteria: CriteriaSet | None,
    *,
    measured: Mapping[str, Any],
    predicted: Mapping[str, Any] | None,
) -> Assessment:
    """Judge every criterion on ``measured`` (an ``InsertionLoss.to_dict()``, i.e.
    ``dropkit il --json``) and ``predicted`` (the same for the predicted sections, or ``None``).

    Returns an :class:`Assessment`; positions without criteria get the verdict ``None``.
    """
    positions = list(measured["positions"])
    if criteria is None:
        return Assessment(False, None, (), tuple((p, None) for p in positions), None)
    nominal = np.array([b["nominal_hz"] for b in measured["bands"]], dtype=float)
    expanded: list[Criterion] = []
    for c in criteria.criteria:
        if c.position == "all":
            expanded += [Criterion(f"{c.id}-{p}", c.kind, p, c.band_min_hz, c.band_max_hz,
                                   c.limit_db, c.statistic) for p in positions]
        elif c.position not in positions:
            raise ManifestError(f"{criteria.source}: criterion {c.id}: position {c.position!r} "
                                f"was not measured in both sections (measured: "
                                f"{', '.join(positions)})")
        else:
            expanded.append(c)
    verdicts = []
    for c in expanded:
        sel = (nominal >= c.band_min_hz) & (nominal <= c.band_max_hz)
        if not np.any(sel):
            raise ManifestError(f"{criteria.source}: criterion {c.id}: no band between "
                                f"{c.band_min_hz:g} and {c.band_max_hz:g} Hz")
        m = measured["positions"][c.position]
        il, lo, hi = (_arr(m[k])[sel] for k in ("il_db", "low_db", "high_db"))
        ok = np.array(m["reliable"], dtype=bool)[sel]
        if c.kind == "min_il":
            verdicts.append(_judge_min_il(c, nominal[sel], il, lo, hi, ok))
        else:
            pred = None
            if predicted is not None and c.position in predicted["positions"]:
                pred = align_bands(measured, predicted, c.position)[sel]
            verdicts.append(_judge_difference(c, nominal[sel], il, lo, hi, ok, pred))
    per_pos = tuple(
        (p, worst([v.verdict for v in verdicts if v.criterion.position == p])) for p in positions
    )
    return Assessment(True, criteria.source, tuple(verdicts), per_pos,
                      worst([v.verdict for v in verdicts]))


def align_bands(measured: Mapping[str, Any], predicted: Mapping[str, Any], position: str
                ) -> np.ndarray:
    """Predicted IL (dB) of ``position`` on the measured bands (NaN where it has no value).

    Bands are matched by nominal frequency; both come from the same IEC 61260-1 band definition.
    """
    pmap = {
        float(b["nominal_hz"]): v
        for b, v in zip(predicted["bands"], predicted["positions"][position]["il_db"], strict=True)
    }
    return _arr([pmap.get(float(b["nominal_hz"])) for b in measured["bands"]])
