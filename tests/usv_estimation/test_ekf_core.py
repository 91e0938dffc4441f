"""PlanarEkf.predict on its own: its transition matrix is the Jacobian of its state step (to
first order in dt), its covariance step is filterpy's P <- F P F^T + Q, and a step that would
not be finite is undone."""

import numpy as np
import pytest

from usv_estimation.ekf_core import BG, DIM_X, EkfConfig, PlanarEkf

STEP = dict(dt=0.04, yaw_rate=0.2, specific_force_xy=(0.3, -0.1), accel_psd=1e-4, gyro_psd=1e-6)


def started(state: np.ndarray | None = None) -> PlanarEkf:
    ekf = PlanarEkf(EkfConfig())
    ekf.initialize(np.array([1.0, 2.0]), np.eye(2) * 0.01, 0.3, 0.01)
    if state is not None:
        ekf._kf.x[:, 0] = state
    return ekf


def stepped(state: np.ndarray, imu_ok: bool) -> np.ndarray:
    ekf = started(state)
    assert ekf.predict(**STEP, gyro_var=1e-6, imu_ok=imu_ok)
    return ekf.x.copy()


@pytest.mark.parametrize("imu_ok", [True, False])
def test_transition_matrix_is_the_jacobian_of_the_state_step(imu_ok):
    x0 = np.array([1.0, 2.0, 0.3, 0.5, -0.2, 0.1, 0.02, -0.01, 0.003, 0.01])
    ekf = started(x0)
    assert ekf.predict(**STEP, gyro_var=1e-6, imu_ok=imu_ok)
    eps = 1e-6
    numeric = np.column_stack(
        [
            (stepped(x0 + eps * e, imu_ok) - stepped(x0 - eps * e, imu_ok)) / (2 * eps)
            for e in np.eye(DIM_X)
        ]
    )
    F = ekf._kf.F
    others = [i for i in range(DIM_X) if i != BG]
    np.testing.assert_allclose(F[:, others], numeric[:, others], atol=1e-8)
    # The gyro bias also turns the mid-step heading the force is rotated by: a second-order
    # term (dt^2 / 2 times the force) the filter leaves out of F.
    np.testing.assert_allclose(F[:, BG], numeric[:, BG], atol=STEP["dt"] ** 2)


@pytest.mark.parametrize("imu_ok", [True, False])
def test_covariance_step_is_f_p_ft_plus_q(imu_ok):
    ekf = started()
    for _ in range(3):
        P_before = ekf.P.copy()
        assert ekf.predict(**STEP, gyro_var=1e-6, imu_ok=imu_ok)
        kf = ekf._kf
        np.testing.assert_array_equal(ekf.P, kf.F @ P_before @ kf.F.T + kf.Q)
        assert np.all(np.diag(kf.Q) >= 0.0) and np.array_equal(kf.Q, kf.Q.T)


def test_a_step_that_is_not_finite_is_undone():
    ekf = started()
    assert ekf.predict(**STEP, gyro_var=1e-6)
    x, P = ekf.x.copy(), ekf.P.copy()
    with np.errstate(over="ignore", invalid="ignore"):  # the overflow is the point here
        assert not ekf.predict(**{**STEP, "specific_force_xy": (1e300, 0.0)}, gyro_var=1e-6)
    assert not ekf.predict(**{**STEP, "dt": float("nan")}, gyro_var=1e-6)
    assert not ekf.predict(**STEP, gyro_var=float("inf"))
    np.testing.assert_array_equal(ekf.x, x)
    np.testing.assert_array_equal(ekf.P, P)
