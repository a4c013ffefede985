"""The result of a simulated drop (:func:`dropkit.sim.drop.simulate_drop`) and its JSON form
(``dropkit simulate --json``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from dropkit.recording import Recording
from dropkit.sim.energy import EnergyBalance
from dropkit.sim.impacts import MIN_FLIGHT_M, Impact
from dropkit.sim.integrate import ContactHistory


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
        Major impacts (:mod:`dropkit.sim.impacts`: contact episodes separated by flights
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
        :data:`dropkit.sim.cache.REDUCTION_CACHE`; ``solve_s`` (contact loop),
        ``record_s`` (outputs, DAQ, impacts), s.
    history : ContactHistory
        The contact loop on the internal grid (positive down), for diagnostics.
    energy : EnergyBalance
        The drop's energy balance (:mod:`dropkit.sim.energy`), checked within 1 %.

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
