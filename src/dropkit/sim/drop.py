"""The wheelset drop: track model → reduced basis → contact integration → DAQ-like Recording.

``simulate_drop(params, mat=...)`` builds the track (:func:`dropkit.sim.track.build_track`),
reduces it to a small basis, integrates the rigid wheel falling onto it through the Hertz
contact (:mod:`dropkit.sim.integrate`), and records the channels a field acquisition would
(:mod:`dropkit.sim.daq`): wheel displacement, contact force, rail acceleration at the drop
point, acceleration of the nearest sleeper and of the ballast under it. All motion channels
are positive **upwards** (accelerometer convention); the contact force is positive in
compression.

Reduced basis (default ``basis="krylov"``)
------------------------------------------
A multi-shift block rational Krylov basis (the "load-dependent Ritz vectors" idea of Wilson,
Yuan & Dickens 1982 with damped shifts, as in interpolatory model reduction): for shift
frequencies f_i (13 on [0, f_max] packed towards low frequency, plus 15/30/45 Hz) and the
damped dynamic stiffness D_i = K + iω_i C − ω_i² M, the blocks D_i⁻¹ B and D_i⁻¹ M D_i⁻¹ B with
B = [contact, sleeper, ballast] (real and imaginary parts) are M-orthonormalised into V; a
second pass adds a shift on each lightly damped resonance the first projection finds (the
rail's pinned–pinned modes, ζ ≈ 1e-3, which a grid shift would miss). M, C, K are projected
onto V (Galerkin: symmetric, passive), so the projected model interpolates the exact transfer
functions at every shift. The shift at 0 puts K⁻¹ B in the basis: the static flexibility at
the contact and the outputs is exact (the residual-flexibility correction is built in). The
complex modes of the projected system (non-proportional damping) are then integrated exactly.
For the shipped track ≈ 200 vectors reproduce the direct receptance at the contact within
0.5 % rms over 2–3000 Hz, and the drop within 0.2 % (peak force, bounce) and 0.12 dB (bands
2–2500 Hz) of a direct Newmark run of the full FE model (benchmarks/simulate.py). The 402
undamped eigenmodes below 3 kHz with projected damping and static residual do worse in the
receptance bands (up to 0.9 dB, README) and cost far more to compute.

``basis="eigen"``: the undamped eigenmodes of the track up to ``f_max_hz``
(:func:`dropkit.sim.modes.modal_basis`, team simfreq), full projected damping, static residual
— the textbook modal basis of the paper, kept for comparison.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from os import PathLike
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from dropkit.errors import ModelError
from dropkit.recording import Channel, Recording
from dropkit.sim.contact import HertzContact
from dropkit.sim.daq import acquire, decimation_factor, design_antialias
from dropkit.sim.impacts import (  # noqa: F401  (contact_episodes: public here too)
    MIN_FLIGHT_M,
    Impact,
    contact_episodes,
    major_impacts,
)
from dropkit.sim.integrate import (
    SIM_BLAS_THREADS,
    ContactHistory,
    ModalStateSpace,
    ReducedSystem,
    WheelDrop,
    integrate_contact,
    track_response,
)
from dropkit.sim.params import TrackParams, load_params

#: upper frequency of the reduced basis, Hz: above the 3 kHz beam-model band (Hou et al.
#: Sec. 2.2.2) and the DAQ passband 0.4·10 kHz
DEFAULT_F_MAX_HZ = 4000.0
#: number of Krylov shifts evenly spread over [0, f_max] (including 0: exact statics)
DEFAULT_N_SHIFTS = 11
#: shift frequencies f_i = f_max (i/(n−1))^p: p > 1 puts more of them at low frequency, where
#: the track's main resonances (≈ 50 and 150 Hz, Hou et al. Fig. 5) and the bounce live
SHIFT_SPACING_POWER = 1.5
#: extra shifts in the band of the ballast-mat and track resonances (≈ 15–50 Hz), where the
#: bounce and the insertion loss live; they cut the band-level error with mat from 0.44 to
#: 0.12 dB against the direct Newmark run (benchmarks/simulate.py)
LOW_SHIFTS_HZ = (15.0, 30.0, 45.0)
#: poles of the first projected model with a damping ratio below this are "sharp" resonances
#: (the rail's pinned–pinned modes: the pads sit at their nodes, ζ ≈ 1e-3)
SHARP_DAMPING_RATIO = 0.05
#: at most this many sharp resonances get a shift of their own (second pass)
N_REFINE_SHIFTS = 6
#: Krylov depth at the refining shifts (contact load only)
REFINE_DEPTH = 1
#: Krylov blocks per shift
DEFAULT_KRYLOV_DEPTH = 2
#: internal steps per output sample (dt = 1/(5 fs_out) = 2e-5 s at 10 kHz: converged to
#: 0.03 % in peak force against dt = 1e-5 and 5e-6 s, tests/test_sim_drop.py)
DEFAULT_OVERSAMPLING = 5
#: complex modes above this fraction of the internal rate go to the static residual (they
#: cannot be resolved on the grid; with the defaults none is dropped: the highest is ≈ 20 kHz)
MODE_CUTOFF_FRACTION = 0.4
#: output channel names (positions rail, sleeper, ballast)
OUTPUTS = ("rail", "sleeper", "ballast")


# -- reduction --------------------------------------------------------------------------------
#: relative M-norm below which a new Krylov direction counts as already in the basis
_DEFLATION_TOL = 1e-10
#: in the re-orthogonalisation passes (unit-M-norm columns), a direction keeping less than this
#: fraction w of its squared M-norm after re-projection is round-off, not a new direction
#: (√w = 1e-5: what survives is at most ≈ 1e-16/1e-5 accurate, i.e. no longer orthogonal)
_REORTH_TOL = 1e-10
#: a block counts as M-orthonormal (to v and within itself) when no entry of its Gram matrices
#: is off by more than this (round-off of one pass is ≈ 1e-15; the projection is insensitive to
#: 1e-9, while uncontrolled loss of orthogonality grows to O(1) over ~30 blocks)
_ORTH_TOL = 1e-9
#: at most this many re-orthogonalisation passes after the first (normally one suffices)
_MAX_REORTH_PASSES = 4


def _m_orthonormalise(v: np.ndarray, x: np.ndarray, m: sp.sparray, tol: float) -> np.ndarray:
    """Columns of x made M-orthonormal to v and among themselves.

    Block classical Gram–Schmidt against v, twice ("twice is enough", Giraud et al. 2005), then
    an M-orthonormal basis of what is left from the eigen-decomposition of its Gram matrix;
    directions whose M-norm fell below ``tol`` × their original one carry nothing new and are
    dropped (deflation).
    """
    ref = np.sqrt(np.maximum(np.einsum("ij,ij->j", x, m @ x), 0.0))
    keep = ref > 0
    y = x[:, keep] / ref[keep]
    for _ in range(2):
        if v.shape[1]:
            y = y - v @ (v.T @ (m @ y))
    gram = y.T @ (m @ y)
    w, u = np.linalg.eigh(0.5 * (gram + gram.T))
    ok = w > tol * tol
    if not np.any(ok):
        return np.zeros((x.shape[0], 0))
    z = y @ (u[:, ok] / np.sqrt(w[ok]))
    # further passes (against v and within the block) remove the round-off the first one left.
    # A first-pass direction with w near the eigh noise floor (≈ 1e-16) is mostly round-off:
    # re-projection leaves little of it (w ≪ 1 below), and dividing by that √w unchecked would
    # put a garbage column into V and make V^T M V indefinite (weak shear coupling: w ≈ 1e-16).
    # So deflate again, and repeat until the block is M-orthonormal to v and within itself.
    for _ in range(_MAX_REORTH_PASSES):
        if v.shape[1]:
            z = z - v @ (v.T @ (m @ z))
        gram = z.T @ (m @ z)
        w, u = np.linalg.eigh(0.5 * (gram + gram.T))
        ok = w > _REORTH_TOL
        z = z @ (u[:, ok] / np.sqrt(w[ok]))
        if z.shape[1] == 0:
            break
        mz = m @ z
        err = np.max(np.abs(z.T @ mz - np.eye(z.shape[1])))
        if v.shape[1]:
            err = max(err, float(np.max(np.abs(v.T @ mz))))
        if err < _ORTH_TOL:
            break
    return z


def krylov_basis(
    k: sp.sparray,
    m: sp.sparray,
    c: sp.sparray,
    loads: np.ndarray,
    *,
    f_max_hz: float,
    n_shifts: int = DEFAULT_N_SHIFTS,
    depth: int = DEFAULT_KRYLOV_DEPTH,
    extra_shifts_hz: tuple[float, ...] = (),
    refine: bool = True,
) -> np.ndarray:
    """M-orthonormal multi-shift block Krylov basis (module docstring), shape (n_dof, r).

    For each shift frequency f_i (evenly spaced on [0, f_max]) with the *damped* dynamic
    stiffness D_i = K + iω_i C − ω_i² M: the blocks D_i⁻¹ B, (D_i⁻¹ M) D_i⁻¹ B, … (``depth`` of
    them); their real and imaginary parts are M-orthonormalised into the basis (block
    classical Gram–Schmidt, twice; directions that add nothing are dropped). The projected
    model then interpolates the exact transfer functions from B at every shift.

    Parameters
    ----------
    k, m, c : sparse (n_dof × n_dof)
        Stiffness (N/m), mass (kg) and damping (N s/m) matrices.
    loads : ndarray (n_dof, n_b)
        Starting block: the contact load vector and the output vectors.
    f_max_hz : float
        Highest shift frequency, Hz.
    n_shifts, depth : int
        Number of shifts and of blocks per shift.
    """
    if n_shifts < 1 or depth < 1 or not f_max_hz > 0:
        raise ModelError("krylov basis: need n_shifts >= 1, depth >= 1, f_max_hz > 0")
    kc, mc, cc = sp.csc_array(k), sp.csc_array(m), sp.csc_array(c)
    b0 = np.asarray(loads, dtype=float)
    grid = f_max_hz * np.linspace(0.0, 1.0, n_shifts) ** SHIFT_SPACING_POWER
    shifts = np.concatenate([grid, LOW_SHIFTS_HZ, np.asarray(extra_shifts_hz, dtype=float)])
    v = _extend_basis(np.zeros((kc.shape[0], 0)), kc, mc, cc, b0, shifts, depth)
    if refine:
        sharp = _sharp_resonances_hz(v, kc, mc, cc, b0[:, 0], f_max_hz=f_max_hz)
        v = _extend_basis(v, kc, mc, cc, b0[:, :1], sharp, REFINE_DEPTH)
    return v


def _extend_basis(v: np.ndarray, kc: sp.csc_array, mc: sp.csc_array, cc: sp.csc_array,
                  b0: np.ndarray, shifts_hz: np.ndarray, depth: int) -> np.ndarray:
    """Append the Krylov blocks of each shift frequency to the M-orthonormal basis v."""
    for f in shifts_hz:
        w = 2 * math.pi * f
        dyn = kc if f == 0 else sp.csc_array(kc + 1j * w * cc - w * w * mc)
        try:
            lu = spla.splu(dyn)
        except RuntimeError as exc:  # exactly singular (undamped, on an eigenvalue)
            raise ModelError(f"krylov shift {f:.1f} Hz hits an eigenvalue: {exc}") from exc
        x = lu.solve(b0 if f == 0 else b0.astype(complex))
        for _ in range(depth):
            parts = x.real if f == 0 else np.hstack([x.real, x.imag])
            new = _m_orthonormalise(v, parts, mc, _DEFLATION_TOL)
            if new.shape[1] == 0:
                break
            v = np.hstack([v, new])
            x = lu.solve(mc @ x)
            x = x / np.linalg.norm(x, axis=0)
    return v


def _sharp_resonances_hz(v: np.ndarray, kc: sp.csc_array, mc: sp.csc_array, cc: sp.csc_array,
                         b: np.ndarray, *, f_max_hz: float) -> np.ndarray:
    """Frequencies of the lightly damped resonances of the projected model that the contact
    force excites, strongest first (at most :data:`N_REFINE_SHIFTS`).

    Undamped Ritz modes φ of (V^T K V, V^T M V) with their modal damping ratio
    ζ = φ^T C_r φ / (2ω) (the diagonal of the projected damping: enough to *find* them);
    those with ζ < :data:`SHARP_DAMPING_RATIO` below f_max are ranked by their peak receptance
    (φ^T g)² / (2 ζ ω²). Where such a sharp resonance sits between two grid shifts the first
    basis misplaces it; a shift on it fixes that (pole-placing rational Krylov).
    """
    kr, mr, cr = (v.T @ (a @ v) for a in (kc, mc, cc))
    w2, phi = _ritz(kr, mr)
    om = np.sqrt(np.maximum(w2, 0.0))
    zeta = np.einsum("ij,ij->j", phi, cr @ phi) / np.maximum(2.0 * om, 1e-300)
    part = (phi.T @ (v.T @ b)) ** 2
    f = om / (2 * math.pi)
    sel = (f > 0) & (f <= f_max_hz) & (zeta < SHARP_DAMPING_RATIO)
    weight = part[sel] / np.maximum(2.0 * zeta[sel] * om[sel] ** 2, 1e-300)
    order = np.argsort(weight)[::-1][:N_REFINE_SHIFTS]
    return np.sort(f[sel][order])


def _ritz(kr: np.ndarray, mr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Generalised symmetric eigenpairs (ω², φ) of the projected (K_r, M_r), φ^T M_r φ = I."""
    import scipy.linalg as sla

    try:
        return sla.eigh(0.5 * (kr + kr.T), 0.5 * (mr + mr.T))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ModelError(
            f"reduced basis: the projected mass matrix is not positive definite ({exc}); "
            "the Krylov basis lost M-orthogonality (try basis=\"eigen\" or other shifts)"
        ) from exc


