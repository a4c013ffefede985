"""Which keys a calibration fits by default, from the layer stack of the parameter set.

The default fit follows the resolved stack of each section (:func:`dropkit.sim.layers.
resolve_layers`; the reference section without the mat, the treated one with it):

- **stage 1, reference section**: ``pad`` stiffness (4e7–2e8 N/m) and damping (1e4–1e5 N s/m);
  the ``ballast`` modulus (3e7–4e8 Pa), or its stiffness when the parameter set states one (the
  same range mapped through the parameter set's pyramid, K_b ∝ E_b); the base: a ``subgrade``'s
  stiffness (3e7–3e8 N/m) and damping (3e3–1e5 N s/m); on a ``deck`` the bearing stiffness and
  damping and, where the layer above rests on the deck through its bed (a mass above the deck),
  the bed stiffness and damping, stiffnesses 3e7–1e9 N/m (a ballast bed on concrete and the
  bearings are stiffer than soil), dampings 3e3–1e5 N s/m; a ``rigid`` base has none.
- **stage 2, treated section**: the ``mat`` bedding modulus (0.01–0.15 N/mm³), or its stiffness
  when stated (that range times the mat area); its damping as the parameter set states it: the
  loss factor (0.05–0.35) when ``mat.loss_factor`` is given, else N s/m (3e3–1e5); site factors
  (0.5–2, log-normal prior σ = 0.15; the two sections are different tracks) on the ballast
  stiffness and on the stiffness of each base link the treated section has (subgrade; deck
  bearing, and deck bed when used).

Keys of a layer the section does not have, and keys that the parameter set overrides (the
modulus of a ballast whose stiffness is given, a mat damping in N s/m when a loss factor is
given), are never fitted: asked for with ``--fit`` they are an error (they would not change the
simulation). The ranges are those of the method (dropkit choice after Table 1 of Hou et al. and
typical track values); ``usp`` (under-sleeper pad) keys are not fitted by default.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from dropkit.studies.fit import CalibrationError

#: the treated section's site factors (calibration keys, not parameter-file keys)
SITE_BALLAST = "site_factor.ballast_stiffness"
SITE_SUBGRADE = "site_factor.subgrade_stiffness"
SITE_DECK_BEARING = "site_factor.deck_bearing_stiffness"
SITE_DECK_BED = "site_factor.deck_bed_stiffness"
SITE_KEYS = (SITE_BALLAST, SITE_SUBGRADE, SITE_DECK_BEARING, SITE_DECK_BED)
#: site factor → the parameter key it scales (the ballast one: see :func:`ballast_key`)
SITE_TARGETS = {SITE_SUBGRADE: "subgrade.stiffness_n_m",
                SITE_DECK_BEARING: "deck.bearing_stiffness_n_m",
                SITE_DECK_BED: "deck.bed_stiffness_n_m"}
SITE_BOUNDS = (0.5, 2.0)

#: default ranges, key → (low, high) in the key's unit (module docstring)
BOUNDS: dict[str, tuple[float, float]] = {
    "pad.stiffness_n_m": (4e7, 2e8),
    "pad.damping_n_s_m": (1e4, 1e5),
    "ballast.modulus_pa": (3e7, 4e8),
    "subgrade.stiffness_n_m": (3e7, 3e8),
    "subgrade.damping_n_s_m": (3e3, 1e5),
    "deck.bed_stiffness_n_m": (3e7, 1e9),
    "deck.bed_damping_n_s_m": (3e3, 1e5),
    "deck.bearing_stiffness_n_m": (3e7, 1e9),
    "deck.bearing_damping_n_s_m": (3e3, 1e5),
    "mat.bedding_modulus_n_m3": (1e7, 1.5e8),
    "mat.damping_n_s_m": (3e3, 1e5),
    "mat.loss_factor": (0.05, 0.35),
    **{k: SITE_BOUNDS for k in SITE_KEYS},
}

#: parameter section → the layer it belongs to (sections not listed are not layers: rail, wheel…)
_LAYER_OF_SECTION = {"pad": "pad", "sleeper": "sleeper", "usp": "usp", "ballast": "ballast",
                     "shear": "ballast", "mat": "mat", "subgrade": "subgrade", "deck": "deck"}


@dataclass(frozen=True)
class Stacks:
    """The resolved layer stacks of the two sections (top down, base last)."""

    reference: tuple[str, ...]
    treated: tuple[str, ...]


def resolve_stacks(params: Any, *, reference_mat: bool = False,
                   treated_mat: bool = True) -> Stacks:
    """Both sections' stacks of ``params`` (a :class:`~dropkit.sim.params.TrackParams`)."""
    from dropkit.sim.layers import resolve_layers

    return Stacks(reference=resolve_layers(params, reference_mat),
                  treated=resolve_layers(params, treated_mat))


def deck_bed_used(layers: Sequence[str]) -> bool:
    """Does the layer above the deck rest on it through the bed (a mass above it: the deck
    layer's ``adapt`` top, :mod:`dropkit.sim.layers.deck`)?"""
    from dropkit.sim.layers import registry

    if "deck" not in layers[1:]:
        return False
    return registry()[layers[layers.index("deck") - 1]].bottom == "node"


def ballast_key(values: Mapping[str, Any]) -> str:
    """The ballast stiffness key that acts: the explicit stiffness if it is set."""
    return "ballast.stiffness_n_m" if values.get("ballast.stiffness_n_m") else "ballast.modulus_pa"


