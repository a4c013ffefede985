"""Parameter set: shipped values (paper Table 1 + dropkit), overrides, errors, hashing."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from dropkit.errors import ModelError, OptionError
from dropkit.options import parse_pairs
from dropkit.sim._ballast import ballast_mass_kg, ballast_stiffness_n_m, mat_stiffness_n_m, pyramid
from dropkit.sim.params import (
    load_params,
    params_hash,
    with_overrides,
)


def test_shipped_set_is_paper_table1() -> None:
    """Values typed from Hou et al. Table 1 (and dropkit for those the table lacks)."""
    p = load_params()
    assert p.rail.E_pa == 2.059e11
    assert p.rail.I_m4 == 3.217e-5
    assert p.rail.mass_kg_m == 60.64
    assert p.rail.area_m2 == 7.745e-3
    assert p.rail.G_pa == pytest.approx(2.059e11 / 2.6, rel=1e-15)
    assert p.rail.shear_coefficient == 0.4
    assert (p.rail.length_m, p.rail.element_length_m) == (60.0, 0.1)
    assert p.rail.theory == "timoshenko" and p.rail.boundary == "clamped"
    assert (p.supports.spacing_m, p.supports.first_m) == (0.6, 0.3)
    assert (p.pad.stiffness_n_m, p.pad.damping_n_s_m) == (6.5e7, 7.5e4)
    assert p.sleeper.mass_kg == 125.5
    assert (p.ballast.density_kg_m3, p.ballast.modulus_pa, p.ballast.height_m) == (
        1.8e3, 1.1e8, 0.45)
    assert p.ballast.damping_n_s_m == 5.88e4
    assert (p.shear.stiffness_n_m, p.shear.damping_n_s_m) == (7.84e7, 8.0e4)
    assert (p.subgrade.stiffness_n_m, p.subgrade.damping_n_s_m) == (7.75e7, 3.115e4)
    # 0.02 N/mm^3 = 0.02 N / (1e-9 m^3) = 2e7 N/m^3
    assert p.mat.bedding_modulus_n_m3 == pytest.approx(0.02 / 1e-9)
    assert p.mat.damping_n_s_m == 1.36e4  # dropkit default (Table 1 literal 1.36e6 is a variant)
    assert p.wheel.mass_kg == 1.2e3 / 2  # one rail carries half the wheelset
    assert (p.wheel.radius_m, p.drop.height_m, p.drop.position_m) == (0.43, 0.025, 30.0)


def test_zhai_pyramid_by_hand() -> None:
    """Zhai et al. (2004) isolated pyramid (``ballast.pyramid = "isolated"``, the earlier
    default), evaluated step by step here.

    tan 35° = 0.7002075382; 2 h tanα = 0.6301868; l_b + … = 0.9031868; l_e + … = 1.5801868.
    M_b = 1800·0.45·(0.95·0.273 + 1.223·0.45·0.70021 + 4/3·0.45²·0.70021²)
        = 810·(0.25935 + 0.38535 + 0.13240) = 629.44 kg.
    K_b = 2·0.677·0.70021·1.1e8 / ln(0.95·0.90319 / (0.273·1.58019)) = 1.04287e8 / 0.68763
        = 1.5166e8 N/m.  Mat: 2e7 N/m³ · 0.90319 · 1.58019 m² = 2.8544e7 N/m.
    """
    p = load_params(overrides={"ballast.pyramid": "isolated"})
    pyr = pyramid(p.ballast)
    assert pyr.mass_kg == pytest.approx(629.44, rel=2e-5)  # 5 significant digits by hand
    assert pyr.stiffness_n_m == pytest.approx(1.5166e8, rel=1e-4)
    assert pyr.base_area_m2 == pytest.approx(0.9031868 * 1.5801868, rel=1e-6)
    # the earlier mat stiffness (bedding modulus x the full isolated base) by its explicit key
    old = with_overrides(p, {"mat.stiffness_n_m": 2.8544e7})
    assert mat_stiffness_n_m(old.mat, old.ballast, spacing_m=0.6) == 2.8544e7
    assert 2e7 * pyr.base_area_m2 == pytest.approx(2.8544e7, rel=1e-4)
    # given directly, the values win over the pyramid
    q = load_params(overrides={"ballast.mass_kg": 500.0, "ballast.stiffness_n_m": "1.2e8",
                               "mat.stiffness_n_m": 3e7})
    assert ballast_mass_kg(q.ballast) == 500.0
    assert ballast_stiffness_n_m(q.ballast) == 1.2e8
    assert mat_stiffness_n_m(q.mat, q.ballast, spacing_m=0.6) == 3e7


def test_zhai_pyramid_equal_lengths_limit() -> None:
    """l_e → l_b: the log formula tends to E_b l (l + 2h tanα)/h (its L'Hôpital limit)."""
    iso = {"ballast.pyramid": "isolated"}
    near = load_params(overrides={"ballast.effective_length_m": 0.273 * (1 + 1e-6), **iso})
    equal = load_params(overrides={"ballast.effective_length_m": 0.273, **iso})
    assert pyramid(equal.ballast).stiffness_n_m == pytest.approx(
        pyramid(near.ballast).stiffness_n_m, rel=1e-5)


def test_overrides_parse_and_do_not_mutate() -> None:
    base = load_params()
    sets = parse_pairs(["rail.theory=euler", "mat.damping_n_s_m = 1.36e6",
                        "site.pad_stiffness_factor=[1, 0.5]", "site.seed=7"], option="--set")
    p = load_params(overrides=sets)
    assert p.rail.theory == "euler"
    assert p.mat.damping_n_s_m == 1.36e6
    assert p.site.pad_stiffness_factor == (1.0, 0.5)
    assert p.site.seed == 7
    q = with_overrides(base, {"pad.stiffness_n_m": 1e8})
    assert q.pad.stiffness_n_m == 1e8 and base.pad.stiffness_n_m == 6.5e7
    assert with_overrides(q, {"ballast.mass_kg": "none"}).ballast.mass_kg is None


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"pad.stifness_n_m": 1.0}, "unknown parameter 'pad.stifness_n_m'"),
        ({"foo.bar": 1.0}, "unknown parameter 'foo.bar'"),
        ({"pad": 1.0}, "unknown parameter 'pad'"),
        ({"pad.stiffness_n_m": "soft"}, "expected a number"),
        ({"pad.stiffness_n_m": -1.0}, "pad.stiffness_n_m: must be in"),
        ({"rail.theory": "bernoulli"}, "rail.theory"),
        ({"mat.node": "spring"}, "mat.node"),
        ({"drop.position_m": 61.0}, "drop.position_m"),
        ({"site.seed": 1.5}, "expected an integer"),
        ({"rail.E_pa": "nan"}, "finite"),
        ({"site.ballast_stiffness_scatter": -0.1}, "site.ballast_stiffness_scatter"),
    ],
)
def test_bad_overrides_raise_model_error(overrides: dict, message: str) -> None:
    with pytest.raises(ModelError, match=message.replace(".", r"\.").replace("(", r"\(")):
        load_params(overrides=overrides)


