"""The wheelset drop: track model → reduced basis → contact integration → DAQ-like Recording.

``simulate_drop(params, mat=...)`` builds the track (:func:`dropkit.sim._track.build_track`),
reduces it to a small basis, integrates the rigid wheel falling onto it through the Hertz
contact (:mod:`dropkit.sim._integrate`), and records the channels a field acquisition would
(:mod:`dropkit.sim._daq`): wheel displacement, contact force, rail acceleration at the drop
point, acceleration of every recorded level of the support nearest to it (sleeper, ballast,
deck: :func:`drop_outputs`), and the force transmitted into the base below the lowest resilient
layer at that support. All motion channels are positive **upwards** (accelerometer convention);
forces are positive in compression (the contact force pushing the rail down, the base force
pushing the base down).

The reduction (Krylov or eigen basis, the outputs) is :mod:`dropkit.sim._reduction`; the complex
modes of the projected system (non-proportional damping, :mod:`dropkit.sim._statespace`) are
then integrated exactly (:mod:`dropkit.sim._integrate`). :func:`simulate_drop` takes its
keywords as one :class:`~dropkit.sim._settings.DropSettings` and runs one function per stage:
the time grid (:func:`~dropkit.sim._settings.time_grid`), the reduced track or its cached copy
(:func:`_reduced_drop`), the contact loop with its energy balance (:func:`_contact_loop`), the
channels on the internal grid (:func:`_internal_channels`), the recording (:func:`_recording`),
and what is measured on it (:func:`_measure`); the result is a :class:`DropSimulation`.
Accuracy against a direct Newmark run of the full FE model and timings:
``benchmarks/simulate.py``, docs/benchmarks-simulate.md.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from os import PathLike
from typing import Any

import numpy as np

from dropkit.recording import Channel, Recording
from dropkit.sim._blas import one_blas_thread
from dropkit.sim._cache import REDUCTION_CACHE, reduction_key
from dropkit.sim._daq import acquire
from dropkit.sim._energy import EnergyBalance, energy_balance
from dropkit.sim._impacts import (  # noqa: F401  (contact_episodes: public here too)
    MIN_FLIGHT_M,
    Impact,
    contact_episodes,
    major_impacts,
)
from dropkit.sim._integrate import (
    ContactHistory,
    ModalStateSpace,
    WheelDrop,
    integrate_contact,
)
from dropkit.sim._outputs import DropOutputs, drop_outputs  # noqa: F401  (public here too)
from dropkit.sim._reduction import (  # noqa: F401  (re-exported: public here too)
    DEFAULT_F_MAX_HZ,
    DEFAULT_KRYLOV_DEPTH,
    DEFAULT_N_SHIFTS,
    OUTPUTS,
    Observation,
    _ritz,
    eigen_basis,
    krylov_basis,
    reduce_track,
)
from dropkit.sim._response import track_response
from dropkit.sim._settings import (  # noqa: F401  (re-exported: public here too)
    CONTACT_STEP_OMEGA,
    DEFAULT_OVERSAMPLING,
    MAX_INTERNAL_STEPS,
    DropSettings,
    TimeGrid,
    as_params,
    time_grid,
)
from dropkit.sim._track import build_track
from dropkit.sim.contact import HertzContact
from dropkit.sim.layers import resolve_layers, section_name
from dropkit.sim.params import TrackParams

#: complex modes above this fraction of the internal rate go to the static residual (they
#: cannot be resolved on the grid; with the defaults none is dropped: the highest is ≈ 20 kHz)
MODE_CUTOFF_FRACTION = 0.4


@dataclass(frozen=True)
class _ReducedDrop:
    """What :data:`dropkit.sim._cache.REDUCTION_CACHE` keeps per track: the reduced track,
    its outputs, and the name of the link landing on the base."""

    track: ModalStateSpace
    outputs: DropOutputs
    base_link: str


# -- the drop ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class DropSimulation:
    """Result of :func:`simulate_drop` (``to_dict()`` is ``dropkit simulate --json``).

    Attributes
    ----------
    recording : Recording
        Channels at ``fs_out_hz``: ``wheel_displacement`` (m, position wheel),
        ``contact_force`` (N, wheel), ``rail_acceleration``, ``sleeper_acceleration``,
        ``ballast_acceleration`` (``deck_acceleration`` on a deck; m/s², at their positions),
        ``base_force`` (N, position base, at the support nearest to the drop:
        :func:`drop_outputs`);
        motion positive up, forces positive in compression; starting ``pre_trigger_s`` before
        the first contact; meta holds the parameter set, its hash and the stack.
    impacts : tuple of Impact
        Major impacts (:mod:`dropkit.sim._impacts`: contact episodes separated by flights
        above :data:`MIN_FLIGHT_M`), times in recording time (s from the first sample).
    contacts : tuple of Impact
        Every contact episode (each loss of contact ends one, however brief).
    flights_mm : tuple of float
        Max wheel rise above the rail surface after each contact episode, mm.
    first_bounce_mm : float
        Max rise of the wheel above the rail surface in the first flight above
        :data:`MIN_FLIGHT_M` (between the 1st and the 2nd major impact), mm.
    peak_rail_m_s2, peak_sleeper_m_s2, peak_ballast_m_s2 : float
        Max |acceleration| of the recorded channels, m/s² (NaN for a level the stack lacks).
    impact_peaks_m_s2 : dict
        Per acceleration position, the max |acceleration| recorded during each major impact
        window (from its onset to the next onset), m/s² (Hou et al. Table 2).
    peak_base_force_n : float
        Max base force at the support nearest to the drop, N.
    first_rise_mm : float
        The first bounce as a plot of the wheel displacement shows it (Hou et al. Fig. 8): the
        wheel's highest point between the 1st and the 2nd major impact minus its lowest point
        in the 1st, mm (the gap bounce ``first_bounce_mm`` plus the track's and the contact's
        compression at the lowest point); NaN with fewer than two major impacts.
    runtime_s : float
        Model build + reduction + solve + recording, s (wall, in process).
    timings_s : dict
        The parts of ``runtime_s``: ``build_s`` (assembly), ``reduce_s`` (basis and
        projection), ``modes_s`` (complex modes), all 0 when the reduced track came from
        :data:`dropkit.sim._cache.REDUCTION_CACHE`; ``solve_s`` (contact loop),
        ``record_s`` (outputs, DAQ, impacts), s.
    history : ContactHistory
        The contact loop on the internal grid (positive down), for diagnostics.
    energy : EnergyBalance
        The drop's energy balance (:mod:`dropkit.sim._energy`), checked within 1 %.

    Examples
    --------
    The shipped set, 0.1 s: the first impact at the end of the 10 ms pre-trigger, the wheel
    bouncing off and landing again; the energy supplied is the wheel's m g h
    (600 kg · 9.80665 m/s² · 0.025 m) and the balance closes to well within 1 % of it:

    >>> from dropkit.sim import load_params, simulate_drop
    >>> sim = simulate_drop(load_params(), duration_s=0.1, pre_trigger_s=0.01)
    >>> sim.n_impacts, round(float(sim.impacts[0].t_s), 4), f"{sim.first_bounce_mm:.1f} mm"
    (2, 0.01, '3.2 mm')
    >>> print(f"{sim.impacts[0].peak_force_n / 1e3:.0f} kN")
    125 kN
    >>> sim.energy.initial_j, sim.energy.max_residual_j < 0.01 * sim.energy.initial_j
    (147.09975, True)
    >>> sorted(sim.to_dict())[:4]  # dropkit simulate --json
    ['basis', 'contacts', 'dt_s', 'energy']
    """

    recording: Recording
    impacts: tuple[Impact, ...]
    contacts: tuple[Impact, ...]
    flights_mm: tuple[float, ...]
    first_bounce_mm: float
    peak_rail_m_s2: float
    peak_sleeper_m_s2: float
    peak_ballast_m_s2: float
    impact_peaks_m_s2: dict[str, list[float]]
    runtime_s: float
    n_modes: int
    dt_s: float
    history: ContactHistory = field(repr=False)
    energy: EnergyBalance
    timings_s: dict[str, float] = field(default_factory=dict)
    peak_base_force_n: float = 0.0
    first_rise_mm: float = math.nan

    @property
    def n_impacts(self) -> int:
        return len(self.impacts)

    def to_dict(self) -> dict[str, Any]:
        meta = self.recording.meta
        return {
            "section": meta.get("section"),
            "mat": meta["mat"],
            "layers": list(meta["layers"]),
            "params_hash": meta["params_hash"],
            "impacts": [i.to_dict() for i in self.impacts],
            "n_impacts": self.n_impacts,
            "contacts": [i.to_dict() for i in self.contacts],
            "n_contacts": len(self.contacts),
            "flights_mm": list(self.flights_mm),
            "min_flight_mm": MIN_FLIGHT_M * 1e3,
            "first_bounce_mm": self.first_bounce_mm,
            "first_rise_mm": _finite_or_none(self.first_rise_mm),
            "peak_force_n": max((i.peak_force_n for i in self.impacts), default=0.0),
            "peak_rail_m_s2": _finite_or_none(self.peak_rail_m_s2),
            "peak_sleeper_m_s2": _finite_or_none(self.peak_sleeper_m_s2),
            "peak_ballast_m_s2": _finite_or_none(self.peak_ballast_m_s2),
            "impact_peaks_m_s2": self.impact_peaks_m_s2,
            "peak_base_force_n": self.peak_base_force_n,
            "n_modes": self.n_modes,
            "basis": meta["basis"],
            "dt_s": self.dt_s,
            "fs_hz": self.recording.fs_hz,
            "n_samples": self.recording.n_samples,
            "pre_trigger_s": meta["pre_trigger_s"],
            "runtime_s": self.runtime_s,
            "timings_s": self.timings_s,
            "energy": self.energy.to_dict(),
        }


def _finite_or_none(x: float) -> float | None:
    """``x``, or None when it is NaN (JSON has no NaN)."""
    return None if math.isnan(x) else x


def _peak(rec: Recording, position: str) -> float:
    """Max |acceleration| at ``position``, m/s² (NaN when the stack has no such level)."""
    if position not in rec.positions:
        return math.nan
    return float(np.max(np.abs(rec.signal(position))))


def hertz_for(params: TrackParams) -> HertzContact:
    """Hertz contact of a parameter set: eq. (15) with eq. (16) from wheel and rail moduli."""
    return HertzContact.from_materials(
        radius_m=params.wheel.radius_m, e_wheel_pa=params.wheel.E_pa,
        nu_wheel=params.wheel.poisson, e_rail_pa=params.rail.E_pa,
        nu_rail=params.rail.poisson,
    )


def simulate_drop(
    params: TrackParams | str | PathLike[str],
    *,
    mat: bool | None = None,
    duration_s: float = 0.5,
    fs_out_hz: float = 10_000.0,
    pre_trigger_s: float = 0.1,
    f_max_hz: float = DEFAULT_F_MAX_HZ,
    basis: str = "krylov",
    n_shifts: int = DEFAULT_N_SHIFTS,
    krylov_depth: int = DEFAULT_KRYLOV_DEPTH,
    dt_s: float | None = None,
    start: str = "contact",
    section: str | None = None,
    progress: Callable[[float], None] | None = None,
) -> DropSimulation:
    """Simulate one wheelset drop and record it like a DAQ (module docstring).

    Parameters
    ----------
    params : TrackParams or path
        Parameter set (:func:`dropkit.sim.params.load_params`), or the path of a TOML
        parameter file.
    mat : bool, optional
        Stack shorthand (:func:`dropkit.sim._track.build_track`): True with the ballast mat,
        False without, None (default) the stack of ``params`` as listed.
    duration_s : float
        Length of the record, s (pre-trigger included).
    fs_out_hz : float
        Output sample rate, Hz.
    pre_trigger_s : float
        Record time before the first contact, s (the free fall, track at rest).
    f_max_hz : float
        Upper frequency of the reduced basis, Hz.
    basis : {"krylov", "eigen"}
        Reduced basis (module docstring).
    n_shifts, krylov_depth : int
        Krylov basis size controls.
    dt_s : float, optional
        Internal step, s; default 1/(N fs_out) with N the least integer >= 5 that keeps
        h ω_c <= :data:`CONTACT_STEP_OMEGA` (ω_c the Hertz contact's own linearised
        frequency). 1/(dt fs_out) must be an integer.
    start : {"contact", "release"}
        Start the integration at the first touch with √(2 g h), or at the release.
    section : str, optional
        Section name written to the recording's meta (default
        :func:`dropkit.sim.layers.section_name`).
    progress : callable, optional
        Called with the fraction of the solve done.

    Returns
    -------
    DropSimulation
        The DAQ-like recording at ``fs_out_hz`` and what was measured on it (impacts, bounce,
        peaks, energy balance).

    Raises
    ------
    ModelError
        An invalid parameter file or value, or a step that does not divide the output period.

    Examples
    --------
    A 0.1 s record of the shipped set (600 kg wheel from 25 mm, 10 kHz, 10 ms pre-trigger).
    Before the first contact the wheel falls freely: 10 ms before it, it is
    √(2 g h) t − g t²/2 = 6.51 mm above its contact position:

    >>> from dropkit.sim import load_params, simulate_drop
    >>> sim = simulate_drop(load_params(), duration_s=0.1, pre_trigger_s=0.01)
    >>> rec = sim.recording
    >>> rec.fs_hz, rec.n_samples, rec.names
    (10000.0, 1000, ('wheel_displacement', 'contact_force', 'rail_acceleration',
                     'sleeper_acceleration', 'ballast_acceleration', 'base_force'))
    >>> [ch.unit for ch in rec.channels]
    ['m', 'N', 'm/s^2', 'm/s^2', 'm/s^2', 'N']
    >>> print(f"{rec.data[0, 0] * 1e3:.2f} mm")
    6.51 mm
    """
    settings = DropSettings(
        mat=mat, duration_s=duration_s, fs_out_hz=fs_out_hz, pre_trigger_s=pre_trigger_s,
        f_max_hz=f_max_hz, basis=basis, n_shifts=n_shifts, krylov_depth=krylov_depth,
        dt_s=dt_s, start=start, section=section)
    with one_blas_thread():
        return _simulate_drop(params, settings, progress)


def _reduced_drop(params: TrackParams, settings: DropSettings, layers: tuple[str, ...],
                  cutoff_hz: float, timings: dict[str, float]) -> _ReducedDrop:
    """The reduced track of the drop, from :data:`REDUCTION_CACHE` or built, reduced and
    diagonalised (``timings`` gets ``build_s``, ``reduce_s``, ``modes_s``; 0 on a hit)."""
    timings.update(build_s=0.0, reduce_s=0.0, modes_s=0.0)

    def make() -> _ReducedDrop:
        t0 = time.perf_counter()
        model = build_track(params, mat=settings.mat)
        t1 = time.perf_counter()
        outputs = drop_outputs(model)
        reduced = reduce_track(model, basis=settings.basis, f_max_hz=settings.f_max_hz,
                               n_shifts=settings.n_shifts, depth=settings.krylov_depth,
                               outputs=outputs.observation)
        t2 = time.perf_counter()
        track = ModalStateSpace.from_reduced(reduced, f_max_hz=cutoff_hz)
        timings.update(build_s=t1 - t0, reduce_s=t2 - t1, modes_s=time.perf_counter() - t2)
        return _ReducedDrop(track=track, outputs=outputs, base_link=model.base_link)

    # the key holds the resolved stack: mat=None with a mat in the stack is mat=True
    key = reduction_key(params, mat="mat" in layers, layers=layers, basis=settings.basis,
                        f_max_hz=settings.f_max_hz, n_shifts=settings.n_shifts,
                        depth=settings.krylov_depth, mode_cutoff_hz=cutoff_hz)
    return REDUCTION_CACHE.get_or_make(key, make)


def _contact_loop(track: ModalStateSpace, contact: HertzContact, wheel: WheelDrop,
                  grid: TimeGrid, start: str, progress: Callable[[float], None] | None
                  ) -> tuple[ContactHistory, EnergyBalance]:
    """The contact loop over the free fall (``start="release"``) and the record, and its
    energy balance, checked (:meth:`dropkit.sim._energy.EnergyBalance.check`)."""
    hist = integrate_contact(track, contact, wheel, dt_s=grid.dt_s,
                             duration_s=(grid.n_fall + grid.n_after) * grid.dt_s, start=start,
                             progress=progress)
    energy = energy_balance(hist, contact, wheel)
    energy.check(dt_s=grid.dt_s)
    return hist, energy


@dataclass(frozen=True)
class _Internal:
    """The recorded channels on the internal grid, before the DAQ filter: ``data`` (wheel
    displacement, contact force, accelerations, base force; positive up / in compression),
    ``wheel_z`` and ``gap`` (m, wheel positive down, above the rail surface), ``t_rec0_s``
    (time from release of record sample 0)."""

    data: np.ndarray
    wheel_z: np.ndarray
    gap: np.ndarray
    t_rec0_s: float


def _internal_channels(track: ModalStateSpace, outputs: DropOutputs, hist: ContactHistory,
                       wheel: WheelDrop, grid: TimeGrid) -> _Internal:
    """Every channel on the internal grid. Record sample j (internal) is history index
    n_fall − n_pre + j; before the history the track is at rest and the wheel falls. One
    response pass gives the acceleration of every level and the base force k w·u + c w·u̇
    (w = α r: on down-positive DOFs w·d = −(compression), hence the weights −α k, −α c)."""
    dt = grid.dt_s
    level_rows = [row for row, _ in outputs.levels]
    a_k, a_c = outputs.base_scale * outputs.base_k_n_m, outputs.base_scale * outputs.base_c_n_s_m
    extra = [r for r in outputs.observation.names if r == "base_branches"]
    resp = track_response(track, hist.force_n, dt_s=dt, names=[*level_rows, outputs.base_row,
                                                               *extra],
                          quantity=[(0.0, 0.0, 1.0)] * len(level_rows) + [(-a_k, -a_c, 0.0)]
                          + [(0.0, -1.0, 0.0)] * len(extra))
    acc, base_force = resp[:len(level_rows)], resp[len(level_rows):].sum(axis=0, keepdims=True)
    idx = grid.n_fall - grid.n_pre + np.arange(grid.n_rec + grid.filt.taps.size)
    lead = idx < 0
    body = np.where(lead, 0, idx)
    t_int = hist.t0_s + dt * idx  # from release
    z_fall = -wheel.drop_height_m + 0.5 * wheel.gravity_m_s2 * np.maximum(t_int, 0.0) ** 2

    def on_record(x: np.ndarray, before: np.ndarray | float) -> np.ndarray:
        return np.where(lead, before, x[body])

    wheel_z = on_record(hist.wheel_disp_m, z_fall)
    data = np.vstack([
        -wheel_z,  # up positive
        on_record(hist.force_n, 0.0),
        *(-on_record(a, 0.0) for a in acc),
        *(on_record(f, 0.0) for f in base_force),
    ])
    return _Internal(data=data, wheel_z=wheel_z, gap=on_record(-hist.compression_m, -z_fall),
                     t_rec0_s=float(t_int[0]))


def _recording(params: TrackParams, settings: DropSettings, layers: tuple[str, ...],
               reduced: _ReducedDrop, internal: _Internal, grid: TimeGrid,
               wheel: WheelDrop) -> Recording:
    """The DAQ-like recording: the internal channels through the anti-alias filter, with
    channel descriptions and the provenance in ``meta``."""
    track, outputs, dt = reduced.track, reduced.outputs, grid.dt_s
    data = acquire(internal.data, grid.filt)[:, : grid.n_rec // grid.factor]
    channels = (
        Channel("wheel_displacement", position="wheel", quantity="displacement", unit_in="m"),
        Channel("contact_force", position="wheel", quantity="force", unit_in="N"),
        *(Channel(f"{row}_acceleration", position=pos, quantity="acceleration")
          for row, pos in outputs.levels),
        Channel("base_force", position="base", quantity="force", unit_in="N"),
    )
    meta = {
        "section": settings.section if settings.section is not None else section_name(layers),
        "source": "dropkit.sim.drop.simulate_drop",
        "mat": "mat" in layers,
        "layers": list(layers),
        "base_link": reduced.base_link,
        "params": params.to_dict(),
        "params_hash": params.params_hash(),
        "basis": settings.basis,
        "n_modes": track.n_modes,
        "f_max_hz": settings.f_max_hz,
        "dt_s": dt,
        "fs_internal_hz": 1.0 / dt,
        "start": settings.start,
        "pre_trigger_s": grid.n_pre * dt,
        "t_release_s": -internal.t_rec0_s,
        "t_first_contact_s": wheel.fall_time_s - internal.t_rec0_s,
        "sign": "motion positive up; contact and base force positive in compression",
    }
    return Recording(
        data=data, fs_hz=settings.fs_out_hz, channels=channels, meta=meta,
        flags=("simulated",),
        history=(f"simulate_drop(layers={','.join(layers)}, basis={settings.basis}, "
                 f"n_modes={track.n_modes}, dt_s={dt:g}, fs_out_hz={settings.fs_out_hz:g})",),
    )


@dataclass(frozen=True)
class _Measured:
    """What :func:`_measure` reads off a drop (the :class:`DropSimulation` fields of the same
    names)."""

    impacts: tuple[Impact, ...]
    contacts: tuple[Impact, ...]
    flights_mm: tuple[float, ...]
    first_bounce_mm: float
    first_rise_mm: float
    impact_peaks_m_s2: dict[str, list[float]]


def _measure(rec: Recording, internal: _Internal, levels: tuple[tuple[str, str], ...],
             settings: DropSettings, grid: TimeGrid, wheel: WheelDrop) -> _Measured:
    """Impacts and bounce from the internal grid (the exact contact state, not the filtered
    one), the peak acceleration of every level per major impact from the recording."""
    dt, n_rec = grid.dt_s, grid.n_rec
    summary = major_impacts(internal.data[1, :n_rec], internal.gap[:n_rec], t0_s=0.0, dt_s=dt)
    contacts, impacts = list(summary.contacts), list(summary.impacts)
    if settings.start == "release" and impacts:  # the touch falls between two steps
        t_touch = wheel.fall_time_s - internal.t_rec0_s
        contacts[0] = replace(contacts[0], t_s=t_touch)
        impacts[0] = replace(impacts[0], t_s=t_touch)
    rise = math.nan
    if len(impacts) >= 2:
        a, b = (int(round(i.t_s / dt)) for i in impacts[:2])
        rise = float(np.max(internal.wheel_z[a:b]) - np.min(internal.wheel_z[a:b])) * 1e3
    onsets = [int(round(i.t_s * settings.fs_out_hz)) for i in impacts] + [rec.n_samples]
    peaks_per = {
        pos: [float(np.max(np.abs(rec.signal(pos)[a:max(b, a + 1)]))) for a, b in
              zip(onsets[:-1], onsets[1:], strict=True)]
        for _, pos in levels
    }
    return _Measured(impacts=tuple(impacts), contacts=tuple(contacts),
                     flights_mm=tuple(f * 1e3 for f in summary.flights_m),
                     first_bounce_mm=summary.first_bounce_m * 1e3, first_rise_mm=rise,
                     impact_peaks_m_s2=peaks_per)


def _simulate_drop(params: TrackParams | str | PathLike[str], settings: DropSettings,
                   progress: Callable[[float], None] | None) -> DropSimulation:
    """:func:`simulate_drop` (on one BLAS thread): parameters and settings checked, time grid,
    reduced track, contact loop and energy balance, channels, recording, what is measured."""
    t_begin = time.perf_counter()
    params = as_params(params)
    settings.check(params)
    contact = hertz_for(params)
    wheel = WheelDrop(params.wheel.mass_kg, params.drop.height_m, params.drop.gravity_m_s2)
    grid = time_grid(settings, contact, wheel)
    layers = resolve_layers(params, settings.mat)
    timings: dict[str, float] = {}
    reduced = _reduced_drop(params, settings, layers, MODE_CUTOFF_FRACTION / grid.dt_s, timings)
    t_solve = time.perf_counter()
    hist, energy = _contact_loop(reduced.track, contact, wheel, grid, settings.start, progress)
    t_record = time.perf_counter()
    timings["solve_s"] = t_record - t_solve
    internal = _internal_channels(reduced.track, reduced.outputs, hist, wheel, grid)
    rec = _recording(params, settings, layers, reduced, internal, grid, wheel)
    found = _measure(rec, internal, reduced.outputs.levels, settings, grid, wheel)
    timings["record_s"] = time.perf_counter() - t_record
    return DropSimulation(
        recording=rec,
        impacts=found.impacts,
        contacts=found.contacts,
        flights_mm=found.flights_mm,
        first_bounce_mm=found.first_bounce_mm,
        peak_rail_m_s2=_peak(rec, "rail"),
        peak_sleeper_m_s2=_peak(rec, "sleeper"),
        peak_ballast_m_s2=_peak(rec, "ballast"),
        impact_peaks_m_s2=found.impact_peaks_m_s2,
        runtime_s=time.perf_counter() - t_begin,
        n_modes=reduced.track.n_modes,
        dt_s=grid.dt_s,
        history=hist,
        timings_s=timings,
        peak_base_force_n=float(np.max(rec.signal("base_force", quantity=None))),
        first_rise_mm=found.first_rise_mm,
        energy=energy,
    )
