"""Pure reference math (LIP, curves, CARE/CLF) against independent references (scipy, finite differences)."""

from __future__ import annotations


import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp
import torch

from robot_rl.references.clf import care_gain, clf_value, planc_clf_matrix, PLANC_CLF_WEIGHTS
from robot_rl.references.curves import bezier, bezier_derivative, cubic
from robot_rl.references.lip import (
    impact_momentum,
    lip_propagate,
    orbital_energy,
    step_time,
    vertical_velocity_target,
)

G = 9.81
DTYPES = [torch.float32, torch.float64]


def _tol(dtype):
    return dict(rtol=1e-4, atol=1e-5) if dtype == torch.float32 else dict(rtol=1e-10, atol=1e-12)


def _lip_expm(p0, L0, t, z0, g=G):
    """Independent LIP solution: matrix exponential of [[0, 1/z0], [g, 0]]."""
    p0, L0, t, z0 = (float(v) for v in (p0, L0, t, z0))
    A = np.array([[0.0, 1.0 / z0], [g, 0.0]])
    return scipy.linalg.expm(A * t) @ np.array([p0, L0])


# ----------------------------------------------------------------------------- LIP
@pytest.mark.parametrize("dtype", DTYPES)
def test_lip_propagate_matches_matrix_exponential(dtype):
    gen = torch.Generator().manual_seed(0)
    p0 = (torch.rand(5, 3, generator=gen, dtype=torch.float64) - 0.5) * 0.6
    L0 = torch.rand(5, 3, generator=gen, dtype=torch.float64) * 1.0
    t = torch.rand(5, 3, generator=gen, dtype=torch.float64) * 0.6
    z0 = 0.6 + 0.3 * torch.rand(5, 3, generator=gen, dtype=torch.float64)  # tensor height
    p, L = lip_propagate(p0.to(dtype), L0.to(dtype), t.to(dtype), z0.to(dtype))
    assert p.dtype == dtype and p.shape == (5, 3)
    ref = np.stack(
        [_lip_expm(a, b, c, d) for a, b, c, d in zip(p0.flatten(), L0.flatten(), t.flatten(), z0.flatten())]
    )
    np.testing.assert_allclose(p.double().flatten().numpy(), ref[:, 0], **_tol(dtype))
    np.testing.assert_allclose(L.double().flatten().numpy(), ref[:, 1], **_tol(dtype))


@pytest.mark.parametrize("dtype", DTYPES)
def test_orbital_energy_is_conserved(dtype):
    p0 = torch.tensor([-0.2, 0.0, 0.1, -0.15], dtype=dtype)
    L0 = torch.tensor([0.8, 0.5, -0.3, 0.1], dtype=dtype)
    z0 = 0.72
    E0 = orbital_energy(p0, L0, z0)
    np.testing.assert_allclose(E0.double().numpy(), ((L0 / z0) ** 2 - G / z0 * p0**2).double().numpy(), **_tol(dtype))
    for t in (0.05, 0.2, 0.5):
        p, L = lip_propagate(p0, L0, t, z0)
        torch.testing.assert_close(orbital_energy(p, L, z0), E0, rtol=1e-4 if dtype == torch.float32 else 1e-10, atol=1e-5 if dtype == torch.float32 else 1e-12)


@pytest.mark.parametrize("dtype", DTYPES)
def test_step_time_hits_target_by_independent_integration(dtype):
    z0 = 0.72
    p0 = torch.tensor([-0.15, -0.2, -0.1, 0.0, -0.12], dtype=dtype)
    L0 = torch.tensor([0.75, 0.9, 0.6, 0.55, 0.8], dtype=dtype)
    p_des = torch.tensor([0.2, 0.24, 0.15, 0.25, 0.18], dtype=dtype)
    T = step_time(p0, L0, p_des, z0, t_min=0.01, t_max=5.0)
    assert T.dtype == dtype
    for k in range(5):
        sol = solve_ivp(
            lambda t, x: [x[1] / z0, G * x[0]],
            (0.0, float(T[k])),
            [float(p0[k]), float(L0[k])],
            rtol=1e-11,
            atol=1e-12,
        )
        assert sol.y[0, -1] == pytest.approx(float(p_des[k]), abs=1e-4 if dtype == torch.float32 else 1e-8)
        # first crossing: p stays below p_des before T
        assert np.all(sol.y[0, :-1] <= float(p_des[k]) + 1e-9)


