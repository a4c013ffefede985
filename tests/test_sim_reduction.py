"""Model reduction (dropkit.sim.reduction): general outputs against the direct FE solution."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from threadpoolctl import threadpool_limits

from dropkit.errors import ModelError
from dropkit.sim.params import load_params
from dropkit.sim.reduction import OUTPUTS, Observation, default_observation, reduce_track
from dropkit.sim.track import build_track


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
            err = [abs(_reduced(red, i, f) / _direct(m, row, f) - 1)
                   for f in np.geomspace(2.0, 2000.0, 40)]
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