def test_a_whole_float_is_an_integer_parameter() -> None:
    """A design sweep's grid gives floats (``supports.count=80:100:2`` → 80.0, 82.0, …): a whole
    one sets an integer parameter, a fractional one is refused (the table above)."""
    p = load_params(overrides={"supports.count": 80.0, "site.seed": 3.0})
    assert (p.supports.count, p.site.seed) == (80, 3)
    assert isinstance(p.supports.count, int) and isinstance(p.site.seed, int)


def test_an_override_without_equals_is_refused_by_the_one_grammar() -> None:
    """``--set`` items go through :func:`dropkit.options.parse_pairs` (the CLI's
    :func:`dropkit.cli.app.overrides`); sim.params has no parser of its own."""
    with pytest.raises(OptionError, match="'pad.stiffness_n_m': expected section.key=value"):
        parse_pairs(["pad.stiffness_n_m"], option="--set", what="section.key=value")


def test_files_unknown_and_missing_keys(tmp_path: Path) -> None:
    good = (Path(__file__).parents[1] / "src/dropkit/sim/data/paper_table1.toml").read_text()
    f = tmp_path / "p.toml"
    f.write_text(good.replace("[pad]\n", "[pad]\ncolour = 1\n"))
    with pytest.raises(ModelError, match="unknown parameter.*pad.colour"):
        load_params(f)
    f.write_text(good.replace("mass_kg = 125.5", ""))
    with pytest.raises(ModelError, match="missing parameter sleeper.mass_kg"):
        load_params(f)
    f.write_text(good + "\n[extra]\nx = 1\n")
    with pytest.raises(ModelError, match="unknown parameter section"):
        load_params(f)
    f.write_text("[rail\n")
    with pytest.raises(ModelError, match="not valid TOML"):
        load_params(f)
    with pytest.raises(ModelError, match="cannot read"):
        load_params(tmp_path / "missing.toml")
    f.write_text(good)
    assert load_params(f) == load_params()


def test_hash_is_stable_and_sensitive() -> None:
    """Same values → same SHA-256; any change → a different one; JSON is canonical."""
    a, b = load_params(), load_params()
    assert params_hash(a) == params_hash(b) == a.params_hash()
    assert len(params_hash(a)) == 64
    c = with_overrides(a, {"mat.damping_n_s_m": 1.36e6})
    assert params_hash(c) != params_hash(a)
    assert b" " not in a.canonical_json()
    # a value given equal to the default hashes the same (the hash is of values, not text)
    assert params_hash(with_overrides(a, {"pad.stiffness_n_m": "65000000"})) == params_hash(a)
    assert math.isfinite(a.to_dict()["rail"]["E_pa"])


