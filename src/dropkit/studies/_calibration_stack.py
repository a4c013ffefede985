"""Which keys a calibration fits by default, from the layer stack of the parameter set.

Every layer declares its calibration keys (:class:`dropkit.sim.layers.CalibrationKey`: default
range, prior, stage, when it is fitted by default and when fitting it would not act) and its site
factors (:class:`dropkit.sim.layers.SiteFactor`); this module derives the default fit from them
along the resolved stack of each section (:func:`dropkit.sim.layers.resolve_layers`; the
reference section without the mat, the treated one with it):

- **stage 1, reference section**: the stage-1 keys of its layers, top down. For the built-in
  layers: ``pad`` stiffness (4e7–2e8 N/m) and damping (1e4–1e5 N s/m); the ``ballast`` modulus
  (3e7–4e8 Pa), or its stiffness when the parameter set states one (the same range mapped
  through the parameter set's pyramid, K_b ∝ E_b); the base: a ``subgrade``'s stiffness
  (3e7–3e8 N/m) and damping (3e3–1e5 N s/m); on a ``deck`` the bearing stiffness and damping
  and, where the layer above rests on the deck through its bed (a mass above the deck), the bed
  stiffness and damping, stiffnesses 3e7–1e9 N/m, dampings 3e3–1e5 N s/m; a ``rigid`` base has
  none.
- **stage 2, treated section**: the stage-2 keys of its layers, top down (the ``mat`` bedding
  modulus, 0.01–0.15 N/mm³, or its stiffness when stated, that range times the mat area; its
  damping as the parameter set states it: the loss factor, 0.05–0.35, when ``mat.loss_factor``
  is given, else N s/m, 3e3–1e5), then the site factors of its layers (0.5–2, log-normal prior
  σ = :data:`dropkit.studies._fit.SITE_FACTOR_SIGMA`; the two sections are different tracks):
  on the ballast stiffness and on the stiffness of each base link (subgrade; deck bearing, and
  deck bed when used). A stage-1 key of a layer only the treated section has is fitted there.

Keys of a layer the section does not have, and keys that the parameter set overrides (the
modulus of a ballast whose stiffness is given, a mat damping in N s/m when a loss factor is
given), are never fitted: asked for with ``--fit`` they are an error (they would not change the
simulation). The ranges are those of the method (dropkit choice after Table 1 of Hou et al. and
typical track values); ``usp`` (under-sleeper pad) keys are not fitted by default.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from dropkit.errors import CalibrationOptionError
from dropkit.sim._ranges import CORE_CALIBRATION
from dropkit.sim.layers import (
    CalibrationKey,
    SiteFactor,
    layer_of_section,
    registry,
    resolve_layers,
)
from dropkit.studies._fit import SITE_FACTOR_SIGMA

#: range of every site factor (module docstring)
SITE_BOUNDS = (0.5, 2.0)


def _calibration_keys() -> dict[str, tuple[str, CalibrationKey]]:
    """key → (layer or core section, its declaration), over the registry and the core
    sections' keys (:data:`dropkit.sim._ranges.CORE_CALIBRATION`)."""
    core = {ck.key: (ck.key.partition(".")[0], ck) for ck in CORE_CALIBRATION}
    return core | {ck.key: (kind, ck) for kind, spec in registry().items()
                   for ck in spec.calibration}


def _site_factors() -> dict[str, tuple[str, SiteFactor]]:
    """site-factor key → (layer, its declaration), over the registry."""
    return {sf.key: (kind, sf) for kind, spec in registry().items() for sf in spec.site_factors}


#: the treated section's site factors (calibration keys, not parameter-file keys)
SITE_KEYS = tuple(_site_factors())


@dataclass(frozen=True)
class Stacks:
    """The resolved layer stacks of the two sections (top down, base last)."""

    reference: tuple[str, ...]
    treated: tuple[str, ...]


def resolve_stacks(params: Any, *, reference_mat: bool = False,
                   treated_mat: bool = True) -> Stacks:
    """Both sections' stacks of ``params`` (a :class:`~dropkit.sim.params.TrackParams`)."""
    return Stacks(reference=resolve_layers(params, reference_mat),
                  treated=resolve_layers(params, treated_mat))


