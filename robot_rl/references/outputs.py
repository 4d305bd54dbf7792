"""The 21 tracked outputs: layout, actual outputs from simulator quantities, and the CLF error ``eta``.

Output order (index: name), shared by ``y_des`` / ``y_act`` and the CLF weights:

     0 com_x, 1 com_y, 2 com_z            whole-body CoM relative to the stance midsole, stance-yaw frame [m]
     3 pelvis_roll, 4 pelvis_pitch, 5 pelvis_yaw
                                          Z-Y-X Euler angles of the pelvis; yaw relative to the stance
                                          midsole's yaw, wrapped to [-pi, pi) [rad]
     6 swing_x, 7 swing_y, 8 swing_z      swing midsole relative to the stance midsole, stance-yaw frame [m]
     9 swing_roll, 10 swing_pitch, 11 swing_yaw
                                          Z-Y-X Euler angles of the swing midsole; yaw relative to the stance yaw
    12 waist_yaw                          joint angles [rad]
    13 left_shoulder_pitch, 14 left_shoulder_roll, 15 left_shoulder_yaw, 16 left_elbow
    17 right_shoulder_pitch, 18 right_shoulder_roll, 19 right_shoulder_yaw, 20 right_elbow

Rates are the exact time derivatives of these quantities: relative positions include the rotation of
the stance-yaw frame, orientation rates are Z-Y-X Euler-angle rates from the angular velocity.
"""

from __future__ import annotations

import torch

from robot_rl.utils.math import euler_zyx_with_rates, rotate_into_yaw_frame, wrap_to_pi

__all__ = [
    "OUTPUT_NAMES",
    "NUM_OUTPUTS",
    "UPPER_BODY_JOINTS",
    "COM_SLICE",
    "PELVIS_ORI_SLICE",
    "SWING_POS_SLICE",
    "SWING_ORI_SLICE",
    "UPPER_BODY_SLICE",
    "ANGLE_OUTPUTS",
    "actual_outputs",
    "output_error",
]

UPPER_BODY_JOINTS: tuple[str, ...] = (
    "waist_yaw",
    "left_shoulder_pitch",
    "left_shoulder_roll",
    "left_shoulder_yaw",
    "left_elbow",
    "right_shoulder_pitch",
    "right_shoulder_roll",
    "right_shoulder_yaw",
    "right_elbow",
)
"""Order of the 9 upper-body joints (outputs 12..20) expected in ``upper_q`` / ``upper_qd``."""

OUTPUT_NAMES: tuple[str, ...] = (
    "com_x",
    "com_y",
    "com_z",
    "pelvis_roll",
    "pelvis_pitch",
    "pelvis_yaw",
    "swing_x",
    "swing_y",
    "swing_z",
    "swing_roll",
    "swing_pitch",
    "swing_yaw",
) + UPPER_BODY_JOINTS
NUM_OUTPUTS = len(OUTPUT_NAMES)
COM_SLICE = slice(0, 3)
PELVIS_ORI_SLICE = slice(3, 6)
SWING_POS_SLICE = slice(6, 9)
SWING_ORI_SLICE = slice(9, 12)
UPPER_BODY_SLICE = slice(12, 21)
ANGLE_OUTPUTS: tuple[int, ...] = (3, 4, 5, 9, 10, 11)
"""Orientation outputs whose position errors are wrapped to [-pi, pi) in :func:`output_error`."""


