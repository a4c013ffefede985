"""Generate the SYNTHETIC sample campaign in ``sample_data/`` (fixed seed, reproducible).

    python sample_data/generate.py            # writes the files next to this script

Two track sections (reference ``nomat``, treated ``mat``), five drops each, accelerometers on
rail, sleeper and ballast, 10 kHz, 1 s per drop with 0.1 s pre-trigger. Drops 1–3 of each
section are DEWESoft-like CSV exports (in g), drops 4–5 protobuf-batched MCAP logs (m/s²).

The signal source is a function (:func:`synthetic_drop`, signature of :data:`SignalSource`) so a
later issue can swap in the simulator: ``generate(out_dir, source=my_source)``.

Signal model (not physics, a plausible stand-in): each wheel impact excites a sum of damped
modes near 50 / 150 / 1000 / 1570 Hz (Hou et al.: receptance peaks 51.7, 149.3 and 1570.8 Hz);
impacts follow a bounce train (no mat: 4 impacts, first bounce 9.33 mm; mat: 2 impacts, first
bounce 3.82 mm — Hou et al. §3.1); the mat moves energy from 40–125 Hz to below 40 Hz (a
softer support: a ~30 Hz mode replaces most of the 50 Hz one — Hou et al. §3.3). First-impact
peaks are of the paper's order (rail ~3000 m/s², sleeper ~80, ballast ~35 m/s², Table 2).
Measurement artefacts: white noise, a DC offset per channel, 50 Hz mains hum.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np

from dropkit.recording import Channel, Recording
from dropkit.units import STANDARD_GRAVITY_M_S2

SEED = 20260301
FS_HZ = 10_000.0
DURATION_S = 1.0
PRE_TRIGGER_S = 0.1
N_DROPS = 5
CSV_DROPS = (1, 2, 3)  # the others are written as MCAP
START = datetime(2026, 3, 1, 9, 0, tzinfo=UTC)

#: (signal source) mat, drop number, random generator → Recording in m/s²
SignalSource = Callable[..., Recording]

#: mode frequency Hz → (damping ratio, amplitude m/s² per position: rail, sleeper, ballast)
_MODES_NOMAT = {
    50.0: (0.15, (300.0, 40.0, 20.0)),
    150.0: (0.10, (500.0, 30.0, 10.0)),
    1000.0: (0.05, (1900.0, 20.0, 6.0)),
    1570.0: (0.02, (800.0, 6.0, 2.0)),
}
_MODES_MAT = {
    30.0: (0.20, (450.0, 70.0, 40.0)),
    50.0: (0.15, (60.0, 8.0, 4.0)),
    150.0: (0.10, (330.0, 20.0, 7.0)),
    1000.0: (0.05, (1800.0, 18.0, 5.0)),
    1570.0: (0.02, (800.0, 6.0, 2.0)),
}
#: bounce trains: (delay after the previous impact s, relative amplitude)
_IMPACTS = {
    False: ((0.0, 1.0), (0.087, 0.56), (0.049, 0.30), (0.029, 0.15)),  # 2·sqrt(2h/g), h=9.33 mm…
    True: ((0.0, 1.0), (0.056, 0.44)),  # h = 3.82 mm
}
_NOISE = (2.0, 0.2, 0.1)  # white noise std, m/s²
_DC = (1.5, -0.3, 0.2)  # DC offsets, m/s²
_HUM = (0.5, 0.05, 0.05)  # 50 Hz mains hum amplitude, m/s²
_NAMES = ("ch1", "ch2", "ch3")
_POSITIONS = ("rail", "sleeper", "ballast")
_RANGES_G = (1000.0, 100.0, 50.0)


def synthetic_drop(*, mat: bool, drop: int, rng: np.random.Generator) -> Recording:
    """One synthetic drop: rail, sleeper, ballast acceleration in m/s² at :data:`FS_HZ`."""
    n = int(round(DURATION_S * FS_HZ))
    t = np.arange(n) / FS_HZ
    data = np.zeros((3, n))
    modes = _MODES_MAT if mat else _MODES_NOMAT
    t_impact = PRE_TRIGGER_S
    for delay, rel in _IMPACTS[mat]:
        t_impact += delay * rng.uniform(0.97, 1.03)
        tau = t - t_impact
        on = tau >= 0
        for f_hz, (zeta, amps) in modes.items():
            f = f_hz * rng.uniform(0.98, 1.02)
            w = 2 * np.pi * f
            wd = w * np.sqrt(1 - zeta**2)
            shape = np.zeros(n)
            shape[on] = np.exp(-zeta * w * tau[on]) * np.sin(wd * tau[on])
            for i, a in enumerate(amps):
                data[i] += rel * a * rng.uniform(0.95, 1.05) * shape
    hum_phase = rng.uniform(0, 2 * np.pi)
    for i in range(3):
        data[i] += _DC[i] + _HUM[i] * np.sin(2 * np.pi * 50.0 * t + hum_phase)
        data[i] += rng.normal(scale=_NOISE[i], size=n)
    chans = tuple(
        Channel(name, position=pos, sensor_range=r * STANDARD_GRAVITY_M_S2)
        for name, pos, r in zip(_NAMES, _POSITIONS, _RANGES_G, strict=True)
    )
    section = "mat" if mat else "nomat"
    t0 = START + timedelta(hours=2 if mat else 0, minutes=10 * drop)
    return Recording(
        data=data, fs_hz=FS_HZ, channels=chans, t0=t0,
        meta={"section": section, "drop": drop, "synthetic": True},
        history=(f"synthetic_drop(mat={mat}, drop={drop})",),
    )


MANIFEST_HEAD = """\
# SYNTHETIC sample campaign written by sample_data/generate.py (seed {seed}); not measured data.
[campaign]
id = "synthetic-2026-03"
site = "synthetic test site (generated)"
sample_rate_hz = 10000
reference_section = "nomat"
treated_section = "mat"
synthetic = true
wheelset_mass_kg = 1200
drop_height_mm = 25
operator = "generate.py"
start_time = {start}

