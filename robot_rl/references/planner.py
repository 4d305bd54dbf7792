"""Batched reduced-order stepping planner (PLANC, numbers page "Reduced-order planner").

The planner knows nothing about the simulator: the env hands it tensors shaped ``[num_envs, ...]``
(world-frame CoM, feet, angular momentum, the course's foothold table, the env time) and gets back
the desired outputs ``y_des`` / ``ydot_des`` (order: :data:`robot_rl.references.outputs.OUTPUT_NAMES`)
plus the step quantities ``T_s``, ``u_des``, phase, stance side and index, foot-switch mask, ``l_des``,
``h_des`` and the next footholds.

Conventions
-----------
* Footholds ``footholds_w [N, M, 3]``: world-frame stone top-centre points in walking order; index 0
  is the spawn spot on the start platform; the robot walks in +x (terrain heading yaw 0).
* Stance side: 0 = left foot in stance, 1 = right. The caller passes ``stance_foot_*`` /
  ``swing_foot_*`` for the side in :attr:`SteppingPlanner.stance_side` *before* the call (the side of the
  previous output). When a step ends on this call, the planner swaps them itself (the old swing foot
  is the new stance foot) and moves the angular momentum to the new contact point with the impact map
  (exact for a change of reference point). After the call, ``output.stance_side`` is the side to use
  for the actual outputs of this control step.
* Quantities "relative to the stance midsole" are expressed in the stance-yaw frame (world frame
  rotated by the stance midsole's yaw). With the stance yaw at 0 (terrain heading) ``l_des`` is the
  page's "next stone x - stance midsole x".

One step (domain) of the planner
--------------------------------
A new step starts when ``t >= t_step_start + T_s`` (by time), or on the first update after a reset
(then with ``T_s = T_init`` and no stance swap). At a switch (by time, not by detected contact) the
stance index becomes the foothold nearest along x to where the new stance foot is: one more when
the foot landed on its target, the same when it stepped short or in place, so ``l_des`` is always the
distance from the real stance foot to the stone after it (``stance_index_rule = "advance"`` instead
counts the step's target, at most one past the nearest). At the start of a step, with ``p+`` (CoM x relative to
the new stance), ``L+`` (about it) and ``k = h_des / l_des``:

* ``T_s = step_time(p+, L+, eps l_des, z~)`` with ``z~ = z0 - k p+``, clamped [t_min, t_max], NaN or
  unreachable -> t_min (``unreachable_step_time`` changes that).
  ``fixed_step_time`` (ablation) replaces it. Standing envs use ``T_init`` (their target is the current
  position, where the LIP time-to-target is degenerate).
* CoM x: Hermite cubic in ``s`` from ``(p+, L+ / z0)`` to ``(eps l_des, v_T)``,
  ``v_T = sqrt(E* + lambda^2 (eps l_des)^2)``, ``lambda^2 = g / z0``.
* CoM z: cubic from the previous step's target height (world height kept across the switch, zero start
  velocity) to ``z_f = z0 + 0.5 (eps h_des + h_des - k_next (1 - eps) l_des)`` with end velocity ``u_des``.
* CoM y: HLIP period-2 orbit for ``T = T_s`` with swing targets ``-/+ step_width + v_y T`` (left/right
  stance), ``|target|`` clamped to ``lateral_clamp``, ``v_y = command_vy - dy / T_s`` with ``dy`` the
  mean of the two feet's y minus the mean of the previous and current stones' y (recentres the feet
  over the stones in one step).
* Swing foot: horizontal ``(1 - b_h(s)) lift-off + b_h(s) target`` with ``b_h`` the degree-4 Bezier
  ``[0, 0, 1, 1, 1]``; vertical degree-6 Bezier
  ``[z_i, z_i + 0.2 d1, z_i + 0.6 d1, z_max, z_n + 0.5 d2, z_n + 0.05 d2, z_n]`` with ``z_max`` the highest
  of the previous/current/next stone plus ``swing_clearance``; target ``(l_des, lateral target, h_des)``.
  Swing roll/pitch 0; swing yaw ``yaw_rate (t - t_step_start)`` with ``yaw_rate = clip(-psi_stance / T_s,
  +/-yaw_rate_clip)``; pelvis yaw takes half of it; pelvis roll/pitch 0.
* Arms and waist: ``default + amp sign sin(pi (s + stance_side) + offset)``, ``amp = amp_per_vx * v_x``.

Every control step, ``u_des`` is recomputed from the LIP prediction of the pre-impact state:
``(x-, L-) = lip_propagate(x, L, T_s - (t - t_step_start), z~)``, ``x+ = x- - l_des``,
``z~+ = (1 - s) z_com + s z_f - h_des`` (pre-impact height above the next stone),
``L_des = z~+ sqrt(E* + (g / z~+) x+^2)``, ``u_des = (L_des - L- + h_des xdot) / l_des``
(:func:`~robot_rl.references.lip.vertical_velocity_target`: NaN -> 0, ``l_des <= 0`` -> 0, clip
``+/-u_max``). Standing envs and the ``zero_momentum_shaping`` ablation use ``u_des = 0``. ``l_des`` and
``h_des`` are re-read every step from the current stance midsole.

Standing envs (``standing`` flag, a ``standing_fraction`` of the envs when the caller does not choose):
``eps = 0``, ``E* = 0``, arm amplitude 0, and the target foothold is the current one (the stance index
does not advance): they step in place.

Everything is vectorised over envs (no Python loops over envs, no ``.item()``, no host syncs); state
and outputs live in preallocated buffers that each :meth:`SteppingPlanner.update` overwrites.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from robot_rl.utils.math import euler_zyx_from_quat, rotate_into_yaw_frame, wrap_to_pi
from robot_rl.references.curves import bezier, bezier_derivative, cubic
from robot_rl.references.lip import (
    impact_momentum,
    lip_propagate,
    step_time,
    vertical_velocity_target,
)
from robot_rl.references.outputs import NUM_OUTPUTS, UPPER_BODY_JOINTS

__all__ = ["PlannerConfig", "PlannerOutput", "SteppingPlanner", "hlip_period2_orbit"]


@dataclass
class PlannerConfig:
    """Constants of the reduced-order planner (numbers page "Reduced-order planner")."""

    z0: float = 0.72
    """Nominal LIP CoM height above the stance foot [m]; ``lambda = sqrt(g / z0)``."""
    g: float = 9.81
    """Gravity [m/s^2]."""
    eps: float = 0.6
    """Pre-impact CoM target as a fraction of the step length: ``x_com^d = eps * l_des``."""
    E_star: float = 0.6
    """Target post-impact orbital energy ``E* = (L/z)^2 - (g/z) p^2`` [m^2/s^2]."""
    t_min: float = 0.2
    """Shortest step time [s]; also the step time where the LIP never reaches the target, unless
    ``unreachable_step_time`` is set."""
    t_max: float = 0.5
    """Longest step time [s]."""
    unreachable_step_time: float | None = None
    """Step time [s] when the LIP never reaches the step's CoM target (too slow, moving away, NaN),
    clamped into [t_min, t_max]; None = ``t_min``, the paper's rule, under which a robot that has
    slowed down is asked for 0.2 s steps. It shapes the references, hence the rewards and the
    teacher's phase input; the student does not observe the planner. Not trained with yet."""
    T_init: float = 0.4
    """Step time of the first step after a reset (and of standing envs) [s]."""
    step_width: float = 0.25
    """Nominal lateral swing-foot target ``y_nom`` (HLIP step width) [m]."""
    lateral_clamp: tuple[float, float] = (0.15, 0.40)
    """Bounds on the magnitude of the lateral swing target [m]."""
    swing_clearance: float = 0.2
    """Swing apex above the highest of the previous/current/next stone [m]."""
    u_max: float = 1.0
    """Clip on the pre-impact vertical CoM velocity target ``u_des`` [m/s]."""
    standing_fraction: float = 0.02
    """Fraction of envs drawn as standing at reset when the caller does not pass ``standing``."""
    fixed_step_time: float | None = None
    """Ablation "fixed T": every step lasts this long [s] (the paper uses 0.4); None = LIP step time."""
    zero_momentum_shaping: bool = False
    """Ablation "fixed zdot_com": ``u_des = 0`` (no vertical-velocity momentum regulation)."""
    command_vx: float = 0.6
    """Forward velocity command [m/s] (scales the arm swing)."""
    command_vy: float = 0.0
    """Lateral velocity command [m/s] (HLIP ``v_y`` before recentring)."""
    yaw_rate_clip: float = 0.5
    """Clip on the swing-foot yaw rate that turns it back to the terrain heading [rad/s]."""
    upper_body_default: tuple[float, ...] = (0.0, 0.07, 0.24, 0.0, 1.39, 0.07, -0.24, 0.0, 1.39)
    """Default angles [rad] of the 9 upper-body joints, order of ``outputs.UPPER_BODY_JOINTS``."""
    arm_amplitude_per_vx: tuple[float, ...] = (0.0, 0.16, 0.0, 0.0, 0.1)
    """Swing amplitude per unit ``v_x`` [rad / (m/s)] of (waist yaw, shoulder pitch, roll, yaw, elbow)."""
    arm_phase_offset: tuple[float, ...] = (math.pi, math.pi / 2, math.pi / 2, 0.0, math.pi / 2)
    """Phase offsets [rad] of (waist yaw, shoulder pitch, roll, yaw, elbow)."""
    min_run: float = 0.05
    """Guard: slopes ``h / l`` are taken as 0 where the horizontal run ``l`` is below this [m]."""
    lip_height_bounds: tuple[float, float] = (0.36, 1.08)
    """Guard: slope-corrected / predicted LIP heights are clamped into this range [m]."""
    stance_index_rule: str = "nearest"
    """Which foothold a step's new stance foot counts as standing on. ``"nearest"``: the one nearest
    (along x) to where it landed, so a short step re-aims the next step at the stone it missed.
    ``"advance"``: the step's target (one more than before: one stone per step, as the paper plans
    its steps), but never more than one ahead of the nearest nor behind it: a robot that
    brings its second foot onto the same stone (a step-to gait) is asked to skip a stone, while
    the targets cannot run away from one that steps in place."""

    def __post_init__(self) -> None:
        if self.stance_index_rule not in ("nearest", "advance"):
            raise ValueError(f"PlannerConfig: stance_index_rule must be 'nearest' or 'advance', "
                             f"got {self.stance_index_rule!r}")
        if not 0 < self.t_min <= self.t_max:
            raise ValueError(f"PlannerConfig: need 0 < t_min <= t_max, got t_min={self.t_min}, t_max={self.t_max}")
        if not 0 <= self.eps <= 1:
            raise ValueError(f"PlannerConfig: eps must lie in [0, 1], got {self.eps}")
        if self.E_star < 0:
            raise ValueError(f"PlannerConfig: E_star must be >= 0, got {self.E_star}")
        if self.z0 <= 0 or self.g <= 0:
            raise ValueError(f"PlannerConfig: z0 and g must be > 0, got z0={self.z0}, g={self.g}")
        if not 0 < self.lateral_clamp[0] <= self.lateral_clamp[1]:
            raise ValueError(f"PlannerConfig: lateral_clamp must be 0 < lo <= hi, got {self.lateral_clamp}")
        if self.unreachable_step_time is not None and self.unreachable_step_time <= 0:
            raise ValueError(f"PlannerConfig: unreachable_step_time must be > 0 or None, got {self.unreachable_step_time}")
        if self.fixed_step_time is not None and self.fixed_step_time <= 0:
            raise ValueError(f"PlannerConfig: fixed_step_time must be > 0 or None, got {self.fixed_step_time}")
        if len(self.upper_body_default) != len(UPPER_BODY_JOINTS):
            raise ValueError(
                f"PlannerConfig: upper_body_default needs {len(UPPER_BODY_JOINTS)} values {UPPER_BODY_JOINTS}"
            )
        if len(self.arm_amplitude_per_vx) != 5 or len(self.arm_phase_offset) != 5:
            raise ValueError(
                "PlannerConfig: arm_amplitude_per_vx and arm_phase_offset need 5 values "
                "(waist yaw, shoulder pitch, shoulder roll, shoulder yaw, elbow)"
            )
        if not 0 < self.lip_height_bounds[0] < self.lip_height_bounds[1]:
            raise ValueError(f"PlannerConfig: lip_height_bounds must be 0 < lo < hi, got {self.lip_height_bounds}")


