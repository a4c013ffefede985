"""Synthetic drop records for tests, benchmarks and notebooks: a damped-sine impact train.

Each impact at ``t_k`` with amplitude ``A_k`` excites every channel as a sum of damped modes
``a(t) = A_k·g_c·Σ_m w_m·exp(−ζ_m·ω_m·τ)·sin(ω_m·√(1−ζ_m²)·τ)``, ``τ = t − t_k ≥ 0``, plus white
Gaussian noise. The default modes sit near the track resonances of Hou et al. (51.7, 149.3 and
1570.8 Hz, §2.3) so the spectra look like a drop; nothing here is a model of the track.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from dropkit.recording import Channel, Recording

#: (frequency Hz, damping ratio, weight) of the default modes
DEFAULT_MODES: tuple[tuple[float, float, float], ...] = (
    (51.7, 0.15, 0.35),
    (149.3, 0.10, 0.25),
    (800.0, 0.05, 0.25),
    (1570.8, 0.02, 0.15),
)
#: default rail impact amplitudes of :func:`synthetic_drop`, m/s² (Hou et al. Table 2: 2960 m/s²
#: first impact, then the rebounds)
_DEFAULT_AMPLITUDES_M_S2: tuple[float, ...] = (2960.0, 1644.0, 800.0, 400.0)
#: default channel gains relative to the rail (Table 2 orders of magnitude: 2960 / 81 / 33 m/s²)
DEFAULT_GAINS: Mapping[str, float] = {"rail": 1.0, "sleeper": 0.03, "ballast": 0.012}
#: sensor ranges, m/s² (1000 g rail, 100 g sleeper, Hou et al. §4; ballast assumed 100 g)
DEFAULT_RANGES_M_S2: Mapping[str, float] = {"rail": 9806.65, "sleeper": 980.665,
                                           "ballast": 980.665}


def damped_modes(t_s: np.ndarray, modes: Sequence[tuple[float, float, float]]) -> np.ndarray:
    """``Σ_m w_m·exp(−ζ_m ω_m t)·sin(ω_d t)`` for ``t ≥ 0`` (zero before), normalised to peak 1."""
    t = np.asarray(t_s, dtype=float)
    y = np.zeros_like(t)
    pos = t >= 0
    tp = t[pos]
    acc = np.zeros_like(tp)
    for f, z, w in modes:
        om = 2 * np.pi * f
        acc += w * np.exp(-z * om * tp) * np.sin(om * np.sqrt(1 - z * z) * tp)
    y[pos] = acc
    return y


def synthetic_drop(
    *,
    fs_hz: float = 10_000.0,
    duration_s: float = 1.5,
    onsets_s: Sequence[float] = (0.2, 0.287, 0.345, 0.385),
    amplitudes_m_s2: Sequence[float] = _DEFAULT_AMPLITUDES_M_S2,
    gains: Mapping[str, float] | None = None,
    modes: Sequence[tuple[float, float, float]] = DEFAULT_MODES,
    noise_m_s2: float | Mapping[str, float] = 0.5,
    seed: int = 0,
    section: str = "synthetic",
    drop: int = 1,
    clipped: Sequence[str] = (),
) -> Recording:
    """A drop record with known impacts (onsets, amplitudes) on rail / sleeper / ballast.

    Parameters
    ----------
    fs_hz, duration_s : float
        Sample rate, Hz, and length, s.
    onsets_s, amplitudes_m_s2 : sequence of float
        Impact times, s, and rail amplitudes (scale of the mode sum), m/s².
    gains : mapping position → float
        Channel amplitude relative to the rail (default :data:`DEFAULT_GAINS`).
    modes : sequence of (Hz, ζ, weight)
    noise_m_s2 : float or mapping position → float
        Standard deviation of the added white noise, m/s².
    seed : int
        Noise seed (reproducible).
    section, drop : str, int
        Written to ``meta`` (with ``id = f"{section}-{drop:02d}"``).
    clipped : sequence of str
        Positions to mark as clipped (metadata only).

    Returns
    -------
    Recording
        One acceleration channel per position (``rail_acc``, …), m/s², flagged
        ``"synthetic"``; ``meta`` holds the onsets and amplitudes.

    Examples
    --------
    >>> from dropkit.dsp import synthetic_drop
    >>> rec = synthetic_drop()
    >>> rec
    <Recording section=synthetic drop=1 3 ch × 15000 @ 10000 Hz: rail_acc(rail), ...>
    >>> rec.meta["onsets_s"], rec.meta["amplitudes_m_s2"][0]
    ([0.2, 0.287, 0.345, 0.385], 2960.0)
    """
    gains = dict(DEFAULT_GAINS if gains is None else gains)
    n = int(round(duration_s * fs_hz))
    t = np.arange(n) / fs_hz
    rng = np.random.default_rng(seed)
    shape = np.zeros(n)
    peak = float(np.max(np.abs(damped_modes(np.arange(int(0.05 * fs_hz)) / fs_hz, modes))))
    for t0, a in zip(onsets_s, amplitudes_m_s2, strict=True):
        shape += a / peak * damped_modes(t - t0, modes)
    data, channels = [], []
    for pos, g in gains.items():
        sig = noise_m_s2[pos] if isinstance(noise_m_s2, Mapping) else noise_m_s2
        data.append(g * shape + sig * rng.standard_normal(n))
        channels.append(Channel(name=f"{pos}_acc", position=pos, quantity="acceleration",
                                unit_in="m/s^2", sensor_range=DEFAULT_RANGES_M_S2.get(pos),
                                clipped=pos in clipped, n_clipped=5 if pos in clipped else 0))
    return Recording(
        data=np.vstack(data), fs_hz=fs_hz, channels=tuple(channels),
        meta={"id": f"{section}-{drop:02d}", "section": section, "drop": drop,
              "source": "dropkit.dsp.synthetic", "onsets_s": list(onsets_s),
              "amplitudes_m_s2": list(amplitudes_m_s2)},
        flags=("synthetic",),
    )



def synthetic_drops(section: str, *, drops: Sequence[int] = (1, 2), scale: float = 1.0,
                    gains: Mapping[str, float] | None = None) -> list[Recording]:
    """The drops of one synthetic section: :func:`synthetic_drop` for each drop number.

    Parameters
    ----------
    section : str
        Section name (in each record's ``meta`` and id).
    drops : sequence of int
        Drop numbers; drop ``i`` has noise seed ``i``.
    scale : float
        Factor on the default impact amplitudes (``scale = 0.5``: levels 20·lg 2 ≈ 6.02 dB
        lower wherever the noise does not matter).
    gains : mapping position → float, optional
        As in :func:`synthetic_drop`.

    Returns
    -------
    list of Recording

    Examples
    --------
    >>> from dropkit.dsp import synthetic_drops
    >>> [(r.meta["id"], r.meta["amplitudes_m_s2"][0]) for r in synthetic_drops("mat", scale=0.5)]
    [('mat-01', 1480.0), ('mat-02', 1480.0)]
    """
    amplitudes = tuple(scale * a for a in _DEFAULT_AMPLITUDES_M_S2)
    return [synthetic_drop(section=section, drop=i, seed=i, amplitudes_m_s2=amplitudes,
                           gains=gains) for i in drops]

def add_synthetic_drops(store: Any, rail_gains: Mapping[str, float], *,
                        drops: Sequence[int] = (1, 2)) -> Any:
    """Fill a store with rail-only synthetic drops: sections by name, rail amplitude by gain.

    Parameters
    ----------
    store : Store
        Anything with :meth:`dropkit.Store.add`; each record goes in under its own section and
        drop number, its id as the source name and the raw bytes.
    rail_gains : mapping section → float
        The sections to add and the rail channel's amplitude relative to
        :func:`synthetic_drop`'s (two sections at gains 1 and 0.5 differ by 20·lg 2 ≈ 6.02 dB).
    drops : sequence of int
        Drop numbers of each section; drop ``i`` has noise seed ``i``.

    Returns
    -------
    Store
        ``store`` itself, for ``store = add_synthetic_drops(Store(path), …)``.

    Examples
    --------
    >>> import tempfile
    >>> from dropkit import Store
    >>> from dropkit.dsp import add_synthetic_drops
    >>> tmp = tempfile.TemporaryDirectory()
    >>> store = add_synthetic_drops(Store(tmp.name), {"nomat": 1.0, "mat": 0.5}, drops=(1, 2, 3))
    >>> sorted(store.sections()), sorted(i.drop for i in store.recordings(section="mat"))
    (['mat', 'nomat'], [1, 2, 3])
    >>> store.close()
    >>> tmp.cleanup()
    """
    for section, gain in rail_gains.items():
        for rec in synthetic_drops(section, drops=drops, gains={"rail": gain}):
            store.add(rec, section=section, drop=rec.meta["drop"], source_name=rec.meta["id"],
                      source_bytes=rec.meta["id"].encode())
    return store