def eigen_basis(model: Any, *, f_max_hz: float) -> np.ndarray:
    """Mass-normalised undamped eigenmodes with f <= ``f_max_hz`` (team simfreq's
    :func:`dropkit.sim.modes.modal_basis`; this adapter only takes its shapes Φ)."""
    from dropkit.sim.modes import modal_basis

    return modal_basis(model, f_max_hz=f_max_hz).shapes


def reduce_track(model: Any, *, basis: str, f_max_hz: float,
                 n_shifts: int = DEFAULT_N_SHIFTS,
                 depth: int = DEFAULT_KRYLOV_DEPTH) -> ReducedSystem:
    """Project a :class:`dropkit.sim.track.TrackModel` onto a reduced basis.

    The track's matrices are used as they are; its DOFs are positive up, the integrator's
    positive down, which for a linear system is only a sign flip of every DOF (same matrices).
    Outputs: rail at the drop point, nearest sleeper, ballast under it (:data:`OUTPUTS`).
    Residual flexibility: ``b^T K⁻¹ s − (V^T b)^T K_r⁻¹ (V^T s)`` from one sparse static solve.
    """
    if np.any(model.M.diagonal() <= 0):
        raise ModelError(
            "the time integrator needs a positive mass on every DOF (use mat.node = \"mass\")"
        )
    b = model.contact_vector
    x = model.drop_x_m
    s = np.stack([b, model.unit_vector(model.sleeper_dof_near(x)),
                  model.unit_vector(model.ballast_dof_near(x))])
    if basis == "krylov":
        v = krylov_basis(model.K, model.M, model.C, s.T, f_max_hz=f_max_hz,
                         n_shifts=n_shifts, depth=depth)
    elif basis == "eigen":
        v = eigen_basis(model, f_max_hz=f_max_hz)
    else:
        raise ModelError(f"basis must be 'krylov' or 'eigen', got {basis!r}")
    kr = v.T @ (model.K @ v)
    mr = v.T @ (model.M @ v)
    cr = v.T @ (model.C @ v)
    sym = lambda a: 0.5 * (a + a.T)  # noqa: E731
    kr, mr, cr = sym(kr), sym(mr), sym(cr)
    gr, sr = v.T @ b, s @ v
    static = s @ spla.spsolve(sp.csc_array(model.K), b)
    kept = sr @ np.linalg.solve(kr, gr)
    res = static - kept
    return ReducedSystem(
        mass=mr, damping=cr, stiffness=kr, contact=gr, outputs=sr, output_names=OUTPUTS,
        residual_contact_m_per_n=max(float(res[0]), 0.0), residual_outputs_m_per_n=res,
    )


