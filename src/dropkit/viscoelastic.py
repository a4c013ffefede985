"""Damping models of a spring layer: Kelvin–Voigt, loss factor, standard linear solid, Maxwell.

A resilient element (rail pad, under-sleeper pad, ballast mat, ballast, subgrade, deck bearing)
is stated as its data sheet states it (DIN 45673-1 for pads and mats, EN 17282 for mats,
EN 13146-9 for pads): the static stiffness (the layer's own stiffness key), and either a viscous
damper or a dynamic stiffness and a loss factor at stated frequencies. Every model is one
complex stiffness k*(ω) = k_s κ(ω) relative to the static stiffness k_s, plus the layer's
viscous damper c in parallel (``damping_n_s_m``; 0 for a pure model):

``kelvin_voigt`` (the default)
    κ = 1 (a spring and the damper).
``loss_factor``
    κ = 1 + iη at every frequency (hysteretic; k_s is then the storage stiffness at every
    frequency). Exact in the frequency domain (the receptance). Refused in the time domain
    (dropkit choice, :func:`prony_series`): it is not causal, and by the Kramers–Kronig relations
    any causal model with a loss factor η over the drop's band :data:`CAUSAL_BAND_HZ` has a
    storage stiffness that varies by ≈ ±(2η/π) ln √(f_hi/f_lo) about its middle (the nearly
    constant hysteretic solid; ±54 % for η = 0.2 over 1 Hz–5 kHz), so a drop would simulate
    another layer than the one stated; a data sheet's loss factor *at stated frequencies* is a
    standard linear solid or a Maxwell series, which are causal.
``sls`` (standard linear solid, Zener)
    κ = 1 + r iωτ/(1 + iωτ): the static spring in parallel with one Maxwell branch (spring r k_s,
    dashpot r k_s τ). Stated as the stiffening ratio |k*(f)|/k_s (``stiffening_ratio``, DIN
    45673-1's dynamic-to-static stiffness ratio) at ``at_hz`` and either the loss factor there
    (``loss_factor``) or the relaxation time ``relaxation_time_s``.
``maxwell`` (generalised Maxwell / Prony series)
    κ = 1 + Σ r_i iωτ_i/(1 + iωτ_i) fitted to a data sheet's stiffening ratios and loss factors
    at stated frequencies (``sheet_freq_hz``, ``sheet_stiffening_ratio``, ``sheet_loss_factor``):
    relaxation times preset, :data:`BRANCHES_PER_DECADE` per decade over the sheet's band, the
    non-negative strengths r_i by non-negative least squares on the relative storage and loss
    residuals (the collocation/least-squares method of Park & Schapery 1999, *Int. J. Solids
    Struct.* 36, 1653; non-negativity keeps every branch passive, Tschoegl 1989, *The
    Phenomenological Theory of Linear Viscoelastic Behavior*, ch. 4).

Each Maxwell branch is an internal node per support between the branch spring and its
dashpot: a first-order internal state, causal and passive. In the frequency domain the node is
massless (the receptance is exact); in the time domain it carries the small mass
:data:`dropkit.sim.layers.INTERNAL_MASS_FRACTION` k τ² that the modal solvers need, which moves
k* by at most that fraction (:func:`dropkit.sim.layers.support_chain`,
:func:`dropkit.sim._track.build_track`; docs/viscoelastic.md).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from dropkit.errors import ModelError

__all__ = ["BRANCHES_PER_DECADE", "CAUSAL_BAND_HZ", "MODELS", "PronySeries", "SpringModel",
           "absent_model_keys", "fit_maxwell", "prony_series", "sls_series"]

#: the damping models of a spring layer (module docstring)
MODELS = ("kelvin_voigt", "loss_factor", "sls", "maxwell")
#: the reduced drop's band, Hz: 1 Hz (below the bounce) to the reduction's upper frequency
#: (:data:`dropkit.sim._reduction.DEFAULT_F_MAX_HZ`, 5 kHz)
CAUSAL_BAND_HZ = (1.0, 5.0e3)
#: preset relaxation times per decade of a Maxwell fit, over the data sheet's band widened by
#: a factor 3 each side (dropkit choice: Park & Schapery 1999 find one or two per decade enough;
#: more make the non-negative least squares ill-conditioned without a better fit)
BRANCHES_PER_DECADE = 2
#: a Maxwell fit off a data-sheet point by more than this in |k*| (relative) is an error, not a
#: model (dropkit choice: about a data sheet's own repeatability)
FIT_TOLERANCE = 0.05
#: ... or by more than this in the loss factor (absolute; dropkit choice: a data sheet states η
#: to two decimals)
FIT_TOLERANCE_ETA = 0.02


@dataclass(frozen=True)
class PronySeries:
    """κ(ω) = r_inf + Σ r_i iωτ_i/(1 + iωτ_i) (relative to the static stiffness) + iη_h.

    Attributes
    ----------
    r_inf : float
        Equilibrium (static) stiffness ratio (1 except for a causal loss-factor fit).
    strength : ndarray
        Branch stiffness ratios r_i (≥ 0).
    tau_s : ndarray
        Relaxation times τ_i, s.
    hysteretic : float
        Loss factor η_h of a frequency-independent loss (frequency domain only; 0 otherwise).
    """

    r_inf: float
    strength: np.ndarray
    tau_s: np.ndarray
    hysteretic: float = 0.0

    def kappa(self, freq_hz: np.ndarray | float) -> np.ndarray:
        """κ(2π f), dimensionless complex."""
        iw = 2j * np.pi * np.asarray(freq_hz, dtype=float)[..., None]
        branches = np.sum(self.strength * iw * self.tau_s / (1 + iw * self.tau_s), axis=-1)
        return self.r_inf + 1j * self.hysteretic + branches

    @property
    def n_branches(self) -> int:
        """Number of Maxwell branches."""
        return int(self.strength.size)


@dataclass(frozen=True, kw_only=True)
class SpringModel:
    """The damping-model keys of a spring layer's section (module docstring).

    Attributes
    ----------
    model : str
        One of :data:`MODELS`.
    loss_factor : float or None
        η: constant (``loss_factor``), or at ``at_hz`` (``sls``).
    stiffening_ratio : float or None
        |k*(f)| / k_s at ``at_hz`` (``sls``), > 1.
    at_hz : float or None
        Frequency of the stated stiffening ratio and loss factor (``sls``), Hz.
    relaxation_time_s : float or None
        τ of the Maxwell branch (``sls``, instead of ``loss_factor``), s.
    sheet_freq_hz, sheet_stiffening_ratio, sheet_loss_factor : tuple of float
        Data-sheet points (``maxwell``): frequencies (Hz), |k*|/k_s and η at each.
    """

    model: str = "kelvin_voigt"
    loss_factor: float | None = None
    stiffening_ratio: float | None = None
    at_hz: float | None = None
    relaxation_time_s: float | None = None
    sheet_freq_hz: tuple[float, ...] = ()
    sheet_stiffening_ratio: tuple[float, ...] = ()
    sheet_loss_factor: tuple[float, ...] = ()

    def check_model(self, section: str, *, viscous_loss_factor: bool = False) -> None:
        """:class:`ModelError` naming the key and the fix unless the keys state ``model``
        (``viscous_loss_factor``: the section turns a Kelvin–Voigt loss factor into its viscous
        damper itself, the mat)."""
        def need(ok: bool, key: str, what: str) -> None:
            if not ok:
                raise ModelError(f"parameter {section}.{key}: {what}")

        m = self.model
        need(m in MODELS, "model", f"{m!r} is not one of {', '.join(MODELS)}")
        sls_keys = ("stiffening_ratio", "at_hz", "relaxation_time_s")
        if m != "sls":
            for key in sls_keys:
                need(getattr(self, key) is None, key,
                     f"applies to {section}.model = \"sls\" only (here {m!r}); remove it")
        if m != "maxwell":
            for key in ("sheet_freq_hz", "sheet_stiffening_ratio", "sheet_loss_factor"):
                need(not getattr(self, key), key,
                     f"applies to {section}.model = \"maxwell\" only (here {m!r}); remove it")
        if m == "kelvin_voigt":
            need(viscous_loss_factor or self.loss_factor is None, "loss_factor",
                 f"applies to {section}.model = \"loss_factor\" or \"sls\" (here "
                 "\"kelvin_voigt\": the viscous damper is damping_n_s_m); set the model or "
                 "remove it")
        elif m == "loss_factor":
            need(self.loss_factor is not None, "loss_factor",
                 "must be given with model = \"loss_factor\" (the constant loss factor η)")
        elif m == "sls":
            need(self.stiffening_ratio is not None and self.at_hz is not None,
                 "stiffening_ratio", "model = \"sls\" needs stiffening_ratio (|k_dyn|/k_static)"
                 " and at_hz (the frequency it is stated at)")
            need((self.loss_factor is None) != (self.relaxation_time_s is None), "loss_factor",
                 "model = \"sls\" needs exactly one of loss_factor (at at_hz) and "
                 "relaxation_time_s")
            sls_series(self, section=section)  # feasibility
        elif m == "maxwell":
            n = len(self.sheet_freq_hz)
            need(n >= 2, "sheet_freq_hz", f"model = \"maxwell\" needs at least two data-sheet "
                 f"frequencies, got {n}")
            for key in ("sheet_stiffening_ratio", "sheet_loss_factor"):
                need(len(getattr(self, key)) == n, key,
                     f"needs one value per {section}.sheet_freq_hz ({n}), got "
                     f"{len(getattr(self, key))}")
            need(all(np.diff(self.sheet_freq_hz) > 0), "sheet_freq_hz",
                 "must be strictly increasing")
            fit_maxwell(self.sheet_freq_hz, self.sheet_stiffening_ratio,
                        self.sheet_loss_factor, section=section)


def absent_model_keys(section: Mapping[str, Any]) -> set[str]:
    """The damping-model keys a section's values (``TrackParams.to_dict()[name]``) leave absent
    (None or an empty list): what a listing of the set may leave out. Empty for a section
    without a damping model.

    Examples
    --------
    >>> from dropkit.sim import load_params
    >>> from dropkit.viscoelastic import absent_model_keys
    >>> sorted(absent_model_keys(load_params().to_dict()["pad"]))[:3]
    ['at_hz', 'loss_factor', 'relaxation_time_s']
    >>> absent_model_keys(load_params().to_dict()["rail"])
    set()
    """
    if section.get("model") not in MODELS:
        return set()
    return {f.name for f in fields(SpringModel)
            if f.name != "model" and section.get(f.name) in (None, (), [])}


def sls_series(s: SpringModel, *, section: str) -> PronySeries:
    """The standard linear solid's branch (r, τ) from the stiffening ratio R at f and the loss
    factor η there or the relaxation time τ (closed form of the Zener element: with x = ωτ,
    κ' = 1 + r x²/(1 + x²), κ'' = r x/(1 + x²), |κ| = R; Tschoegl 1989, ch. 3)."""
    ratio, f = float(s.stiffening_ratio or 0.0), float(s.at_hz or 0.0)
    if not ratio > 1.0:
        raise ModelError(f"parameter {section}.stiffening_ratio: must exceed 1 (a standard "
                         f"linear solid stiffens with frequency), got {ratio:g}")
    w = 2 * math.pi * f
    if s.loss_factor is not None:
        eta = float(s.loss_factor)
        storage = ratio / math.sqrt(1 + eta * eta)
        if not (eta > 0 and storage > 1.0):
            raise ModelError(
                f"parameter {section}.loss_factor: {eta:g} with stiffening_ratio {ratio:g} "
                f"leaves a storage stiffness ratio {storage:.3g} <= 1; a standard linear solid "
                "needs 0 < η < √(R² − 1) (lower the loss factor or state a generalised Maxwell "
                "series)")
        x = (storage - 1.0) / (eta * storage)
        r = eta * storage * (1 + x * x) / x
        tau = x / w
    else:
        tau = float(s.relaxation_time_s or 0.0)
        x = w * tau
        a, b = x * x / (1 + x * x), x / (1 + x * x)
        r = (-a + math.sqrt(a * a - (a * a + b * b) * (1 - ratio * ratio))) / (a * a + b * b)
    return PronySeries(1.0, np.array([r]), np.array([tau]))


def _relaxation_times(lo_hz: float, hi_hz: float) -> np.ndarray:
    """τ_i = 1/(2π f_i), f_i log-spaced from lo to hi, :data:`BRANCHES_PER_DECADE` a decade."""
    n = max(2, math.ceil(BRANCHES_PER_DECADE * math.log10(hi_hz / lo_hz)) + 1)
    return 1.0 / (2 * math.pi * np.geomspace(lo_hz, hi_hz, n))


def _nnls_fit(freq_hz: np.ndarray, target: np.ndarray, tau_s: np.ndarray) -> PronySeries:
    """Branch strengths r_i ≥ 0 (r_inf = 1) by non-negative least squares of κ − 1 to
    ``target`` − 1 on the storage and loss parts, each row relative to |target| (Lawson &
    Hanson 1974, :func:`scipy.optimize.nnls`; imported here: scipy.optimize takes ≈ 1 s to
    import cold, which every parameter set would pay otherwise)."""
    from scipy.optimize import nnls

    iwt = 2j * np.pi * freq_hz[:, None] * tau_s[None, :]
    basis = iwt / (1 + iwt)
    rhs = target - 1.0
    scale = 1.0 / np.abs(target)
    a = np.vstack([basis.real * scale[:, None], basis.imag * scale[:, None]])
    b = np.concatenate([rhs.real * scale, rhs.imag * scale])
    x, _ = nnls(a, b, maxiter=50 * a.shape[1])
    return PronySeries(1.0, x, tau_s)


def fit_maxwell(freq_hz: Sequence[float], stiffening_ratio: Sequence[float],
                loss_factor: Sequence[float], *, section: str = "layer") -> PronySeries:
    """Generalised Maxwell series (r_inf = 1: the static stiffness) fitted to data-sheet points.

    Parameters
    ----------
    freq_hz : sequence of float
        Data-sheet frequencies, Hz (increasing).
    stiffening_ratio : sequence of float
        |k*(f)| / k_static at each.
    loss_factor : sequence of float
        η(f) = k''/k' at each.
    section : str
        Parameter section named in an error.

    Returns
    -------
    PronySeries
        Relaxation times preset (module docstring), strengths by NNLS (Park & Schapery 1999).

    Raises
    ------
    ModelError
        When the fit misses a point by more than :data:`FIT_TOLERANCE` in |k*| or
        :data:`FIT_TOLERANCE_ETA` in η.

    Examples
    --------
    Points of a known two-branch solid (relaxation at 10 and 300 Hz) are reproduced within
    2 % in |k*| and 0.02 in η by the preset grid of relaxation times (two a decade):

    >>> import numpy as np
    >>> from dropkit.viscoelastic import PronySeries, fit_maxwell
    >>> truth = PronySeries(1.0, np.array([0.3, 0.4]), np.array([1 / (2 * np.pi * 10),
    ...                                                           1 / (2 * np.pi * 300)]))
    >>> f = np.array([5.0, 10.0, 31.5, 63.0, 100.0, 200.0, 400.0])
    >>> k = truth.kappa(f)
    >>> fit = fit_maxwell(f, np.abs(k), k.imag / k.real)
    >>> kf = fit.kappa(f)
    >>> bool(np.max(np.abs(np.abs(kf) / np.abs(k) - 1)) < 0.02)
    True
    >>> bool(np.max(np.abs(kf.imag / kf.real - k.imag / k.real)) < 0.02)
    True
    """
    f = np.asarray(freq_hz, dtype=float)
    ratio = np.asarray(stiffening_ratio, dtype=float)
    eta = np.asarray(loss_factor, dtype=float)
    storage = ratio / np.sqrt(1 + eta * eta)
    target = storage * (1 + 1j * eta)
    fit = _nnls_fit(f, target, _relaxation_times(f[0] / 3, f[-1] * 3))
    got = fit.kappa(f)
    mag_err = np.abs(np.abs(got) / ratio - 1)
    eta_err = np.abs(got.imag / got.real - eta)
    worst = int(np.argmax(np.maximum(mag_err / FIT_TOLERANCE, eta_err / FIT_TOLERANCE_ETA)))
    if mag_err[worst] > FIT_TOLERANCE or eta_err[worst] > FIT_TOLERANCE_ETA:
        raise ModelError(
            f"parameter {section}.sheet_freq_hz: a generalised Maxwell series (non-negative "
            f"branches, static stiffness fixed) misses the data sheet at {f[worst]:g} Hz by "
            f"{100 * mag_err[worst]:.3g} % in stiffness (limit {100 * FIT_TOLERANCE:g} %) and "
            f"{eta_err[worst]:.3g} in loss factor (limit {FIT_TOLERANCE_ETA:g}): check the "
            "sheet's static stiffness and points (a passive solid stiffens with frequency)")
    return fit


def prony_series(s: SpringModel, *, causal: bool, section: str = "layer") -> PronySeries:
    """The model of ``s`` as a :class:`PronySeries`: Kelvin–Voigt (no branches), the exact
    hysteretic loss (``causal=False`` only: refused in the time domain, module docstring), the
    standard linear solid, the fitted Maxwell series."""
    if s.model == "loss_factor":
        eta = float(s.loss_factor or 0.0)
        if causal:
            lo, hi = CAUSAL_BAND_HZ
            swing = 2 * eta / math.pi * math.log(math.sqrt(hi / lo))
            raise ModelError(
                f"parameter {section}.model: \"loss_factor\" (η = {eta:g} at every frequency)"
                " has no causal time-domain form (a causal η over "
                f"{lo:g}–{hi:g} Hz moves the storage stiffness by ±{100 * swing:.2g} %); for a "
                "drop state the data sheet's point as model = \"sls\" (stiffening_ratio, at_hz, "
                "loss_factor) or its points as model = \"maxwell\"")
        return PronySeries(1.0, np.zeros(0), np.zeros(0), hysteretic=eta)
    if s.model == "sls":
        return sls_series(s, section=section)
    if s.model == "maxwell":
        return fit_maxwell(s.sheet_freq_hz, s.sheet_stiffening_ratio, s.sheet_loss_factor,
                           section=section)
    return PronySeries(1.0, np.zeros(0), np.zeros(0))
