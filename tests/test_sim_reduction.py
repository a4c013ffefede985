"""Model reduction (dropkit.sim._reduction): general outputs against the direct FE solution."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from threadpoolctl import threadpool_limits

from dropkit.errors import ModelError
from dropkit.sim._cache import REDUCTION_CACHE, ReductionCache
from dropkit.sim._integrate import ModalStateSpace
from dropkit.sim._reduction import (
    OUTPUTS,
    Observation,
    ShiftPencil,
    default_observation,
    reduce_track,
)
from dropkit.sim._track import build_track
from dropkit.sim.params import load_params, with_overrides


@pytest.fixture(scope="module")
def coarse_mat():
    """The paper's 0.3 m rail mesh with the mat (three DOFs per support)."""
    return build_track(load_params(overrides={"rail.element_length_m": 0.3}), mat=True)


def _direct(model, out: np.ndarray, f_hz: float) -> complex:
    """out · (K + iωC − ω²M)⁻¹ b: the full model's receptance, m/N."""
    w = 2 * math.pi * f_hz
    d = sp.csc_array(model.K + 1j * w * model.C - w * w * model.M)
    return complex(out @ spla.spsolve(d, model.contact_vector.astype(complex)))


def _reduced(red, i: int, f_hz: float) -> complex:
    w = 2 * math.pi * f_hz
    x = np.linalg.solve(red.stiffness + 1j * w * red.damping - w * w * red.mass, red.contact)
    return complex(red.outputs[i] @ x + red.residual_outputs_m_per_n[i])


def test_general_observation_matches_the_direct_receptance(coarse_mat) -> None:
    """Outputs beyond the default three: the mat compression (ballast − mat node, a
    difference row) and the displacement of a sleeper two bays away. Their transfer
    functions from the contact force agree with the direct sparse solution of the full model
    within 1 % rms over 2–2000 Hz (the same accuracy class as the contact receptance), the
    static value (0 Hz, the residual flexibility built in) to 1e-8."""
    m = coarse_mat
    j = m.nearest_support(m.drop_x_m)
    comp = m.unit_vector(int(m.ballast_dof[j])) - m.unit_vector(int(m.mat_dof[j]))
    far = m.unit_vector(int(m.sleeper_dof[j + 2]))
    obs = Observation(("mat_compression", "far_sleeper"), np.stack([comp, far]))
    with threadpool_limits(limits=1, user_api="blas"):
        red = reduce_track(m, outputs=obs)
        assert red.output_names == ("mat_compression", "far_sleeper")
        for i, row in enumerate(obs.matrix):
            assert _reduced(red, i, 0.0).real == pytest.approx(_direct(m, row, 0.0).real,
                                                               rel=1e-8)
            fs = np.geomspace(2.0, 2000.0, 40)
            direct = np.array([_direct(m, row, f) for f in fs])
            reduced = np.array([_reduced(red, i, f) for f in fs])
            # relative error, judged against at least a tenth of the largest response: a far
            # output passes near a node (the far sleeper at 69 Hz: 5 % of its peak), where a
            # relative error says nothing of the basis
            scale = np.maximum(np.abs(direct), 0.1 * np.abs(direct).max())
            err = np.abs(reduced - direct) / scale
            assert math.sqrt(np.mean(np.square(err))) < 0.01


def test_default_observation_is_the_three_positions(coarse_mat) -> None:
    """Default outputs: rail at the drop point (= the contact vector), the nearest sleeper
    and the ballast under it; passing them explicitly gives the same reduced system."""
    m = coarse_mat
    obs = default_observation(m)
    assert obs.names == OUTPUTS == ("rail", "sleeper", "ballast")
    np.testing.assert_array_equal(obs.matrix[0], m.contact_vector)
    assert obs.matrix[1, m.sleeper_dof_near(m.drop_x_m)] == 1.0
    assert obs.matrix[2, m.ballast_dof_near(m.drop_x_m)] == 1.0
    with threadpool_limits(limits=1, user_api="blas"):
        a = reduce_track(m)
        b = reduce_track(m, outputs=obs)
    np.testing.assert_array_equal(a.outputs, b.outputs)
    np.testing.assert_array_equal(a.stiffness, b.stiffness)
    assert a.residual_contact_m_per_n == b.residual_contact_m_per_n


def test_bad_observations_raise_model_error(coarse_mat) -> None:
    n = coarse_mat.n_dof
    with pytest.raises(ModelError, match="one name per output"):
        Observation(("a",), np.zeros((2, n)))
    with pytest.raises(ModelError, match="duplicate"):
        Observation(("a", "a"), np.zeros((2, n)))
    with pytest.raises(ModelError, match="finite"):
        Observation(("a",), np.full((1, n), np.nan))
    with pytest.raises(ModelError, match="columns"):
        reduce_track(coarse_mat, outputs=Observation(("a",), np.zeros((1, n + 1))))


