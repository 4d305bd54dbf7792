"""Control Lyapunov function for the 21 tracked outputs.

Each output error ``e_i = y_act_i - y_des_i`` is modelled as a double integrator
``d/dt [e_i, edot_i] = [[0, 1], [0, 0]] [e_i, edot_i] + [0, 1] v_i``. With ``Q_i = diag(q_pos_i, q_vel_i)``
and ``R_i = r_i`` the continuous-time algebraic Riccati equation (CARE)
``A^T P + P A - P B R^-1 B^T P + Q = 0`` has, per output, the closed-form positive definite solution

    P_i = [[a, b], [b, c]],  b = sqrt(r q_pos),  c = sqrt(r (q_vel + 2 b)),  a = b c / r

(from the (1,1), (2,2) and (1,2) entries: ``q_pos = b^2 / r``, ``2 b + q_vel = c^2 / r``, ``a = b c / r``).
The full ``P`` is block diagonal for ``eta = [e1, e1dot, e2, e2dot, ...]`` and ``V = eta^T P eta``
(numbers page; the paper writes 1/2 eta^T P eta).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from robot_rl.references.outputs import NUM_OUTPUTS, OUTPUT_NAMES

__all__ = [
    "care_gain",
    "clf_value",
    "CLFWeights",
    "PLANC_CLF_WEIGHTS",
    "planc_clf_matrix",
    "CLFTracker",
]


def care_gain(q_pos: torch.Tensor, q_vel: torch.Tensor, r: torch.Tensor) -> torch.Tensor:
    """CARE solution for ``n`` independent double integrators.

    Args:
        q_pos: position-error weights [n] or [..., n] (> 0).
        q_vel: velocity-error weights, broadcastable with ``q_pos`` (>= 0).
        r: input weights, broadcastable (> 0).

    Returns:
        ``P`` [..., 2n, 2n], block diagonal with the 2x2 blocks ``[[a, b], [b, c]]`` for the ordering
        ``eta = [e1, e1dot, e2, e2dot, ...]``.
    """
    q_pos, q_vel, r = torch.broadcast_tensors(
        torch.as_tensor(q_pos), torch.as_tensor(q_vel), torch.as_tensor(r)
    )
    dtype = q_pos.dtype if q_pos.is_floating_point() else torch.get_default_dtype()
    q_pos, q_vel, r = q_pos.to(dtype), q_vel.to(dtype), r.to(dtype)
    b = torch.sqrt(r * q_pos)
    c = torch.sqrt(r * (q_vel + 2 * b))
    a = b * c / r
    n = q_pos.shape[-1]
    lead = q_pos.shape[:-1]
    diag = torch.stack((a, c), -1).reshape(*lead, 2 * n)
    off = torch.stack((b, torch.zeros_like(b)), -1).reshape(*lead, 2 * n)[..., :-1]
    return torch.diag_embed(diag) + torch.diag_embed(off, offset=1) + torch.diag_embed(off, offset=-1)


def clf_value(eta: torch.Tensor, P: torch.Tensor) -> torch.Tensor:
    """``V = eta^T P eta``; ``eta`` [..., 2n], ``P`` [..., 2n, 2n] (broadcast) -> ``V`` [...]."""
    return ((eta.unsqueeze(-2) @ P).squeeze(-2) * eta).sum(-1)


@dataclass(frozen=True)
class CLFWeights:
    """Per-output CARE weights, in the order of :data:`robot_rl.references.outputs.OUTPUT_NAMES`."""

    q_pos: tuple[float, ...]
    """Weight on the position error of each output."""
    q_vel: tuple[float, ...]
    """Weight on the velocity error of each output."""
    r: tuple[float, ...]
    """Input weight of each output's double integrator."""

    def __post_init__(self) -> None:
        for name in ("q_pos", "q_vel", "r"):
            if len(getattr(self, name)) != NUM_OUTPUTS:
                raise ValueError(
                    f"CLFWeights.{name} needs {NUM_OUTPUTS} entries ({OUTPUT_NAMES}), got {len(getattr(self, name))}"
                )