def _relative(
    pos_w: torch.Tensor,
    vel_w: torch.Tensor,
    origin_w: torch.Tensor,
    origin_vel_w: torch.Tensor,
    yaw: torch.Tensor,
    yaw_rate: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Position and its time derivative of ``pos_w`` relative to a point moving/yawing with the stance foot."""
    r, rv = rotate_into_yaw_frame(torch.stack((pos_w - origin_w, vel_w - origin_vel_w)), yaw).unbind(0)
    # d/dt Rz(yaw)^T d = Rz(yaw)^T d_dot - yaw_rate e_z x r
    rdot = torch.stack((rv[..., 0] + yaw_rate * r[..., 1], rv[..., 1] - yaw_rate * r[..., 0], rv[..., 2]), -1)
    return r, rdot


def actual_outputs(
    com_pos_w: torch.Tensor,
    com_vel_w: torch.Tensor,
    pelvis_quat_w: torch.Tensor,
    pelvis_angvel_w: torch.Tensor,
    stance_pos_w: torch.Tensor,
    stance_vel_w: torch.Tensor,
    stance_quat_w: torch.Tensor,
    stance_angvel_w: torch.Tensor,
    swing_pos_w: torch.Tensor,
    swing_vel_w: torch.Tensor,
    swing_quat_w: torch.Tensor,
    swing_angvel_w: torch.Tensor,
    upper_q: torch.Tensor,
    upper_qd: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The 21 actual outputs and their rates from simulator quantities.

    Args (all world frame, batched over ``[N]``):
        com_pos_w, com_vel_w: whole-body CoM position [N, 3] [m] and velocity [N, 3] [m/s].
        pelvis_quat_w: pelvis orientation [N, 4] (w, x, y, z); pelvis_angvel_w: [N, 3] [rad/s], world frame.
        stance_pos_w, stance_vel_w, stance_quat_w, stance_angvel_w: stance midsole pose and twist.
        swing_pos_w, swing_vel_w, swing_quat_w, swing_angvel_w: swing midsole pose and twist.
        upper_q, upper_qd: the 9 upper-body joints [N, 9] in :data:`UPPER_BODY_JOINTS` order.

    Returns:
        ``(y, ydot)`` [N, 21] in :data:`OUTPUT_NAMES` order.
    """
    # the three frames' angles and rates from one batched pass: [N, 3 (stance, pelvis, swing), 3 (r, p, y)]
    rpy, rpy_d = euler_zyx_with_rates(torch.stack((stance_quat_w, pelvis_quat_w, swing_quat_w), 1),
                                      torch.stack((stance_angvel_w, pelvis_angvel_w, swing_angvel_w), 1))
    st_yaw, st_yaw_rate = rpy[:, 0, 2], rpy_d[:, 0, 2]
    # CoM and swing midsole together: [N, 2, 3]
    rel, rel_d = _relative(torch.stack((com_pos_w, swing_pos_w), 1), torch.stack((com_vel_w, swing_vel_w), 1),
                           stance_pos_w.unsqueeze(1), stance_vel_w.unsqueeze(1),
                           st_yaw.unsqueeze(1), st_yaw_rate.unsqueeze(1))
    (com, sw), (com_d, sw_d) = rel.unbind(1), rel_d.unbind(1)
    pr, pp, py = rpy[:, 1].unbind(-1)
    prd, ppd, pyd = rpy_d[:, 1].unbind(-1)
    sr, sp, sy = rpy[:, 2].unbind(-1)
    srd, spd, syd = rpy_d[:, 2].unbind(-1)
    y = torch.cat(
        (
            com,
            torch.stack((pr, pp, wrap_to_pi(py - st_yaw)), -1),
            sw,
            torch.stack((sr, sp, wrap_to_pi(sy - st_yaw)), -1),
            upper_q,
        ),
        -1,
    )
    ydot = torch.cat(
        (
            com_d,
            torch.stack((prd, ppd, pyd - st_yaw_rate), -1),
            sw_d,
            torch.stack((srd, spd, syd - st_yaw_rate), -1),
            upper_qd,
        ),
        -1,
    )
    return y, ydot


def output_error(
    y_act: torch.Tensor, ydot_act: torch.Tensor, y_des: torch.Tensor, ydot_des: torch.Tensor
) -> torch.Tensor:
    """CLF error ``eta`` [..., 42] = ``[e1, e1dot, e2, e2dot, ...]`` with ``e = y_act - y_des``.

    The position errors of the orientation outputs (:data:`ANGLE_OUTPUTS`: pelvis and swing roll, pitch,
    yaw) are wrapped to [-pi, pi); for roll and pitch this is a no-op in any non-fallen pose.
    """
    e = y_act - y_des
    e = torch.cat(
        (
            e[..., COM_SLICE],
            wrap_to_pi(e[..., PELVIS_ORI_SLICE]),
            e[..., SWING_POS_SLICE],
            wrap_to_pi(e[..., SWING_ORI_SLICE]),
            e[..., UPPER_BODY_SLICE],
        ),
        -1,
    )
    edot = ydot_act - ydot_des
    return torch.stack((e, edot), -1).reshape(*e.shape[:-1], 2 * e.shape[-1])
