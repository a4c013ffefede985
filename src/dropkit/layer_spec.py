"""The types a track-layer module declares itself with (:mod:`dropkit.sim.layers`).

Imported by the layers, by :mod:`dropkit.sim.params` and by :mod:`dropkit.sim._ranges` alike, so
that none of them imports another to know what a layer is. It sits outside :mod:`dropkit.sim`
on purpose (dropkit choice): a plugin module may be imported first by another registry (the
readers' discovery at CLI start-up), and importing anything under ``dropkit.sim`` builds the
parameter types from the layer registry, which would then meet the plugin half-imported. A layer
module imports from here (and numpy), not from ``dropkit.sim``.

A layer module defines ``LAYER = LayerSpec(...)``: its name in ``stack.layers``, how its chain
items join the layers around it, its parameter sections (frozen dataclasses, fields with units in
their names), the accepted range of each numeric field, the relations it checks beyond the
ranges, its assembly into the support chain (:class:`Link` and :class:`Node` items), and the keys
a calibration fits (:class:`CalibrationKey`, :class:`SiteFactor`).
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from dropkit.errors import ModelError
from dropkit.viscoelastic import SpringModel


@dataclass(frozen=True)
class Range:
    """Accepted values ``lo <= x <= hi`` (``lo < x`` when ``lo_open``), in ``unit``."""

    lo: float
    hi: float
    unit: str = ""
    lo_open: bool = False
    hi_open: bool = False

    def __contains__(self, x: float) -> bool:
        above = x > self.lo if self.lo_open else x >= self.lo
        below = x < self.hi if self.hi_open else x <= self.hi
        return bool(above and below)

    def __str__(self) -> str:
        lo, hi = f"{self.lo:g}", f"{self.hi:g}"
        unit = f" {self.unit}" if self.unit else ""
        return f"{'(' if self.lo_open else '['}{lo}, {hi}{')' if self.hi_open else ']'}{unit}"


def positive(hi: float, unit: str) -> Range:
    """``0 < x <= hi`` in ``unit``."""
    return Range(0.0, hi, unit, lo_open=True)


#: stiffness of a spring, N/m: from "absent" (1e-3) to "rigid" (:mod:`dropkit.sim._ranges`)
STIFFNESS = Range(1e-3, 1e18, "N/m")
#: viscous damping, N s/m
DAMPING = Range(0.0, 1e12, "N s/m")
#: a lumped mass, kg
MASS = Range(1e-6, 1e8, "kg")
#: Young's modulus, Pa
MODULUS = Range(1e3, 1e20, "Pa")
#: Poisson's ratio (thermodynamic bounds of an isotropic solid)
POISSON = Range(-1.0, 0.5, "", lo_open=True, hi_open=True)
#: a length of the track's geometry, m
LENGTH = Range(1e-3, 1e3, "m")
#: a per-support factor or a coefficient of variation of one
FACTOR = Range(0.0, 1e3, "", lo_open=True)
SCATTER = Range(0.0, 2.0)


def check(name: str, ok: bool, what: str) -> None:
    """:class:`ModelError` ``parameter {name}: {what}`` unless ``ok``."""
    if not ok:
        raise ModelError(f"parameter {name}: {what}")


@dataclass(frozen=True)
class SpringDamper:
    """A spring-damper: stiffness [N/m] and viscous damping [N s/m]."""

    stiffness_n_m: float
    damping_n_s_m: float


@dataclass(frozen=True)
class SpringLayer(SpringModel, SpringDamper):
    """A spring layer's section: the static stiffness [N/m], a parallel viscous damper
    [N s/m] and the damping model (:class:`dropkit.viscoelastic.SpringModel`: ``model``,
    ``loss_factor``, ``stiffening_ratio``, ``at_hz``, …; Kelvin–Voigt by default)."""


@dataclass(frozen=True)
class Link:
    """A spring-damper of one layer at every support.

    Attributes
    ----------
    layer : str
        Layer (or part) name, e.g. ``"pad"``, ``"mat"``, ``"deck_bed"``.
    k_n_m, c_n_s_m : ndarray (n_sup,)
        Stiffness [N/m] (the static one for a viscoelastic spring) and viscous damping
        [N s/m] per support.
    interface_mass_kg : float or None
        Mass of the node inserted when another link follows directly below (0: massless);
        None: this layer cannot sit on another resilient layer.
    spring : SpringModel or None
        The spring's damping model (None: Kelvin–Voigt); the assembly expands its Maxwell
        branches (:func:`dropkit.sim.layers.support_chain`).
    section : str
        The parameter section of ``spring`` (named in its errors).
    hysteretic_n_m : ndarray (n_sup,) or None
        Imaginary stiffness η k of a frequency-independent loss [N/m] (frequency domain only;
        set by the assembly).
    """

    layer: str
    k_n_m: np.ndarray
    c_n_s_m: np.ndarray
    interface_mass_kg: float | None = None
    spring: SpringModel | None = None
    section: str = ""
    hysteretic_n_m: np.ndarray | None = None


@dataclass(frozen=True)
class Node:
    """A lumped mass (one vertical DOF per support).

    Attributes
    ----------
    name : str
        Node name, e.g. ``"sleeper"``, ``"ballast"``, ``"deck"``, ``"mat"`` (interface under the
        mat).
    mass_kg : ndarray (n_sup,)
        Mass per support [kg] (0: massless interface node).
    position : str or None
        Recording position of the node's acceleration channel; None: not recorded.
    shear_k_n_m, shear_c_n_s_m : ndarray (n_sup − 1,) or None
        Spring-damper between this node at support j and at support j + 1.
    """

    name: str
    mass_kg: np.ndarray
    position: str | None = None
    shear_k_n_m: np.ndarray | None = None
    shear_c_n_s_m: np.ndarray | None = None


Item = Link | Node
#: ``(values, layers) -> bool``: ``values`` the parameter set flattened to ``section.key →
#: value``, ``layers`` the stack of the section the key is fitted on
KeyPredicate = Callable[[Mapping[str, Any], Sequence[str]], bool]


@dataclass(frozen=True)
class CalibrationKey:
    """A parameter key a calibration may fit, and how (:mod:`dropkit.studies._calibration_stack`).

    Attributes
    ----------
    key : str
        ``section.field`` (e.g. ``"pad.stiffness_n_m"``).
    stage : {1, 2}
        1: fitted to the reference section (without the mat); 2: to the treated one (with it).
        Required: a key of a layer only the treated section has goes to stage 2 either way.
    bounds : (low, high), callable or None
        Default range in the key's unit, or ``bounds(params) -> (low, high)`` from the parameter
        set; None: the calibration's fallback (the parameter set's value ÷/× 3).
    prior : (value, sd) or None
        Default log-normal prior, in the key's unit (as ``calibrate --prior KEY=VALUE±SD``).
    default : bool or callable
        Fitted by default; a callable ``(values, layers) -> bool`` decides per parameter set
        (e.g. the ballast modulus only when no stiffness is stated).
    unused : callable or None
        ``(values, layers) -> str | None``: why fitting the key would not change the simulation
        (the message after ``--fit KEY:``), or None when it acts.
    """

    key: str
    stage: Literal[1, 2]
    bounds: tuple[float, float] | Callable[[Any], tuple[float, float]] | None = None
    prior: tuple[float, float] | None = None
    default: bool | KeyPredicate = True
    unused: Callable[[Mapping[str, Any], Sequence[str]], str | None] | None = None

    def __post_init__(self) -> None:
        if self.stage not in (1, 2):
            raise ModelError(f"calibration key {self.key}: stage must be 1 (reference section) "
                             f"or 2 (treated section), got {self.stage!r}")

    def fitted_by_default(self, values: Mapping[str, Any], layers: Sequence[str]) -> bool:
        """Is the key in the default fit of a section with ``layers``?"""
        return self.default if isinstance(self.default, bool) else self.default(values, layers)


@dataclass(frozen=True)
class SiteFactor:
    """A factor on one stiffness of the treated section, fitted in stage 2 (the two sections
    are different tracks); bounds and prior are the calibration's (one rule for every factor).

    Attributes
    ----------
    name : str
        The key is ``site_factor.<name>`` (e.g. ``"ballast_stiffness"``).
    target : str or callable
        The parameter key it scales, or ``target(values) -> key``.
    default : bool or callable
        As :attr:`CalibrationKey.default`; also whether the factor exists for the stack.
    """

    name: str
    target: str | Callable[[Mapping[str, Any]], str]
    default: bool | KeyPredicate = True

    @property
    def key(self) -> str:
        """``site_factor.<name>``."""
        return f"site_factor.{self.name}"

    def target_key(self, values: Mapping[str, Any]) -> str:
        """The parameter key the factor scales for these values."""
        return self.target if isinstance(self.target, str) else self.target(values)

    def applies(self, values: Mapping[str, Any], layers: Sequence[str]) -> bool:
        """Does a treated section with ``layers`` have this factor?"""
        return self.default if isinstance(self.default, bool) else self.default(values, layers)


Build = Callable[[Any, Any, str], tuple[Item, ...]]


@dataclass(frozen=True)
class LayerSpec:
    """What a layer module registers as ``LAYER``.

    Attributes
    ----------
    kind : str
        The name in ``stack.layers``.
    top : {"link", "node", "adapt", "none"}
        What the layer starts with: a link, a node, a link only below a node (``"adapt"``:
        the deck's bed spring), or nothing (``"none"``: the rigid base grounds the link above).
    bottom : {"link", "node"}
        What it ends with (a base's bottom is always grounded).
    interface : bool
        A link at its bottom may be followed by another link (an interface node goes between).
    base : bool
        This is a base (exactly one, the last layer).
    build : callable
        ``build(params, sup, above) -> tuple[Item, ...]``: the layer's chain items at every
        support, from the :class:`~dropkit.sim.params.TrackParams` ``params`` and the
        :class:`~dropkit.sim._track.SupportProperties` ``sup`` (``sup.x_m``: the support
        positions), ``above`` the kind of the item directly above ("link" or "node"; the rail
        point counts as a node).
    sections : mapping
        Parameter section name → its frozen dataclass (every field with a default, so parameter
        files without the section load unchanged, unless the shipped set gives it); a section
        named like the layer is the usual case. ``section.validate()`` is called when present.
    ranges : mapping
        ``section.field`` → :class:`Range` of every numeric field of the sections.
    validate : callable or None
        ``validate(params)``: relations beyond the ranges (raises ``ModelError``).
    calibration : tuple of CalibrationKey
        The keys a calibration fits, in the order they are fitted.
    site_factors : tuple of SiteFactor
        The treated section's factors on this layer's stiffnesses.
    order : int
        Place of the sections in parameter listings (the built-ins use 10–80; plugins after).
    """

    kind: str
    top: str
    bottom: str
    interface: bool
    base: bool
    build: Build
    sections: Mapping[str, type] = field(default_factory=dict)
    ranges: Mapping[str, Range] = field(default_factory=dict)
    validate: Callable[[Any], None] | None = None
    calibration: tuple[CalibrationKey, ...] = ()
    site_factors: tuple[SiteFactor, ...] = ()
    order: int = 1000

    def __post_init__(self) -> None:
        for name, cls in self.sections.items():
            if not (dataclasses.is_dataclass(cls) and cls.__dataclass_params__.frozen):  # type: ignore[attr-defined]
                raise ModelError(f"layer {self.kind}: section {name} must be a frozen dataclass")
            hints = typing.get_type_hints(cls)
            for f in dataclasses.fields(cls):
                numeric = hints[f.name] in (float, int, float | None, int | None,
                                            tuple[float, ...])
                if numeric and f"{name}.{f.name}" not in self.ranges:
                    raise ModelError(f"layer {self.kind}: numeric field {name}.{f.name} has no "
                                     "range (LayerSpec.ranges)")
        for ck in self.calibration:
            if ck.key.partition(".")[0] not in self.sections:
                raise ModelError(f"layer {self.kind}: calibration key {ck.key} is not in its "
                                 f"sections ({', '.join(self.sections) or 'none'})")

    def items(self, params: Any, sup: Any, *, above: str) -> tuple[Item, ...]:
        """The layer's chain items at every support (``above``: "link" or "node")."""
        return self.build(params, sup, above)


# -- the spring layers' common piece: the damping model's keys -----------------------------------

#: bounds a calibration fits a stiffening ratio R in (dropkit choice: pads and mats stiffen
#: by ≈ 1.2–3, DIN 45673-1 reports up to ≈ 4; from 1.2 every loss factor of
#: :data:`LOSS_FACTOR_BOUNDS` is feasible for a standard linear solid, η < √(R² − 1) = 0.66)
STIFFENING_BOUNDS = (1.2, 4.0)
#: bounds a calibration fits a loss factor in (dropkit choice: elastomers 0.05–0.35, soils and
#: ballast up to ≈ 0.6)
LOSS_FACTOR_BOUNDS = (0.02, 0.6)
#: bounds a calibration fits a relaxation time in, s (dropkit choice: relaxation frequencies
#: 1/(2πτ) from 1.6 Hz to 1.6 kHz, the drop's band)
RELAXATION_BOUNDS_S = (1e-4, 0.1)


def spring_ranges(section: str) -> dict[str, Range]:
    """The ranges of the damping-model keys of ``section`` (:class:`SpringModel`)."""
    return {f"{section}.loss_factor": Range(0.0, 10.0),
            f"{section}.stiffening_ratio": Range(1.0, 100.0, lo_open=True),
            f"{section}.at_hz": positive(1e5, "Hz"),
            f"{section}.relaxation_time_s": positive(1e3, "s"),
            f"{section}.sheet_freq_hz": positive(1e5, "Hz"),
            f"{section}.sheet_stiffening_ratio": Range(1.0, 100.0),
            f"{section}.sheet_loss_factor": Range(0.0, 10.0)}


def _model_is(section: str, *models: str) -> KeyPredicate:
    def given(values: Mapping[str, Any], layers: Sequence[str] = ()) -> bool:
        return values.get(f"{section}.model", "kelvin_voigt") in models
    return given


def _sls_with(section: str, key: str) -> KeyPredicate:
    def given(values: Mapping[str, Any], layers: Sequence[str] = ()) -> bool:
        return _model_is(section, "sls")(values) and values.get(f"{section}.{key}") is not None
    return given


def _either(a: KeyPredicate, b: KeyPredicate) -> KeyPredicate:
    def given(values: Mapping[str, Any], layers: Sequence[str] = ()) -> bool:
        return a(values, layers) or b(values, layers)
    return given


def _unused_unless(section: str, key: str, acting: KeyPredicate, what: str
                   ) -> Callable[[Mapping[str, Any], Sequence[str]], str | None]:
    def unused(values: Mapping[str, Any], layers: Sequence[str]) -> str | None:
        return None if acting(values) else f"{section}.{key} acts {what}"
    return unused


def spring_keys(section: str, stage: Literal[1, 2], *, loss_factor: bool = True
                ) -> tuple[CalibrationKey, ...]:
    """Calibration keys of the damping model of ``section``: the stiffening ratio and the loss
    factor (or relaxation time) of a standard linear solid, the loss factor of the
    ``loss_factor`` model; fitted by default where the parameter set's model states them.
    ``loss_factor=False``: the section declares its own loss-factor key (the mat)."""
    sls, tau = _model_is(section, "sls"), _sls_with(section, "relaxation_time_s")
    eta = _either(_model_is(section, "loss_factor"), _sls_with(section, "loss_factor"))
    keys = [CalibrationKey(f"{section}.stiffening_ratio", stage=stage, bounds=STIFFENING_BOUNDS,
                           default=sls, unused=_unused_unless(section, "stiffening_ratio", sls,
                                                              'with model = "sls" only')),
            CalibrationKey(f"{section}.relaxation_time_s", stage=stage,
                           bounds=RELAXATION_BOUNDS_S, default=tau,
                           unused=_unused_unless(section, "relaxation_time_s", tau,
                                                 'with model = "sls" stated by it only'))]
    if loss_factor:
        keys.append(CalibrationKey(
            f"{section}.loss_factor", stage=stage, bounds=LOSS_FACTOR_BOUNDS, default=eta,
            unused=_unused_unless(section, "loss_factor", eta, 'with model = "loss_factor" or '
                                  '"sls" stated by it only')))
    return tuple(keys)


def check_spring(section: str) -> Callable[[Any], None]:
    """A :attr:`LayerSpec.validate` checking the damping model of ``params.<section>``."""
    def validate(params: Any) -> None:
        getattr(params, section).check_model(section)
    return validate


def spring_layer(kind: str, *, base: bool, stiffness_bounds: tuple[float, float],
                 damping_bounds: tuple[float, float], site_factor: bool, order: int
                 ) -> LayerSpec:
    """The spec of a layer that is one spring of section ``kind`` (:class:`SpringLayer`)
    between the item above and the one below (``pad``, ``subgrade``): calibrated in stage 1
    (stiffness, damping, its damping model's keys), with a stage-2 site factor on the
    stiffness when ``site_factor``."""
    def build(params: Any, sup: Any, above: str) -> tuple[Item, ...]:
        return (Link(kind, getattr(sup, f"{kind}_k_n_m"), getattr(sup, f"{kind}_c_n_s_m"),
                     spring=getattr(params, kind), section=kind),)

    return LayerSpec(
        kind=kind, top="link", bottom="link", interface=False, base=base, build=build,
        sections={kind: SpringLayer},
        ranges={f"{kind}.stiffness_n_m": STIFFNESS, f"{kind}.damping_n_s_m": DAMPING,
                **spring_ranges(kind)},
        validate=check_spring(kind),
        calibration=(CalibrationKey(f"{kind}.stiffness_n_m", stage=1, bounds=stiffness_bounds),
                     CalibrationKey(f"{kind}.damping_n_s_m", stage=1, bounds=damping_bounds),
                     *spring_keys(kind, 1)),
        site_factors=((SiteFactor(f"{kind}_stiffness", target=f"{kind}.stiffness_n_m"),)
                      if site_factor else ()),
        order=order)