def _mat_keys(values: Mapping[str, Any]) -> tuple[str, str]:
    stiff = "mat.stiffness_n_m" if values.get("mat.stiffness_n_m") else \
        "mat.bedding_modulus_n_m3"
    damp = "mat.loss_factor" if values.get("mat.loss_factor") is not None else \
        "mat.damping_n_s_m"
    return stiff, damp


def _base_keys(layers: Sequence[str]) -> list[str]:
    if "subgrade" in layers:
        return ["subgrade.stiffness_n_m", "subgrade.damping_n_s_m"]
    if "deck" in layers:
        bed = ["deck.bed_stiffness_n_m", "deck.bed_damping_n_s_m"] if deck_bed_used(
            layers) else []
        return [*bed, "deck.bearing_stiffness_n_m", "deck.bearing_damping_n_s_m"]
    return []


def site_factor_keys(layers: Sequence[str]) -> list[str]:
    """The site factors of a treated section with ``layers`` (module docstring)."""
    out = [SITE_BALLAST] if "ballast" in layers else []
    if "subgrade" in layers:
        out.append(SITE_SUBGRADE)
    if "deck" in layers:
        out.extend([SITE_DECK_BED] if deck_bed_used(layers) else [])
        out.append(SITE_DECK_BEARING)
    return out


def default_fit(values: Mapping[str, Any], stacks: Stacks) -> tuple[list[str], list[str]]:
    """The default keys of stage 1 and stage 2 (module docstring); ``values`` the parameter
    set's flattened ``section.key → value``."""
    ref, tr = stacks.reference, stacks.treated
    s1: list[str] = []
    if "pad" in ref:
        s1 += ["pad.stiffness_n_m", "pad.damping_n_s_m"]
    if "ballast" in ref:
        s1.append(ballast_key(values))
    s1 += _base_keys(ref)
    s2: list[str] = list(_mat_keys(values)) if "mat" in tr else []
    s2 += site_factor_keys(tr)
    return s1, s2


def default_bounds(key: str, params: Any) -> tuple[float, float] | None:
    """Default range of ``key``; for an explicit ballast or mat stiffness the modulus range
    mapped through the parameter set's pyramid or mat area; None if the method has none."""
    from dataclasses import replace

    from dropkit.sim.ballast import mat_area_m2, pyramid

    if key == "ballast.stiffness_n_m":
        b = params.ballast
        k_per_pa = pyramid(replace(b, modulus_pa=1.0),
                           spacing_m=params.supports.spacing_m).stiffness_n_m
        lo, hi = BOUNDS["ballast.modulus_pa"]
        return lo * k_per_pa, hi * k_per_pa
    if key == "mat.stiffness_n_m":
        area = mat_area_m2(params.mat, params.ballast, spacing_m=params.supports.spacing_m)
        lo, hi = BOUNDS["mat.bedding_modulus_n_m3"]
        return lo * area, hi * area
    return BOUNDS.get(key)


def stage_of(key: str, stacks: Stacks) -> int:
    """2 for mat keys, site factors and keys of a layer only the treated section has; else 1."""
    if key.startswith(("mat.", "site_factor.")):
        return 2
    layer = _LAYER_OF_SECTION.get(key.partition(".")[0])
    return 2 if layer is not None and layer not in stacks.reference and \
        layer in stacks.treated else 1


#: key → (the key that replaces it, why, whether it does for these values)
_REPLACED: dict[str, tuple[str, str, Any]] = {
    "ballast.modulus_pa": ("ballast.stiffness_n_m", "the ballast stiffness is given",
                           lambda v: bool(v.get("ballast.stiffness_n_m"))),
    "mat.bedding_modulus_n_m3": ("mat.stiffness_n_m", "the mat stiffness is given",
                                 lambda v: bool(v.get("mat.stiffness_n_m"))),
    "mat.damping_n_s_m": ("mat.loss_factor", "the mat damping is given as a loss factor",
                          lambda v: v.get("mat.loss_factor") is not None),
}


def check_fit_key(key: str, values: Mapping[str, Any], stacks: Stacks) -> None:
    """A fitted key must act on its section's simulation (module docstring); else
    :class:`CalibrationError` saying what to fit instead."""
    stage = stage_of(key, stacks)
    layers = stacks.treated if stage == 2 else stacks.reference
    if key in SITE_KEYS:
        if key not in site_factor_keys(stacks.treated):
            raise CalibrationError(f"--fit {key}: the treated section's stack "
                                   f"({', '.join(stacks.treated)}) has no such layer")
        return
    section = key.partition(".")[0]
    layer = _LAYER_OF_SECTION.get(section)
    if layer is not None and layer not in layers:
        raise CalibrationError(f"--fit {key}: the {'treated' if stage == 2 else 'reference'} "
                               f"section's stack ({', '.join(layers)}) has no {layer!r} layer")
    if key.startswith("deck.bed_") and not deck_bed_used(layers):
        raise CalibrationError(f"--fit {key}: the deck's bed is not used under "
                               f"{', '.join(layers)} (a resilient layer rests on the deck)")
    if key in _REPLACED:
        other, why, active = _REPLACED[key]
        if active(values):
            raise CalibrationError(f"--fit {key}: {why} ({other}); fit {other} instead")
    if key == "mat.loss_factor" and values.get("mat.loss_factor") is None:
        raise CalibrationError("--fit mat.loss_factor: the parameter set gives the mat damping "
                               "in N s/m (fit mat.damping_n_s_m, or set mat.loss_factor and "
                               "mat.loss_factor_freq_hz in the parameter file)")