# -- the drop ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class DropSimulation:
    """Result of :func:`simulate_drop` (``to_dict()`` is ``dropkit simulate --json``).

    Attributes
    ----------
    recording : Recording
        Channels at ``fs_out_hz`` (wheel displacement m, contact force N, rail / sleeper /
        ballast acceleration m/s²; motion positive up), starting ``pre_trigger_s`` before the
        first contact; meta holds the parameter set and its hash.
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
        Max |acceleration| of the recorded channels, m/s².
    impact_peaks_m_s2 : dict
        Per position, the max |acceleration| recorded during each major impact window (from
        its onset to the next onset), m/s² (Hou et al. Table 2).
    runtime_s : float
        Model build + reduction + solve + recording, s (wall, in process).
    history : ContactHistory
        The contact loop on the internal grid (positive down), for diagnostics.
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
    timings_s: dict[str, float] = field(default_factory=dict)

    @property
    def n_impacts(self) -> int:
        return len(self.impacts)

    def to_dict(self) -> dict[str, Any]:
        meta = self.recording.meta
        return {
            "section": meta.get("section"),
            "mat": meta["mat"],
            "params_hash": meta["params_hash"],
            "impacts": [i.to_dict() for i in self.impacts],
            "n_impacts": self.n_impacts,
            "contacts": [i.to_dict() for i in self.contacts],
            "n_contacts": len(self.contacts),
            "flights_mm": list(self.flights_mm),
            "min_flight_mm": MIN_FLIGHT_M * 1e3,
            "first_bounce_mm": self.first_bounce_mm,
            "peak_force_n": max((i.peak_force_n for i in self.impacts), default=0.0),
            "peak_rail_m_s2": self.peak_rail_m_s2,
            "peak_sleeper_m_s2": self.peak_sleeper_m_s2,
            "peak_ballast_m_s2": self.peak_ballast_m_s2,
            "impact_peaks_m_s2": self.impact_peaks_m_s2,
            "n_modes": self.n_modes,
            "basis": meta["basis"],
            "dt_s": self.dt_s,
            "fs_hz": self.recording.fs_hz,
            "n_samples": self.recording.n_samples,
            "pre_trigger_s": meta["pre_trigger_s"],
            "runtime_s": self.runtime_s,
            "timings_s": self.timings_s,
        }


def hertz_for(params: Any) -> HertzContact:
    """Hertz contact of a parameter set: eq. (15) with eq. (16) from wheel and rail moduli."""
    return HertzContact.from_materials(
        radius_m=params.wheel.radius_m, e_wheel_pa=params.wheel.E_pa,
        nu_wheel=params.wheel.poisson, e_rail_pa=params.rail.E_pa,
        nu_rail=params.rail.poisson,
    )


def simulate_drop(
    params: Any,
    *,
    mat: bool,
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
    params : TrackParams
        Parameter set (:func:`dropkit.sim.params.load_params`).
    mat : bool
        With the ballast mat (keyword-only, no default).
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
        Internal step, s; default 1/(5 fs_out). 1/(dt fs_out) must be an integer.
    start : {"contact", "release"}
        Start the integration at the first touch with √(2 g h), or at the release.
    section : str, optional
        Section name written to the recording's meta.
    progress : callable, optional
        Called with the fraction of the solve done.
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=SIM_BLAS_THREADS, user_api="blas"):
        return _simulate_drop(
            params, mat=mat, duration_s=duration_s, fs_out_hz=fs_out_hz,
            pre_trigger_s=pre_trigger_s, f_max_hz=f_max_hz, basis=basis, n_shifts=n_shifts,
            krylov_depth=krylov_depth, dt_s=dt_s, start=start, section=section,
            progress=progress,
        )


def _simulate_drop(
    params: Any,
    *,
    mat: bool,
    duration_s: float,
    fs_out_hz: float,
    pre_trigger_s: float,
    f_max_hz: float,
    basis: str,
    n_shifts: int,
    krylov_depth: int,
    dt_s: float | None,
    start: str,
    section: str | None,
    progress: Callable[[float], None] | None,
) -> DropSimulation:
    from dropkit.sim.track import build_track

    t_begin = time.perf_counter()
    if isinstance(params, str | PathLike):  # a parameter file, as `dropkit simulate --params`
        params = load_params(params)
    elif not isinstance(params, TrackParams):
        raise ModelError(f"params must be TrackParams or a TOML file path, not "
                         f"{type(params).__name__}")
    if not (duration_s > pre_trigger_s >= 0):
        raise ModelError("need duration_s > pre_trigger_s >= 0")
    dt = 1.0 / (DEFAULT_OVERSAMPLING * fs_out_hz) if dt_s is None else float(dt_s)
    factor = decimation_factor(fs_in_hz=1.0 / dt, fs_out_hz=fs_out_hz)
    if params.drop.gravity_m_s2 <= 0 or params.drop.height_m <= 0:
        raise ModelError("a drop needs gravity > 0 and a drop height > 0")
    timings: dict[str, float] = {}
    model = build_track(params, mat=mat)
    timings["build_s"] = time.perf_counter() - t_begin
    t1 = time.perf_counter()
    reduced = reduce_track(model, basis=basis, f_max_hz=f_max_hz, n_shifts=n_shifts,
                           depth=krylov_depth)
    track = ModalStateSpace.from_reduced(reduced, f_max_hz=MODE_CUTOFF_FRACTION / dt)
    timings["reduce_s"] = time.perf_counter() - t1
    contact = hertz_for(params)
    wheel = WheelDrop(params.wheel.mass_kg, params.drop.height_m, params.drop.gravity_m_s2)

    # internal grid: record sample 0 sits n_pre internal steps before the first touch
    filt = design_antialias(fs_in_hz=1.0 / dt, fs_out_hz=fs_out_hz)
    n_pre = int(round(pre_trigger_s * fs_out_hz)) * factor
    n_rec = int(round(duration_s * fs_out_hz)) * factor
    n_after = n_rec - n_pre + filt.taps.size  # beyond the record end: no end effect
    t2 = time.perf_counter()
    if start == "contact":
        hist = integrate_contact(track, contact, wheel, dt_s=dt, duration_s=n_after * dt,
                                 start="contact", progress=progress)
        i_touch = 0
    elif start == "release":
        n_fall = int(math.floor(wheel.fall_time_s / dt))
        hist = integrate_contact(track, contact, wheel, dt_s=dt,
                                 duration_s=(n_fall + n_after) * dt, start="release",
                                 progress=progress)
        i_touch = n_fall  # last step before the touch
    else:
        raise ModelError(f"start must be 'contact' or 'release', got {start!r}")
    timings["solve_s"] = time.perf_counter() - t2
    t3 = time.perf_counter()

    # responses (positive down) on the history grid; record sample j (internal) is history
    # index i_touch − n_pre + j; before the history the track is at rest and the wheel falls
    acc = track_response(track, hist.force_n, dt_s=dt, quantity="acceleration")
    n_int = n_rec + filt.taps.size  # a filter length past the record end: no end effect
    idx = i_touch - n_pre + np.arange(n_int)
    lead = idx < 0
    body = np.where(lead, 0, idx)
    t_int = hist.t0_s + dt * idx  # from release
    z_fall = -wheel.drop_height_m + 0.5 * wheel.gravity_m_s2 * np.maximum(t_int, 0.0) ** 2

    def on_record(x: np.ndarray, before: np.ndarray | float) -> np.ndarray:
        return np.where(lead, before, x[body])

    wheel_z = on_record(hist.wheel_disp_m, z_fall)
    gap = on_record(-hist.compression_m, -z_fall)  # wheel above the rail surface, m
    internal = np.vstack([
        -wheel_z,  # up positive
        on_record(hist.force_n, 0.0),
        -on_record(acc[0], 0.0),
        -on_record(acc[1], 0.0),
        -on_record(acc[2], 0.0),
    ])
    data = acquire(internal, filt)[:, : n_rec // factor]
    t_rec0 = float(t_int[0])  # time from release of record sample 0
    t_touch = wheel.fall_time_s
    channels = (
        Channel("wheel_displacement", position="wheel", quantity="displacement", unit_in="m"),
        Channel("contact_force", position="wheel", quantity="force", unit_in="N"),
        Channel("rail_acceleration", position="rail", quantity="acceleration"),
        Channel("sleeper_acceleration", position="sleeper", quantity="acceleration"),
        Channel("ballast_acceleration", position="ballast", quantity="acceleration"),
    )
    sec = section if section is not None else ("sim-mat" if mat else "sim-nomat")
    meta = {
        "section": sec,
        "source": "dropkit.sim.drop.simulate_drop",
        "mat": bool(mat),
        "params": params.to_dict(),
        "params_hash": params.params_hash(),
        "basis": basis,
        "n_modes": track.n_modes,
        "f_max_hz": f_max_hz,
        "dt_s": dt,
        "fs_internal_hz": 1.0 / dt,
        "start": start,
        "pre_trigger_s": n_pre * dt,
        "t_release_s": -t_rec0,
        "t_first_contact_s": t_touch - t_rec0,
        "sign": "motion positive up; contact force positive in compression",
    }
    rec = Recording(
        data=data, fs_hz=fs_out_hz, channels=channels, meta=meta, flags=("simulated",),
        history=(f"simulate_drop(mat={bool(mat)}, basis={basis}, n_modes={track.n_modes}, "
                 f"dt_s={dt:g}, fs_out_hz={fs_out_hz:g})",),
    )

    # impacts and bounce from the internal grid (exact contact state, not the filtered one)
    f_int = internal[1, :n_rec]
    summary = major_impacts(f_int, gap[:n_rec], t0_s=0.0, dt_s=dt)
    contacts, impacts = list(summary.contacts), list(summary.impacts)
    if start == "release" and impacts:  # the touch falls between two steps: its exact time
        contacts[0] = replace(contacts[0], t_s=t_touch - t_rec0)
        impacts[0] = replace(impacts[0], t_s=t_touch - t_rec0)
    first_bounce = summary.first_bounce_m * 1e3
    onsets = [int(round(i.t_s * fs_out_hz)) for i in impacts] + [rec.n_samples]
    peaks_per = {
        pos: [float(np.max(np.abs(rec.signal(pos)[a:max(b, a + 1)]))) for a, b in
              zip(onsets[:-1], onsets[1:], strict=True)]
        for pos in OUTPUTS
    }
    timings["record_s"] = time.perf_counter() - t3
    runtime = time.perf_counter() - t_begin
    return DropSimulation(
        recording=rec,
        impacts=tuple(impacts),
        contacts=tuple(contacts),
        flights_mm=tuple(f * 1e3 for f in summary.flights_m),
        first_bounce_mm=first_bounce,
        peak_rail_m_s2=float(np.max(np.abs(rec.signal("rail")))),
        peak_sleeper_m_s2=float(np.max(np.abs(rec.signal("sleeper")))),
        peak_ballast_m_s2=float(np.max(np.abs(rec.signal("ballast")))),
        impact_peaks_m_s2=peaks_per,
        runtime_s=runtime,
        n_modes=track.n_modes,
        dt_s=dt,
        history=hist,
        timings_s=timings,
    )
