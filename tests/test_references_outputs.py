"""Actual outputs from simulator quantities, the CLF error eta, and the CLF tracker's Vdot."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from robot_rl.utils.math import euler_zyx_from_quat, euler_zyx_rates, euler_zyx_with_rates, quat_to_matrix, wrap_to_pi
from robot_rl.references.clf import CLFTracker, clf_value, planc_clf_matrix
from robot_rl.references.outputs import NUM_OUTPUTS, OUTPUT_NAMES, actual_outputs, output_error


def _quat_mul(a, b):
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ),
        -1,
    )


def _axis_angle_quat(axis, angle):
    axis = axis / torch.linalg.vector_norm(axis, dim=-1, keepdim=True)
    return torch.cat((torch.cos(angle / 2).unsqueeze(-1), axis * torch.sin(angle / 2).unsqueeze(-1)), -1)


class Trajectory:
    """A smooth body trajectory: q(t) = exp(w t) q0 with a constant world angular velocity w; p(t) polynomial."""

    def __init__(self, gen, n):
        d = dict(dtype=torch.float64)
        self.q0 = _axis_angle_quat(torch.randn(n, 3, generator=gen, **d), 0.3 * torch.rand(n, generator=gen, **d))
        self.w = 0.8 * torch.randn(n, 3, generator=gen, **d)
        self.p0 = torch.randn(n, 3, generator=gen, **d)
        self.v0 = torch.randn(n, 3, generator=gen, **d)
        self.a = torch.randn(n, 3, generator=gen, **d)

    def quat(self, t):
        ang = torch.linalg.vector_norm(self.w, dim=-1) * t
        return _quat_mul(_axis_angle_quat(self.w, ang), self.q0)

    def pos(self, t):
        return self.p0 + self.v0 * t + 0.5 * self.a * t * t

    def vel(self, t):
        return self.v0 + self.a * t


def test_output_layout():
    assert NUM_OUTPUTS == 21 and len(OUTPUT_NAMES) == 21
    assert OUTPUT_NAMES[:3] == ("com_x", "com_y", "com_z")
    assert OUTPUT_NAMES[5] == "pelvis_yaw" and OUTPUT_NAMES[11] == "swing_yaw"
    assert OUTPUT_NAMES[12] == "waist_yaw" and OUTPUT_NAMES[20] == "right_elbow"


def test_euler_matches_matrix_and_rates_match_finite_differences():
    gen = torch.Generator().manual_seed(0)
    n = 16
    tr = Trajectory(gen, n)
    q = tr.quat(0.2)
    roll, pitch, yaw = euler_zyx_from_quat(q)
    R = quat_to_matrix(q)
    # Z-Y-X: R = Rz(yaw) Ry(pitch) Rx(roll) -> R[2,0] = -sin(pitch), R[1,0]/R[0,0] = tan(yaw), R[2,1]/R[2,2] = tan(roll)
    torch.testing.assert_close(R[:, 2, 0], -torch.sin(pitch))
    torch.testing.assert_close(torch.atan2(R[:, 1, 0], R[:, 0, 0]), yaw)
    torch.testing.assert_close(torch.atan2(R[:, 2, 1], R[:, 2, 2]), roll)
    h = 1e-6
    ep = torch.stack(euler_zyx_from_quat(tr.quat(0.2 + h)), -1)
    em = torch.stack(euler_zyx_from_quat(tr.quat(0.2 - h)), -1)
    fd = wrap_to_pi(ep - em) / (2 * h)
    rates = torch.stack(euler_zyx_rates(q, tr.w), -1)
    torch.testing.assert_close(rates, fd, atol=1e-6, rtol=1e-6)
    # the batched form: frames stacked along dim 1 give each frame's angles and finite-difference rates
    rpy, rpy_d = euler_zyx_with_rates(torch.stack((q, q.flip(0)), 1), torch.stack((tr.w, tr.w.flip(0)), 1))
    torch.testing.assert_close(rpy, torch.stack((torch.stack((roll, pitch, yaw), -1),
                                                 torch.stack((roll, pitch, yaw), -1).flip(0)), 1))
    torch.testing.assert_close(rpy_d, torch.stack((fd, fd.flip(0)), 1), atol=1e-6, rtol=1e-6)


def test_actual_output_rates_are_time_derivatives():
    """With a moving, yawing stance foot the rates equal finite differences of the outputs."""
    gen = torch.Generator().manual_seed(1)
    n = 8
    com, pelvis, stance, swing = (Trajectory(gen, n) for _ in range(4))
    upper_q0 = torch.randn(n, 9, generator=gen, dtype=torch.float64)
    upper_qd = torch.randn(n, 9, generator=gen, dtype=torch.float64)

    def outputs(t):
        return actual_outputs(
            com.pos(t), com.vel(t), pelvis.quat(t), pelvis.w,
            stance.pos(t), stance.vel(t), stance.quat(t), stance.w,
            swing.pos(t), swing.vel(t), swing.quat(t), swing.w,
            upper_q0 + upper_qd * t, upper_qd,
        )

    t0, h = 0.3, 1e-6
    y, yd = outputs(t0)
    assert y.shape == (n, 21) and yd.shape == (n, 21)
    yp, _ = outputs(t0 + h)
    ym, _ = outputs(t0 - h)
    d = yp - ym
    d[:, [5, 11]] = wrap_to_pi(d[:, [5, 11]])
    torch.testing.assert_close(yd, d / (2 * h), atol=1e-5, rtol=1e-5)
    # positions relative to the stance foot in its yaw frame
    _, _, st_yaw = euler_zyx_from_quat(stance.quat(t0))
    rel = com.pos(t0) - stance.pos(t0)
    torch.testing.assert_close(torch.linalg.vector_norm(y[:, 0:3], dim=-1), torch.linalg.vector_norm(rel, dim=-1))
    torch.testing.assert_close(y[:, 0], torch.cos(st_yaw) * rel[:, 0] + torch.sin(st_yaw) * rel[:, 1])


def test_output_error_interleaves_and_wraps_yaw():
    y_des = torch.zeros(2, 21)
    y_act = torch.zeros(2, 21)
    y_act[:, 0] = 0.1
    y_act[:, 5] = 2 * math.pi - 0.1  # pelvis yaw: wraps to -0.1
    y_act[:, 11] = -2 * math.pi + 0.2  # swing yaw: wraps to 0.2
    y_act[:, 12] = 4.0  # joint angles are not wrapped
    yd_act = torch.zeros(2, 21)
    yd_act[:, 0] = 0.5
    eta = output_error(y_act, yd_act, y_des, torch.zeros(2, 21))
    assert eta.shape == (2, 42)
    torch.testing.assert_close(eta[:, 0], torch.full((2,), 0.1))
    torch.testing.assert_close(eta[:, 1], torch.full((2,), 0.5))
    torch.testing.assert_close(eta[:, 10], torch.full((2,), -0.1), atol=1e-5, rtol=0)
    torch.testing.assert_close(eta[:, 22], torch.full((2,), 0.2), atol=1e-5, rtol=0)
    torch.testing.assert_close(eta[:, 24], torch.full((2,), 4.0))


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_clf_tracker_vdot_history(dtype):
    n = 3
    P = planc_clf_matrix(dtype=dtype)
    tr = CLFTracker(n, P, dt=0.02)
    # eta scaled so that V(k) = (1 + 0.1 k)^2 V1 -> quadratic in time
    eta1 = torch.zeros(n, 42, dtype=dtype)
    eta1[:, 0] = 0.01
    V1 = clf_value(eta1, P)
    Vs, Vds = [], []
    restart_at = 4
    for k in range(7):
        restart = torch.tensor([k == restart_at, False, False])
        V, Vd = tr.compute(eta1 * (1 + 0.1 * k), restart)
        Vs.append(V.clone())
        Vds.append(Vd.clone())
    V_true = lambda k: (1 + 0.1 * k) ** 2 * V1  # noqa: E731
    dV_true = lambda k: 2 * (1 + 0.1 * k) * 0.1 / 0.02 * V1  # noqa: E731
    tol = dict(rtol=1e-4, atol=1e-6) if dtype == torch.float32 else dict(rtol=1e-10, atol=1e-12)
    torch.testing.assert_close(Vs[3], V_true(3), **tol)
    assert torch.all(Vds[0] == 0)  # first sample of a history
    torch.testing.assert_close(Vds[1], (V_true(1) - V_true(0)) / 0.02, **tol)  # first order
    for k in (2, 3):  # 3-point backward difference is exact for a quadratic
        torch.testing.assert_close(Vds[k], dV_true(k), **tol)
    for k in (4, 5, 6):  # envs 1, 2 keep their history
        torch.testing.assert_close(Vds[k][1:], dV_true(k)[1:], **tol)
    # env 0 restarted at k = 4: 0, then first order, then 3-point again
    assert Vds[restart_at][0] == 0
    torch.testing.assert_close(Vds[5][0], (V_true(5) - V_true(4))[0] / 0.02, **tol)
    torch.testing.assert_close(Vds[6][0], dV_true(6)[0], **tol)
    # env reset forgets the history of the chosen envs only
    tr.reset(torch.tensor([2]))
    V, Vd = tr.compute(eta1 * 1.7)
    assert Vd[2] == 0 and Vd[0] != 0 and Vd[1] != 0


def test_tracker_rejects_bad_dt():
    with pytest.raises(ValueError, match="dt"):
        CLFTracker(2, planc_clf_matrix(), dt=0.0)


def test_planc_matrix_block_structure():
    P = planc_clf_matrix(dtype=torch.float64)
    assert P.shape == (42, 42)
    mask = torch.zeros(42, 42, dtype=torch.bool)
    for i in range(21):
        mask[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = True
    assert torch.all(P[~mask] == 0)
    assert np.all(np.linalg.eigvalsh(P.numpy()) > 0)
