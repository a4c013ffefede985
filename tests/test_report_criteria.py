"""Verdict logic on hand-built insertion-loss dicts whose outcome follows from the decision rule.

Each case states the interval and the limit, so the expected verdict is read off directly:
interval wholly above a minimum → PASS, wholly below → FAIL, straddling or unreliable →
INCONCLUSIVE; worst-of combination FAIL > INCONCLUSIVE > PASS.
"""

from __future__ import annotations

import pytest

from dropkit.errors import ManifestError
from dropkit.report import _criteria as c


def il(values: list[tuple[float, float, float, bool]], nominal=(40, 50, 63)) -> dict:  # noqa: ANN001
    """One position "rail" with bands (nominal) and (il, low, high, reliable) per band."""
    return {
        "bands": [{"nominal_hz": f, "centre_hz": float(f), "lower_hz": f * 0.89,
                   "upper_hz": f * 1.12} for f in nominal],
        "positions": {"rail": {
            "il_db": [v[0] for v in values], "low_db": [v[1] for v in values],
            "high_db": [v[2] for v in values], "reliable": [v[3] for v in values]}},
    }


def crit(kind="min_il", limit=10.0, stat="each", lo=40, hi=63, pos="rail"):  # noqa: ANN001, ANN201
    entry = {"kind": kind, "position": pos, "band_min_hz": lo, "band_max_hz": hi,
             "limit_db": limit}
    if kind == "min_il":
        entry["statistic"] = stat
    return c.parse_criteria([entry], source="test", fmax_hz=600.0)


def verdict(m, cs, pred=None) -> c.Verdict:  # noqa: ANN001
    a = c.evaluate(cs, measured=m, predicted=pred)
    assert len(a.verdicts) == 1
    return a.verdicts[0]


@pytest.mark.parametrize(
    ("bands", "expected"),
    [
        ([(15, 12, 18, True)] * 3, c.PASS),                                   # all above 10
        ([(15, 12, 18, True), (6, 4, 8, True), (15, 12, 18, True)], c.FAIL),   # 50 Hz below
        ([(15, 12, 18, True), (10.5, 9, 12, True), (15, 12, 18, True)], c.INCONCLUSIVE),
        ([(15, 12, 18, True), (15, 12, 18, False), (15, 12, 18, True)], c.INCONCLUSIVE),
        # a conclusive failure in a reliable band wins over an unreliable one
        ([(5, 3, 7, True), (15, 12, 18, False), (15, 12, 18, True)], c.FAIL),
        # limit exactly at the lower bound meets the limit (≥)
        ([(12, 10, 14, True)] * 3, c.PASS),
    ],
)
def test_min_il_each_band(bands, expected) -> None:  # noqa: ANN001
    assert verdict(il(bands), crit()).verdict == expected


def test_min_il_each_reports_worst_band() -> None:
    v = verdict(il([(15, 12, 18, True), (11, 10.5, 12, True), (14, 12, 16, True)]), crit())
    assert v.verdict == c.PASS and (v.value_db, v.low_db, v.high_db) == (11, 10.5, 12)


@pytest.mark.parametrize(
    ("bands", "expected", "mean"),
    [
        # means: il (20+8+11)/3 = 13, low (18+6+9)/3 = 11, high (22+10+13)/3 = 15 → PASS at 10
        ([(20, 18, 22, True), (8, 6, 10, True), (11, 9, 13, True)], c.PASS, (13, 11, 15)),
        # low mean (6+6+6)/3 = 6 < 10 < high mean 12 → straddles
        ([(9, 6, 12, True)] * 3, c.INCONCLUSIVE, (9, 6, 12)),
        ([(6, 5, 7, True)] * 3, c.FAIL, (6, 5, 7)),
    ],
)
def test_min_il_band_mean(bands, expected, mean) -> None:  # noqa: ANN001
    v = verdict(il(bands), crit(stat="mean"))
    assert v.verdict == expected
    assert (v.value_db, v.low_db, v.high_db) == pytest.approx(mean)