def test_step_time_slope_corrected_height_tensor():
    """z0 as a tensor (slope-corrected height) is used per element."""
    p0 = torch.tensor([-0.15, -0.15], dtype=torch.float64)
    L0 = torch.tensor([0.7, 0.7], dtype=torch.float64)
    z = torch.tensor([0.65, 0.80], dtype=torch.float64)
    T = step_time(p0, L0, torch.full_like(p0, 0.2), z, t_min=0.0, t_max=5.0)
    for k in range(2):
        A = np.array([[0.0, 1.0 / float(z[k])], [G, 0.0]])
        x = scipy.linalg.expm(A * float(T[k])) @ np.array([-0.15, 0.7])
        assert x[0] == pytest.approx(0.2, abs=1e-9)
    assert T[0] != T[1]


@pytest.mark.parametrize("dtype", DTYPES)
def test_step_time_clamps(dtype):
    z0 = 0.72
    # too far: needs far longer than t_max -> t_max
    T_far = step_time(torch.tensor([-0.2], dtype=dtype), torch.tensor([0.9], dtype=dtype), 2.0, z0)
    assert float(T_far) == pytest.approx(0.5)
    # unreachable: E < 0 oscillation that turns back before the target -> t_min
    T_unr = step_time(torch.tensor([-0.2], dtype=dtype), torch.tensor([0.1], dtype=dtype), 0.3, z0)
    assert float(T_unr) == pytest.approx(0.2)
    # moving away from the target -> t_min
    T_away = step_time(torch.tensor([0.05], dtype=dtype), torch.tensor([-0.5], dtype=dtype), 0.3, z0)
    assert float(T_away) == pytest.approx(0.2)
    # NaN input -> t_min
    T_nan = step_time(torch.tensor([float("nan")], dtype=dtype), torch.tensor([0.5], dtype=dtype), 0.3, z0)
    assert float(T_nan) == pytest.approx(0.2)
    # very close target reached almost at once -> clamped up to t_min
    T_near = step_time(torch.tensor([0.199], dtype=dtype), torch.tensor([1.0], dtype=dtype), 0.2, z0)
    assert float(T_near) == pytest.approx(0.2)
    # in range stays unclamped
    T_mid = step_time(torch.tensor([-0.15], dtype=dtype), torch.tensor([0.75], dtype=dtype), 0.2, z0)
    assert 0.2 < float(T_mid) < 0.5


@pytest.mark.parametrize("dtype", DTYPES)
def test_step_time_unreachable_fallback_only_where_the_target_is_never_reached(dtype):
    z0 = 0.72
    p0 = torch.tensor([-0.2, 0.05, float("nan"), 0.199, -0.15], dtype=dtype)  # unreachable, away, NaN, near, mid
    L0 = torch.tensor([0.1, -0.5, 0.5, 1.0, 0.75], dtype=dtype)
    p_des = torch.tensor([0.3, 0.3, 0.3, 0.2, 0.2], dtype=dtype)
    paper = step_time(p0, L0, p_des, z0)
    T = step_time(p0, L0, p_des, z0, t_unreachable=0.4)
    assert T[:3].tolist() == pytest.approx([0.4] * 3)  # the three never-reached cases
    assert T[3:].tolist() == pytest.approx(paper[3:].tolist())  # reached early (t_min) and in range: unchanged
    # the fallback is clamped into the bounds like every other step time
    assert step_time(p0[:1], L0[:1], 0.3, z0, t_unreachable=2.0).item() == pytest.approx(0.5)


def test_step_time_batched_shapes():
    p0 = torch.full((4, 2, 3), -0.15)
    L0 = torch.full((4, 2, 3), 0.75)
    T = step_time(p0, L0, 0.2, 0.72)
    assert T.shape == (4, 2, 3)
    assert torch.all((T >= 0.2) & (T <= 0.5))


def test_impact_momentum_is_change_of_reference_point():
    """Eq. 7 equals the point-mass angular momentum (r - c) x v taken about the new contact point."""
    gen = np.random.default_rng(0)
    for _ in range(10):
        r = gen.uniform([-0.1, 0.5], [0.4, 0.9])  # CoM (x, z) relative to the old stance foot
        v = gen.uniform([0.2, -1.0], [1.5, 1.0])
        c = gen.uniform([0.2, -0.2], [0.7, 0.2])  # new contact (x_sw, z_sw)

        def ang(about):
            d = r - about
            return d[1] * v[0] - d[0] * v[1]  # y component of d x v with (x, z) in the sagittal plane

        L_minus = ang(np.zeros(2))
        L_plus = impact_momentum(
            torch.tensor(L_minus), torch.tensor(c[0]), torch.tensor(c[1]), torch.tensor(v[1]), torch.tensor(v[0])
        )
        assert float(L_plus) == pytest.approx(ang(c), abs=1e-12)


