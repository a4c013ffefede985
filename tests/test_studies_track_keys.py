"""The rail's and the viscoelastic layers' keys reach the studies where the other parameters
do: ``calibrate --fit`` (default bounds and stage from the core sections' and the layers'
declarations), ``montecarlo --cov`` and ``sweep --param`` (checked before a cluster starts)."""

from __future__ import annotations

import pytest

from dropkit.errors import ModelError
from dropkit.sim._ranges import CORE_CALIBRATION, RANGES
from dropkit.sim.params import shipped_path
from dropkit.studies._calibrate import CalibrationSpec, build_parameters
from dropkit.studies._fit import CalibrationError
from dropkit.studies.montecarlo import prepare_params
from dropkit.studies.spec import CovSpec, MonteCarloSpec, SweepSpec, parse_range
from dropkit.studies.sweep import check_params

SLS = str(shipped_path("mat_sls.toml"))


def _fitted(spec: CalibrationSpec) -> dict[str, tuple[int, float, float]]:
    s1, s2 = build_parameters(spec)
    return {p.key: (stage, p.low, p.high) for stage, ps in ((1, s1), (2, s2)) for p in ps}


def test_rail_keys_calibrate_with_declared_bounds_in_stage_1() -> None:
    """The rail's keys carry declared bounds (not the ÷/× 3 fallback) inside their accepted
    ranges, stage 1, never fitted by default; the loss factor is refused where the drop would
    not use it (no matching frequency)."""
    for ck in CORE_CALIBRATION:
        lo, hi = ck.bounds
        assert lo in RANGES[ck.key] and hi in RANGES[ck.key]
    got = _fitted(CalibrationSpec(fit=("rail.rotary_inertia_kg_m2_m",)))
    assert got == {"rail.rotary_inertia_kg_m2_m": (1, 0.1, 0.5)}
    got = _fitted(CalibrationSpec(fit=("rail.damping_n_s_m2",),
                                  initial={"rail.damping_n_s_m2": 1000.0}))
    assert got == {"rail.damping_n_s_m2": (1, 1e2, 1e4)}
    s1, _ = build_parameters(CalibrationSpec(fit=("rail.damping_n_s_m2",)))  # 0 in the set
    assert s1[0].initial == pytest.approx(1e3)  # mid-range of its declared bounds
    default = _fitted(CalibrationSpec())
    assert not any(k.startswith("rail.") for k in default)
    with pytest.raises(CalibrationError, match="rail.loss_factor_freq_hz"):
        build_parameters(CalibrationSpec(fit=("rail.loss_factor",)))


def test_viscoelastic_keys_of_both_mat_classes_and_a_pad() -> None:
    """A standard-linear-solid mat's keys go to stage 2 with their declared bounds, the
    Kelvin–Voigt mat of the same site fits its viscous damping there instead; a pad's
    stiffening ratio (pad as a standard linear solid, asked for) is stage 1."""
    sls = _fitted(CalibrationSpec(fit=("mat.stiffening_ratio", "mat.loss_factor"),
                                  params_path=SLS))
    assert sls == {"mat.stiffening_ratio": (2, 1.2, 4.0), "mat.loss_factor": (2, 0.05, 0.35)}
    kv = _fitted(CalibrationSpec(fit=("mat.damping_n_s_m",)))
    assert kv == {"mat.damping_n_s_m": (2, 3e3, 1e5)}
    with pytest.raises(CalibrationError, match="pad.stiffening_ratio acts"):
        build_parameters(CalibrationSpec(fit=("pad.stiffening_ratio",)))


def test_montecarlo_and_sweep_reach_the_new_keys() -> None:
    """``--cov`` and ``--param`` on the rail's damping and rotary inertia and on the standard
    linear solid's keys are accepted; a key the parameter set's model does not use is refused
    by the parameter checks (the Kelvin–Voigt mat has no stiffening ratio)."""
    for key in ("rail.damping_n_s_m2", "supports.spacing_m"):
        prepare_params(MonteCarloSpec(n=2, covs=(CovSpec(key, 0.1),), per_support=False), None)
    prepare_params(MonteCarloSpec(n=2, covs=(CovSpec("mat.stiffening_ratio", 0.1),),
                                  per_support=False), SLS)
    for text, path in (("rail.damping_n_s_m2=0:2000:3", None),
                       ("rail.rotary_inertia_kg_m2_m=0.2:0.3:2", None),
                       ("mat.stiffening_ratio=1.2:1.8:3", SLS),
                       ("mat.loss_factor=0.05:0.2:2", SLS)):
        check_params(SweepSpec(params=(parse_range(text),)), path)
    with pytest.raises(ModelError, match="mat.stiffening_ratio"):
        check_params(SweepSpec(params=(parse_range("mat.stiffening_ratio=1.2:1.8:3"),)), None)
