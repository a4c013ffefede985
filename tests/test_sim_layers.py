"""The support layer stack: geometry defaults against numeric integrals of the pyramid, stack
validation errors, the mat shorthand, and the chains of the layer types."""

from __future__ import annotations

import ast
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

import dropkit
from dropkit.errors import ModelError
from dropkit.sim._ballast import (
    mat_area_m2,
    mat_damping_n_s_m,
    mat_stiffness_n_m,
    overlap_height_m,
    pyramid,
)
from dropkit.sim._ranges import RANGES
from dropkit.sim._track import build_track
from dropkit.sim.layers import (
    CalibrationKey,
    LayerSpec,
    registry,
    resolve_layers,
    validate_stack,
)
from dropkit.sim.params import TrackParams, load_params, with_overrides
from dropkit.studies._calibration_stack import SITE_KEYS, default_bounds

BASE = load_params()


def _section(z: float, *, overlap: bool) -> tuple[float, float]:
    """(along, across) of the stress-distribution pyramid's cross-section at depth z [m]
    (Zhai et al. 2004): both grow by 2 z tan α; along the track it is capped at the sleeper
    spacing when neighbouring pyramids overlap."""
    b = BASE.ballast
    t = math.tan(math.radians(b.angle_deg))
    along = b.base_width_m + 2 * z * t
    if overlap:
        along = min(along, BASE.supports.spacing_m)
    return along, b.effective_length_m + 2 * z * t


@pytest.mark.parametrize("overlap", [True, False])
def test_pyramid_against_numeric_integrals(overlap: bool) -> None:
    """M_b = ρ ∫ A(z) dz, 1/K_b = ∫ dz / (E_b A(z)) over the ballast height, by adaptive
    quadrature of the cross-section A(z) (breakpoint at h₀ for the overlap), against the closed
    forms. Overlap (the geometry default): M_b = 542.1 kg, K_b = 1.425e8 N/m."""
    b = BASE.ballast
    h0 = overlap_height_m(b, spacing_m=0.6)
    assert h0 == pytest.approx((0.6 - 0.273) / (2 * math.tan(math.radians(35.0))), rel=1e-14)
    assert h0 == pytest.approx(0.2335, abs=1e-4) and b.height_m > h0

    def area(z: float) -> float:
        a, c = _section(z, overlap=overlap)
        return a * c

    pts = [h0] if overlap else None
    vol = quad(area, 0.0, b.height_m, points=pts, epsabs=0, epsrel=1e-13)[0]
    flex = quad(lambda z: 1.0 / (b.modulus_pa * area(z)), 0.0, b.height_m, points=pts,
                epsabs=0, epsrel=1e-13)[0]
    p = BASE if overlap else with_overrides(BASE, {"ballast.pyramid": "isolated"})
    pyr = pyramid(p.ballast, spacing_m=0.6)
    assert pyr.mass_kg == pytest.approx(b.density_kg_m3 * vol, rel=1e-10)
    assert pyr.stiffness_n_m == pytest.approx(1.0 / flex, rel=1e-10)
    if overlap:
        assert BASE.ballast.pyramid == "auto"
        assert pyr.mass_kg == pytest.approx(542.1, abs=0.05)
        assert pyr.stiffness_n_m == pytest.approx(1.425e8, rel=5e-4)
    m = build_track(p, mat=False)
    assert m.supports.ballast_mass_kg[0] == pyr.mass_kg
    assert m.supports.ballast_k_n_m[0] == pyr.stiffness_n_m


