"""Stepping planner driven by an ideal point-mass model (no simulator).

The point mass tracks the references "exactly": after each planner update at time t its CoM and swing
foot are moved to the desired outputs predicted to t + dt (value + rate dt + 1/2 acceleration dt^2,
the acceleration from the change of the desired rates within the step). Its angular momentum about the
stance foot is the point-mass one, ``(z - z_st) xdot - (x - x_st) zdot``. All checks of the post-impact
state use these point-mass quantities, not the planner's internals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
import scipy.linalg
import torch

from robot_rl.references.clf import CLFTracker, clf_value, planc_clf_matrix
from robot_rl.references.outputs import actual_outputs, output_error
from robot_rl.references.planner import PlannerConfig, SteppingPlanner, hlip_period2_orbit

G = 9.81
Z0 = 0.72
E_STAR = 0.6


def make_course(n_envs, n_stones=24, spacing=(0.30, 0.40), max_dz=0.10, seed=0, dtype=torch.float32):
    """Height-varying course: cumulative height steps U(-max_dz, max_dz), spacing U(spacing)."""
    gen = torch.Generator().manual_seed(seed)
    lo, hi = spacing
    sp = lo + (hi - lo) * torch.rand(n_envs, n_stones - 1, generator=gen, dtype=torch.float64)
    xs = torch.cat((torch.zeros(n_envs, 1, dtype=torch.float64), sp.cumsum(1)), 1)
    dz = (2 * torch.rand(n_envs, n_stones - 1, generator=gen, dtype=torch.float64) - 1) * max_dz
    zs = torch.cat((torch.zeros(n_envs, 1, dtype=torch.float64), dz.cumsum(1)), 1)
    return torch.stack((xs, torch.zeros_like(xs), zs), -1).to(dtype)


@dataclass
class Switch:
    env: int
    t: float
    index: int
    side: int
    T_s: float
    E_plus: float
    p_plus: float
    landing_err: np.ndarray  # new stance foot minus its target stone, world [m]


@dataclass
class PointMass:
    """Ideal tracker state for N envs: CoM, both feet (index 0 left, 1 right), flat unit quats."""

    com: torch.Tensor
    vel: torch.Tensor
    feet: torch.Tensor
    quat: torch.Tensor

    @classmethod
    def standing_at_spawn(cls, n, dtype):
        feet = torch.zeros(n, 2, 3, dtype=dtype)
        feet[:, 0, 1] = 0.125
        feet[:, 1, 1] = -0.125
        quat = torch.zeros(n, 4, dtype=dtype)
        quat[:, 0] = 1.0
        com = torch.zeros(n, 3, dtype=dtype)
        com[:, 2] = Z0
        return cls(com, torch.zeros(n, 3, dtype=dtype), feet, quat)


def run_point_mass(planner, course, duration, dt=0.005, pm=None, on_step=None):
    """Drive ``planner`` with the ideal point mass for ``duration`` s; returns (switches, per-step log)."""
    n = planner.num_envs
    dtype = planner.dtype
    pm = pm or PointMass.standing_at_spawn(n, dtype)
    ar = torch.arange(n)
    t = torch.zeros(n, dtype=dtype)
    yd_prev = None
    switches: list[Switch] = []
    log = {"T_s": [], "u_des": [], "phase": [], "index": [], "switch": []}
    for k in range(int(round(duration / dt))):
        side = planner.stance_side.clone()
        st, sw = pm.feet[ar, side], pm.feet[ar, 1 - side]
        r = pm.com - st
        L = r[:, 2] * pm.vel[:, 0] - r[:, 0] * pm.vel[:, 2]
        out = planner.update(t, pm.com, pm.vel, L, st, sw, pm.quat, pm.quat)
        side = out.stance_side.clone()
        st = pm.feet[ar, side]
        if k > 0:
            for j in torch.nonzero(out.foot_switch).flatten().tolist():
                p = float(pm.com[j, 0] - st[j, 0])
                z = float(pm.com[j, 2] - st[j, 2])
                Lp = z * float(pm.vel[j, 0]) - p * float(pm.vel[j, 2])
                target = course[j, int(out.stance_index[j])]
                switches.append(
                    Switch(
                        env=j,
                        t=float(t[j]),
                        index=int(out.stance_index[j]),
                        side=int(side[j]),
                        T_s=float(out.T_s[j]),
                        E_plus=(Lp / z) ** 2 - G / z * p**2,
                        p_plus=p,
                        landing_err=(st[j] - target).double().numpy(),
                    )
                )
        for key, val in (("T_s", out.T_s), ("u_des", out.u_des), ("phase", out.phase), ("index", out.stance_index), ("switch", out.foot_switch)):
            log[key].append(val.clone())
        if on_step is not None:
            on_step(k, t, out, pm)
        y, yd = out.y_des.clone(), out.ydot_des.clone()
        if yd_prev is None:
            yd_prev = yd
        acc = torch.where(out.foot_switch.unsqueeze(-1), torch.zeros_like(yd), (yd - yd_prev) / dt)
        yd_prev = yd
        # stance-yaw frame is the world frame here (flat unit quaternions)
        pm.com = st + y[:, 0:3] + dt * yd[:, 0:3] + 0.5 * dt * dt * acc[:, 0:3]
        pm.vel = yd[:, 0:3] + dt * acc[:, 0:3]
        pm.feet[ar, 1 - side] = st + y[:, 6:9] + dt * yd[:, 6:9] + 0.5 * dt * dt * acc[:, 6:9]
        t = t + dt
    return switches, {k: torch.stack(v) for k, v in log.items()}


def _planner(n, course, cfg=None, dtype=torch.float32, standing=None):
    pl = SteppingPlanner(n, course.shape[1], cfg or PlannerConfig(), dtype=dtype)
    pl.reset(None, course, standing=torch.zeros(n, dtype=torch.bool) if standing is None else standing)
    return pl


# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n_envs,dtype", [(1, torch.float64), (64, torch.float32)])
def test_point_mass_walks_course_with_regulated_energy(n_envs, dtype):
    course = make_course(n_envs, dtype=dtype, seed=n_envs)
    pl = _planner(n_envs, course, dtype=dtype)
    switches, log = run_point_mass(pl, course, duration=3.0)
    cfg = pl.cfg
    # step times always within [t_min, t_max]
    assert torch.all((log["T_s"] >= cfg.t_min - 1e-6) & (log["T_s"] <= cfg.t_max + 1e-6))
    assert torch.all((log["phase"] >= 0) & (log["phase"] <= 1))
    assert len(switches) >= 5 * n_envs
    E = np.array([s.E_plus for s in switches])
    assert np.all(np.abs(E - E_STAR) < 0.06), (E.min(), E.max())
    for j in range(n_envs):
        sj = [s for s in switches if s.env == j]
        assert len(sj) >= 5
        # stance index advances by one per step, side alternates
        assert [s.index for s in sj] == list(range(1, len(sj) + 1))
        assert all(a.side != b.side for a, b in zip(sj[:-1], sj[1:]))
        # switch by time: each step lasted its T_s, rounded up to the update period
        for a, b in zip(sj[:-1], sj[1:]):
            assert a.T_s - 1e-5 <= b.t - a.t < a.T_s + 0.005 + 1e-5
        for s in sj:
            assert s.p_plus < 0  # CoM behind the new stance foot after impact
            assert abs(s.landing_err[0]) < 3e-3 and abs(s.landing_err[2]) < 3e-3  # lands on the stone


def test_lateral_step_width_and_recentring():
    n = 4
    course = make_course(n, seed=11)
    pl = _planner(n, course)
    widths = []

    def on_step(k, t, out, pm):
        widths.append((pm.feet[:, 0, 1] - pm.feet[:, 1, 1]).clone())

    run_point_mass(pl, course, duration=2.0, on_step=on_step)
    w = torch.stack(widths)
    assert torch.all(w > 0.1) and torch.all(w < 0.45)  # left foot stays left of the right foot
    # after a few steps the feet straddle the lane: mean foot y ~ 0, width ~ step_width
    torch.testing.assert_close(w[-1], torch.full_like(w[-1], 0.25), atol=0.03, rtol=0)


def test_zero_momentum_shaping_ablation_leaves_energy_unregulated():
    n = 16
    course = make_course(n, seed=5)
    pl = _planner(n, course)
    pl0 = _planner(n, course, PlannerConfig(zero_momentum_shaping=True))
    sw, _ = run_point_mass(pl, course, duration=2.5)
    sw0, log0 = run_point_mass(pl0, course, duration=2.5)
    assert torch.all(log0["u_des"] == 0)
    err = np.mean([abs(s.E_plus - E_STAR) for s in sw])
    err0 = np.mean([abs(s.E_plus - E_STAR) for s in sw0])
    assert err < 0.03
    assert err0 > 0.15  # without the vertical-velocity shaping the post-impact energy drifts


def test_fixed_step_time_ablation():
    n = 8
    course = make_course(n, seed=2)
    pl = _planner(n, course, PlannerConfig(fixed_step_time=0.4))
    switches, log = run_point_mass(pl, course, duration=2.0)
    assert torch.all(log["T_s"] == torch.tensor(0.4, dtype=torch.float32))
    assert len(switches) >= 4 * n


@pytest.mark.parametrize("fallback,expected", [(None, 0.2), (0.45, 0.45)])
def test_robot_standing_still_gets_the_unreachable_step_time(fallback, expected):
    # a CoM at rest above the feet never reaches the next step's target: the paper's rule asks for
    # t_min, unreachable_step_time for its own value; the first step is T_init either way
    n = 2
    course = make_course(n)
    pl = _planner(n, course, PlannerConfig(unreachable_step_time=fallback))
    pm = PointMass.standing_at_spawn(n, torch.float32)
    L, ar = torch.zeros(n), torch.arange(n)
    T_s = []
    for k in range(30):  # 0.6 s at 0.02 s: one switch by time at 0.4 s
        side = pl.stance_side.clone()
        out = pl.update(torch.full((n,), 0.02 * k), pm.com, pm.vel, L, pm.feet[ar, side], pm.feet[ar, 1 - side],
                        pm.quat, pm.quat)
        T_s.append(out.T_s.clone())
    assert torch.all(T_s[0] == 0.4) and torch.allclose(T_s[-1], torch.full((n,), expected))


def test_first_update_starts_step_with_T_init_and_switch_flag():
    n = 3
    course = make_course(n)
    pl = _planner(n, course)
    pm = PointMass.standing_at_spawn(n, torch.float32)
    t = torch.full((n,), 1.7)  # arbitrary env time
    L = torch.zeros(n)
    out = pl.update(t, pm.com, pm.vel, L, pm.feet[:, 0], pm.feet[:, 1], pm.quat, pm.quat)
    assert torch.all(out.foot_switch)
    assert torch.all(out.T_s == 0.4)
    assert torch.all(out.phase == 0)
    assert torch.all(out.stance_index == 0) and torch.all(out.stance_side == 0)
    torch.testing.assert_close(out.t_step_start, t)
    torch.testing.assert_close(out.next_foothold_w, course[:, 1])
    # the references start at the measured state: CoM above the spawn, swing foot at lift-off
    torch.testing.assert_close(out.y_des[:, 0], pm.com[:, 0] - pm.feet[:, 0, 0])
    torch.testing.assert_close(out.y_des[:, 2], pm.com[:, 2] - pm.feet[:, 0, 2])
    torch.testing.assert_close(out.y_des[:, 6:9], pm.feet[:, 1] - pm.feet[:, 0])
    out = pl.update(t + 0.02, pm.com, pm.vel, L, pm.feet[:, 0], pm.feet[:, 1], pm.quat, pm.quat)
    assert not torch.any(out.foot_switch)
    torch.testing.assert_close(out.phase, torch.full((n,), 0.05))


def test_standing_envs_step_in_place():
    n = 4
    course = make_course(n)
    standing = torch.tensor([True, False, True, False])
    pl = _planner(n, course, standing=standing)
    switches, log = run_point_mass(pl, course, duration=1.5)
    assert torch.all(log["index"][:, standing] == 0)
    assert torch.all(log["u_des"][:, standing] == 0)
    assert torch.all(log["T_s"][:, standing] == 0.4)
    assert torch.all(log["index"][-1, ~standing] >= 2)
    assert torch.all(pl.output.y_des[standing, 12:] == pl.output.y_des[standing, 12:][0])  # no arm swing


def test_stance_index_follows_where_the_foot_landed():
    """The target is always the stone after the one the stance foot stands on: a robot that steps in
    place keeps its target 1 stone ahead (bounded l_des), one that lands two stones ahead skips one."""
    n = 3
    course = make_course(n, spacing=(0.35, 0.35))
    pl = _planner(n, course)
    pm = PointMass.standing_at_spawn(n, torch.float32)
    L, dt = torch.zeros(n), 0.02
    ar = torch.arange(n)
    t = torch.zeros(n)
    landing = {0: None, 1: 2, 2: 3}  # env -> stones ahead of its stance stone the swing foot is put (None: in place)
    seen = []
    for _ in range(int(2.0 / dt)):
        side = pl.stance_side.clone()
        # the swing foot is placed (kinematically) on its env's stone, relative to the stance stone
        for j, skip in landing.items():
            if skip is not None:
                base = int(pl.stance_index[j])
                tgt = course[j, min(base + skip, course.shape[1] - 1)]
                pm.feet[j, 1 - side[j], 0] = tgt[0]
                pm.feet[j, 1 - side[j], 2] = tgt[2]
        st, sw = pm.feet[ar, side], pm.feet[ar, 1 - side]
        before = pl.stance_index.clone()
        out = pl.update(t, pm.com, pm.vel, L, st, sw, pm.quat, pm.quat)
        if t[0] > 0 and out.foot_switch.any():
            seen.append((before, out.stance_index.clone()))
            # l_des is the distance from the actual new stance foot to the stone after its own
            new_st = pm.feet[ar, out.stance_side]
            after = torch.clamp(out.stance_index + 1, max=course.shape[1] - 1)
            torch.testing.assert_close(out.next_foothold_w, course[ar, after])
            torch.testing.assert_close(out.l_des, out.next_foothold_w[:, 0] - new_st[:, 0])
        t = t + dt
    assert len(seen) >= 4
    for before, after in seen:
        assert after[0] == 0  # stepping in place: still on the spawn foothold, target stone 1
        assert after[1] == torch.clamp(before[1] + 2, max=course.shape[1] - 1)  # landed 2 stones ahead
        assert after[2] == torch.clamp(before[2] + 3, max=course.shape[1] - 1)
    assert float(pl.output.l_des[0]) == pytest.approx(0.35, abs=1e-5)  # bounded, not growing with time


@pytest.mark.parametrize("rule,expected_step_to", [("nearest", [1, 1, 2, 2, 3, 3]), ("advance", [1, 2, 3, 3, 4, 4])])
def test_stance_index_rules_on_step_through_step_to_and_in_place(rule, expected_step_to):
    """Feet put by hand on chosen stones (spacing 0.35 m): env 0 steps in place, env 1 one stone per
    step, env 2 brings the second foot onto the first one's stone (a step-to gait: stones 1, 1, 2, 2,
    ...). "nearest" counts the stone under the foot; "advance" counts the step's target, at most one
    past that stone, so the step-to gait is always asked for the stone after next (l_des 0.70 m)
    and stepping in place keeps a bounded target under both rules."""
    n, spacing = 3, 0.35
    course = make_course(n, spacing=(spacing, spacing), max_dz=0.0)
    pl = _planner(n, course, PlannerConfig(stance_index_rule=rule))
    pm = PointMass.standing_at_spawn(n, torch.float32)
    L, dt, ar = torch.zeros(n), 0.02, torch.arange(n)
    t = torch.zeros(n)
    pattern = [lambda c: 0, lambda c: c + 1, lambda c: c // 2 + 1]  # stone of the c-th landing (c from 0)
    switches = [0] * n
    indices: list[list[int]] = [[] for _ in range(n)]
    l_des: list[list[float]] = [[] for _ in range(n)]
    for _ in range(int(3.0 / dt)):
        side = pl.stance_side.clone()
        for j in range(n):  # the swing foot is (kinematically) on the stone of this env's next landing
            pm.feet[j, 1 - side[j], 0] = course[j, pattern[j](switches[j]), 0]
        out = pl.update(t, pm.com, pm.vel, L, pm.feet[ar, side], pm.feet[ar, 1 - side], pm.quat, pm.quat)
        if t[0] > 0:
            for j in torch.nonzero(out.foot_switch).flatten().tolist():
                switches[j] += 1
                indices[j].append(int(out.stance_index[j]))
                l_des[j].append(float(out.l_des[j]))
        t = t + dt
    assert min(len(i) for i in indices) >= 6
    assert set(indices[0]) == {0 if rule == "nearest" else 1}  # in place: bounded under both rules
    assert indices[1][:6] == [1, 2, 3, 4, 5, 6]  # one stone per step: the rules agree
    assert indices[2][:6] == expected_step_to
    # l_des from the real stance foot: one stone ahead under "nearest", two once step-to under "advance"
    assert l_des[2][2:6] == pytest.approx([spacing if rule == "nearest" else 2 * spacing] * 4, abs=1e-5)
    assert max(l_des[0]) == pytest.approx(spacing if rule == "nearest" else 2 * spacing, abs=1e-5)


def test_stance_index_rule_is_checked():
    with pytest.raises(ValueError, match="stance_index_rule"):
        PlannerConfig(stance_index_rule="furthest")


def test_reset_subset_leaves_other_envs_untouched():
    n = 8
    course = make_course(n, seed=3)
    pl_a = _planner(n, course)
    pl_b = _planner(n, course)
    pm_a = PointMass.standing_at_spawn(n, torch.float32)
    dt = 0.02
    ids = torch.tensor([1, 5])
    others = torch.tensor([i for i in range(n) if i not in (1, 5)])
    ar = torch.arange(n)
    t = torch.zeros(n)
    new_course = make_course(2, seed=99)
    for k in range(60):
        if k == 30:
            before = {name: getattr(pl_a, name).clone() for name in ("stance_index", "stance_side", "T_s", "t_step_start", "x_start", "z_target_w", "y_des")}
            pl_a.reset(ids, new_course, stance_side=torch.tensor([1, 0]), standing=torch.tensor([False, False]))
            for name, val in before.items():
                torch.testing.assert_close(getattr(pl_a, name)[others], val[others], rtol=0, atol=0)
            torch.testing.assert_close(pl_a.footholds_w[others], course[others], rtol=0, atol=0)
            torch.testing.assert_close(pl_a.footholds_w[ids], new_course, rtol=0, atol=0)
            assert torch.all(pl_a.stance_index[ids] == 0)
        side_a = pl_a.stance_side.clone()
        side_b = pl_b.stance_side.clone()
        inputs = []
        for side in (side_a, side_b):
            st, sw = pm_a.feet[ar, side], pm_a.feet[ar, 1 - side]
            r = pm_a.com - st
            inputs.append((st, sw, r[:, 2] * pm_a.vel[:, 0] - r[:, 0] * pm_a.vel[:, 2]))
        out_a = pl_a.update(t, pm_a.com, pm_a.vel, inputs[0][2], inputs[0][0], inputs[0][1], pm_a.quat, pm_a.quat)
        out_b = pl_b.update(t, pm_a.com, pm_a.vel, inputs[1][2], inputs[1][0], inputs[1][1], pm_a.quat, pm_a.quat)
        for name in ("y_des", "ydot_des", "T_s", "u_des", "phase", "stance_index", "stance_side", "foot_switch"):
            torch.testing.assert_close(getattr(out_a, name)[others], getattr(out_b, name)[others], rtol=0, atol=0)
        if k == 30:
            assert torch.all(out_a.foot_switch[ids])
            assert torch.all(out_a.stance_side[ids] == torch.tensor([1, 0]))
        # drive the shared point mass with planner b
        side = out_b.stance_side
        st = pm_a.feet[ar, side]
        pm_a.com = st + out_b.y_des[:, 0:3] + dt * out_b.ydot_des[:, 0:3]
        pm_a.vel = out_b.ydot_des[:, 0:3].clone()
        pm_a.feet[ar, 1 - side] = st + out_b.y_des[:, 6:9] + dt * out_b.ydot_des[:, 6:9]
        t = t + dt


def test_nan_inputs_are_guarded():
    n = 4
    course = make_course(n)
    pl = _planner(n, course)
    pm = PointMass.standing_at_spawn(n, torch.float32)
    L = torch.zeros(n)
    pl.update(torch.zeros(n), pm.com, pm.vel, L, pm.feet[:, 0], pm.feet[:, 1], pm.quat, pm.quat)
    vel = pm.vel.clone()
    vel[0] = float("nan")
    L_bad = torch.tensor([float("nan"), float("inf"), 0.0, 0.0])
    # force a switch on all envs and feed NaN/inf momentum
    out = pl.update(torch.full((n,), 0.41), pm.com, vel, L_bad, pm.feet[:, 0], pm.feet[:, 1], pm.quat, pm.quat)
    assert torch.all(out.foot_switch)
    assert torch.all(torch.isfinite(out.T_s)) and torch.all((out.T_s >= 0.2) & (out.T_s <= 0.5))
    assert torch.all(torch.isfinite(out.u_des))
    assert torch.all(torch.isfinite(out.y_des)) and torch.all(torch.isfinite(out.ydot_des))


def test_hlip_period2_orbit_is_periodic():
    lam = math.sqrt(G / Z0)
    A1 = np.array([[0.0, 1.0], [lam**2, 0.0]])
    for u_cur, u_next, T in ((-0.25, 0.25, 0.4), (-0.20, 0.30, 0.3), (0.27, -0.19, 0.45)):
        y0, v0 = hlip_period2_orbit(
            torch.tensor(u_cur, dtype=torch.float64), torch.tensor(u_next, dtype=torch.float64), torch.tensor(T, dtype=torch.float64), lam
        )
        x = np.array([float(y0), float(v0)])
        x1 = scipy.linalg.expm(A1 * T) @ x - np.array([u_cur, 0.0])
        x2 = scipy.linalg.expm(A1 * T) @ x1 - np.array([u_next, 0.0])
        np.testing.assert_allclose(x2, x, atol=1e-10)
    # symmetric gait: CoM starts half a step width inside the stance foot, moving towards it
    y0, v0 = hlip_period2_orbit(torch.tensor(-0.25), torch.tensor(0.25), torch.tensor(0.4), lam)
    assert float(y0) == pytest.approx(-0.125, abs=1e-6) and float(v0) > 0


def _quat_from_euler(roll, pitch, yaw):
    cr, sr = torch.cos(roll / 2), torch.sin(roll / 2)
    cp, sp = torch.cos(pitch / 2), torch.sin(pitch / 2)
    cy, sy = torch.cos(yaw / 2), torch.sin(yaw / 2)
    return torch.stack(
        (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy), -1
    )


def _rotm_euler(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = (float(f(a)) for a in (roll, pitch, yaw) for f in (np.cos, np.sin))
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return Rz @ Ry @ Rx


def _angvel_w_from_euler_rates(e, edot, h=1e-6):
    """World angular velocity from Euler angles and rates, by differentiating R numerically."""
    Rp = _rotm_euler(*(e + h * edot))
    Rm = _rotm_euler(*(e - h * edot))
    R = _rotm_euler(*e)
    W = (Rp - Rm) / (2 * h) @ R.T
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


def test_clf_is_zero_when_actual_equals_desired():
    """Build simulator quantities from the desired outputs (rotated stance frame) and recover them."""
    n = 6
    course = make_course(n, seed=4, dtype=torch.float64)
    pl = _planner(n, course, dtype=torch.float64)
    run_point_mass(pl, course, duration=0.73, dt=0.01)
    out = pl.output
    y, yd = out.y_des.clone(), out.ydot_des.clone()
    yaw_st = torch.linspace(-0.3, 0.3, n, dtype=torch.float64)
    st_pos = torch.tensor([0.4, 0.05, 0.1], dtype=torch.float64).repeat(n, 1)
    zeros = torch.zeros(n, dtype=torch.float64)
    st_quat = _quat_from_euler(zeros, zeros, yaw_st)
    c, s = torch.cos(yaw_st), torch.sin(yaw_st)

    def to_world(v):
        return torch.stack((c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1], v[:, 2]), -1)

    com_pos = st_pos + to_world(y[:, 0:3])
    com_vel = to_world(yd[:, 0:3])  # static stance foot: no frame rotation term
    sw_pos = st_pos + to_world(y[:, 6:9])
    sw_vel = to_world(yd[:, 6:9])
    # give the orientations non-trivial values so the Euler-rate path is exercised
    y[:, 3], y[:, 4], yd[:, 3], yd[:, 4] = 0.05, -0.08, 0.3, -0.2
    y[:, 9], y[:, 10], yd[:, 9], yd[:, 10] = -0.04, 0.1, 0.5, 0.4
    quats, angvels = [], []
    for sl in (slice(3, 6), slice(9, 12)):
        e = torch.stack((y[:, sl.start], y[:, sl.start + 1], y[:, sl.start + 2] + yaw_st), -1)
        quats.append(_quat_from_euler(e[:, 0], e[:, 1], e[:, 2]))
        angvels.append(
            torch.tensor(np.stack([_angvel_w_from_euler_rates(e[j].numpy(), yd[j, sl].numpy()) for j in range(n)]))
        )
    y_act, yd_act = actual_outputs(
        com_pos, com_vel, quats[0], angvels[0],
        st_pos, torch.zeros(n, 3, dtype=torch.float64), st_quat, torch.zeros(n, 3, dtype=torch.float64),
        sw_pos, sw_vel, quats[1], angvels[1],
        y[:, 12:], yd[:, 12:],
    )
    torch.testing.assert_close(y_act, y, atol=1e-9, rtol=0)
    torch.testing.assert_close(yd_act, yd, atol=1e-6, rtol=0)
    eta = output_error(y_act, yd_act, y, yd)
    P = planc_clf_matrix(dtype=torch.float64)
    V = clf_value(eta, P)
    assert torch.all(V.abs() < 1e-6)
    tracker = CLFTracker(n, P)
    V2, Vdot = tracker.compute(eta)
    assert torch.all(V2.abs() < 1e-6) and torch.all(Vdot == 0)
    # and a 1 cm CoM x error gives V = P[0, 0] * 0.01^2
    y_off = y_act.clone()
    y_off[:, 0] += 0.01
    V_off = clf_value(output_error(y_off, yd_act, y, yd), P)
    torch.testing.assert_close(V_off, torch.full_like(V_off, float(P[0, 0]) * 1e-4), atol=1e-6, rtol=1e-6)


def test_reference_rates_match_finite_differences_within_a_step():
    """ydot_des is the time derivative of y_des between switches (fixed plan, tiny time steps)."""
    n = 5
    course = make_course(n, seed=8, dtype=torch.float64)
    pl = _planner(n, course, PlannerConfig(zero_momentum_shaping=True), dtype=torch.float64)
    run_point_mass(pl, course, duration=0.61, dt=0.01)
    # freeze the measured state; with u_des = 0 the plan inside the step depends on time only
    pm_side = pl.stance_side.clone()
    st_pos = pl.stance_pos_start_w.clone()
    quat = pl.stance_quat_start_w.clone()
    sw_pos = st_pos + torch.tensor([-0.3, -0.2, 0.0], dtype=torch.float64)
    com = st_pos + torch.tensor([0.0, 0.0, Z0], dtype=torch.float64)
    vel = torch.zeros(n, 3, dtype=torch.float64)
    L = torch.zeros(n, dtype=torch.float64)
    t_mid = pl.t_step_start + 0.5 * pl.T_s
    h = 1e-5
    ys = []
    for dt_ in (-h, 0.0, h):
        out = pl.update(t_mid + dt_, com, vel, L, st_pos, sw_pos, quat, quat)
        assert not torch.any(out.foot_switch)
        ys.append((out.y_des.clone(), out.ydot_des.clone()))
    assert torch.all(pl.stance_side == pm_side)
    fd = (ys[2][0] - ys[0][0]) / (2 * h)
    torch.testing.assert_close(ys[1][1], fd, atol=1e-5, rtol=1e-5)


def test_references_are_continuous_across_foot_switches():
    """World-frame CoM, arm references and the new swing foot's start continue through each switch."""
    n, dt = 16, 0.005
    course = make_course(n, seed=7)
    pl = _planner(n, course)
    ar = torch.arange(n)
    rec = []

    def on_step(k, t, out, pm):
        st = pm.feet[ar, out.stance_side]
        rec.append(
            (
                out.foot_switch.clone(),
                st + out.y_des[:, 0:3],
                st + out.y_des[:, 6:9],
                out.y_des[:, 12:].clone(),
                out.ydot_des.clone(),
                pm.feet[ar, 1 - out.stance_side].clone(),
            )
        )

    run_point_mass(pl, course, duration=2.0, dt=dt, on_step=on_step)
    checked = 0
    for k in range(2, len(rec)):
        sw = rec[k][0]
        if not torch.any(sw):
            continue
        prev, cur = rec[k - 1], rec[k]
        com_jump = (cur[1] - (prev[1] + dt * prev[4][:, 0:3]))[sw].abs()
        arm_jump = (cur[3] - (prev[3] + dt * prev[4][:, 12:]))[sw].abs()
        assert torch.all(com_jump < 0.01), com_jump
        assert torch.all(arm_jump < 1e-3)
        torch.testing.assert_close(cur[2][sw], cur[5][sw])  # new swing reference starts at the lift-off foot
        checked += int(sw.sum())
    assert checked >= 4 * n