@pytest.mark.parametrize("dtype", DTYPES)
def test_u_des_and_impact_land_on_target_energy(dtype):
    """Pre-impact point mass + swing foot at (l_des, h_des): the impact with zdot = u_des gives E+ = E*."""
    z0, E_star = 0.72, 0.6
    eps = 0.6
    l_des = torch.tensor([0.35, 0.40, 0.30, 0.45], dtype=dtype)
    h_des = torch.tensor([0.00, 0.10, -0.10, 0.05], dtype=dtype)
    x_minus = eps * l_des  # CoM ahead of the stance foot
    z_minus = torch.full_like(l_des, z0) + eps * h_des  # CoM height above the old stance foot
    xdot_minus = torch.tensor([0.9, 1.0, 0.8, 1.1], dtype=dtype)
    L_minus = z_minus * xdot_minus  # LIP-style pre-impact momentum (zdot not yet applied)
    x_plus = x_minus - l_des
    z_plus = z_minus - h_des
    L_des = z_plus * torch.sqrt(E_star + G / z_plus * x_plus**2)
    u = vertical_velocity_target(L_des, L_minus, h_des, xdot_minus, l_des, u_max=10.0)
    L_plus = impact_momentum(L_minus, l_des, h_des, u, xdot_minus)
    E_plus = orbital_energy(x_plus, L_plus, z_plus)
    torch.testing.assert_close(E_plus, torch.full_like(E_plus, E_star), **({} if dtype == torch.float64 else dict(rtol=1e-4, atol=1e-5)))
    assert torch.all(x_plus < 0) and torch.all(L_plus > 0)  # behind the new foot, moving forward
    # independent check: the post-impact LIP about the new foot passes over it (E* > 0)
    for k in range(4):
        zk = float(z_plus[k])
        sol = solve_ivp(lambda t, x: [x[1] / zk, G * x[0]], (0.0, 1.0), [float(x_plus[k]), float(L_plus[k])], rtol=1e-10)
        assert sol.y[0, -1] > 0.0


