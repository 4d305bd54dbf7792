"""A batch of MuJoCo-Warp worlds with zero-copy torch views.

One ``mujoco.MjModel`` is put on the device once; ``num_envs`` worlds share it. Model fields that
vary per world (terrain box sizes, masses, friction) are allocated with a leading world dimension
through ``mujoco_warp.put_model(batch_sizes=...)``.

Invariants a caller can rely on:

* ``step()`` advances every world by ``decimation`` physics steps, then refreshes kinematics
  (``xpos``, ``site_xpos``, ``subtree_com``, ``cvel``, ``subtree_linvel``/``subtree_angmom``) so that
  everything read after ``step()`` belongs to the new ``qpos``/``qvel``. On CUDA the whole thing
  is one captured CUDA graph; on the CPU it is plain kernel launches.
* Torch tensors in ``self.data`` and ``self.model`` are views of the warp arrays (no copies):
  writing ``sim.data.ctrl[...]`` is seen by the next ``step()``. Graph capture records array
  pointers, so the arrays are never reallocated after ``__init__``.
* torch and warp run on one CUDA stream (torch's current stream is set to warp's), so torch
  writes before ``step()`` and reads after it need no extra synchronisation.
* ``check_health()`` reports worlds whose contact or constraint buffers overflowed or whose state
  is not finite; the environment resets them. Solver-iteration bits are not treated as failures.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Sequence

import mujoco
import mujoco_warp as mjw
import torch
import warp as wp

from robot_rl.utils.math import quat_to_matrix

log = logging.getLogger(__name__)

# Overflow bits that mean the world's physics is wrong (buffers too small), as opposed to the
# solver stopping at its iteration cap, which is the intended behaviour with few iterations.
_FATAL_OVERFLOW = int(
    mjw.OverflowType.NEFC
    | mjw.OverflowType.NJMAX_NNZ
    | mjw.OverflowType.BROADPHASE
    | mjw.OverflowType.NARROWPHASE
    | mjw.OverflowType.CCD
)


@dataclass
class SimConfig:
    """Physics settings of the batched simulation."""

    timestep: float = 0.005
    """Physics step [s] (numbers page: 0.005)."""

    decimation: int = 4
    """Physics steps per control step (policy at 1 / (timestep * decimation) Hz)."""

    solver_iterations: int = 5
    """Newton solver iterations per physics step. 5 (was 10) measured in the fifth session
    (docs/benchmarks.md): env step 9.49 -> 8.10 ms at 4096 worlds on an H100, and the 2431-iteration
    teacher, trained at 10, walks the same at 10, 5 and 3 (32 worlds, 16 s: 14.6-15.0 stones, no
    terminations, deepest penetration per 2 s 8-31 mm at every setting). The solve does not always
    converge in 5: the shipped student on level-9 courses (16 worlds, 8 s, CPU,
    ``scripts/rollout_diagnostics.py``) stops at the cap in 12-14 % of its worlds' physics steps (the last of each control step), at 10
    in none, and walks about as far (stance index after 8 s 8.00 against 8.25, one stall each, deepest
    penetration per 2 s 12-37 mm against 12-36 mm)."""

    ls_iterations: int = 10
    """Line-search iterations per solver iteration (was 20, measured with ``solver_iterations``)."""

    cone: str = "pyramidal"
    """Friction cone: 'pyramidal' or 'elliptic'."""

    nconmax: int = 48
    """Contacts allocated per world (measured worst case for the G1 on boxes is well below this)."""

    njmax: int = 192
    """Constraint rows allocated per world (pyramidal: 4 rows per contact, plus joint limits)."""

    max_abs_qvel: float = 1000.0
    """Largest |qvel| entry [m/s or rad/s] of a healthy world. Above it the world counts as diverged
    and is reset like a non-finite one: a G1's joints stay below ~40 rad/s, while a solve that
    blows up (wild actions early in training) can fling a robot kilometres before any NaN shows."""

    use_cuda_graph: bool = True
    """Capture the decimated step as one CUDA graph (ignored on the CPU)."""

    per_world_fields: tuple[str, ...] = (
        "geom_size",
        "geom_rbound",
        "geom_aabb",
        "geom_friction",
        "body_mass",
        "body_ipos",
        "body_inertia",
        "body_subtreemass",
    )
    """Model fields given a per-world leading dimension, so events and terrain can vary them."""

    def __post_init__(self) -> None:
        if self.cone not in ("pyramidal", "elliptic"):
            raise ValueError(f"SimConfig.cone must be 'pyramidal' or 'elliptic', got {self.cone!r}")
        if self.decimation < 1 or self.timestep <= 0:
            raise ValueError(f"SimConfig needs decimation >= 1 and timestep > 0, got {self.decimation}, {self.timestep}")


def resolve_device(requested: str | None = None) -> str:
    """'cuda:0' when a GPU is usable by both torch and warp, else 'cpu'; an explicit request wins."""
    if requested and requested != "auto":
        if requested.startswith("cuda") and not torch.cuda.is_available():
            raise RuntimeError(f"device '{requested}' requested but torch sees no CUDA GPU; use device=cpu")
        return requested
    return "cuda:0" if torch.cuda.is_available() else "cpu"


class _Views:
    """Attribute access to torch views of a warp struct's arrays, created lazily and cached."""

    def __init__(self, source):
        self._source = source
        self._cache: dict[str, torch.Tensor] = {}

    def __getattr__(self, name: str) -> torch.Tensor:
        if name.startswith("_"):
            raise AttributeError(name)
        cache = self.__dict__["_cache"]
        if name not in cache:
            arr = getattr(self.__dict__["_source"], name)
            if not isinstance(arr, wp.array):
                raise AttributeError(f"'{name}' is not an array field of {type(self._source).__name__}")
            cache[name] = wp.to_torch(arr)
        return cache[name]