def test_overlap_pyramid_hand_calculation() -> None:
    """Zhai et al. (2004) overlapping pyramids, shipped Table 1 values, by hand:
    tan 35° = 0.700208; h₀ = (0.6 − 0.273)/(2·0.700208) = 0.233502 m (so 2 h₀ tanα = 0.327 m,
    l_b + 2 h₀ tanα = 0.6 m = l_s, l_e + 2 h₀ tanα = 1.277 m).
    V₁ = h₀ (0.25935 + 1.223·0.163500 + 4/3·0.163500²) = 0.233502·0.494954 = 0.115573 m³;
    V₂ = (0.45 − 0.233502)·0.6·(0.95 + 0.683502·0.700208) = 0.129899·1.428593 = 0.185573 m³;
    M_b = 1800·0.301146 = 542.06 kg.
    1/K₁ = ln(0.95·0.6/(0.273·1.277)) / (2·0.677·0.700208·1.1e8) = 0.491653/1.042889e8
         = 4.71433e-9 m/N; 1/K₂ = ln(1.580187/1.277)/(2·0.700208·1.1e8·0.6)
         = 0.213028/9.24274e7 = 2.30481e-9 m/N; K_b = 1/7.01914e-9 = 1.42468e8 N/m
    (Zhai's overlap case: 542 kg, 1.42e8 N/m). Tolerance 1e-4: the 6-digit hand arithmetic."""
    from dropkit.sim._ballast import overlap_pyramid

    p = load_params(overrides={"ballast.pyramid": "overlap"})
    m_b, k_b = overlap_pyramid(p.ballast, spacing_m=0.6)
    assert m_b == pytest.approx(542.06, rel=1e-4)
    assert k_b == pytest.approx(1.42468e8, rel=1e-4)
    pyr = pyramid(p.ballast, spacing_m=p.supports.spacing_m)
    assert (pyr.mass_kg, pyr.stiffness_n_m) == (m_b, k_b)
    assert ballast_mass_kg(p.ballast, spacing_m=0.6) == m_b
    assert ballast_stiffness_n_m(p.ballast, spacing_m=0.6) == k_b
    # the default "auto" chooses the overlap from the geometry (h_b = 0.45 > h₀ = 0.2335 m)
    auto = load_params()
    assert auto.ballast.pyramid == "auto"
    assert pyramid(auto.ballast, spacing_m=0.6) == pyr
    with pytest.raises(ModelError):
        pyramid(p.ballast)  # overlap needs the spacing


def test_overlap_pyramid_without_overlap_is_the_isolated_one() -> None:
    """Spacing ≥ pyramid base l_b + 2 h_b tanα = 0.903 m: no overlap (h₀ ≥ h_b), so the
    overlap formulas reduce to the isolated pyramid (same M_b, K_b to round-off), and "auto"
    chooses the isolated one."""
    from dropkit.sim._ballast import overlap_pyramid, pyramid_kind

    b = load_params(overrides={"ballast.pyramid": "isolated"}).ballast
    iso = pyramid(b)
    assert pyramid_kind(load_params().ballast, spacing_m=1.0) == "isolated"
    assert pyramid_kind(load_params().ballast, spacing_m=0.6) == "overlap"
    m_b, k_b = overlap_pyramid(b, spacing_m=1.0)
    assert m_b == pytest.approx(iso.mass_kg, rel=1e-12)
    assert k_b == pytest.approx(iso.stiffness_n_m, rel=1e-12)


def test_bad_pyramid_name_is_a_model_error() -> None:
    with pytest.raises(ModelError, match="ballast.pyramid"):
        load_params(overrides={"ballast.pyramid": "cone"})