def test_yaw_references_turn_swing_foot_to_terrain_heading():
    n = 2
    course = make_course(n)
    pl = _planner(n, course)
    pm = PointMass.standing_at_spawn(n, torch.float32)
    yaw = torch.tensor([0.1, 0.4])  # the second one saturates the 0.5 rad/s clip
    quat = torch.stack((torch.cos(yaw / 2), torch.zeros(n), torch.zeros(n), torch.sin(yaw / 2)), -1)
    L = torch.zeros(n)
    out = pl.update(torch.zeros(n), pm.com, pm.vel, L, pm.feet[:, 0], pm.feet[:, 1], quat, pm.quat)
    rate = torch.tensor([-0.1 / 0.4, -0.5])
    torch.testing.assert_close(out.ydot_des[:, 11], rate)
    torch.testing.assert_close(out.ydot_des[:, 5], 0.5 * rate)
    out = pl.update(torch.full((n,), 0.4 - 1e-4), pm.com, pm.vel, L, pm.feet[:, 0], pm.feet[:, 1], quat, pm.quat)
    torch.testing.assert_close(out.y_des[:, 11], torch.tensor([-0.1, -0.2]), atol=1e-3, rtol=0)
    torch.testing.assert_close(out.y_des[:, 5], torch.tensor([-0.05, -0.1]), atol=1e-3, rtol=0)
    assert torch.all(out.y_des[:, [3, 4, 9, 10]] == 0)