class Simulation:
    """``num_envs`` MuJoCo-Warp worlds of one model, stepped together on one device."""

    def __init__(self, mj_model: mujoco.MjModel, num_envs: int, cfg: SimConfig | None = None,
                 device: str | None = None):
        self.cfg = cfg = cfg or SimConfig()
        self.num_envs = num_envs
        self.device = torch.device(resolve_device(device))
        self.wp_device = wp.get_device(str(self.device))
        mj_model.opt.timestep = cfg.timestep
        mj_model.opt.iterations = cfg.solver_iterations
        mj_model.opt.ls_iterations = cfg.ls_iterations
        mj_model.opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
        mj_model.opt.cone = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL,
                             "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}[cfg.cone]
        self.mj_model = mj_model
        self.mj_data = mujoco.MjData(mj_model)
        if mj_model.nkey:
            mujoco.mj_resetDataKeyframe(mj_model, self.mj_data, 0)
        mujoco.mj_forward(mj_model, self.mj_data)

        with wp.ScopedDevice(self.wp_device):
            batch = {name: num_envs for name in cfg.per_world_fields}
            self.wp_model = mjw.put_model(mj_model, batch_sizes=batch)
            # overflows are counted and reset by check_health(); in-kernel printing would only slow the step
            self.wp_model.opt.warn_overflow = 0
            self.wp_data = mjw.put_data(mj_model, self.mj_data, nworld=num_envs,
                                        nconmax=cfg.nconmax, njmax=cfg.njmax)
            self._reset_mask_wp = wp.zeros(num_envs, dtype=bool)
        if self.device.type == "cuda":
            torch.cuda.set_stream(wp.stream_to_torch(wp.get_stream(self.wp_device)))

        self.data = _Views(self.wp_data)
        self.model = _Views(self.wp_model)
        self.contact = _Views(self.wp_data.contact)
        self._reset_mask = wp.to_torch(self._reset_mask_wp)
        self._step_graph = None
        self._refresh_graph = None
        # initial state to restore on reset: the keyframe (or qpos0)
        self.init_qpos = torch.tensor(self.mj_data.qpos, dtype=torch.float32, device=self.device)
        self.init_ctrl = torch.tensor(self.mj_data.ctrl, dtype=torch.float32, device=self.device)
        self._capture()

    # -- stepping ----------------------------------------------------------------------------
    @property
    def step_dt(self) -> float:
        """Control step [s]."""
        return self.cfg.timestep * self.cfg.decimation

    def _launch_step(self) -> None:
        for _ in range(self.cfg.decimation):
            mjw.step(self.wp_model, self.wp_data)
        self._launch_refresh()

    def _launch_refresh(self) -> None:
        mjw.kinematics(self.wp_model, self.wp_data)
        mjw.com_pos(self.wp_model, self.wp_data)
        mjw.com_vel(self.wp_model, self.wp_data)
        mjw.subtree_vel(self.wp_model, self.wp_data)

    def _capture(self) -> None:
        with wp.ScopedDevice(self.wp_device):
            # one uncaptured pass loads every kernel module (module loads cannot be captured)
            mjw.forward(self.wp_model, self.wp_data)
            self._launch_refresh()
            mjw.reset_data(self.wp_model, self.wp_data, reset=self._reset_mask_wp)
            if self.device.type == "cuda" and self.cfg.use_cuda_graph:
                saved = {n: wp.clone(getattr(self.wp_data, n)) for n in ("qpos", "qvel", "ctrl")}
                self._launch_step()  # warm-up: compiles and loads the step's kernels
                with wp.ScopedCapture() as cap:
                    self._launch_step()
                self._step_graph = cap.graph
                with wp.ScopedCapture() as cap:
                    self._launch_refresh()
                self._refresh_graph = cap.graph
                for n, arr in saved.items():
                    wp.copy(getattr(self.wp_data, n), arr)
            self.forward_kinematics()

    def step(self) -> None:
        """Advance all worlds by one control step (``decimation`` physics steps)."""
        with wp.ScopedDevice(self.wp_device):
            if self._step_graph is not None:
                wp.capture_launch(self._step_graph)
            else:
                self._launch_step()

    def forward_kinematics(self) -> None:
        """Recompute positions and velocities derived from ``qpos``/``qvel`` (after writing them)."""
        with wp.ScopedDevice(self.wp_device):
            if self._refresh_graph is not None:
                wp.capture_launch(self._refresh_graph)
            else:
                self._launch_refresh()

    # -- resets and health -------------------------------------------------------------------
    def reset(self, env_ids: torch.Tensor, qpos: torch.Tensor | None = None,
              qvel: torch.Tensor | None = None) -> None:
        """Reset the given worlds: clear their data, then set ``qpos``/``qvel`` (default: the keyframe).

        Args:
            env_ids: ``[k]`` long tensor of world indices.
            qpos: ``[k, nq]`` or None. qvel: ``[k, nv]`` or None (zeros).

        Mocap poses (the terrain's stones) are kept: ``mujoco_warp.reset_data`` would put them
        back to the model's defaults, but they belong to the world's course, not to its state.
        Kinematics are not refreshed here: call ``forward_kinematics()`` once after all writes.
        """
        if env_ids.numel() == 0:
            return
        d = self.data
        mocap_pos, mocap_quat = d.mocap_pos[env_ids].clone(), d.mocap_quat[env_ids].clone()
        self._reset_mask.zero_()
        self._reset_mask[env_ids] = True
        with wp.ScopedDevice(self.wp_device):
            mjw.reset_data(self.wp_model, self.wp_data, reset=self._reset_mask_wp)
        d.mocap_pos[env_ids] = mocap_pos
        d.mocap_quat[env_ids] = mocap_quat
        d.qpos[env_ids] = self.init_qpos if qpos is None else qpos
        d.qvel[env_ids] = 0.0 if qvel is None else qvel
        d.ctrl[env_ids] = self.init_ctrl
        d.overflow[env_ids] = 0

    def reset_masked(self, mask: torch.Tensor, qpos: torch.Tensor) -> None:
        """Reset the worlds where ``mask`` [num_envs] is True to ``qpos`` [num_envs, nq] (rows used
        only where masked), at rest, with torch writes only: fixed shapes, no host sync, so it can
        run inside a captured CUDA graph.

        Clears the state MuJoCo carries from one step to the next (velocities, controls, actuator
        activations, solver warm start, applied forces, time, overflow bits); everything else is
        recomputed by the next step. Mocap poses (the stones) are kept. Call ``forward_kinematics()``
        before reading positions derived from the new ``qpos``.
        """
        d, m1 = self.data, mask[:, None]
        d.qpos.copy_(torch.where(m1, qpos, d.qpos))
        d.ctrl.copy_(torch.where(m1, self.init_ctrl, d.ctrl))
        for name in ("qvel", "qacc_warmstart", "qfrc_applied", "act"):
            buf = getattr(d, name)
            if buf.numel():
                buf.masked_fill_(m1, 0.0)
        d.xfrc_applied.masked_fill_(mask[:, None, None], 0.0)
        d.time.masked_fill_(mask, 0.0)
        d.overflow.masked_fill_(mask, 0)

    def check_health(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Find broken worlds after a step.

        Returns:
            bad: ``[num_envs]`` bool, worlds to reset (buffer overflow, non-finite or diverged state).
            n_overflow: scalar tensor, worlds with a fatal overflow bit.
            n_nonfinite: scalar tensor, worlds with NaN/inf in qpos or qvel, or an |qvel| entry
                above ``max_abs_qvel`` (diverged).
        """
        d = self.data
        overflow = (d.overflow & _FATAL_OVERFLOW) != 0
        # written so that NaN fails it: NaN <= x is False
        healthy_vel = (d.qvel.abs() <= self.cfg.max_abs_qvel).all(-1)
        nonfinite = ~(torch.isfinite(d.qpos).all(-1) & healthy_vel)
        return overflow | nonfinite, overflow.sum(), nonfinite.sum()

    def max_contacts_per_world(self) -> torch.Tensor:
        """Largest number of active contacts in any world (for sizing ``nconmax``); syncs."""
        nacon = int(wp.to_torch(self.wp_data.nacon)[0].item())
        if nacon == 0:
            return torch.zeros((), dtype=torch.long)
        worldid = wp.to_torch(self.wp_data.contact.worldid)[:nacon].long()
        return torch.bincount(worldid, minlength=self.num_envs).max()

    def max_penetration(self) -> float:
        """Deepest penetration among the active contacts [m] (0 if none); syncs (diagnostics only)."""
        nacon = int(self.data.nacon[0])
        if nacon == 0:
            return 0.0
        return float(torch.clamp(-self.contact.dist[:nacon].min(), min=0.0))

    def solver_iterations_used(self) -> torch.Tensor:
        """Newton iterations ``[num_envs]`` (int) of each world's last physics step. A world at
        ``cfg.solver_iterations`` stopped at the cap, possibly before converging: its contact forces
        are an unfinished iterate (diagnostics; compare ``scripts/compare_warp_mujoco.py``)."""
        return wp.to_torch(self.wp_data.solver_niter)

    def geom_xmat(self) -> torch.Tensor:
        """Geom orientations ``[num_envs, ngeom, 3, 3]`` (geom -> world), after ``step()`` or
        ``forward_kinematics()``. MuJoCo-Warp 4.0 keeps them as matrices (``Data.geom_xmat``, a view);
        4.1 as (w, x, y, z) quaternions (``Data.geom_xquat``, converted here)."""
        if hasattr(self.wp_data, "geom_xmat"):
            return self.data.geom_xmat
        return quat_to_matrix(self.data.geom_xquat)

    def max_constraints_per_world(self) -> torch.Tensor:
        """Largest number of constraint rows in any world (for sizing ``njmax``)."""
        return wp.to_torch(self.wp_data.nefc).max()


def name_to_ids(model: mujoco.MjModel, obj: mujoco.mjtObj, names: Sequence[str]) -> list[int]:
    """Ids of named MuJoCo objects, with an error listing what exists when a name is wrong."""
    ids = []
    for name in names:
        i = mujoco.mj_name2id(model, obj, name)
        if i < 0:
            kind = str(obj).split(".")[-1]
            n = {mujoco.mjtObj.mjOBJ_BODY: model.nbody, mujoco.mjtObj.mjOBJ_GEOM: model.ngeom,
                 mujoco.mjtObj.mjOBJ_SITE: model.nsite, mujoco.mjtObj.mjOBJ_JOINT: model.njnt}.get(obj, 0)
            valid = [mujoco.mj_id2name(model, obj, k) for k in range(n)]
            raise KeyError(f"no {kind} named '{name}'; the model has: {valid}")
        ids.append(i)
    return ids