def test_reduction_cache_hits_on_the_same_section_and_misses_on_a_change() -> None:
    """simulate_drop keeps the reduced track in the LRU cache keyed by the parameter hash,
    the mat flag and the reduction settings: a repeated drop of one section is a hit (and
    bit-identical), a changed parameter, mat flag or setting is a miss."""
    from dropkit.sim.drop import simulate_drop

    p = load_params(overrides={"rail.element_length_m": 0.3})
    q = load_params(overrides={"rail.element_length_m": 0.3, "pad.stiffness_n_m": 7e7})
    REDUCTION_CACHE.clear()
    kw = {"duration_s": 0.02, "pre_trigger_s": 0.001}
    a = simulate_drop(p, mat=False, **kw)
    assert (REDUCTION_CACHE.hits, REDUCTION_CACHE.misses) == (0, 1)
    b = simulate_drop(p, mat=False, **kw)
    assert (REDUCTION_CACHE.hits, REDUCTION_CACHE.misses) == (1, 1)
    np.testing.assert_array_equal(a.recording.data, b.recording.data)
    assert b.timings_s["reduce_s"] == 0.0 < a.timings_s["reduce_s"]
    simulate_drop(q, mat=False, **kw)
    simulate_drop(p, mat=True, **kw)
    simulate_drop(p, mat=False, n_shifts=10, **kw)
    assert (REDUCTION_CACHE.hits, REDUCTION_CACHE.misses) == (1, 4)
    assert len(REDUCTION_CACHE) == 4
    REDUCTION_CACHE.clear()


def test_drops_of_one_track_from_other_heights_share_its_reduction() -> None:
    """The wheel and its release height are not part of the track: drops of one track from
    24, 25 and 26 mm and with a heavier wheel are one reduction (one miss, then hits), and
    each record equals the one simulated with a cold cache; another track is a miss."""
    from dropkit.sim.drop import simulate_drop

    p = load_params(overrides={"rail.element_length_m": 0.3})
    kw = {"mat": False, "duration_s": 0.02, "pre_trigger_s": 0.001}
    changes = [{"drop.height_m": h} for h in (0.024, 0.025, 0.026)] + [{"wheel.mass_kg": 700.0}]
    REDUCTION_CACHE.clear()
    warm = [simulate_drop(with_overrides(p, c), **kw) for c in changes]
    assert (REDUCTION_CACHE.hits, REDUCTION_CACHE.misses) == (3, 1)
    for c, w in zip(changes, warm, strict=True):
        REDUCTION_CACHE.clear()
        cold = simulate_drop(with_overrides(p, c), **kw)
        np.testing.assert_array_equal(cold.recording.data, w.recording.data)
    assert not np.allclose(warm[0].recording.data, warm[2].recording.data)
    simulate_drop(with_overrides(p, {"supports.spacing_m": 0.65}), **kw)
    assert REDUCTION_CACHE.misses == 2
    REDUCTION_CACHE.clear()


def test_reduction_cache_is_a_bounded_lru() -> None:
    """At most maxsize entries; the least recently used one goes first; values read-only."""
    cache = ReductionCache(maxsize=2)
    made = []

    def make(k: str):  # noqa: ANN202
        def f() -> ModalStateSpace:
            made.append(k)
            z = np.zeros(1, complex)
            return ModalStateSpace(z, z, z, np.zeros((1, 1), complex), 0.0, np.zeros(1), ("a",))
        return f

    a = cache.get_or_make("a", make("a"))
    cache.get_or_make("b", make("b"))
    assert cache.get_or_make("a", make("a")) is a  # hit: "a" is now the most recent
    cache.get_or_make("c", make("c"))  # evicts "b"
    cache.get_or_make("a", make("a"))
    cache.get_or_make("b", make("b"))  # rebuilt
    assert made == ["a", "b", "c", "b"] and len(cache) == 2
    with pytest.raises(ValueError):
        a.eigvals[0] = 1.0
    with pytest.raises(ModelError):
        ReductionCache(maxsize=-1)


def test_shift_pencil_solves_like_a_dense_solve(coarse_mat) -> None:
    """The pencil's profile LDLᵀ of D(ω) = K + iωC − ω²M (shared sparsity pattern, natural
    order) gives the dense LAPACK solution of the assembled matrix to 1e-10, at 0 Hz (real) and
    at shifts across the band (the pinned–pinned resonance 1077 Hz among them), for one and
    several right-hand sides; the factorisation's growth stays far below the SuperLU fallback's
    threshold there."""
    m = coarse_mat
    pencil = ShiftPencil(m.K, m.M, m.C)
    rhs = np.random.default_rng(1).standard_normal((m.n_dof, 3))
    for f in (0.0, 27.5, 1077.0, 4000.0):
        w = 2 * math.pi * f
        ref = np.linalg.solve((m.K + 1j * w * m.C - w * w * m.M).toarray(), rhs)
        x = pencil.factor(f)(rhs)
        assert np.isrealobj(x) == (f == 0)
        np.testing.assert_allclose(x, ref, rtol=0, atol=1e-10 * np.max(np.abs(ref)))
        np.testing.assert_allclose(pencil.factor(f)(rhs[:, 0]), ref[:, 0], rtol=0,
                                   atol=1e-10 * np.max(np.abs(ref)))
        assert pencil._ldlt(w) is not None  # the LDLᵀ itself, not the fallback