def test_bounded_mat_area() -> None:
    """The mat carries the overlapping pyramid's base: A(h_b) = 0.6 × 1.580 = 0.948 m² (the
    integrand's cross-section at the bottom), k_mat = 2e7 N/m³ × 0.948 m² = 1.896e7 N/m; an
    explicit area is used as given, one above spacing × base width is refused."""
    along, across = _section(BASE.ballast.height_m, overlap=True)
    area = along * across
    assert area == pytest.approx(0.948, abs=5e-4)
    assert mat_area_m2(BASE.mat, BASE.ballast, spacing_m=0.6) == pytest.approx(area, rel=1e-14)
    k = mat_stiffness_n_m(BASE.mat, BASE.ballast, spacing_m=0.6)
    assert k == pytest.approx(2e7 * area, rel=1e-14) and k == pytest.approx(1.896e7, rel=5e-4)
    assert build_track(BASE, mat=True).supports.mat_k_n_m[0] == k
    small = with_overrides(BASE, {"mat.area_m2": 0.5})
    assert build_track(small, mat=True).supports.mat_k_n_m[0] == pytest.approx(1e7)
    with pytest.raises(ModelError, match="mat.area_m2"):
        load_params(overrides={"mat.area_m2": 1.427})
    # the earlier stiffness by its key (explicit stiffness: no area check)
    old = with_overrides(BASE, {"mat.stiffness_n_m": 2.8544e7})
    assert build_track(old, mat=True).supports.mat_k_n_m[0] == 2.8544e7


def test_mat_loss_factor() -> None:
    """c = η k / ω at the stated frequency: the loss factor c ω / k of the resulting damper at
    that frequency is η again."""
    p = with_overrides(BASE, {"mat.loss_factor": 0.3, "mat.loss_factor_freq_hz": 20.0})
    m = build_track(p, mat=True)
    k, c = m.supports.mat_k_n_m[0], m.supports.mat_c_n_s_m[0]
    assert c * 2 * math.pi * 20.0 / k == pytest.approx(0.3, rel=1e-14)
    assert mat_damping_n_s_m(BASE.mat, k) == BASE.mat.damping_n_s_m
    with pytest.raises(ModelError, match="mat.loss_factor_freq_hz"):
        load_params(overrides={"mat.loss_factor": 0.3})


@pytest.mark.parametrize(("layers", "match"), [
    ("pad,sleeper,ballast,gravel,subgrade", "unknown layer.*gravel"),
    ("pad,sleeper,ballast,subgrade,deck", "exactly one base"),
    ("pad,sleeper,ballast", "exactly one base"),
    ("pad,sleeper,subgrade,ballast", "must be the last"),
    ("pad,sleeper,ballast,rigid", "cannot rest directly"),
    ("sleeper,ballast,subgrade", "directly under the rail"),
    ("pad,sleeper,sleeper,subgrade", "more than once"),
    ("pad,ballast,mat,mat,subgrade", "more than once"),
    ("pad,usp,sleeper,ballast,subgrade", "interface"),
])
def test_bad_stack_is_a_model_error_naming_the_key(layers: str, match: str) -> None:
    with pytest.raises(ModelError, match="stack.layers") as exc:
        load_params(overrides={"stack.layers": layers})
    assert exc.match(match)


@pytest.mark.parametrize("key", ["pad.stiffness_n_m", "usp.stiffness_n_m",
                                 "deck.bearing_stiffness_n_m", "mat.stiffness_n_m"])
def test_negative_stiffness_is_a_model_error_naming_the_key(key: str) -> None:
    with pytest.raises(ModelError, match=key.replace(".", r"\.")):
        load_params(overrides={key: -1e7})


def test_mat_shorthand_and_registry() -> None:
    assert resolve_layers(BASE, None) == ("pad", "sleeper", "ballast", "subgrade")
    assert resolve_layers(BASE, True) == ("pad", "sleeper", "ballast", "mat", "subgrade")
    deck = with_overrides(BASE, {"stack.layers": ["pad", "sleeper", "ballast", "mat", "deck"]})
    assert resolve_layers(deck, False) == ("pad", "sleeper", "ballast", "deck")
    assert resolve_layers(deck, None) == resolve_layers(deck, True)
    assert set(registry()) == {"pad", "sleeper", "usp", "ballast", "mat", "subgrade", "deck",
                               "rigid"}
    validate_stack(["pad", "sleeper", "usp", "ballast", "mat", "rigid"])
    validate_stack(["pad", "sleeper", "deck"])  # the deck's bed spring under the sleeper
    # a TOML file without [stack] (written before the layer stack) loads with the default
    assert BASE.stack.layers == ("pad", "sleeper", "ballast", "subgrade")


def _static_deflection(m, x: float) -> np.ndarray:  # noqa: ANN001
    import scipy.sparse.linalg as spl

    return spl.spsolve(m.K.tocsc(), m.rail_point(x))


