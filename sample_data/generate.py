"""Generate the SYNTHETIC sample campaign in ``sample_data/`` (fixed seeds; reproducible to the
tolerances in ``README.md``: the random draws exactly, the simulated signals within physical
tolerances, as BLAS round-off differs between CPUs).

    python sample_data/generate.py            # writes the files next to this script
    python sample_data/generate.py OUT_DIR    # or somewhere else

Two track sections (reference ``nomat``, treated ``mat``), five drops each, accelerometers on
rail, sleeper and ballast, 10 kHz, 1.7 s per drop with 0.5 s pre-trigger before the first
contact. Drops 1–3 of each section are DEWESoft-like CSV exports (in g, 6 decimals), drops 4–5
protobuf-batched MCAP logs (m/s², float64). ``README.md`` (next to this file) documents it all.

Signal source (:func:`field_drop`, the default): the dropkit simulator
(:func:`dropkit.sim.simulate_drop`) on a perturbed "site" — ballast stiffness scattered from
sleeper to sleeper (log-normal, CoV :data:`BALLAST_STIFFNESS_SCATTER`, its own seed per section),
pad damping × :data:`PAD_DAMPING_FACTOR` of the shipped value, drop height 25 ± 1 mm — whose
rail / sleeper / ballast accelerations (already through the simulator's DAQ anti-alias
decimation filter, :mod:`dropkit.sim._daq`) get what a field acquisition adds
(:func:`add_acquisition`): sensor noise, a DC offset and 50 Hz mains hum, the noise band-limited
by the same DAQ filter. Only the accelerometer channels are written (a field DAQ has no contact
force or wheel displacement).

:func:`synthetic_drop` is the old analytic stand-in (damped sines), kept as a FAST TEST SOURCE
for tests that need a campaign in milliseconds: ``generate(out_dir, source=synthetic_drop)``.
The committed files are NOT made with it.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import numpy as np

from dropkit.recording import Channel, Recording
from dropkit.units import STANDARD_GRAVITY_M_S2

#: master seed: drop heights, noise, DC offsets and hum phases are drawn from it in drop order
SEED = 20260301
FS_HZ = 10_000.0
N_DROPS = 5
CSV_DROPS = (1, 2, 3)  # the others are written as MCAP
START = datetime(2026, 3, 1, 9, 0, tzinfo=UTC)

#: (signal source) mat, drop number, random generator → Recording in m/s²
SignalSource = Callable[..., Recording]

# -- the simulated campaign (field_drop) ---------------------------------------------------------

#: record before the first contact, s: the DSP's per-band SNR comes from this noise
#: (dropkit.dsp._window takes its noise window before the event window's 0.05 s pre-trigger)
RECORD_PRE_TRIGGER_S = 0.5
#: record length, s: 0.5 s pre-trigger + 1.2 s after the first contact, which covers the DSP's
#: default event window (dropkit.dsp._window: 0.05 s before the onset + 1.0 s in all)
RECORD_DURATION_S = 1.7
#: nominal drop height, m (Hou et al. Table 1: 25 mm); each drop draws uniformly within ± scatter
DROP_HEIGHT_M = 0.025
DROP_HEIGHT_SCATTER_M = 0.001
#: ballast stiffness per sleeper: mean-one log-normal factors with this coefficient of variation
#: (dropkit.sim.params.SiteParams; "±15 % from sleeper to sleeper")
BALLAST_STIFFNESS_SCATTER = 0.15
#: the site's random ballast field: one seed per section (different pieces of track)
SITE_SEEDS: Mapping[str, int] = {"nomat": 4101, "mat": 4202}
#: pad (fastening) damping of the site relative to the shipped Table 1 value (7.5e4 N s/m)
PAD_DAMPING_FACTOR = 1.3

_POSITIONS = ("rail", "sleeper", "ballast")
_NAMES = ("ch1", "ch2", "ch3")
_RANGES_G = (1000.0, 100.0, 50.0)
#: sensor + cabling noise density, (m/s²)/√Hz, white over the DAQ passband: rail 0.015 →
#: ≈ 1.0 m/s² rms over 0–4.5 kHz (a ±1000 g shock accelerometer); sleeper and ballast sensors
#: (±100 g, ±50 g) are ten and twenty times quieter (≈ 0.1 and 0.05 m/s² rms)
NOISE_DENSITY_M_S2_RTHZ: Mapping[str, float] = {"rail": 0.015, "sleeper": 0.0015,
                                                "ballast": 0.00075}
#: DC offset per channel, m/s² (sensor zero offset + ADC offset; DC-coupled conditioning),
#: plus a small drift from drop to drop (normal, σ = 5 % of the offset)
DC_OFFSET_M_S2: Mapping[str, float] = {"rail": 1.8, "sleeper": -0.35, "ballast": 0.22}
DC_DRIFT_FRACTION = 0.05
#: 50 Hz mains hum (ground loop), amplitude m/s² per channel; random phase per drop
MAINS_HZ = 50.0
HUM_AMPLITUDE_M_S2: Mapping[str, float] = {"rail": 0.3, "sleeper": 0.03, "ballast": 0.02}
#: the noise is drawn at this multiple of FS_HZ and decimated through the DAQ filter
NOISE_OVERSAMPLING = 2


#: the shipped defaults the committed campaign was made with (before the geometry defaults:
#: isolated Zhai pyramid, mat stiffness on the full pyramid base), pinned so the generator keeps
#: reproducing the committed files within the README's tolerances (docs/model.md, "Reproducing
#: earlier results")
EARLIER_DEFAULTS = {"ballast.pyramid": "isolated", "mat.stiffness_n_m": 2.8544e7}


def site_params(*, mat: bool, height_m: float = DROP_HEIGHT_M) -> Any:
    """The perturbed site's parameter set for one section (a :class:`~dropkit.sim.TrackParams`).

    Shipped set (Hou et al. Table 1 + dropkit choices) with the earlier defaults
    (:data:`EARLIER_DEFAULTS`), ballast stiffness scattered per sleeper
    (CoV :data:`BALLAST_STIFFNESS_SCATTER`, seed :data:`SITE_SEEDS`), pad damping ×
    :data:`PAD_DAMPING_FACTOR`, and the drop height ``height_m`` [m].
    """
    from dropkit.sim import load_params

    nominal = load_params()
    section = "mat" if mat else "nomat"
    return load_params(overrides={
        **EARLIER_DEFAULTS,
        "site.ballast_stiffness_scatter": BALLAST_STIFFNESS_SCATTER,
        "site.seed": SITE_SEEDS[section],
        "pad.damping_n_s_m": PAD_DAMPING_FACTOR * nominal.pad.damping_n_s_m,
        "drop.height_m": height_m,
    })


def add_acquisition(clean_m_s2: np.ndarray, *, fs_hz: float,
                    rng: np.random.Generator) -> tuple[np.ndarray, dict[str, Any]]:
    """What the field acquisition adds to clean accelerations (3 × n: rail, sleeper, ballast).

    Sensor noise (white, :data:`NOISE_DENSITY_M_S2_RTHZ`) is drawn at
    ``NOISE_OVERSAMPLING · fs_hz`` and decimated through the simulator's DAQ anti-alias filter
    (:func:`dropkit.sim._daq.design_antialias`: flat to 0.4 fs, ≥ 100 dB from 0.5 fs), as the
    analogue noise goes through the DAQ's decimation filter; then a DC offset and 50 Hz hum.
    Returns the new array (the input is not changed) and what was drawn.
    """
    from dropkit.sim._daq import acquire, design_antialias

    n = clean_m_s2.shape[1]
    fs_in = NOISE_OVERSAMPLING * fs_hz
    sigma = np.array([NOISE_DENSITY_M_S2_RTHZ[p] for p in _POSITIONS]) * np.sqrt(fs_in / 2.0)
    raw = rng.standard_normal((3, n * NOISE_OVERSAMPLING)) * sigma[:, None]
    noise = acquire(raw, design_antialias(fs_in_hz=fs_in, fs_out_hz=fs_hz))[:, :n]
    dc = np.array([DC_OFFSET_M_S2[p] for p in _POSITIONS])
    dc = dc * (1.0 + DC_DRIFT_FRACTION * rng.standard_normal(3))
    phase = float(rng.uniform(0.0, 2.0 * np.pi))
    t = np.arange(n) / fs_hz
    hum = np.array([HUM_AMPLITUDE_M_S2[p] for p in _POSITIONS])[:, None] * np.sin(
        2.0 * np.pi * MAINS_HZ * t + phase)
    drawn = {"dc_offset_m_s2": dc.tolist(), "hum_phase_rad": phase}
    return clean_m_s2 + noise + dc[:, None] + hum, drawn


def field_drop(*, mat: bool, drop: int, rng: np.random.Generator) -> Recording:
    """One drop of the campaign: the simulator on the perturbed site, then the acquisition.

    Draws the drop height (uniform in :data:`DROP_HEIGHT_M` ± :data:`DROP_HEIGHT_SCATTER_M`),
    runs :func:`dropkit.sim.simulate_drop` (:data:`RECORD_DURATION_S`,
    :data:`RECORD_PRE_TRIGGER_S`, 10 kHz), keeps rail / sleeper / ballast acceleration [m/s²]
    and adds noise, DC and hum (:func:`add_acquisition`).
    """
    from dropkit.sim import simulate_drop

    section = "mat" if mat else "nomat"
    height_m = DROP_HEIGHT_M + DROP_HEIGHT_SCATTER_M * float(rng.uniform(-1.0, 1.0))
    params = site_params(mat=mat, height_m=height_m)
    sim = simulate_drop(params, mat=mat, duration_s=RECORD_DURATION_S, fs_out_hz=FS_HZ,
                        pre_trigger_s=RECORD_PRE_TRIGGER_S, section=section)
    srec = sim.recording
    clean = np.vstack([srec.signal(p) for p in _POSITIONS])
    data, drawn = add_acquisition(clean, fs_hz=FS_HZ, rng=rng)
    chans = tuple(
        Channel(name, position=pos, sensor_range=r * STANDARD_GRAVITY_M_S2)
        for name, pos, r in zip(_NAMES, _POSITIONS, _RANGES_G, strict=True)
    )
    t0 = START + timedelta(hours=2 if mat else 0, minutes=10 * drop)
    meta = {"section": section, "drop": drop, "synthetic": True, "drop_height_m": height_m,
            "params_hash": srec.meta["params_hash"], "n_impacts_model": len(sim.impacts), **drawn}
    return Recording(data=data, fs_hz=FS_HZ, channels=chans, t0=t0, meta=meta,
                     history=(f"field_drop(mat={mat}, drop={drop})", *srec.history))


# -- the analytic stand-in: FAST TEST SOURCE only ------------------------------------------------

STANDIN_DURATION_S = 1.0
STANDIN_PRE_TRIGGER_S = 0.1

#: (stand-in) mode frequency Hz → (damping ratio, amplitude m/s² at rail, sleeper, ballast)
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
    """FAST TEST SOURCE (not the committed data): an analytic damped-sine drop, 1 s, 0.1 s
    pre-trigger, rail / sleeper / ballast acceleration in m/s² at :data:`FS_HZ`, with white
    noise, DC offset and 50 Hz hum. Kept for ``tests/test_ingest_*.py`` and
    ``generate(out_dir, source=synthetic_drop)`` (a campaign in milliseconds).
    """
    n = int(round(STANDIN_DURATION_S * FS_HZ))
    t = np.arange(n) / FS_HZ
    data = np.zeros((3, n))
    modes = _MODES_MAT if mat else _MODES_NOMAT
    t_impact = STANDIN_PRE_TRIGGER_S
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
# SYNTHETIC sample campaign written by sample_data/generate.py (source {source}, seed {seed});
# not measured data (see sample_data/README.md).
[campaign]
id = "synthetic-2026-03"
site = "synthetic test site (dropkit simulator, perturbed track; generated)"
sample_rate_hz = 10000
reference_section = "nomat"
treated_section = "mat"
synthetic = true
wheelset_mass_kg = 1200
drop_height_mm = 25
wheelset_drops_per_section = 5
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
    out_dir: Path, *, source: SignalSource = field_drop, seed: int = SEED,
    progress: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write the campaign (CSV + MCAP files and ``campaign.toml``) to ``out_dir``.

    Parameters
    ----------
    out_dir : Path
        Output folder (created; files in it are overwritten).
    source : callable
        ``source(mat=…, drop=…, rng=…) -> Recording`` (m/s²): :func:`field_drop` (the committed
        campaign, ≈ 1.5 s per drop) or :func:`synthetic_drop` (fast test source).
    seed : int
        Master seed; every random draw comes from it in drop order (nomat 1–5, then mat 1–5).
    progress : callable, optional
        Called with a line per written file.

    Returns
    -------
    list of Path
        The data files in drop order, then ``campaign.toml``.
    """
    from dropkit.io._csv_export import write_dewesoft_csv
    from dropkit.io.mcap_export import write_batched_mcap

    out_dir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    manifest = [MANIFEST_HEAD.format(seed=seed, start=START.isoformat().replace("+00:00", "Z"),
                                     source=getattr(source, "__name__", "source"))]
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
            if progress is not None:
                progress(f"{path}  {path.stat().st_size / 1e3:.0f} kB")
    (out_dir / "campaign.toml").write_text("".join(manifest), encoding="utf-8")
    return [*written, out_dir / "campaign.toml"]


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent
    generate(out, progress=print)