# -- accepted ranges (dropkit.sim._ranges) ------------------------------------------------------
def test_every_numeric_parameter_has_a_range() -> None:
    """The range table covers every float and integer field (tuples item by item), and the
    shipped sets lie inside it (they load)."""
    import dataclasses
    import typing

    from dropkit.sim._ranges import RANGES
    from dropkit.sim.params import HOU_READING, TrackParams, shipped_path

    numeric = set()
    for sec in dataclasses.fields(TrackParams):
        cls = typing.get_type_hints(TrackParams)[sec.name]
        for f, hint in typing.get_type_hints(cls).items():
            if any(t in (float, int) for t in (hint, *typing.get_args(hint))):
                numeric.add(f"{sec.name}.{f}")
            elif typing.get_origin(hint) is tuple and typing.get_args(hint)[0] is float:
                numeric.add(f"{sec.name}.{f}")
    assert numeric and numeric == set(RANGES)
    load_params(shipped_path(HOU_READING))


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("pad.stiffness_n_m", 1e300),  # RuntimeWarnings, then a nan step compliance
        ("ballast.stiffness_n_m", 1e300),
        ("rail.E_pa", 1e300),
        ("wheel.mass_kg", -5.0),
        ("wheel.mass_kg", 0.0),
        ("sleeper.mass_kg", -1.0),
        ("deck.mass_kg", 0.0),
        ("drop.height_m", 0.0),
        ("drop.height_m", -0.025),
        ("drop.gravity_m_s2", 0.0),
        ("mat.damping_n_s_m", -1.0),
        ("usp.interface_mass_kg", 0.0),
        ("site.seed", -1),  # numpy's SeedSequence refuses it with a ValueError
        ("site.pad_stiffness_factor", [1.0, -0.5]),
    ],
)
def test_absurd_values_are_refused_with_key_value_and_range(key: str, value: object) -> None:
    """Each message names the key, the accepted range and the value given."""
    from dropkit.sim._ranges import RANGES

    with pytest.raises(ModelError) as err:
        load_params(overrides={key: value})
    msg = str(err.value)
    bad = value[-1] if isinstance(value, list) else value
    assert key in msg and str(RANGES[key]) in msg and repr(bad) in msg, msg
    assert "\n" not in msg


# -- extends: a file that states only its changes -----------------------------------------------
def test_file_extending_the_shipped_set_states_only_its_changes(tmp_path: Path) -> None:
    """`extends = "default"` + one changed key is the shipped set with that key changed; a
    chain of files (relative paths) overlays in order; "none" makes an optional absent."""
    f = tmp_path / "soft.toml"
    f.write_text('extends = "default"\n[pad]\nstiffness_n_m = 3.0e7\n')
    assert load_params(f) == load_params(overrides={"pad.stiffness_n_m": 3.0e7})
    sub = tmp_path / "sub"
    sub.mkdir()
    g = sub / "heavy.toml"
    g.write_text('extends = "../soft.toml"\n[wheel]\nmass_kg = 1200.0\n'
                 '[ballast]\nmass_kg = 500.0\n')
    assert load_params(g) == load_params(overrides={
        "pad.stiffness_n_m": 3.0e7, "wheel.mass_kg": 1200.0, "ballast.mass_kg": 500.0})
    h = tmp_path / "computed.toml"
    h.write_text('extends = "sub/heavy.toml"\n[ballast]\nmass_kg = "none"\n')
    assert load_params(h).ballast.mass_kg is None
    empty = tmp_path / "same.toml"
    empty.write_text('extends = "default"\n')
    assert load_params(empty).params_hash() == load_params().params_hash()
    from dropkit.sim.params import HOU_READING, shipped_path

    hou = tmp_path / "hou.toml"
    hou.write_text('extends = "hou_reading"\n')
    assert load_params(hou) == load_params(shipped_path(HOU_READING))


@pytest.mark.parametrize(("text", "match"), [
    ('extends = "a.toml"\n', "extends cycle"),
    ('extends = "missing.toml"\n', "missing.toml: cannot read"),
    ("extends = 3\n", "extends must name"),
    ('extends = "default"\n[pad]\nstifness_n_m = 1.0\n', "unknown parameter.*pad.stifness_n_m"),
])
def test_extends_errors_name_the_file(tmp_path: Path, text: str, match: str) -> None:
    a = tmp_path / "a.toml"
    a.write_text(text)
    with pytest.raises(ModelError, match=match):
        load_params(a)


def test_an_extends_cycle_of_two_files_is_refused(tmp_path: Path) -> None:
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text('extends = "b.toml"\n')
    b.write_text('extends = "a.toml"\n')
    with pytest.raises(ModelError, match="extends cycle"):
        load_params(a)


def test_calibrate_writes_a_standalone_file_from_an_extending_one(tmp_path: Path) -> None:
    """calibrate's written files (tomli_w of the source's table plus the fitted values) load
    elsewhere as the calibrated set, also when the source extends another file by a relative
    path (the written table has the chain resolved)."""
    from types import SimpleNamespace

    from dropkit.studies._calibrate import write_calibrated_params

    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "base.toml").write_text('extends = "default"\n[pad]\nstiffness_n_m = 8e7\n')
    src = tmp_path / "in" / "p.toml"
    src.write_text('extends = "base.toml"\n[sleeper]\nmass_kg = 130.0\n')
    fitted = {"subgrade.stiffness_n_m": 9.0e7}
    result = SimpleNamespace(values=fitted, fixed={}, to_dict=lambda: {})
    paths = write_calibrated_params(result, tmp_path / "out" / "cal.toml", params_path=str(src),
                                    header={})
    for path in paths:
        assert load_params(path) == load_params(src, overrides=fitted)
