"""Calibration of viscoelastic layers: the keys a standard-linear-solid mat adds through the
layer registry, its default stages, and a stiffening ratio recovered from a synthetic campaign;
a Kelvin–Voigt and a standard-linear-solid mat are two parameter files of one site and both
calibrate."""

from __future__ import annotations

import numpy as np
import pytest

from dropkit.dsp._campaign import analyze_recordings
from dropkit.dsp._window import WindowSpec
from dropkit.sim import load_params, simulate_drop
from dropkit.sim.params import shipped_path
from dropkit.studies._calibrate import CalibrationSpec, build_parameters, calibrate_sections
from dropkit.studies._fit import CalibrationError

SLS_FILE = str(shipped_path("mat_sls.toml"))
SITE = (0.5, 2.0)


def _stage2(path: str | None) -> dict:
    _, p2 = build_parameters(CalibrationSpec(params_path=path))
    return {p.key: (p.low, p.high) for p in p2}


def test_default_fit_of_the_two_model_classes_of_one_site() -> None:
    """The shipped (Kelvin–Voigt) mat fits its N s/m damping; the standard linear solid of
    the same site fits its stiffening ratio (1.2–4) and loss factor (0.05–0.35) instead; the
    static stiffness (bedding modulus) and the site factors in both; stage 1 is the same."""
    kv, sls = _stage2(None), _stage2(SLS_FILE)
    common = {"mat.bedding_modulus_n_m3": (1e7, 1.5e8), "site_factor.ballast_stiffness": SITE,
              "site_factor.subgrade_stiffness": SITE}
    assert kv == {**common, "mat.damping_n_s_m": (3e3, 1e5)}
    assert sls == {**common, "mat.stiffening_ratio": (1.2, 4.0), "mat.loss_factor": (0.05, 0.35)}
    s1 = [build_parameters(CalibrationSpec(params_path=p))[0] for p in (None, SLS_FILE)]
    assert [p.key for p in s1[0]] == [p.key for p in s1[1]]


def test_a_key_the_model_does_not_use_is_refused() -> None:
    """The stiffening ratio of a Kelvin–Voigt mat would not change the simulation."""
    with pytest.raises(CalibrationError, match=r'mat\.stiffening_ratio acts with model = "sls"'):
        build_parameters(CalibrationSpec(fit=("mat.stiffening_ratio",)))


def _section(path: str, overrides: dict, *, mat: bool, name: str, seed: int):
    """Two drops (25 ± 1 mm), white noise well below the drop (as the calibration tests)."""
    rng = np.random.default_rng(seed)
    recs = []
    for d in range(2):
        over = overrides | {"drop.height_m": 0.025 + 0.001 * rng.uniform(-1, 1)}
        rec = simulate_drop(load_params(path, overrides=over), mat=mat, duration_s=0.6,
                            pre_trigger_s=0.1, section=name).recording
        data = rec.data.copy()
        noise = {"rail": 0.5, "sleeper": 0.02, "ballast": 0.01}
        for i, ch in enumerate(rec.channels):
            if ch.quantity == "acceleration":
                data[i] += noise[ch.position] * rng.standard_normal(data.shape[1])
        recs.append(rec.replace(data=data, meta=rec.meta | {"id": f"{name}-{d + 1}",
                                                             "drop": d + 1}))
    return analyze_recordings(recs, section=name, window=WindowSpec(pre_s=0.05, length_s=0.45))


def test_stiffening_ratio_recovered_from_a_campaign() -> None:
    """A treated section simulated with the mat stiffening 1.6 at 20 Hz (the file: 1.3): the
    calibration from the file's value gives it back within 5 %, inside its 95 % interval."""
    ref = _section(SLS_FILE, {}, mat=False, name="ref", seed=1)
    tr = _section(SLS_FILE, {"mat.stiffening_ratio": 1.6}, mat=True, name="tr", seed=2)
    spec = CalibrationSpec(fit=("mat.stiffening_ratio",), starts=1, bands_hz=(16.0, 630.0),
                           params_path=SLS_FILE)
    res = calibrate_sections(ref, tr, spec)
    [est] = res.stages[-1].estimates
    assert est.value == pytest.approx(1.6, rel=0.05)
    assert est.low_95 <= 1.6 <= est.high_95