@dataclass
class PlannerOutput:
    """References of one control step; all tensors are planner buffers overwritten by the next update."""

    y_des: torch.Tensor
    """Desired outputs [N, 21] (order ``outputs.OUTPUT_NAMES``)."""
    ydot_des: torch.Tensor
    """Desired output rates [N, 21] (per second)."""
    T_s: torch.Tensor
    """Duration of the current step [N] [s]."""
    u_des: torch.Tensor
    """Pre-impact vertical CoM velocity target [N] [m/s]."""
    phase: torch.Tensor
    """Phase ``s = (t - t_step_start) / T_s`` in [0, 1] [N]."""
    stance_side: torch.Tensor
    """Stance foot [N] (long): 0 left, 1 right."""
    stance_index: torch.Tensor
    """Index of the stance foothold in the env's foothold table [N] (long)."""
    foot_switch: torch.Tensor
    """[N] bool, True on the control step a new step starts (including the first step after a reset)."""
    l_des: torch.Tensor
    """Next foothold minus stance midsole, along the stance-yaw x axis [N] [m]."""
    h_des: torch.Tensor
    """Next foothold height minus stance midsole height [N] [m]."""
    swing_target: torch.Tensor
    """End-of-step swing midsole target relative to the stance midsole, stance-yaw frame [N, 3] [m]."""
    stance_foothold_w: torch.Tensor
    """Current stance foothold (table entry ``stance_index``) [N, 3], world."""
    next_foothold_w: torch.Tensor
    """Target foothold of the swing foot [N, 3], world (equals the current one for standing envs)."""
    after_next_foothold_w: torch.Tensor
    """Foothold after the target [N, 3], world."""
    stance_pos_start_w: torch.Tensor
    """Stance midsole position at the start of the step [N, 3] (for the holonomic reward)."""
    stance_quat_start_w: torch.Tensor
    """Stance midsole orientation (w, x, y, z) at the start of the step [N, 4]."""
    t_step_start: torch.Tensor
    """Env time at which the current step started [N] [s]."""
    energy_plus: torch.Tensor
    """Orbital energy of the measured state at the last step start, with the CoM height above the
    new stance midsole as pendulum height [N] [m^2/s^2] (diagnostic)."""
    standing: torch.Tensor
    """[N] bool, the env is a standing env."""


