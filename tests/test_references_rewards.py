"""CLF and holonomic reward terms (robot_rl/rewards/clf_terms.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from robot_rl.references.clf import planc_clf_matrix
from robot_rl.rewards.clf_terms import (
    clf_decrease_penalty,
    clf_decrease_scale,
    clf_reward,
    clf_reward_scale,
    holonomic_position,
    holonomic_position_error,
    holonomic_velocity,
    holonomic_velocity_error,
    lambda_max,
)


def test_scales_match_numpy():
    P = planc_clf_matrix(dtype=torch.float64)
    Pn = P.numpy()
    lmax = np.linalg.eigvalsh(Pn).max()
    assert float(lambda_max(P)) == pytest.approx(lmax, rel=1e-12)
    assert float(clf_reward_scale(P)) == pytest.approx(lmax * 0.09, rel=1e-12)
    fro = np.linalg.norm(Pn, "fro")
    assert float(clf_decrease_scale(P)) == pytest.approx(2 * fro * 0.2 * 0.3 + lmax * 0.04, rel=1e-12)
    assert float(clf_decrease_scale(P, norm_ord=2)) == pytest.approx(2 * lmax * 0.06 + lmax * 0.04, rel=1e-10)


def test_clf_reward_form():
    Vm = 2.0
    V = torch.tensor([0.0, 1.0, 10.0, 100.0])
    r = clf_reward(V, Vm)
    torch.testing.assert_close(r, torch.tensor([1.0, math.exp(-0.5), math.exp(-5.0), math.exp(-5.0)]))
    assert torch.all(r[1:] <= r[:-1])


def test_clf_decrease_penalty_form():
    M = 4.0
    V = torch.tensor([1.0, 1.0, 1.0, 1.0])
    Vdot = torch.tensor([-2.0, -1.0, 1.0, 10.0])
    p = clf_decrease_penalty(V, Vdot, M)
    torch.testing.assert_close(p, torch.tensor([0.0, 0.0, 0.5, 1.0]))


def test_holonomic_terms():
    err5 = torch.tensor([[0.0] * 5, [0.1, 0.0, 0.0, 0.1, 0.0]])
    torch.testing.assert_close(holonomic_position(err5), torch.tensor([1.0, math.exp(-0.02 / 0.05)]))
    err4 = torch.tensor([[0.0] * 4, [0.2, 0.0, 0.0, 0.2]])
    torch.testing.assert_close(holonomic_velocity(err4), torch.tensor([1.0, math.exp(-0.08 / 0.1)]))


def _yaw_roll_quat(roll, yaw):
    # q = qz(yaw) * qx(roll)
    cr, sr, cy, sy = math.cos(roll / 2), math.sin(roll / 2), math.cos(yaw / 2), math.sin(yaw / 2)
    return torch.tensor([cy * cr, cy * sr, sy * sr, sy * cr])


def test_holonomic_errors():
    start_pos = torch.tensor([[1.0, 0.1, 0.2]])
    pos = torch.tensor([[1.01, 0.08, 0.2]])
    q0 = _yaw_roll_quat(0.0, math.pi - 0.05).unsqueeze(0)
    q = _yaw_roll_quat(0.1, -math.pi + 0.05).unsqueeze(0)  # yaw changed by +0.1 through the +-pi cut
    err = holonomic_position_error(pos, q, start_pos, q0)
    torch.testing.assert_close(err, torch.tensor([[0.01, -0.02, 0.0, 0.1, 0.1]]), atol=1e-6, rtol=0)
    v = holonomic_velocity_error(torch.tensor([[0.1, 0.2, 0.3]]), torch.tensor([[1.0, 2.0, 3.0]]))
    torch.testing.assert_close(v, torch.tensor([[0.1, 0.2, 0.3, 3.0]]))