_ARM_QP = (40.0, 100.0, 50.0, 30.0)  # shoulder pitch / roll / yaw, elbow
PLANC_CLF_WEIGHTS = CLFWeights(
    q_pos=(300.0, 120.0, 400.0, 420.0, 200.0, 300.0, 3500.0, 3500.0, 3500.0, 30.0, 10.0, 400.0, 500.0)
    + _ARM_QP
    + _ARM_QP,
    q_vel=(50.0, 15.0, 10.0, 20.0, 10.0, 10.0, 125.0, 125.0, 100.0, 1.0, 1.0, 10.0, 10.0) + (1.0,) * 8,
    r=(0.1,) * 3 + (0.05,) * 3 + (0.05,) * 3 + (0.02,) * 3 + (0.1,) + (0.01,) * 8,
)
"""The numbers page's table ("Outputs and CLF")."""


def planc_clf_matrix(
    weights: CLFWeights = PLANC_CLF_WEIGHTS,
    device: torch.device | str | None = None,
    dtype: torch.dtype = torch.float32,
) -> torch.Tensor:
    """``P`` [42, 42] for the 21 outputs from ``weights`` (default: the numbers page's table)."""
    kw = dict(dtype=torch.float64)
    P = care_gain(torch.tensor(weights.q_pos, **kw), torch.tensor(weights.q_vel, **kw), torch.tensor(weights.r, **kw))
    return P.to(device=device, dtype=dtype)


class CLFTracker:
    """Batched ``V`` and ``Vdot`` over the policy steps of ``num_envs`` envs.

    ``Vdot`` is the 3-point backward difference ``(3 V_k - 4 V_{k-1} + V_{k-2}) / (2 dt)`` once two earlier
    samples of the current history exist; with one earlier sample it is the first-order difference
    ``(V_k - V_{k-1}) / dt``; on the first sample of a history it is 0. The history restarts on
    :meth:`reset` (env reset) and on the step where ``restart`` is True (pass the planner's foot-switch
    mask: the outputs are re-referenced to the new stance foot there, so ``V`` jumps).

    Buffers are preallocated; :meth:`compute` performs no host synchronisation.
    """

    def __init__(
        self,
        num_envs: int,
        P: torch.Tensor,
        dt: float = 0.02,
        device: torch.device | str | None = None,
    ) -> None:
        if dt <= 0:
            raise ValueError(f"CLFTracker: dt must be > 0, got {dt}")
        self.P = P.to(device=device) if device is not None else P
        self.dt = float(dt)
        self.num_envs = num_envs
        dev, dtype = self.P.device, self.P.dtype
        self._v_prev = torch.zeros(num_envs, 2, device=dev, dtype=dtype)  # [V_{k-1}, V_{k-2}]
        self._count = torch.zeros(num_envs, device=dev, dtype=torch.long)
        self.V = torch.zeros(num_envs, device=dev, dtype=dtype)
        self.Vdot = torch.zeros(num_envs, device=dev, dtype=dtype)

    def reset(self, env_ids: torch.Tensor | slice | None = None) -> None:
        """Forget the history of ``env_ids`` (all envs when None; a [N] bool mask is sync-free)."""
        if isinstance(env_ids, torch.Tensor) and env_ids.dtype == torch.bool:
            self._count.masked_fill_(env_ids, 0)
            self._v_prev.masked_fill_(env_ids[:, None], 0.0)
            return
        ids = slice(None) if env_ids is None else env_ids
        self._count[ids] = 0
        self._v_prev[ids] = 0.0

    def compute(self, eta: torch.Tensor, restart: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """``(V, Vdot)`` [num_envs] for ``eta`` [num_envs, 42]; ``restart`` [num_envs] bool starts a new history.

        Call once per policy step. The returned tensors are internal buffers, overwritten on the next call.
        """
        V = clf_value(eta, self.P)
        count = self._count
        if restart is not None:
            count = torch.where(restart, torch.zeros_like(count), count)
        v1, v2 = self._v_prev[:, 0], self._v_prev[:, 1]
        d3 = (3.0 * V - 4.0 * v1 + v2) / (2.0 * self.dt)
        d1 = (V - v1) / self.dt
        vdot = torch.where(count >= 2, d3, torch.where(count == 1, d1, torch.zeros_like(V)))
        self._v_prev[:, 1] = v1
        self._v_prev[:, 0] = V
        self._count.copy_(torch.clamp(count + 1, max=2))
        self.V.copy_(V)
        self.Vdot.copy_(vdot)
        return self.V, self.Vdot