def hlip_period2_orbit(
    u_cur: torch.Tensor, u_next: torch.Tensor, T: torch.Tensor, lam: torch.Tensor | float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Start-of-step lateral state ``(y+, ydot+)`` of the HLIP period-2 orbit (no double support).

    The lateral CoM obeys ``yddot = lam^2 y`` relative to the stance foot; a step of duration ``T`` maps
    ``x+ -> A x+`` with ``A = [[cosh, sinh / lam], [lam sinh, cosh]](lam T)``, and the foot switch with swing
    target ``u`` maps ``x- -> x- - [u, 0]``. Two steps with targets ``u_cur`` then ``u_next`` return to the
    start: ``x+ = A (A x+ - U_cur) - U_next``, i.e. ``(A^2 - I) x+ = A U_cur + U_next`` (solved in closed form).

    Args:
        u_cur, u_next: lateral swing targets [m] of this and the next step (relative to their stance foot).
        T: step duration [s] (> 0). lam: ``sqrt(g / z0)`` [1/s].
    Returns:
        ``(y+, ydot+)`` relative to the current stance foot [m], [m/s].
    """
    lt = lam * T
    c, s = torch.cosh(lt), torch.sinh(lt)
    C, S = torch.cosh(2 * lt), torch.sinh(2 * lt)
    r0 = c * u_cur + u_next
    r1 = lam * s * u_cur
    det = (C - 1) ** 2 - S**2  # = 2 (1 - C) < 0 for T > 0
    y0 = ((C - 1) * r0 - (S / lam) * r1) / det
    v0 = (-lam * S * r0 + (C - 1) * r1) / det
    return y0, v0


class SteppingPlanner:
    """Per-env LIP/HLIP stepping planner (see the module docstring for the equations).

    Args:
        num_envs: N.
        num_footholds: M, entries in each env's foothold table (>= 2).
        cfg: constants.
        device, dtype: where and in which precision the buffers live.
        generator: torch generator for drawing standing envs at reset.
    """

    def __init__(
        self,
        num_envs: int,
        num_footholds: int,
        cfg: PlannerConfig | None = None,
        device: torch.device | str = "cpu",
        dtype: torch.dtype = torch.float32,
        generator: torch.Generator | None = None,
    ) -> None:
        if num_footholds < 2:
            raise ValueError(f"SteppingPlanner: need at least 2 footholds per env, got {num_footholds}")
        self.cfg = cfg if cfg is not None else PlannerConfig()
        self.num_envs = N = num_envs
        self.num_footholds = num_footholds
        self.device = torch.device(device)
        self.dtype = dtype
        self.generator = generator
        kw = dict(device=self.device, dtype=dtype)
        z = lambda *shape: torch.zeros(*shape, **kw)  # noqa: E731
        # --- course and flags
        self.footholds_w = z(N, num_footholds, 3)
        self.standing = torch.zeros(N, device=self.device, dtype=torch.bool)
        self._needs_init = torch.ones(N, device=self.device, dtype=torch.bool)
        # --- step state
        self.stance_side = torch.zeros(N, device=self.device, dtype=torch.long)
        self.stance_index = torch.zeros(N, device=self.device, dtype=torch.long)
        self.t_step_start = z(N)
        self.T_s = torch.full((N,), self.cfg.T_init, **kw)
        self.x_start = z(N)  # CoM x spline start position (p+) [m]
        self.v_start = z(N)  # CoM x spline start velocity (L+ / z0) [m/s]
        self.z_start_w = z(N)  # CoM z spline start height, world [m]
        self.z_target_w = z(N)  # latest CoM z end-of-step target, world [m] (previous step's target at a switch)
        self.z_lip = torch.full((N,), self.cfg.z0, **kw)  # slope-corrected LIP height of this step [m]
        self.liftoff_pos_w = z(N, 3)
        self.stance_pos_start_w = z(N, 3)
        self.stance_quat_start_w = z(N, 4)
        self.stance_quat_start_w[:, 0] = 1.0
        self.lat_y0 = z(N)
        self.lat_v0 = z(N)
        self.lat_target = z(N)
        self.yaw_rate = z(N)
        self.energy_plus = z(N)
        # --- constants
        self._upper_default = torch.tensor(self.cfg.upper_body_default, **kw)
        a, o = self.cfg.arm_amplitude_per_vx, self.cfg.arm_phase_offset
        # per-joint amplitude / offset / side sign for (waist, L arm x4, R arm x4)
        self._upper_amp = torch.tensor((a[0],) + tuple(a[1:]) * 2, **kw)
        self._upper_offset = torch.tensor((o[0],) + tuple(o[1:]) * 2, **kw)
        self._upper_sign = torch.tensor((1.0,) + (1.0,) * 4 + (-1.0,) * 4, **kw)
        self._bh_ctrl = torch.tensor((0.0, 0.0, 1.0, 1.0, 1.0), **kw)
        self._arange = torch.arange(N, device=self.device)
        # --- outputs
        self.y_des = z(N, NUM_OUTPUTS)
        self.ydot_des = z(N, NUM_OUTPUTS)
        self.u_des = z(N)
        self.phase = z(N)
        self.foot_switch = torch.zeros(N, device=self.device, dtype=torch.bool)
        self.l_des = z(N)
        self.h_des = z(N)
        self.swing_target = z(N, 3)
        self.stance_foothold_w = z(N, 3)
        self.next_foothold_w = z(N, 3)
        self.after_next_foothold_w = z(N, 3)
        self._output = PlannerOutput(
            y_des=self.y_des,
            ydot_des=self.ydot_des,
            T_s=self.T_s,
            u_des=self.u_des,
            phase=self.phase,
            stance_side=self.stance_side,
            stance_index=self.stance_index,
            foot_switch=self.foot_switch,
            l_des=self.l_des,
            h_des=self.h_des,
            swing_target=self.swing_target,
            stance_foothold_w=self.stance_foothold_w,
            next_foothold_w=self.next_foothold_w,
            after_next_foothold_w=self.after_next_foothold_w,
            stance_pos_start_w=self.stance_pos_start_w,
            stance_quat_start_w=self.stance_quat_start_w,
            t_step_start=self.t_step_start,
            energy_plus=self.energy_plus,
            standing=self.standing,
        )

    @property
    def output(self) -> PlannerOutput:
        """The references of the last :meth:`update` (live buffers)."""
        return self._output

    # ------------------------------------------------------------------ reset
    def reset(
        self,
        env_ids: torch.Tensor | slice | None,
        footholds_w: torch.Tensor,
        stance_side: torch.Tensor | None = None,
        standing: torch.Tensor | None = None,
    ) -> None:
        """Start over in ``env_ids`` (all envs when None) on a new course.

        Args:
            env_ids: long indices [K] (or a slice / bool mask) of the envs to reset.
            footholds_w: their foothold tables [K, M, 3], world frame (see module docstring).
            stance_side: first stance side [K] (0 left, 1 right); left when None.
            standing: [K] bool standing flags; drawn with probability ``cfg.standing_fraction`` when None.

        The next :meth:`update` starts the first step of these envs from their measured state with
        ``T_s = T_init`` and reports ``foot_switch = True`` for them.
        """
        ids = slice(None) if env_ids is None else env_ids
        if footholds_w.shape[-2:] != (self.num_footholds, 3):
            raise ValueError(
                f"SteppingPlanner.reset: footholds_w must be [K, {self.num_footholds}, 3], "
                f"got {tuple(footholds_w.shape)}"
            )
        self.footholds_w[ids] = footholds_w.to(device=self.device, dtype=self.dtype)
        k = self.footholds_w[ids].shape[0]
        if stance_side is None:
            self.stance_side[ids] = 0
        else:
            self.stance_side[ids] = stance_side.to(device=self.device, dtype=torch.long)
        if standing is None:
            draw = torch.rand(k, device=self.device, generator=self.generator)
            self.standing[ids] = draw < self.cfg.standing_fraction
        else:
            self.standing[ids] = standing.to(device=self.device, dtype=torch.bool)
        self._needs_init[ids] = True
        self.stance_index[ids] = 0
        self.t_step_start[ids] = 0.0
        self.T_s[ids] = self.cfg.T_init
        for buf in (self.x_start, self.v_start, self.z_start_w, self.z_target_w, self.lat_y0, self.lat_v0,
                    self.lat_target, self.yaw_rate, self.energy_plus, self.u_des, self.phase):
            buf[ids] = 0.0
        self.z_lip[ids] = self.cfg.z0
        self.foot_switch[ids] = False

    def reset_masked(self, mask: torch.Tensor, footholds_w: torch.Tensor, standing: torch.Tensor) -> None:
        """:meth:`reset` for the envs where ``mask`` [N] is True, with fixed shapes and no host sync.

        ``footholds_w`` [N, M, 3] and ``standing`` [N] are given for every env; only masked rows are
        used. Same end state as ``reset(mask.nonzero(), footholds_w[mask], standing=standing[mask])``
        (tested), but capturable in a CUDA graph.
        """
        m2 = mask[:, None, None]
        self.footholds_w.copy_(torch.where(m2, footholds_w.to(self.dtype), self.footholds_w))
        self.standing.copy_(torch.where(mask, standing, self.standing))
        self._needs_init.logical_or_(mask)
        self.stance_side.masked_fill_(mask, 0)
        self.stance_index.masked_fill_(mask, 0)
        self.t_step_start.masked_fill_(mask, 0.0)
        self.T_s.masked_fill_(mask, self.cfg.T_init)
        for buf in (self.x_start, self.v_start, self.z_start_w, self.z_target_w, self.lat_y0, self.lat_v0,
                    self.lat_target, self.yaw_rate, self.energy_plus, self.u_des, self.phase):
            buf.masked_fill_(mask, 0.0)
        self.z_lip.masked_fill_(mask, self.cfg.z0)
        self.foot_switch.masked_fill_(mask, False)

    # ----------------------------------------------------------------- update
    def _foothold(self, idx: torch.Tensor) -> torch.Tensor:
        return self.footholds_w[self._arange, idx]

    def update(
        self,
        t: torch.Tensor,
        com_pos_w: torch.Tensor,
        com_vel_w: torch.Tensor,
        L_about_stance: torch.Tensor,
        stance_foot_pos_w: torch.Tensor,
        swing_foot_pos_w: torch.Tensor,
        stance_foot_quat_w: torch.Tensor,
        swing_foot_quat_w: torch.Tensor,
    ) -> PlannerOutput:
        """Advance the planner to env time ``t`` and return this control step's references.

        Args:
            t: env time [N] [s].
            com_pos_w, com_vel_w: whole-body CoM position [N, 3] [m] and velocity [N, 3] [m/s], world.
            L_about_stance: mass-normalised angular momentum about the stance midsole [N] [m^2/s]: the
                component along the stance-yaw frame's y axis of ``L_com / m + (r_com - r_foot) x v_com``
                (positive walking forward).
            stance_foot_pos_w, swing_foot_pos_w: midsole positions [N, 3] [m], world, for the side in
                :attr:`stance_side` before this call.
            stance_foot_quat_w, swing_foot_quat_w: midsole orientations [N, 4] (w, x, y, z), same sides.

        Returns:
            :class:`PlannerOutput` (live buffers).
        """
        cfg = self.cfg
        dt_ = dict(device=self.device, dtype=self.dtype)
        t, com_pos_w, com_vel_w, L_about_stance = (x.to(**dt_) for x in (t, com_pos_w, com_vel_w, L_about_stance))
        stance_foot_pos_w, swing_foot_pos_w, stance_foot_quat_w, swing_foot_quat_w = (
            x.to(**dt_) for x in (stance_foot_pos_w, swing_foot_pos_w, stance_foot_quat_w, swing_foot_quat_w)
        )
        M = self.num_footholds
        z0, g = cfg.z0, cfg.g
        lam2 = g / z0
        lam = math.sqrt(lam2)
        h_lo, h_hi = cfg.lip_height_bounds

        new = self._needs_init.clone()
        switch = (~new) & (t >= self.t_step_start + self.T_s)
        start = new | switch
        standing = self.standing

        # ---- the old swing foot becomes the stance foot on a switch
        sw3 = switch.unsqueeze(-1)
        st_pos = torch.where(sw3, swing_foot_pos_w, stance_foot_pos_w)
        sw_pos = torch.where(sw3, stance_foot_pos_w, swing_foot_pos_w)
        st_quat = torch.where(sw3, swing_foot_quat_w, stance_foot_quat_w)
        # headings of the old stance and swing feet from one batched pass
        _, _, foot_yaw = euler_zyx_from_quat(torch.stack((stance_foot_quat_w, swing_foot_quat_w), 1))
        old_yaw = foot_yaw[:, 0]
        rel_new_old, vel_old = rotate_into_yaw_frame(
            torch.stack((swing_foot_pos_w - stance_foot_pos_w, com_vel_w), 1), old_yaw.unsqueeze(1)).unbind(1)
        L_moved = impact_momentum(L_about_stance, rel_new_old[:, 0], rel_new_old[:, 2], vel_old[:, 2], vel_old[:, 0])
        L_now = torch.where(switch, L_moved, L_about_stance)
        L_now = torch.nan_to_num(L_now, nan=0.0, posinf=0.0, neginf=0.0)

        torch.where(switch, 1 - self.stance_side, self.stance_side, out=self.stance_side)
        # The new stance foot stands on the foothold nearest to it along the course (x); the target is
        # the one after. Advancing by one per step regardless would let the targets run away from a
        # robot that steps short or in place (errors of metres, a saturated CLF reward, no gradient).
        landed = (self.footholds_w[..., 0] - st_pos[:, 0:1]).abs().argmin(dim=-1)
        if cfg.stance_index_rule == "advance":
            # the step's target, within [nearest, nearest + 1]: see PlannerConfig.stance_index_rule
            landed = torch.minimum(torch.maximum(self.stance_index + 1, landed), torch.clamp(landed + 1, max=M - 1))
        torch.where(switch & ~standing, landed, self.stance_index, out=self.stance_index)
        i = self.stance_index
        i_prev = torch.clamp(i - 1, min=0)
        i_next = torch.where(standing, i, torch.clamp(i + 1, max=M - 1))
        i_after = torch.where(standing, i, torch.clamp(i + 2, max=M - 1))
        f_prev, f_cur = self._foothold(i_prev), self._foothold(i)
        f_next, f_after = self._foothold(i_next), self._foothold(i_after)

        # ---- current state in the stance-yaw frame
        st_yaw = torch.where(switch, foot_yaw[:, 1], old_yaw)
        rc, vc, d_next = rotate_into_yaw_frame(
            torch.stack((com_pos_w - st_pos, com_vel_w, f_next - st_pos), 1), st_yaw.unsqueeze(1)).unbind(1)
        rc = torch.nan_to_num(rc)
        vc = torch.nan_to_num(vc)
        l_des, h_des = d_next[:, 0], d_next[:, 2]
        k_slope = torch.where(l_des > cfg.min_run, h_des / torch.clamp(l_des, min=cfg.min_run), torch.zeros_like(l_des))
        run_next = f_after[:, 0] - f_next[:, 0]
        k_next = torch.where(
            run_next > cfg.min_run,
            (f_after[:, 2] - f_next[:, 2]) / torch.clamp(run_next, min=cfg.min_run),
            torch.zeros_like(run_next),
        )
        eps = torch.where(standing, torch.zeros_like(l_des), torch.full_like(l_des, cfg.eps))
        E_star = torch.where(standing, torch.zeros_like(l_des), torch.full_like(l_des, cfg.E_star))

        # ---- quantities fixed at the start of a step
        p_plus = rc[:, 0]
        z_lip_new = torch.clamp(z0 - k_slope * p_plus, h_lo, h_hi)
        if cfg.fixed_step_time is not None:
            T_new = torch.full_like(p_plus, cfg.fixed_step_time)
        else:
            T_lip = step_time(p_plus, L_now, eps * l_des, z_lip_new, g, cfg.t_min, cfg.t_max,
                              cfg.unreachable_step_time)
            T_new = torch.where(new | standing, torch.full_like(T_lip, cfg.T_init), T_lip)
        z_height = torch.clamp(rc[:, 2], h_lo, h_hi)
        E_new = (L_now / z_height) ** 2 - (g / z_height) * p_plus**2

        # lateral HLIP orbit
        dy = 0.5 * (st_pos[:, 1] + sw_pos[:, 1]) - 0.5 * (f_prev[:, 1] + f_cur[:, 1])
        v_y = cfg.command_vy - dy / T_new
        side_sign = torch.where(self.stance_side == 0, -torch.ones_like(l_des), torch.ones_like(l_des))
        lo, hi = cfg.lateral_clamp
        u_cur = side_sign * torch.clamp(side_sign * (side_sign * cfg.step_width + v_y * T_new), lo, hi)
        u_nxt = -side_sign * torch.clamp(-side_sign * (-side_sign * cfg.step_width + v_y * T_new), lo, hi)
        lat_y0, lat_v0 = hlip_period2_orbit(u_cur, u_nxt, T_new, lam)
        yaw_rate_new = torch.clamp(-wrap_to_pi(st_yaw) / T_new, -cfg.yaw_rate_clip, cfg.yaw_rate_clip)

        def keep(new_val: torch.Tensor, buf: torch.Tensor) -> None:
            mask = start if buf.dim() == 1 else start.unsqueeze(-1)
            torch.where(mask, new_val, buf, out=buf)  # in place: one kernel, no temporary

        keep(t, self.t_step_start)
        keep(T_new, self.T_s)
        keep(p_plus, self.x_start)
        keep(L_now / z0, self.v_start)
        keep(torch.where(new, com_pos_w[:, 2], self.z_target_w), self.z_start_w)
        keep(z_lip_new, self.z_lip)
        keep(sw_pos, self.liftoff_pos_w)
        keep(st_pos, self.stance_pos_start_w)
        keep(st_quat, self.stance_quat_start_w)
        keep(lat_y0, self.lat_y0)
        keep(lat_v0, self.lat_v0)
        keep(u_cur, self.lat_target)
        keep(yaw_rate_new, self.yaw_rate)
        keep(E_new, self.energy_plus)
        self.foot_switch.copy_(start)
        self._needs_init.zero_()

        # ---- every control step
        T_s = self.T_s
        tau = torch.clamp(t - self.t_step_start, min=0.0)
        tau = torch.minimum(tau, T_s)
        s = tau / T_s
        # CoM x
        x_end = eps * l_des
        v_end = torch.sqrt(E_star + lam2 * x_end**2)
        com_x, com_xd = cubic(self.x_start, self.v_start, x_end, v_end, s, T_s)
        # u_des from the LIP prediction of the pre-impact state
        z_f = z0 + 0.5 * (eps * h_des + h_des - k_next * (1 - eps) * l_des)
        if cfg.zero_momentum_shaping:
            u_des = torch.zeros_like(l_des)
        else:
            x_m, L_m = lip_propagate(rc[:, 0], L_now, T_s - tau, self.z_lip, g)
            x_plus = x_m - l_des
            z_plus = torch.clamp((1 - s) * rc[:, 2] + s * z_f - h_des, h_lo, h_hi)
            L_des = z_plus * torch.sqrt(torch.clamp(E_star + (g / z_plus) * x_plus**2, min=0.0))
            u_des = vertical_velocity_target(L_des, L_m, h_des, vc[:, 0], l_des, cfg.u_max)
            u_des = torch.where(standing, torch.zeros_like(u_des), u_des)
        # CoM z
        z_start = self.z_start_w - st_pos[:, 2]
        com_z, com_zd = cubic(z_start, torch.zeros_like(z_start), z_f, u_des, s, T_s)
        self.z_target_w.copy_(z_f + st_pos[:, 2])
        # CoM y (HLIP)
        com_y, Ly = lip_propagate(self.lat_y0, z0 * self.lat_v0, tau, z0, g)
        com_yd = Ly / z0
        # swing foot
        lift = rotate_into_yaw_frame(self.liftoff_pos_w - st_pos, st_yaw)
        b_h = bezier(self._bh_ctrl, s)
        db_h = bezier_derivative(self._bh_ctrl, s) / T_s
        dx = l_des - lift[:, 0]
        dyl = self.lat_target - lift[:, 1]
        sw_x, sw_xd = lift[:, 0] + b_h * dx, db_h * dx
        sw_y, sw_yd = lift[:, 1] + b_h * dyl, db_h * dyl
        z_i, z_n = lift[:, 2], h_des
        highest = torch.maximum(torch.maximum(f_prev[:, 2], f_cur[:, 2]), f_next[:, 2])
        z_max = highest + cfg.swing_clearance - st_pos[:, 2]
        d1, d2 = z_max - z_i, z_max - z_n
        ctrl = torch.stack(
            (z_i, z_i + 0.2 * d1, z_i + 0.6 * d1, z_max, z_n + 0.5 * d2, z_n + 0.05 * d2, z_n), -1
        )
        sw_z = bezier(ctrl, s)
        sw_zd = bezier_derivative(ctrl, s) / T_s
        # orientations
        zeros = torch.zeros_like(s)
        yaw_sw = self.yaw_rate * tau
        # upper body
        vx = torch.where(standing, zeros, torch.full_like(s, cfg.command_vx))
        arg = math.pi * (s + self.stance_side.to(self.dtype)).unsqueeze(-1) + self._upper_offset
        amp = self._upper_amp * self._upper_sign * vx.unsqueeze(-1)
        q_up = self._upper_default + amp * torch.sin(arg)
        qd_up = amp * torch.cos(arg) * (math.pi / T_s).unsqueeze(-1)

        yr = self.yaw_rate
        lower = (com_x, com_y, com_z, zeros, zeros, 0.5 * yaw_sw, sw_x, sw_y, sw_z, zeros, zeros, yaw_sw)
        lower_d = (com_xd, com_yd, com_zd, zeros, zeros, 0.5 * yr, sw_xd, sw_yd, sw_zd, zeros, zeros, yr)
        self.y_des.copy_(torch.cat((torch.stack(lower, -1), q_up), -1))
        self.ydot_des.copy_(torch.cat((torch.stack(lower_d, -1), qd_up), -1))
        self.u_des.copy_(u_des)
        self.phase.copy_(s)
        self.l_des.copy_(l_des)
        self.h_des.copy_(h_des)
        self.swing_target.copy_(torch.stack((l_des, self.lat_target, h_des), -1))
        self.stance_foothold_w.copy_(f_cur)
        self.next_foothold_w.copy_(f_next)
        self.after_next_foothold_w.copy_(f_after)
        return self._output
