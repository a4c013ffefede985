"""Impact detection on the project's own simulator output (dropkit.sim, shipped parameters =
Hou et al. Table 1): every contact episode found once, onsets within 1 ms (dropkit choice).

Truth: ``DropSimulation.contacts[*].t_s``, the contact start times of the simulator's contact loop
(independent of the detector). The recorded channels went through the simulator's linear-phase
anti-alias FIR (dropkit.sim.daq), which rings *before* the true onset — the realistic case a
"first sample above a few noise σ" onset gets wrong by up to 3 ms.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dropkit.dsp import detect_impacts
from dropkit.recording import Recording
from dropkit.sim import load_params, simulate_drop

#: record length, s: 0.1 s pre-trigger plus all contact episodes (the last starts at 0.209 s)
DURATION_S = 0.35
#: onset tolerance, s (dropkit choice: onset times to <= 1 ms)
ONSET_TOL_S = 1e-3


@pytest.fixture(scope="module")
def sims() -> dict[bool, tuple[Recording, np.ndarray]]:
    """One simulation per track type (≈ 1 s each), shared by the tests of this module. The
    earlier shipped defaults (isolated pyramid, k_mat = 2.8544e7 N/m) are pinned: the episode
    counts below are theirs."""
    params = load_params(overrides={"ballast.pyramid": "isolated", "mat.stiffness_n_m": 2.8544e7})
    out = {}
    for mat in (False, True):
        sim = simulate_drop(params, mat=mat, duration_s=DURATION_S)
        out[mat] = (sim.recording, np.array([float(i.t_s) for i in sim.contacts]))
    return out


def _with_noise(rec: Recording, sigma_m_s2: float, seed: int) -> Recording:
    """White Gaussian noise of ``sigma_m_s2`` added to the acceleration channels (a new array)."""
    rng = np.random.default_rng(seed)
    data = rec.data.copy()
    for i, ch in enumerate(rec.channels):
        if ch.quantity == "acceleration":
            data[i] += rng.normal(0.0, sigma_m_s2, data.shape[1])
    return dataclasses.replace(rec, data=data)


def _assert_matches(onsets_s: np.ndarray, truth_s: np.ndarray) -> None:
    """One detection per contact episode (no misses, no double triggers), each within 1 ms."""
    assert onsets_s.size == truth_s.size, (onsets_s, truth_s)
    np.testing.assert_allclose(onsets_s, truth_s, rtol=0, atol=ONSET_TOL_S)


@pytest.mark.parametrize("mat", [False, True])
def test_sim_truth_is_what_the_issue_describes(sims, mat: bool) -> None:
    """Guard on the truth itself: the shipped parameters give 4 contact episodes without the
    mat and 3 with it, the first at the end of the 0.1 s pre-trigger (simulate_drop default) —
    so the tests below really cover the small last bounces."""
    rec, truth = sims[mat]
    assert truth.size == (3 if mat else 4)
    assert truth[0] == pytest.approx(0.1, abs=1e-9)


@pytest.mark.parametrize("mat", [False, True])
def test_noiseless_sim_onsets_within_1_ms(sims, mat: bool) -> None:
    """Noiseless records: the noise floor is NOISE_FLOOR_REL of the peak, the DAQ filter's
    pre-ringing must not date the onset early."""
    rec, truth = sims[mat]
    _assert_matches(detect_impacts(rec).onsets_s, truth)


@pytest.mark.parametrize("mat", [False, True])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_noisy_sim_onsets_within_1_ms(sims, mat: bool, seed: int) -> None:
    """0.5 m/s² white noise on every accelerometer (a 10 kHz IEPE chain; the smallest contact
    peak on the high-passed rail signal is ≈ 33 m/s², i.e. well above the 8σ trigger)."""
    rec, truth = sims[mat]
    imp = detect_impacts(_with_noise(rec, 0.5, seed))
    _assert_matches(imp.onsets_s, truth)
    # the reported noise σ is the measured one of the high-passed pre-trigger (0.5 m/s² white
    # noise keeps 1 − 400/5000 of its power above 400 Hz: σ ≈ 0.48), within 10 % (1000 samples)
    assert imp.noise_sigma_m_s2 == pytest.approx(0.5 * np.sqrt(1 - 400 / 5000), rel=0.1)