def test_shift_pencil_pivots_where_the_ldlt_would_grow() -> None:
    """A pencil whose leading pivot nearly vanishes (K = [[1e-14, 1, 0], [1, 1, 1], [0, 1, 3]],
    a massless first DOF, M = diag(0, 1, 1), C = 0: the pivot-free LDLᵀ would divide by 1e-14
    and lose ≈ 14 digits; its growth ρ ≈ 1e14 exceeds MAX_GROWTH) is factorised with partial
    pivoting instead: the solution agrees with the dense LAPACK solve to 1e-12, at 0 Hz and at
    a shift."""
    import dropkit.sim._pencil as pencil_mod

    k = sp.csr_array(np.array([[1e-14, 1.0, 0.0], [1.0, 1.0, 1.0], [0.0, 1.0, 3.0]]))
    mass = sp.diags_array([0.0, 1.0, 1.0]).tocsr()
    pencil = ShiftPencil(k, mass, sp.csr_array((3, 3)))
    rhs = np.array([1.0, 2.0, 3.0])
    for f in (0.0, 0.05):
        w = 2 * math.pi * f
        ref = np.linalg.solve(k.toarray() - w * w * mass.toarray(), rhs)
        np.testing.assert_allclose(pencil.factor(f)(rhs), ref, rtol=1e-12)
        assert pencil._ldlt(w) is None  # refused: ρ above MAX_GROWTH
    assert pencil_mod.MAX_GROWTH < 1e14


def test_shift_pencil_without_numba_uses_superlu(coarse_mat, monkeypatch) -> None:
    """Without numba (no compiled LDLᵀ kernels) every shift goes to SuperLU: the same solution
    as the dense LAPACK solve to 1e-10 at a shift in the band."""
    import dropkit.sim._pencil as pencil_mod

    monkeypatch.setattr(pencil_mod, "_kernels", lambda: None)
    m = coarse_mat
    rhs = np.random.default_rng(2).standard_normal(m.n_dof)
    w = 2 * math.pi * 500.0
    ref = np.linalg.solve((m.K + 1j * w * m.C - w * w * m.M).toarray(), rhs)
    x = ShiftPencil(m.K, m.M, m.C).factor(500.0)(rhs)
    np.testing.assert_allclose(x, ref, rtol=0, atol=1e-10 * np.max(np.abs(ref)))


@pytest.mark.parametrize("mat", [False, True])
def test_krylov_reduction_is_insensitive_to_round_off(mat: bool) -> None:
    """The reduced track of the sample campaign's site (sample_data/generate.py) is the same
    after a perturbation of the matrices at round-off level (1e-15 relative, as another BLAS
    kernel would give): the same basis size and the same contact receptance within 1e-6
    relative at 5 Hz – 4 kHz (measured ≈ 1e-8). A deflation decided on Gram eigenvalues at the
    round-off floor kept one more or one fewer O(1) random direction and moved the receptance
    by 2.7e-3 near 1.2 kHz."""
    base = load_params()
    params = load_params(overrides={
        "ballast.pyramid": "isolated", "mat.stiffness_n_m": 2.8544e7,
        "site.ballast_stiffness_scatter": 0.15, "site.seed": 4202 if mat else 4101,
        "pad.damping_n_s_m": 1.3 * base.pad.damping_n_s_m})
    model = build_track(params, mat=mat)
    rng = np.random.default_rng(1)

    def jitter(a):
        a = sp.csr_array(a, copy=True)
        a.data *= 1.0 + 1e-15 * rng.uniform(-1.0, 1.0, a.data.size)
        b = sp.triu(a, 1)
        return sp.csr_array(b + b.T + sp.diags_array(a.diagonal()))  # still symmetric

    other = dataclasses.replace(model, K=jitter(model.K), M=jitter(model.M), C=jitter(model.C))
    with threadpool_limits(limits=1, user_api="blas"):
        a, b = reduce_track(model), reduce_track(other)
    assert a.stiffness.shape == b.stiffness.shape
    f = np.geomspace(5.0, 4000.0, 40)
    ha = np.array([_reduced(a, 0, x) for x in f])
    hb = np.array([_reduced(b, 0, x) for x in f])
    assert np.max(np.abs(hb / ha - 1.0)) < 1e-6