[sections.nomat]
label = "ballasted track without mat"
has_mat = false

[sections.mat]
label = "ballasted track with ballast mat"
has_mat = true

[signoff]
prepared_by = "dropkit sample data"
checked_by = ""
"""

ENTRY = """
[[recordings]]
file = "{file}"
section = "{section}"
drop = {drop}
units = "{units}"
{channels}
time = {time}
"""
#: CSV columns are named ch1…ch3 (the manifest says where each sensor was); MCAP channels are
#: named by topic (/accel/rail …) and the ranges are given by position
CSV_CHANNELS = """\
channels = { ch1 = "rail", ch2 = "sleeper", ch3 = "ballast" }
sensor_range_g = { ch1 = 1000, ch2 = 100, ch3 = 50 }"""
MCAP_CHANNELS = """\
channels = { "/accel/rail" = "rail", "/accel/sleeper" = "sleeper", "/accel/ballast" = "ballast" }
sensor_range_g = { rail = 1000, sleeper = 100, ballast = 50 }"""


def generate(
    out_dir: Path, *, source: SignalSource = synthetic_drop, seed: int = SEED
) -> list[Path]:
    """Write the campaign (CSV + MCAP files and ``campaign.toml``) to ``out_dir``."""
    from dropkit.io.csv_export import write_dewesoft_csv
    from dropkit.io.mcap_export import write_batched_mcap

    out_dir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    manifest = [MANIFEST_HEAD.format(seed=seed, start=START.isoformat().replace("+00:00", "Z"))]
    written = []
    for section, mat in (("nomat", False), ("mat", True)):
        for drop in range(1, N_DROPS + 1):
            rec = source(mat=mat, drop=drop, rng=rng)
            if drop in CSV_DROPS:
                path, units, chans = out_dir / f"{section}_drop{drop}.csv", "g", CSV_CHANNELS
                # 6 decimals in g = 1e-5 m/s², far below the noise; keeps the files small
                write_dewesoft_csv(rec, path, units=units, decimals=6)
            else:
                path, units, chans = out_dir / f"{section}_drop{drop}.mcap", "m/s^2", MCAP_CHANNELS
                write_batched_mcap(rec, path, encoding="protobuf", block_size=1000)
            written.append(path)
            time = rec.t0.isoformat().replace("+00:00", "Z") if rec.t0 else '""'
            manifest.append(ENTRY.format(file=path.name, section=section, drop=drop,
                                         units=units, channels=chans, time=time))
    (out_dir / "campaign.toml").write_text("".join(manifest), encoding="utf-8")
    return [*written, out_dir / "campaign.toml"]


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent
    for p in generate(out):
        print(f"{p}  {p.stat().st_size / 1e3:.0f} kB")