@pytest.mark.parametrize(
    ("bands", "expected"),
    [
        # lower bounds (9 + 10 + 11)/3 = 10 exactly: the band mean meets the limit (≥) → PASS
        ([(12, 9, 15, True), (13, 10, 16, True), (14, 11, 17, True)], c.PASS),
        # a hair below: 9.999…/… → the interval of the mean straddles the limit
        ([(12, 9, 15, True), (13, 10, 16, True), (14, 10.999, 17, True)], c.INCONCLUSIVE),
        # upper bounds (9 + 10 + 11)/3 = 10 exactly: not below the limit → INCONCLUSIVE
        ([(6, 3, 9, True), (7, 4, 10, True), (8, 5, 11, True)], c.INCONCLUSIVE),
        # a hair below → the whole interval of the mean is below the limit → FAIL
        ([(6, 3, 9, True), (7, 4, 10, True), (8, 5, 10.999, True)], c.FAIL),
    ],
)
def test_min_il_band_mean_at_the_boundary(bands, expected) -> None:  # noqa: ANN001
    """Guarded acceptance (ILAC-G8:09/2019, 4.2) at the limit itself: a lower bound *equal* to
    the minimum meets it, an upper bound equal to it is not a violation. The means are exact in
    binary floating point (30/3), so the comparison is decided by the rule, not by rounding."""
    assert verdict(il(bands), crit(limit=10.0, stat="mean")).verdict == expected


@pytest.mark.parametrize(
    ("band", "expected"),
    [
        ((12, 10, 14, True), c.PASS),          # lower bound = limit: meets it
        ((8, 6, 10, True), c.INCONCLUSIVE),    # upper bound = limit: not below it
        ((8, 6, 9.999, True), c.FAIL),
    ],
)
def test_min_il_each_band_at_the_boundary(band, expected) -> None:  # noqa: ANN001
    assert verdict(il([band] * 3), crit(limit=10.0)).verdict == expected


@pytest.mark.parametrize(
    ("pred_il", "expected"),
    [
        ([16, 16, 16], c.INCONCLUSIVE),  # measured [8, 12]: nearest end 4 = tolerance, farthest 8
        ([16.001, 16, 16], c.FAIL),      # nearest end beyond the tolerance
        ([14, 14, 14], c.PASS),          # farthest end 6 = tolerance 6: within
    ],
)
def test_max_abs_difference_at_the_boundary(pred_il, expected) -> None:  # noqa: ANN001
    m = il([(10, 8, 12, True)] * 3)
    limit = 4.0 if expected != c.PASS else 6.0
    v = verdict(m, crit(kind="max_abs_difference", limit=limit), pred=pred(pred_il))
    assert v.verdict == expected


def test_band_range_selects_nominal_bands() -> None:
    """Only the 50 Hz band is in 45–55 Hz: the failing 40 Hz band must not count."""
    bands = [(1, 0, 2, True), (15, 12, 18, True), (15, 12, 18, True)]
    assert verdict(il(bands), crit(lo=45, hi=55)).verdict == c.PASS
    with pytest.raises(ManifestError, match="no band between"):
        verdict(il(bands), crit(lo=1000, hi=2000))


def pred(values: list[float]) -> dict:
    m = il([(v, v, v, True) for v in values])
    return m


@pytest.mark.parametrize(
    ("pred_il", "expected", "value"),
    [
        # measured 10 [8, 12]; prediction 11 → |d| 1, distance to interval 0 … 3 ≤ 4 → PASS
        ([11, 11, 11], c.PASS, (1, 0, 3)),
        # prediction 13.5: 1.5 … 5.5 straddles 4
        ([11, 13.5, 11], c.INCONCLUSIVE, (3.5, 1.5, 5.5)),
        # prediction 17: distance 5 … 9 > 4 → FAIL
        ([11, 17, 11], c.FAIL, (7, 5, 9)),
    ],
)
def test_max_abs_difference(pred_il, expected, value) -> None:  # noqa: ANN001
    m = il([(10, 8, 12, True)] * 3)
    v = verdict(m, crit(kind="max_abs_difference", limit=4.0), pred=pred(pred_il))
    assert v.verdict == expected
    assert (v.value_db, v.low_db, v.high_db) == pytest.approx(value)


def test_max_abs_difference_without_prediction_is_inconclusive() -> None:
    v = verdict(il([(10, 8, 12, True)] * 3), crit(kind="max_abs_difference", limit=4.0))
    assert v.verdict == c.INCONCLUSIVE and "no prediction" in v.reason


