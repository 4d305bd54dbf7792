"""Reference manager: runs the LIP/HLIP stepping planner every control step and scores tracking.

Per step it measures the robot (whole-body CoM and its velocity, angular momentum about the stance
midsole, both midsoles' poses and twists, pelvis pose and twist, upper-body joints), advances the
planner (``robot_rl.references.planner.SteppingPlanner``) which switches feet by time, computes the 21
actual outputs in the frame of the (possibly new) stance foot, the CLF error ``eta``, ``V`` and
its 3-point ``Vdot`` (history restarted on env reset and foot switch), and the holonomic errors of
the stance foot. Reward and observation terms read the results from here.
"""

from __future__ import annotations

import torch

from robot_rl.references.clf import CLFTracker, planc_clf_matrix
from robot_rl.references.outputs import actual_outputs, output_error
from robot_rl.references.planner import PlannerConfig, SteppingPlanner
from robot_rl.rewards.clf_terms import (
    clf_decrease_scale,
    clf_reward_scale,
    holonomic_position_error,
    holonomic_velocity_error,
)
from robot_rl.utils.math import quat_rotate, yaw_from_quat


class ReferenceManager:
    """Planner state, desired and actual outputs, CLF values and holonomic errors of every env."""

    def __init__(self, cfg: PlannerConfig, env, compile_update: bool = False):
        self.cfg = cfg
        self.env = env
        n, dev = env.num_envs, env.device
        gen = torch.Generator(device=dev)
        gen.manual_seed(env.seed + 29)
        self.planner = SteppingPlanner(n, env.cfg.terrain.num_footholds, self.cfg, device=dev, generator=gen)
        P = planc_clf_matrix(device=dev)
        self.P = P
        # scales once at set-up (eigvalsh syncs with the host)
        self.V_scale = float(clf_reward_scale(P))
        self.Vdot_scale = float(clf_decrease_scale(P))
        self.tracker = CLFTracker(n, P, dt=env.step_dt, device=dev)
        # the planner's update is ~1100 elementwise ops on [N] tensors: inductor fuses them
        self._planner_update = torch.compile(self.planner.update, dynamic=False) if compile_update \
            else self.planner.update
        self._arange = torch.arange(n, device=dev)
        self.upper_ids = torch.arange(12, 21, device=dev)  # waist yaw + arms, in UPPER_BODY_JOINTS order
        self.y_act = torch.zeros(n, 21, device=dev)
        self.ydot_act = torch.zeros(n, 21, device=dev)
        self.eta = torch.zeros(n, 42, device=dev)
        self.holonomic_pos_err = torch.zeros(n, 5, device=dev)
        self.holonomic_vel_err = torch.zeros(n, 4, device=dev)

    # -- measurements ---------------------------------------------------------------------------
    def _feet(self):
        robot = self.env.robot
        pos = robot.foot_pos_w  # [N, 2, 3]
        quat = robot.foot_quat_w  # [N, 2, 4]
        vel, angvel = robot.foot_vel_w()
        return pos, quat, vel, angvel

    def _side(self, x: torch.Tensor, side: torch.Tensor) -> torch.Tensor:
        return x[self._arange, side]

    def _angular_momentum_about(self, foot_pos_w: torch.Tensor, foot_quat_w: torch.Tensor) -> torch.Tensor:
        """Mass-normalised angular momentum about a midsole along the foot-yaw frame's y axis [N] m^2/s."""
        robot = self.env.robot
        r = robot.com_pos_w - foot_pos_w
        L_w = robot.angmom_com_w / robot.total_mass + torch.cross(r, robot.com_vel_w, dim=-1)
        yaw = yaw_from_quat(foot_quat_w)
        return -torch.sin(yaw) * L_w[:, 0] + torch.cos(yaw) * L_w[:, 1]

    # -- lifecycle ------------------------------------------------------------------------------
    def reset(self, env_ids: torch.Tensor) -> None:
        standing = self.env.command_manager.standing[env_ids]
        self.planner.reset(env_ids, self.env.terrain.table.footholds_w[env_ids], standing=standing)
        self.tracker.reset(env_ids)

    def reset_masked(self, mask: torch.Tensor) -> None:
        """:meth:`reset` for the envs where ``mask`` [N] is True (fixed shapes, no host sync)."""
        self.planner.reset_masked(mask, self.env.terrain.table.footholds_w, self.env.command_manager.standing)
        self.tracker.reset(mask)

    def update(self) -> None:
        env, robot, pl = self.env, self.env.robot, self.planner
        pos, quat, vel, angvel = self._feet()
        st, sw = pl.stance_side, 1 - pl.stance_side
        out = self._planner_update(
            env.episode_time_s,
            robot.com_pos_w,
            robot.com_vel_w,
            self._angular_momentum_about(self._side(pos, st), self._side(quat, st)),
            self._side(pos, st),
            self._side(pos, sw),
            self._side(quat, st),
            self._side(quat, sw),
        )
        st, sw = out.stance_side, 1 - out.stance_side  # after a switch the outputs use the new stance foot
        pelvis_angvel_w = quat_rotate(robot.root_quat_w, robot.root_ang_vel_b)
        y, ydot = actual_outputs(
            robot.com_pos_w, robot.com_vel_w, robot.root_quat_w, pelvis_angvel_w,
            self._side(pos, st), self._side(vel, st), self._side(quat, st), self._side(angvel, st),
            self._side(pos, sw), self._side(vel, sw), self._side(quat, sw), self._side(angvel, sw),
            robot.joint_pos[:, self.upper_ids], robot.joint_vel[:, self.upper_ids],
        )
        self.y_act.copy_(y)
        self.ydot_act.copy_(ydot)
        self.eta.copy_(output_error(y, ydot, out.y_des, out.ydot_des))
        self.tracker.compute(self.eta, restart=out.foot_switch)
        self.holonomic_pos_err.copy_(holonomic_position_error(
            self._side(pos, st), self._side(quat, st), out.stance_pos_start_w, out.stance_quat_start_w))
        self.holonomic_vel_err.copy_(holonomic_velocity_error(self._side(vel, st), self._side(angvel, st)))

    # -- views for terms ------------------------------------------------------------------------
    @property
    def output(self):
        return self.planner.output

    @property
    def y_des(self) -> torch.Tensor:
        """Desired outputs [N, 21] (order ``references.outputs.OUTPUT_NAMES``)."""
        return self.planner.output.y_des

    @property
    def T_s(self) -> torch.Tensor:
        """Duration of each env's current step [N] s."""
        return self.planner.output.T_s

    @property
    def stance_side(self) -> torch.Tensor:
        """Stance foot [N] (0 left, 1 right)."""
        return self.planner.output.stance_side

    @property
    def next_foothold_w(self) -> torch.Tensor:
        """Target foothold of the swing foot [N, 3], world."""
        return self.planner.output.next_foothold_w

    @property
    def V(self) -> torch.Tensor:
        return self.tracker.V

    @property
    def Vdot(self) -> torch.Tensor:
        return self.tracker.Vdot

    def phase_features(self) -> torch.Tensor:
        """[N, 2] sin and cos of 2 pi s."""
        s = 2.0 * torch.pi * self.planner.phase
        return torch.stack((torch.sin(s), torch.cos(s)), dim=-1)

    def stone_deltas(self) -> torch.Tensor:
        """[N, 6] next - stance foothold and after-next - next foothold, world xyz [m]."""
        out = self.planner.output
        return torch.cat((out.next_foothold_w - out.stance_foothold_w,
                          out.after_next_foothold_w - out.next_foothold_w), dim=-1)

    def output_features(self) -> torch.Tensor:
        """[N, 84] actual outputs, desired outputs and both rates."""
        out = self.planner.output
        return torch.cat((self.y_act, out.y_des, self.ydot_act, out.ydot_des), dim=-1)

    def log(self) -> dict[str, torch.Tensor]:
        out = self.planner.output
        return {
            "Reference/V": self.V.mean(),
            "Reference/step_time": out.T_s.mean(),
            "Reference/u_des": out.u_des.mean(),
            "Reference/com_x_error": self.eta[:, 0].abs().mean(),
            "Reference/swing_x_error": self.eta[:, 12].abs().mean(),
            "Reference/swing_z_error": self.eta[:, 16].abs().mean(),
        }
