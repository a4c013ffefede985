"""The simulated drops of a fit are analysed on the fitted bands only (studies/_calibrate.py).

Truth: the full analysis of the measured drops (:func:`dropkit.dsp.analyze_recording` on all
bands from 1 Hz) of the same simulated record: the reduced analysis gives the same flight time
and peak ratio, and band levels within :data:`TOL_DB` (the transform is shorter, so the band
sums' partial bins differ a little) with the FFT method, the same levels with the filter bank.
"""

from __future__ import annotations

import numpy as np
import pytest

from dropkit.dsp._campaign import analyze_recording, default_bands
from dropkit.dsp._window import WindowSpec
from dropkit.sim import load_params, simulate_drop
from dropkit.studies._calibrate import SINGLE_DROP, SimTask, simulate_targets
from dropkit.studies._targets import simulated_targets

WINDOW = WindowSpec(pre_s=0.05, length_s=0.5)
#: dropkit choice: far below the drop-to-drop standard error of a measured mean (0.05 dB)
TOL_DB = 0.02
BANDS = default_bands(10_000.0)
NOMINAL_HZ = np.asarray(BANDS.nominal_hz)


def _masks(fmin_hz: float, fmax_hz: float) -> dict[str, np.ndarray]:
    band = (NOMINAL_HZ >= fmin_hz) & (NOMINAL_HZ <= fmax_hz)
    return {"rail": band, "sleeper": band, "ballast": band & (NOMINAL_HZ >= 31.5)}


@pytest.mark.parametrize("mat, overrides, method, tol_db", [
    (False, {}, "fft", TOL_DB),
    (True, {}, "fft", TOL_DB),
    (False, {"pad.stiffness_n_m": 4e7, "pad.damping_n_s_m": 5e3,
             "subgrade.stiffness_n_m": 2e8}, "fft", TOL_DB),
    (True, {"mat.bedding_modulus_n_m3": 1e7}, "fft", TOL_DB),
    (True, {}, "filterbank", 1e-9),
])
def test_fitted_bands_give_the_full_analysis_levels(mat, overrides, method, tol_db):
    masks = _masks(16.0, 630.0)
    task = SimTask(params_path=None, mat=mat, section="x", duration_s=0.7, pre_trigger_s=0.1,
                   window=WINDOW, band_index=np.asarray(BANDS.index), method=method,
                   masks=masks, heights=SINGLE_DROP)
    got = simulate_targets(task, overrides)
    sim = simulate_drop(load_params(None, overrides=overrides), mat=mat, duration_s=0.7,
                        pre_trigger_s=0.1, section="x")
    full = simulated_targets(analyze_recording(sim.recording, window=WINDOW, bands=BANDS,
                                               method=method), masks)
    assert got.flight_s == full.flight_s and got.log_peak_ratio == full.log_peak_ratio
    for p in masks:
        assert got.level_db[p].shape == (int(masks[p].sum()),)
        np.testing.assert_allclose(got.level_db[p], full.level_db[p], rtol=0, atol=tol_db,
                                   err_msg=p)


def test_the_fitted_span_runs_from_the_lowest_to_the_highest_fitted_band():
    masks = _masks(20.0, 400.0) | {"deck": (NOMINAL_HZ >= 50.0) & (NOMINAL_HZ <= 500.0)}
    task = SimTask(params_path=None, mat=False, section="x", duration_s=0.7, pre_trigger_s=0.1,
                   window=WINDOW, band_index=np.asarray(BANDS.index), method="fft",
                   masks=masks)
    span = task.fitted_span()
    assert (NOMINAL_HZ[span][0], NOMINAL_HZ[span][-1]) == (20.0, 500.0)