def test_prediction_matched_by_nominal_band() -> None:
    """The prediction may cover other bands (here 31.5–80 Hz): 40/50/63 Hz are matched by
    nominal frequency, so a wrong value placed at 31.5 Hz must not leak into 40 Hz."""
    p = il([(99, 99, 99, True), (10, 10, 10, True), (10, 10, 10, True), (10, 10, 10, True),
            (99, 99, 99, True)], nominal=(31.5, 40, 50, 63, 80))
    v = verdict(il([(10, 9, 11, True)] * 3), crit(kind="max_abs_difference", limit=2.0), p)
    assert v.verdict == c.PASS and v.value_db == 0


def test_positions_and_overall_worst_of() -> None:
    m = il([(15, 12, 18, True)] * 3)
    m["positions"]["sleeper"] = {"il_db": [5] * 3, "low_db": [4] * 3, "high_db": [6] * 3,
                                 "reliable": [True] * 3}
    m["positions"]["ballast"] = {"il_db": [10] * 3, "low_db": [8] * 3, "high_db": [12] * 3,
                                 "reliable": [True] * 3}
    a = c.evaluate(crit(pos="all"), measured=m, predicted=None)
    assert dict(a.positions) == {"rail": c.PASS, "sleeper": c.FAIL, "ballast": c.INCONCLUSIVE}
    assert a.overall == c.FAIL
    assert [v.criterion.id for v in a.verdicts] == ["C1-rail", "C1-sleeper", "C1-ballast"]
    assert c.worst([c.PASS, c.INCONCLUSIVE]) == c.INCONCLUSIVE and c.worst([]) is None


def test_no_criteria() -> None:
    a = c.evaluate(None, measured=il([(15, 12, 18, True)] * 3), predicted=None)
    assert not a.supplied and a.overall is None and a.statement == "no acceptance criteria supplied"
    assert dict(a.positions) == {"rail": None}


def test_unknown_position_is_an_error() -> None:
    with pytest.raises(ManifestError, match="'wheel' was not measured"):
        c.evaluate(crit(pos="wheel"), measured=il([(15, 12, 18, True)] * 3), predicted=None)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[[criteria]]\nkind='max_il'\nposition='rail'\nlimit_db=1", "kind 'max_il'"),
        ("[[criteria]]\nkind='min_il'\nposition='rail'\nlimit_db=1", "band_min_hz and"),
        ("[[criteria]]\nkind='min_il'\nposition='rail'\nband_min_hz=1\nband_max_hz=2",
         "limit_db is required"),
        ("[[criteria]]\nkind='min_il'\nposition='rail'\nband_min_hz=9\nband_max_hz=2\n"
         "limit_db=1", "band_min_hz > band_max_hz"),
        ("criteria = 3", "expected one or more"),
        ("[[criteria", "criteria file"),
    ],
)
def test_bad_criteria_files(tmp_path, text, match) -> None:  # noqa: ANN001
    p = tmp_path / "crit.toml"
    p.write_text(text)
    with pytest.raises(ManifestError, match=match):
        c.load_criteria(p, fmax_hz=600.0)


def test_criteria_file_and_manifest(tmp_path) -> None:  # noqa: ANN001
    p = tmp_path / "crit.toml"
    p.write_text("[[criteria]]\nkind='max_abs_difference'\nposition='all'\nlimit_db=5\n")
    cs = c.load_criteria(p, fmax_hz=600.0)
    assert cs.criteria[0].band_max_hz == 600.0 and cs.criteria[0].id == "C1"
    assert c.criteria_from_campaign({"campaign": {"id": "x"}}, fmax_hz=600) is None
    m = c.criteria_from_campaign({"criteria": [{"kind": "min_il", "position": "rail",
                                                "band_min_hz": 40, "band_max_hz": 125,
                                                "limit_db": 10}]}, fmax_hz=600)
    assert m.source == "the campaign manifest" and m.criteria[0].limit_db == 10
    with pytest.raises(ManifestError, match="not found"):
        c.load_criteria(tmp_path / "none.toml", fmax_hz=600.0)


@pytest.mark.parametrize("stat", ["each", "mean"])
def test_missing_interval_is_inconclusive(stat: str) -> None:
    """One drop per section gives no interval (null in il --json): the rule cannot decide,
    however far the value is from the limit."""
    m = il([(30, None, None, True)] * 3)
    v = verdict(m, crit(stat=stat))
    assert v.verdict == c.INCONCLUSIVE and "no measured interval" in v.reason
    v = verdict(m, crit(kind="max_abs_difference", limit=4.0), pred=pred([30, 30, 30]))
    assert v.verdict == c.INCONCLUSIVE and v.value_db == 0
