"""Impact detection and grouping on the project's own simulator output, against its contact truth.

Truth: the simulator's contact loop (independent of the detector): ``DropSimulation.contacts``
(every contact episode, from the exact contact force) and ``DropSimulation.impacts`` (episodes
grouped into major impacts by the wheel's flight height, :data:`dropkit.sim._impacts.MIN_FLIGHT_M`),
with ``flights_mm`` the wheel's max rise above the rail after each episode. The detector sees
only the accelerometer channels (a field DAQ has no contact force): the contact-force and
wheel-displacement channels are removed before detection.

Cases: wheel mass 600 / 1200 kg × isolated / overlapping ballast pyramid × without / with mat.
They hold what a fixed dead time got wrong: 1200 kg contacts of 14.6–23.5 ms (longer than the
old 12 ms dead time: a false onset at the release), and chatter touches after flights of
0.02–0.44 mm that belong to the impact before them. The recorded channels went through the
simulator's linear-phase anti-alias FIR (dropkit.sim._daq), which rings *before* the true onset.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from dropkit.dsp import detect_impacts, peak_table
from dropkit.dsp._settings import DEFAULT_MIN_FLIGHT_M
from dropkit.recording import Recording
from dropkit.sim import load_params, simulate_drop
from dropkit.sim._impacts import MIN_FLIGHT_M
from dropkit.sim.drop import DropSimulation

#: record length, s: 0.1 s pre-trigger plus every contact (the last starts at 0.359 s)
DURATION_S = 0.5
#: onset tolerance, s ("onset times to <= 1 ms")
ONSET_TOL_S = 1e-3
#: release tolerance, s: the release is dated from the rail's low-frequency motion (the wheel
#: leaves when the rail accelerates downward faster than g), 0.3–1.5 ms early on these records
RELEASE_TOL_S = 2e-3
#: flight-height tolerance, m, or FLIGHT_TOL_REL: a free flight of duration t rises h = g t²/8,
#: so an onset (or release) dated 0.5 ms off moves h by 2·0.5 ms / t, 2.2 % at the 46 ms flights
#: of these records
FLIGHT_TOL_M = 0.05e-3
FLIGHT_TOL_REL = 0.03

CASES = list(itertools.product((600.0, 1200.0), ("isolated", "overlap"), (False, True)))


@pytest.fixture(scope="module")
def sims() -> dict[tuple[float, str, bool], DropSimulation]:
    """One 0.5 s simulation per case (≈ 0.5 s each), shared by the tests of this module."""
    out = {}
    for mass, pyramid, mat in CASES:
        # the mat stiffness is pinned at the value the cases were chosen with (the isolated
        # pyramid's base area; the shipped default is the bounded area since)
        params = load_params(overrides={"wheel.mass_kg": mass, "ballast.pyramid": pyramid,
                                        "mat.stiffness_n_m": 2.8544e7})
        out[mass, pyramid, mat] = simulate_drop(params, mat=mat, duration_s=DURATION_S)
    return out


def _measured(rec: Recording, sigma_m_s2: float = 0.0, seed: int = 0, sign: float = 1.0
              ) -> Recording:
    """The accelerometer channels only (as a field DAQ records them), times ``sign``, plus white
    Gaussian noise of ``sigma_m_s2`` (a new recording)."""
    rows = [i for i, ch in enumerate(rec.channels) if ch.quantity == "acceleration"]
    rng = np.random.default_rng(seed)
    data = sign * rec.data[rows] + rng.normal(0.0, sigma_m_s2, (len(rows), rec.n_samples))
    return dataclasses.replace(rec, data=data, channels=tuple(rec.channels[i] for i in rows))


def test_thresholds_agree() -> None:
    """The detector's impact threshold is the simulator's definition of a major impact."""
    assert DEFAULT_MIN_FLIGHT_M == MIN_FLIGHT_M


def test_truth_holds_long_contacts_and_chatter(sims) -> None:
    """Guard on the truth: the cases really contain contacts longer than 12 ms (the 1200 kg first
    contact without mat, 14.6–14.8 ms; 600 kg contacts are shorter) and chatter (episodes
    grouped into one major impact, after flights below 0.5 mm) — so the tests below cover what a
    fixed dead time got wrong."""
    for (mass, _, mat), sim in sims.items():
        first = sim.contacts[0]
        if mass == 600.0 or not mat:
            assert (first.t_end_s - first.t_s > 0.012) == (mass == 1200.0)
    chatter = [k for k, sim in sims.items() if len(sim.contacts) > len(sim.impacts)]
    assert len(chatter) >= 5
    flights = np.concatenate([np.asarray(s.flights_mm[:-1]) for s in sims.values()])
    assert np.any((flights > 0.4) & (flights < 0.5)) and np.any((flights > 0.5) & (flights < 0.7))


@pytest.mark.parametrize("noise", [0.0, 0.5])
@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c}")
def test_impacts_follow_the_simulated_contacts(sims, case, noise: float) -> None:
    """One impact per simulated major impact (no false onset at a release, no chatter counted
    as an impact), onsets within 1 ms; inside each impact one touch per contact episode (onsets
    within 1 ms), the release of its last contact within 2 ms and the flight before it within
    0.05 mm (or 2 %) — from the accelerometers alone, noiseless and with 0.5 m/s² white noise."""
    sim = sims[case]
    imp = detect_impacts(_measured(sim.recording, noise, seed=1))
    assert imp.settings["grouping"] == "flight"
    assert len(imp) == len(sim.impacts), (imp.onsets_s, [i.t_s for i in sim.impacts])
    np.testing.assert_allclose(imp.onsets_s, [i.t_s for i in sim.impacts], atol=ONSET_TOL_S)
    first_episode = 0
    for got, want in zip(imp.impacts, sim.impacts, strict=True):
        episodes = sim.contacts[first_episode:first_episode + want.n_contacts]
        assert got.n_contacts == want.n_contacts
        np.testing.assert_allclose(got.contact_onsets_s, [e.t_s for e in episodes],
                                   atol=ONSET_TOL_S)
        if first_episode == 0:
            assert got.flight_before_m is None
        else:
            assert got.flight_before_m == pytest.approx(
                sim.flights_mm[first_episode - 1] * 1e-3, abs=FLIGHT_TOL_M, rel=FLIGHT_TOL_REL)
        if want is sim.impacts[-1]:
            assert got.release_s is None  # the wheel comes to rest on the rail
        else:
            assert got.release_s == pytest.approx(episodes[-1].t_end_s, abs=RELEASE_TOL_S)
        first_episode += want.n_contacts


def test_table2_second_impact_with_a_1200_kg_wheel(sims) -> None:
    """Table 2 with a 1200 kg wheel (isolated pyramid, no mat): the first contact lasts 14.6 ms;
    the second impact's first rail peak is the bounce's (the simulator's max |a| of its second
    major impact, ≈ 1177 m/s², within 1 %), not the release of the first contact (112 m/s²
    with the former 12 ms dead time)."""
    sim = sims[1200.0, "isolated", False]
    row = peak_table([detect_impacts(_measured(sim.recording))]).rows["rail"]
    assert row.second_m_s2 == pytest.approx(sim.impact_peaks_m_s2["rail"][1], rel=0.01)
    assert row.second_m_s2 == pytest.approx(1177.0, rel=0.02)
    assert row.first_m_s2 == pytest.approx(sim.impact_peaks_m_s2["rail"][0], rel=0.01)


@pytest.mark.parametrize("case", [(1200.0, "isolated", True), (1200.0, "overlap", False)],
                         ids=str)
def test_sensor_mounted_upside_down_groups_the_same(sims, case) -> None:
    """Negated accelerometer signals (polarity from the first contact): the same impacts and
    touches."""
    sim = sims[case]
    up = detect_impacts(_measured(sim.recording))
    down = detect_impacts(_measured(sim.recording, sign=-1.0))
    assert [i.n_contacts for i in down.impacts] == [i.n_contacts for i in up.impacts]
    np.testing.assert_allclose(down.onsets_s, up.onsets_s, atol=1e-4)
