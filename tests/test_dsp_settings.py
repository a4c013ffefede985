"""Analysis settings as objects (one home for every default), the metric registry, and library
messages that name the setting rather than a command-line flag."""

from __future__ import annotations

import dataclasses
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

from dropkit import dsp
from dropkit.dsp._campaign import resolve_exclude
from dropkit.dsp._settings import AnalysisSettings, ImpactSettings
from dropkit.dsp.metrics import metrics
from dropkit.dsp.synthetic import synthetic_drop
from dropkit.errors import DropkitError
from dropkit.plugins import PLUGINS_ENV, PluginError, _discover

REPO = Path(__file__).resolve().parents[1]


def test_impact_settings_object_and_keywords_detect_the_same() -> None:
    """A changed threshold given as an ImpactSettings or as a keyword gives the same impacts,
    and the settings recorded with them are the object's fields (noise_s only when set)."""
    rec = synthetic_drop(seed=3)
    by_object = dsp.detect_impacts(rec, settings=ImpactSettings(k_on=20.0, rise=2.0))
    by_keyword = dsp.detect_impacts(rec, k_on=20.0, rise=2.0)
    assert by_object == by_keyword
    assert by_object.settings["k_on"] == 20.0 and by_object.settings["rise"] == 2.0
    fields = {f.name for f in dataclasses.fields(ImpactSettings)} - {"noise_s"}
    assert set(by_object.settings) == fields | {"grouping"}
    with pytest.raises(TypeError, match="no setting k_onn"):
        dsp.detect_impacts(rec, k_onn=3.0)


def test_analysis_settings_replace_keeps_what_is_not_given() -> None:
    s = AnalysisSettings().replace(method="filterbank", averaging=None, pre_s=0.04)
    assert (s.method, s.averaging) == ("filterbank", "energy")
    assert (s.window.pre_s, s.window.length_s) == (0.04, AnalysisSettings().window.length_s)
    assert s.replace() is s
    with pytest.raises(TypeError, match=r"no setting windw .*settings: averaging"):
        s.replace(windw=None)
    with pytest.raises(DropkitError, match="method 'fir': must be one of fft, filterbank"):
        AnalysisSettings(method="fir")  # type: ignore[arg-type]


def test_settings_object_and_keywords_analyse_alike() -> None:
    """``settings=`` and the same fields as keywords give the same section analysis, and
    the settings reach the drops (window, method, averaging, SNR threshold)."""
    recs = [synthetic_drop(section="s", drop=d, seed=d) for d in (1, 2)]
    s = AnalysisSettings(method="filterbank", averaging="arithmetic", snr_min_db=6.0,
                         window=dsp.WindowSpec(pre_s=0.04, length_s=0.8))
    a = dsp.analyze_recordings(recs, section="s", settings=s)
    b = dsp.analyze_recordings(recs, section="s", method="filterbank", averaging="arithmetic",
                               snr_min_db=6.0, pre_s=0.04, length_s=0.8)
    assert a.to_dict() == b.to_dict()
    assert (a.method, a.averaging, a.window) == ("filterbank", "arithmetic", s.window)
    assert a.positions["rail"].snr_threshold_db == 6.0


def test_band_range_is_a_setting() -> None:
    rec = synthetic_drop(seed=1)
    a = dsp.analyze_recording(rec, settings=AnalysisSettings(fmin_hz=20.0, fmax_hz=1000.0))
    bands = a.levels["rail"].bands
    assert (bands.nominal_hz[0], bands.nominal_hz[-1]) == (20.0, 1000.0)


def test_cli_reads_its_defaults_from_the_settings() -> None:
    """No default is copied into the CLI: the options of analyze and il default to the
    settings' own, and the settings module loads without scipy (the CLI imports it for
    --help)."""
    from dropkit.cli import analyze as cli_analyze
    from dropkit.cli import opts

    defaults = AnalysisSettings()
    for command in (cli_analyze.analyze, cli_analyze.il_command):
        params = inspect.signature(command).parameters
        assert params["method"].default == defaults.method
        assert params["averaging"].default == defaults.averaging
        assert params["pre"].default is None and params["length"].default is None
    assert opts.ANALYSIS == defaults
    assert cli_analyze.settings(method="fft", averaging="energy", pre=None,
                                length=0.5) == defaults.replace(length_s=0.5)
    code = ("import sys, dropkit.dsp._settings, dropkit.cli.analyze; "
            "print('scipy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env={"PYTHONPATH": str(REPO / "src")})
    assert out.stdout.strip() == "False"


def test_library_messages_name_the_setting_not_a_flag() -> None:
    with pytest.raises(DropkitError) as exc:
        resolve_exclude(["nope"], ["a1", "b2"])
    assert str(exc.value).startswith("exclude 'nope': no recording") and "--" not in str(exc.value)
    with pytest.raises(DropkitError) as exc:
        dsp.campaign_sections(_NoCampaign())
    assert "--" not in str(exc.value) and "reference and treated" in str(exc.value)


class _NoCampaign:
    def campaign(self) -> None:
        return None


def test_the_shipped_metric_is_table_2() -> None:
    assert [m.name for m in metrics()] == ["peak_table"]
    rec = synthetic_drop(seed=2)
    sec = dsp.analyze_recordings([rec], section="s")
    assert sec.peak_table is sec.metrics["peak_table"]
    rows = sec.metric_rows()
    assert {r["position"] for r in rows} == {"rail", "sleeper", "ballast"}
    assert all(r["metric"] == "peak_table" and r["unit"] == "m/s²" for r in rows)


@pytest.mark.parametrize("name", ["impacts", "peak_table"])
def test_a_metric_may_not_take_a_used_name(name: str, tmp_path: Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "toy_clash.py").write_text(
        "from dropkit.dsp.metrics import Metric\n"
        f"METRIC = Metric(name={name!r}, description='x', unit='1', compute=lambda d: {{}})\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv(PLUGINS_ENV, "toy_clash")
    sys.modules.pop("toy_clash", None)
    _discover.cache_clear()
    try:
        with pytest.raises(PluginError, match=f"toy_clash.*METRIC.name '{name}' is taken"):
            metrics()
    finally:
        _discover.cache_clear()
        sys.modules.pop("toy_clash", None)
