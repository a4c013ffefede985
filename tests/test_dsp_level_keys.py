"""Band levels and IL per position *and quantity*: a force channel gets levels and an insertion
loss of its own (key ``<position>_force``), checked against the scaling law of band energies."""

from __future__ import annotations

import numpy as np
import pytest

from dropkit.dsp import analyze_recordings, insertion_loss
from dropkit.dsp._event import level_key
from dropkit.recording import Channel, Recording

FS_HZ = 10_000.0


def _drop(force_scale: float, seed: int) -> Recording:
    """A 1.3 s record: a decaying 80 Hz + 900 Hz burst at 0.1 s on the rail (m/s²) over white
    noise, and a base force channel = ``force_scale`` × the same burst (N)."""
    t = np.arange(int(1.3 * FS_HZ)) / FS_HZ
    tau = np.clip(t - 0.1, 0.0, None)
    burst = np.where(t >= 0.1, np.exp(-tau / 0.05) * (2000 * np.sin(2 * np.pi * 80 * tau)
                                                     + 800 * np.sin(2 * np.pi * 900 * tau)), 0.0)
    rng = np.random.default_rng(seed)
    rail = burst + rng.normal(0.0, 0.05, t.size)
    data = np.vstack([rail, force_scale * burst])
    chans = (Channel("rail_acceleration", position="rail"),
             Channel("base_force", position="base", quantity="force", unit_in="N"))
    return Recording(data=data, fs_hz=FS_HZ, channels=chans, meta={"section": "s", "drop": 1})


def test_force_channel_levels_and_il() -> None:
    """Energies scale with the square of the amplitude: a base force 3 × the rail burst sits
    20 log10 3 = 9.54 dB above the rail's levels where the burst dominates the noise, and a
    treated base force at half the reference one gives an IL of 20 log10 2 = 6.02 dB in every
    band (noise-free channel)."""
    assert (level_key("rail", "acceleration"), level_key("base", "force")) == ("rail",
                                                                               "base_force")
    ref = analyze_recordings([_drop(3.0, seed=1)], section="ref")
    trt = analyze_recordings([_drop(1.5, seed=2)], section="trt")
    a = ref.recordings[0]
    assert set(a.levels) == {"rail", "base_force"}
    lr, lf = a.levels["rail"], a.levels["base_force"]
    fc = np.asarray(lr.bands.nominal_hz)
    strong = (fc >= 63) & (fc <= 1000)
    diff = 10 * np.log10(lf.energy_m2_s3[strong] / lr.energy_m2_s3[strong])
    np.testing.assert_allclose(diff, 20 * np.log10(3.0), atol=0.05)
    il = insertion_loss(ref, trt)
    np.testing.assert_allclose(il.positions["base_force"].il_db, 20 * np.log10(2.0), atol=1e-9)
    assert il.positions["rail"].il_db[strong] == pytest.approx(0.0, abs=0.05)