def test_vertical_velocity_target_guards():
    L_des = torch.tensor([0.7, 0.7, 0.7, 0.7, float("nan"), 0.7])
    L_minus = torch.tensor([0.8, 0.8, 0.8, 0.8, 0.8, 0.2])
    h = torch.tensor([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    xd = torch.ones(6)
    l = torch.tensor([0.4, 0.0, -0.3, float("nan"), 0.4, 0.4])
    u = vertical_velocity_target(L_des, L_minus, h, xd, l, u_max=1.0)
    assert u[0] == pytest.approx(-0.25)
    assert torch.all(u[1:5] == 0)
    assert u[5] == pytest.approx(1.0)  # (0.7 - 0.2) / 0.4 = 1.25 clipped


# -------------------------------------------------------------------------- curves
@pytest.mark.parametrize("dtype", DTYPES)
def test_cubic_boundary_values_and_rates(dtype):
    y0 = torch.tensor([0.1, -0.2], dtype=dtype)
    dy0 = torch.tensor([1.0, 0.3], dtype=dtype)
    y1 = torch.tensor([0.3, 0.5], dtype=dtype)
    dy1 = torch.tensor([-0.5, 2.0], dtype=dtype)
    T = torch.tensor([0.4, 0.25], dtype=dtype)
    for s_val, (ye, dye) in ((0.0, (y0, dy0)), (1.0, (y1, dy1))):
        y, dy = cubic(y0, dy0, y1, dy1, torch.full_like(y0, s_val), T)
        torch.testing.assert_close(y, ye)
        torch.testing.assert_close(dy, dye)
    # returned rate is d/dt: compare with a central finite difference in time
    y64 = [v.double() for v in (y0, dy0, y1, dy1)]
    T64 = T.double()
    s = torch.tensor([0.3, 0.7], dtype=torch.float64)
    h = 1e-6
    yp, _ = cubic(*y64, s + h / T64, T64)
    ym, _ = cubic(*y64, s - h / T64, T64)
    _, dy = cubic(*y64, s, T64)
    torch.testing.assert_close(dy, (yp - ym) / (2 * h), rtol=1e-6, atol=1e-8)
    # dtype preserved
    assert cubic(y0, dy0, y1, dy1, torch.full_like(y0, 0.5), T)[0].dtype == dtype


@pytest.mark.parametrize("dtype", DTYPES)
def test_bezier_boundaries_and_derivative(dtype):
    gen = torch.Generator().manual_seed(3)
    ctrl = torch.randn(4, 7, generator=gen, dtype=torch.float64)  # degree 6
    s0 = torch.zeros(4, dtype=torch.float64)
    s1 = torch.ones(4, dtype=torch.float64)
    c = ctrl.to(dtype)
    torch.testing.assert_close(bezier(c, s0.to(dtype)), c[:, 0])
    torch.testing.assert_close(bezier(c, s1.to(dtype)), c[:, -1])
    n = 6
    torch.testing.assert_close(bezier_derivative(c, s0.to(dtype)), n * (c[:, 1] - c[:, 0]))
    torch.testing.assert_close(bezier_derivative(c, s1.to(dtype)), n * (c[:, -1] - c[:, -2]))
    s = torch.tensor([0.1, 0.4, 0.55, 0.9], dtype=torch.float64)
    h = 1e-6
    fd = (bezier(ctrl, s + h) - bezier(ctrl, s - h)) / (2 * h)
    torch.testing.assert_close(bezier_derivative(ctrl, s), fd, rtol=1e-6, atol=1e-7)
    # against an independent de Casteljau evaluation
    for k in range(4):
        pts = ctrl[k].numpy().copy()
        for r in range(n):
            pts = (1 - float(s[k])) * pts[:-1] + float(s[k]) * pts[1:]
        assert float(bezier(ctrl[k], s[k])) == pytest.approx(pts[0], abs=1e-12)


def test_bezier_broadcast_shared_control_points():
    ctrl = torch.tensor([0.0, 0.0, 1.0, 1.0, 1.0])  # the planner's horizontal blend
    s = torch.linspace(0, 1, 11).reshape(11)
    b = bezier(ctrl, s)
    assert b.shape == (11,)
    assert b[0] == 0 and b[-1] == pytest.approx(1.0)
    assert torch.all(b[1:] >= b[:-1])  # monotone blend
    db = bezier_derivative(ctrl, s)
    assert db[0] == 0 and db[-1] == pytest.approx(0.0, abs=1e-6)


# ----------------------------------------------------------------------- CARE / CLF
@pytest.mark.parametrize("dtype", DTYPES)
def test_care_gain_solves_riccati_and_matches_scipy(dtype):
    w = PLANC_CLF_WEIGHTS
    qp = torch.tensor(w.q_pos, dtype=dtype)
    qv = torch.tensor(w.q_vel, dtype=dtype)
    r = torch.tensor(w.r, dtype=dtype)
    P = care_gain(qp, qv, r)
    n = len(w.q_pos)
    assert P.shape == (2 * n, 2 * n) and P.dtype == dtype
    A1 = np.array([[0.0, 1.0], [0.0, 0.0]])
    B1 = np.array([[0.0], [1.0]])
    A = scipy.linalg.block_diag(*([A1] * n))
    B = scipy.linalg.block_diag(*([B1] * n))
    Q = np.diag(np.stack([np.array(w.q_pos), np.array(w.q_vel)], -1).reshape(-1))
    R = np.diag(np.array(w.r))
    P_ref = scipy.linalg.solve_continuous_are(A, B, Q, R)
    Pn = P.double().numpy()
    rel = 1e-5 if dtype == torch.float32 else 1e-9
    np.testing.assert_allclose(Pn, P_ref, rtol=rel, atol=rel * np.abs(P_ref).max())
    res = A.T @ Pn + Pn @ A - Pn @ B @ np.linalg.inv(R) @ B.T @ Pn + Q
    assert np.abs(res).max() < rel * 10 * np.abs(Q).max()
    assert np.all(np.linalg.eigvalsh(Pn) > 0)
    np.testing.assert_allclose(Pn, Pn.T)


def test_care_gain_batched_and_clf_value():
    qp = torch.tensor([[300.0, 120.0], [10.0, 20.0]], dtype=torch.float64)
    qv = torch.tensor([[50.0, 15.0], [1.0, 2.0]], dtype=torch.float64)
    r = torch.tensor(0.1, dtype=torch.float64)
    P = care_gain(qp, qv, r)
    assert P.shape == (2, 4, 4)
    for k in range(2):
        torch.testing.assert_close(P[k], care_gain(qp[k], qv[k], r))
    eta = torch.randn(2, 5, 4, dtype=torch.float64)
    V = clf_value(eta, P.unsqueeze(1))
    ref = torch.einsum("bni,bij,bnj->bn", eta, P, eta)
    torch.testing.assert_close(V, ref)
    assert torch.all(clf_value(torch.zeros(3, 42), planc_clf_matrix()) == 0)
