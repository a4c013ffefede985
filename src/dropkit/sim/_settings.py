"""What a simulated drop is asked for, and the internal time grid that follows from it.

:class:`DropSettings` holds the keywords of :func:`dropkit.sim.drop.simulate_drop` (one object
instead of a dozen passed-through keywords); :func:`time_grid` chooses the internal step (the
Hertz contact resolved, :data:`CONTACT_STEP_OMEGA`) and places the record on it
(:class:`TimeGrid`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from os import PathLike
from typing import Any

from dropkit.errors import ModelError
from dropkit.sim._daq import decimation_factor, design_antialias
from dropkit.sim._integrate import WheelDrop
from dropkit.sim._reduction import DEFAULT_F_MAX_HZ, DEFAULT_KRYLOV_DEPTH, DEFAULT_N_SHIFTS
from dropkit.sim.contact import HertzContact, linearised_frequency_rad_s
from dropkit.sim.params import TrackParams, load_params

#: internal steps per output sample (dt = 1/(5 fs_out) = 2e-5 s at 10 kHz: converged to
#: 0.03 % in peak force against dt = 1e-5 and 5e-6 s, tests/test_sim_drop.py), at least
DEFAULT_OVERSAMPLING = 5
#: the internal step h keeps h ω_c at most this, ω_c the Hertz contact's own linearised
#: frequency (:func:`dropkit.sim.contact.linearised_frequency_rad_s`; >= 40 steps per contact).
#: dropkit choice from the energy residual of the scheme, measured ≈ 0.09 (h ω_c)² of m g h
#: for 10–1200 kg wheels (docs/model.md): 1e-3 here, a tenth of the 1 % check
#: (:data:`dropkit.sim._energy.ENERGY_TOLERANCE`). The default 600 and 1200 kg wheels have
#: h ω_c = 0.045 and 0.034 at 2e-5 s: the default step stands
CONTACT_STEP_OMEGA = 0.1
#: most internal steps one drop may take: its histories and responses hold ≈ 300 B per step
#: (measured: 1.8 GB peak at 5.2e6 steps, 0.3 GB at 6.5e4), so ≈ 1.2 GB (dropkit choice for a
#: machine that runs several drops at once); 80 s of record at the default 2e-5 s step
MAX_INTERNAL_STEPS = 4_000_000


@dataclass(frozen=True)
class DropSettings:
    """How :func:`dropkit.sim.drop.simulate_drop` builds, reduces, integrates and records a
    drop (its keywords, same meaning and defaults; ``check`` refuses a bad combination)."""

    mat: bool | None = None
    duration_s: float = 0.5
    fs_out_hz: float = 10_000.0
    pre_trigger_s: float = 0.1
    f_max_hz: float = DEFAULT_F_MAX_HZ
    basis: str = "krylov"
    n_shifts: int = DEFAULT_N_SHIFTS
    krylov_depth: int = DEFAULT_KRYLOV_DEPTH
    dt_s: float | None = None
    start: str = "contact"
    section: str | None = None

    def check(self, params: TrackParams) -> None:
        """ModelError for a record, rate, start or drop that cannot be simulated."""
        if not (math.isfinite(self.duration_s) and self.duration_s > self.pre_trigger_s >= 0):
            raise ModelError(f"need 0 <= pre_trigger_s < duration_s < inf, got pre_trigger_s = "
                             f"{self.pre_trigger_s!r} s, duration_s = {self.duration_s!r} s")
        if not (math.isfinite(self.fs_out_hz) and self.fs_out_hz > 0):
            raise ModelError(f"fs_out_hz must be finite and > 0, got {self.fs_out_hz!r}")
        if params.drop.gravity_m_s2 <= 0 or params.drop.height_m <= 0:
            raise ModelError("a drop needs gravity > 0 and a drop height > 0")
        if self.start not in ("contact", "release"):
            raise ModelError(f"start must be 'contact' or 'release', got {self.start!r}")


@dataclass(frozen=True)
class TimeGrid:
    """The internal time grid of a drop and how the record sits on it.

    ``dt_s`` the internal step, ``factor`` internal steps per output sample, ``n_pre`` /
    ``n_rec`` the pre-trigger and the record in internal steps, ``n_after`` the steps
    integrated after the first touch (a filter length past the record end: no end effect),
    ``n_fall`` the steps of the free fall before it (``start="release"``; else 0).
    """

    dt_s: float
    factor: int
    filt: Any
    n_pre: int
    n_rec: int
    n_after: int
    n_fall: int


def as_params(params: TrackParams | str | PathLike[str]) -> TrackParams:
    """A parameter set, or the one in a TOML file (as ``dropkit simulate --params``)."""
    if isinstance(params, str | PathLike):
        return load_params(params)
    if not isinstance(params, TrackParams):
        raise ModelError(f"params must be TrackParams or a TOML file path, not "
                         f"{type(params).__name__}")
    return params


def time_grid(settings: DropSettings, contact: HertzContact, wheel: WheelDrop) -> TimeGrid:
    """The internal step (:data:`CONTACT_STEP_OMEGA`, :data:`DEFAULT_OVERSAMPLING`, or
    ``settings.dt_s``) and the record on it; refuses more than :data:`MAX_INTERNAL_STEPS`."""
    fs = settings.fs_out_hz
    omega_c = linearised_frequency_rad_s(contact, mass_kg=wheel.mass_kg,
                                         speed_m_s=wheel.impact_speed_m_s)
    over = (max(DEFAULT_OVERSAMPLING, math.ceil(omega_c / (CONTACT_STEP_OMEGA * fs)))
            if settings.dt_s is None else 0)
    dt = 1.0 / (over * fs) if over else float(settings.dt_s)  # type: ignore[arg-type]
    factor = decimation_factor(fs_in_hz=1.0 / dt, fs_out_hz=fs)
    release = settings.start == "release"
    n_steps = (settings.duration_s + (wheel.fall_time_s if release else 0.0)) / dt
    if n_steps > MAX_INTERNAL_STEPS:
        why = (f"; the step resolves the Hertz contact of the {wheel.mass_kg:g} kg wheel "
               f"(h ω_c <= {CONTACT_STEP_OMEGA:g}, ω_c = {omega_c:.3g} rad/s)"
               if over > DEFAULT_OVERSAMPLING else "")
        raise ModelError(
            f"duration_s = {settings.duration_s:g} s needs {n_steps:.3g} internal steps of "
            f"{dt:.3g} s, more than the {MAX_INTERNAL_STEPS:.3g} a drop may take (memory of "
            f"the outputs, ≈ 300 B per step): at most {MAX_INTERNAL_STEPS * dt:.3g} s at this "
            f"step{why}")
    filt = design_antialias(fs_in_hz=1.0 / dt, fs_out_hz=fs)
    n_pre = int(round(settings.pre_trigger_s * fs)) * factor
    n_rec = int(round(settings.duration_s * fs)) * factor
    return TimeGrid(dt_s=dt, factor=factor, filt=filt, n_pre=n_pre, n_rec=n_rec,
                 n_after=n_rec - n_pre + filt.taps.size,
                 n_fall=int(math.floor(wheel.fall_time_s / dt)) if release else 0)