def site_target(key: str, values: Mapping[str, Any]) -> str:
    """The parameter key the site factor ``key`` scales for the parameter set ``values``."""
    return _site_factors()[key][1].target_key(values)


def site_factor_keys(layers: Sequence[str], values: Mapping[str, Any] | None = None
                     ) -> list[str]:
    """The site factors of a treated section with ``layers`` (module docstring)."""
    reg, values = registry(), values or {}
    return [sf.key for name in layers for sf in reg[name].site_factors
            if sf.applies(values, layers)]


def stage_of(key: str, stacks: Stacks) -> int:
    """The stage a key is fitted in: 2 for a site factor and for a key of a layer only the
    treated section has; else the stage its layer declares for it (a key the layer does not
    declare, e.g. ``mat.interface_mass_kg``: 2 when all the layer's declared keys are stage 2);
    1 for a key of no layer."""
    if key in _site_factors():
        return 2
    layer = layer_of_section(key.partition(".")[0])
    if layer is None:
        return 1
    if layer not in stacks.reference and layer in stacks.treated:
        return 2
    declared = _calibration_keys().get(key)
    stages = {declared[1].stage} if declared is not None else \
        {ck.stage for ck in registry()[layer].calibration}
    return 2 if stages == {2} else 1


def default_fit(values: Mapping[str, Any], stacks: Stacks) -> tuple[list[str], list[str]]:
    """The default keys of stage 1 and stage 2 (module docstring); ``values`` the parameter
    set's flattened ``section.key → value``."""
    reg = registry()
    out: dict[int, list[str]] = {1: [], 2: []}
    for stage, layers in ((1, stacks.reference), (2, stacks.treated)):
        out[stage] += [ck.key for name in layers for ck in reg[name].calibration
                       if stage_of(ck.key, stacks) == stage
                       and ck.fitted_by_default(values, layers)]
    out[2] += site_factor_keys(stacks.treated, values)
    return out[1], out[2]


def default_bounds(key: str, params: Any) -> tuple[float, float] | None:
    """Default range of ``key`` (declared by its layer, or computed from ``params`` as for an
    explicit ballast or mat stiffness); None if the method has none."""
    if key in _site_factors():
        return SITE_BOUNDS
    declared = _calibration_keys().get(key)
    bounds = None if declared is None else declared[1].bounds
    return bounds(params) if callable(bounds) else bounds


def default_prior(key: str) -> tuple[float, float] | None:
    """Default log-normal prior ``(median, σ of ln)`` of ``key``: the site factors' (1, σ), a
    layer's declared ``(value, sd)`` as a log-normal with that coefficient of variation, or
    None (no prior)."""
    if key in _site_factors():
        return 1.0, SITE_FACTOR_SIGMA
    declared = _calibration_keys().get(key)
    if declared is None or declared[1].prior is None:
        return None
    value, sd = declared[1].prior
    return value, math.sqrt(math.log1p((sd / value) ** 2))


def check_fit_key(key: str, values: Mapping[str, Any], stacks: Stacks) -> None:
    """A fitted key must act on its section's simulation (module docstring); else
    :class:`~dropkit.errors.CalibrationOptionError` (setting ``fit``) saying what to fit
    instead."""
    stage = stage_of(key, stacks)
    layers = stacks.treated if stage == 2 else stacks.reference
    if key in _site_factors():
        if key not in site_factor_keys(stacks.treated, values):
            raise CalibrationOptionError("fit", f" {key}: the treated section's stack "
                                         f"({', '.join(stacks.treated)}) has no such layer")
        return
    layer = layer_of_section(key.partition(".")[0])
    if layer is not None and layer not in layers:
        raise CalibrationOptionError("fit", f" {key}: the "
                                     f"{'treated' if stage == 2 else 'reference'} section's "
                                     f"stack ({', '.join(layers)}) has no {layer!r} layer")
    declared = _calibration_keys().get(key)
    why = None if declared is None or declared[1].unused is None else \
        declared[1].unused(values, layers)
    if why is not None:
        raise CalibrationOptionError("fit", f" {key}: {why}")