def test_chains_and_base_force_statics() -> None:
    """For a static load of 1 N up at the drop point (u = K⁻¹ b) the base forces of all
    supports sum to the load (equilibrium: the only other path to ground, the clamped rail ends
    30 m away, carries < 1e-6 of it), for every base; the deck chain holds the deck masses, the
    usp chain its interface node."""
    p = BASE
    for stack, base_link in (("pad,sleeper,ballast,subgrade", "subgrade"),
                             ("pad,sleeper,ballast,mat,subgrade", "subgrade"),
                             ("pad,sleeper,ballast,deck", "deck_bed"),
                             ("pad,sleeper,usp,ballast,mat,deck", "mat"),
                             ("pad,sleeper,ballast,mat,rigid", "mat")):
        m = build_track(with_overrides(p, {"stack.layers": stack}))
        assert m.base_link == base_link
        u = _static_deflection(m, 30.0)
        k_row, _ = m.base_force_total_rows()
        assert k_row @ u == pytest.approx(-1.0, rel=1e-6)  # 1 N up: the base is pulled up
        k_near, _ = m.base_force_rows(30.0)
        assert 0.05 < -(k_near @ u) < 0.6  # the nearest support takes a share
        if "deck" in stack:
            d = m.node_dof["deck"]
            assert np.all(m.M.diagonal()[d] == p.deck.mass_kg)
            assert m.node_position["deck"] == "deck"
        if "usp" in stack:
            assert np.all(m.M.diagonal()[m.node_dof["usp"]] == p.usp.interface_mass_kg)
            assert m.node_position["usp"] is None


# -- a layer owns its slice (dropkit.layer_spec) -------------------------------------------------

def test_parameter_sections_ranges_and_calibration_keys_come_from_the_layers() -> None:
    """Every layer's sections are TrackParams sections, its ranges are in RANGES, and the
    calibration keys come from the specs (no table outside the layer modules)."""
    sections = {f.name for f in dataclasses.fields(TrackParams)}
    for kind, spec in registry().items():
        assert set(spec.sections) <= sections, kind
        assert all(RANGES[k] is r for k, r in spec.ranges.items()), kind
        for ck in spec.calibration:
            assert default_bounds(ck.key, BASE) is not None, ck.key
    assert set(SITE_KEYS) == {sf.key for s in registry().values() for sf in s.site_factors}
    assert registry()["mat"].calibration[0].stage == 2


def test_a_calibration_key_needs_a_stage_and_a_numeric_field_a_range() -> None:
    with pytest.raises(TypeError, match="stage"):
        CalibrationKey("toy.stiffness_n_m")  # type: ignore[call-arg]
    with pytest.raises(ModelError, match="stage must be 1 .* or 2 .*got 3"):
        CalibrationKey("toy.stiffness_n_m", stage=3)  # type: ignore[arg-type]

    @dataclasses.dataclass(frozen=True)
    class Toy:
        stiffness_n_m: float = 1e8

    with pytest.raises(ModelError, match="toy.stiffness_n_m has no range"):
        LayerSpec(kind="toy", top="link", bottom="link", interface=True, base=False,
                  build=lambda p, s, a: (), sections={"toy": Toy})
    with pytest.raises(ModelError, match="calibration key mat.x is not in its sections"):
        LayerSpec(kind="toy", top="link", bottom="link", interface=True, base=False,
                  build=lambda p, s, a: (), calibration=(CalibrationKey("mat.x", stage=1),))


def test_no_deferred_imports_between_parameters_layers_and_calibration_stages() -> None:
    """The parameter types, the ranges, the layers and the calibration stages import each
    other at module level only (the spec types live in a module all of them import)."""
    src = Path(dropkit.__file__).parent
    files = [src / "layer_spec.py", src / "sim" / "params.py", src / "sim" / "_ranges.py",
             src / "sim" / "_track.py", src / "sim" / "_ballast.py",
             src / "studies" / "_calibration_stack.py",
             *sorted((src / "sim" / "layers").glob("*.py"))]
    deferred = []
    for path in files:
        for fn in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                deferred += [f"{path.name}:{n.lineno}" for n in ast.walk(fn)
                             if isinstance(n, ast.Import | ast.ImportFrom)]
    assert not deferred, deferred
