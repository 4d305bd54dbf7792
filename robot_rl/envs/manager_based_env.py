"""``ManagerBasedRLEnv``: the G1 on per-world stepping-stone courses, driven by managers.

One control step (``step_dt = timestep * decimation``):

    action manager -> ctrl            (scale, offset, clip; zero copy into warp)
    simulation.step()                 (one CUDA graph of ``decimation`` physics steps + kinematics)
    health check                      (overflow / non-finite worlds are reset, counted and logged)
    command + reference managers      (planner advances: y_des, T_s, u_des; CLF V, Vdot)
    termination manager               (terminated vs time-out)
    reward manager                    (weighted terms, per-term episode sums)
    reset of finished worlds          (curriculum level, new course, reset events, robot on its spawn)
    interval events                   (pushes)
    observation manager               (groups: policy / teacher / critic, noise where configured)

Everything stays on the device as ``[num_envs, ...]`` tensors; there are no per-env Python loops.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import mujoco
import torch

from robot_rl.assets import g1
from robot_rl.envs.managers.action_manager import ActionCfg, ActionManager
from robot_rl.envs.managers.command_manager import CommandManager, VelocityCommandCfg
from robot_rl.envs.managers.curriculum_manager import CurriculumManager, CurriculumTermCfg
from robot_rl.envs.managers.episode_stats import EpisodeStats
from robot_rl.envs.managers.event_manager import EventManager, EventTermCfg
from robot_rl.envs.managers.observation_manager import ObservationManager, ObsGroupCfg
from robot_rl.envs.managers.reward_manager import RewardManager, RewardTermCfg
from robot_rl.envs.managers.terrain_manager import LevelCfg, TerrainManager
from robot_rl.envs.managers.termination_manager import TerminationManager, TerminationTermCfg
from robot_rl.envs.robot import Robot
from robot_rl.references.planner import PlannerConfig
from robot_rl.sim import SimConfig, Simulation
from robot_rl.terrains import TerrainConfig, add_stones_to_spec, default_course

log = logging.getLogger(__name__)


@dataclass
class EnvCfg:
    """Everything that defines an environment; tasks are instances of this."""

    num_envs: int = 4096
    """Number of parallel worlds."""

    seed: int = 42
    """Seed of torch's generators used by the env (courses, events, commands)."""

    episode_length_s: float = 40.0
    """Safety time limit [s] (a time-out, bootstrapped). Courses normally end by success or failure:
    the longest course (20 stones at 0.7 m, platforms, 1.2 m past the last stone) takes ~27 s at 0.6 m/s."""

    sim: SimConfig = field(default_factory=SimConfig)
    """Physics settings."""

    robot: g1.G1Config = field(default_factory=g1.G1Config)
    """How the G1 is built."""

    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    """Course generation, curriculum constants and height scan."""

    levels: LevelCfg = field(default_factory=LevelCfg)
    """How terrain levels are chosen on reset (curriculum, random, fixed)."""

    actions: ActionCfg = field(default_factory=ActionCfg)
    """Joint position action settings."""

    commands: VelocityCommandCfg = field(default_factory=VelocityCommandCfg)
    """Velocity command ranges."""

    reference: PlannerConfig | None = None
    """Stepping-planner settings; None runs without the planner (and without CLF rewards)."""

    observations: dict[str, ObsGroupCfg] = field(default_factory=dict)
    """Observation groups by name (e.g. 'policy', 'teacher', 'critic')."""

    rewards: dict[str, RewardTermCfg] = field(default_factory=dict)
    """Reward terms by name."""

    terminations: dict[str, TerminationTermCfg] = field(default_factory=dict)
    """Termination terms by name."""

    events: dict[str, EventTermCfg] = field(default_factory=dict)
    """Startup, reset and interval events by name."""

    curriculum: dict[str, CurriculumTermCfg] = field(default_factory=dict)
    """Settings that change with training progress, by name (e.g. the finetune's observation noise
    ramp); called once per env step. The terrain level curriculum is ``levels``."""

    capture_graphs: bool = True
    """On the GPU, run the fixed-shape parts of a step as captured CUDA graphs (off: eager, for debugging)."""

    masked_resets: bool | None = None
    """Reset finished worlds with fixed-shape masked writes inside a captured graph (no host sync
    per step; episode statistics are then logged every ``episode_log_every`` steps). Off: resets by
    index, eagerly, after one ``nonzero`` per step (needed for 'reset'-mode events). None: on for
    CUDA devices unless the task has 'reset' events (H100, 4096 envs: PPO 124k -> 202k env steps/s,
    docs/benchmarks.md), off on the CPU, where nothing is captured and redrawing every world's
    course each step costs more."""

    episode_log_every: int | None = None
    """With masked resets: steps between two read-outs of the episode statistics. None: the
    training runner's rollout length (``agent.num_steps_per_env``, set by ``train``; 24 for an env
    built alone), so each logged iteration holds one read-out. (Several read-outs of one iteration
    are weighed by their ``Episode/count`` in the training logger; one is also fewer host reads.)"""

    compile_resets: bool = False
    """With masked resets on CUDA: ``torch.compile`` the course arithmetic of the reset graph (97 of
    its 244 ops; the random draws stay eager). Off until measured on the GPU (predicted ~0.25 ms less
    per env step at 4096 envs); same courses as eager (tests/test_compile_reference.py, slow).
    Ignored on the CPU, where inductor's C++ vectoriser miscompiles the function's masked selects."""

    compile_reference: bool | None = None
    """``torch.compile`` the planner's per-step update (about 800 small ops fused into few kernels).
    None: on for CUDA devices, off on the CPU (where compiling costs more than it saves). Measured on
    an H100 at 4096 envs: post-physics section 1.35 -> 0.74 ms; correctness tested on the CPU (slow)."""


def build_scene(cfg: EnvCfg, keyframe_on_spawn: bool = False) -> mujoco.MjModel:
    """Compile the G1 plus the K stone boxes and the floor into one ``MjModel``.

    The keyframe stands the robot at the origin (the environment offsets it onto each world's spawn
    foothold). ``keyframe_on_spawn`` moves it onto the spawn foothold of the course compiled into the
    model (``default_course``) instead, for plain-MuJoCo runs, which never write a course: at the
    origin the robot stands half inside the 1 m start platform (capsules up to 15 cm deep).
    """
    spec = g1.build_g1_spec(cfg.robot)
    add_stones_to_spec(spec, cfg.terrain)
    g1.add_default_keyframe(spec, cfg.robot)
    model = spec.compile()
    if keyframe_on_spawn:
        model.key_qpos[:, 0:3] += default_course(cfg.terrain).spawn_pos_w[0].double().numpy()
    return model


class ManagerBasedRLEnv:
    """Batched RL environment (rsl-rl style: ``step(actions) -> obs, rew, dones, extras``)."""

    def __init__(self, cfg: EnvCfg, device: str | None = None):
        self.cfg = cfg
        self.num_envs = cfg.num_envs
        self.seed = cfg.seed
        torch.manual_seed(cfg.seed)
        self.mj_model = build_scene(cfg)
        self.sim = Simulation(self.mj_model, cfg.num_envs, cfg.sim, device)
        self.device = self.sim.device
        self.step_dt = self.sim.step_dt
        self.physics_dt = cfg.sim.timestep
        self.max_episode_length = int(round(cfg.episode_length_s / self.step_dt))
        self.robot = Robot(self.sim)

        n, dev = self.num_envs, self.device
        self.episode_length_buf = torch.zeros(n, dtype=torch.long, device=dev)
        self.reset_buf = torch.ones(n, dtype=torch.bool, device=dev)
        self.common_step_counter = 0
        self.extras: dict = {}
        self._spawn_offset = torch.tensor((0.0, 0.0, cfg.robot.pelvis_height), device=dev)
        # cumulative counters kept as tensors, so reading them needs no host sync
        self._health_counts = {"overflow": torch.zeros((), device=dev),
                               "nonfinite": torch.zeros((), device=dev)}

        # Order matters: terms may read state owned by earlier managers.
        self.terrain = TerrainManager(cfg.terrain, cfg.levels, self)
        self.command_manager = CommandManager(cfg.commands, self)
        self.action_manager = ActionManager(cfg.actions, self)
        self.reference = None
        if cfg.reference is not None:
            from robot_rl.envs.managers.reference_manager import ReferenceManager

            compile_update = dev.type == "cuda" if cfg.compile_reference is None else cfg.compile_reference
            self.reference = ReferenceManager(cfg.reference, self, compile_update=compile_update)
        self.termination_manager = TerminationManager(cfg.terminations, self)
        self.reward_manager = RewardManager(cfg.rewards, self)
        self.event_manager = EventManager(cfg.events, self)
        self.observation_manager = ObservationManager(cfg.observations, self)
        self.curriculum_manager = CurriculumManager(cfg.curriculum, self)

        self.event_manager.apply("startup")
        self.obs_buf = {k: torch.zeros(n, d, device=dev) for k, d in self.observation_manager.group_dims.items()}
        self.reset()
        self._reward_buf = torch.zeros(n, device=dev)
        self._done_buf = torch.zeros(n, dtype=torch.bool, device=dev)
        self._broken_buf = torch.zeros(n, dtype=torch.bool, device=dev)  # overflow / non-finite / diverged
        self._time_out_buf = torch.zeros(n, dtype=torch.bool, device=dev)
        self._use_graphs = cfg.capture_graphs and dev.type == "cuda"
        self._episode_stats = EpisodeStats(dev)
        self._steps_since_log = 0
        self._episode_log_every = cfg.episode_log_every or 24  # None: set by train, else 24
        # the reset path this env takes (cfg.masked_resets resolved)
        has_reset_events = bool(self.event_manager.terms["reset"])
        self.masked_resets = (dev.type == "cuda" and not has_reset_events) if cfg.masked_resets is None \
            else cfg.masked_resets
        if self.masked_resets and has_reset_events:
            raise ValueError("masked_resets=True cannot run 'reset' events (they take env_ids); "
                             f"move {[t.name for t, _ in self.event_manager.terms['reset']]} to 'startup' "
                             "or set masked_resets=False")
        self._graphs: dict[str, torch.cuda.CUDAGraph | None] = {}  # None: capture failed, run eagerly
        self._warmup: dict[str, int] = {}
        log.info("env ready: %d worlds on %s, obs groups %s, %d actions, dt %.3f s",
                 n, dev, self.observation_manager.group_dims, self.num_actions, self.step_dt)

    # -- properties -----------------------------------------------------------------------------
    @property
    def num_actions(self) -> int:
        return self.action_manager.action_dim

    @property
    def episode_time_s(self) -> torch.Tensor:
        """Time since the episode started [num_envs] s."""
        return self.episode_length_buf.float() * self.step_dt

    # -- stepping -------------------------------------------------------------------------------
    def step(self, action: torch.Tensor):
        """Advance one control step. Returns ``(obs groups, reward [N], done [N] bool, extras)``.

        The fixed-shape parts (health check, planner, terminations, rewards; then interval events
        and observations) run as two captured CUDA graphs on the GPU (``EnvCfg.capture_graphs``);
        the resets of finished worlds, whose count changes every step, run eagerly by index, or as
        a third graph of masked writes with ``EnvCfg.masked_resets`` (the default on the GPU).
        Outputs live in static buffers that the next step overwrites.
        """
        self.action_manager.process(action)
        self.sim.step()
        self.common_step_counter += 1
        self.curriculum_manager.update()  # host-side; writes settings the graphs read in place
        self._run("post_physics", self._post_physics)
        if self.masked_resets:
            return self._finish_step_masked()

        extras = {"time_outs": self._time_out_buf, "log": {}}
        reset_ids = self._done_buf.nonzero(as_tuple=False).squeeze(-1)  # the step's one host sync
        if reset_ids.numel() > 0:
            self.robot.invalidate()
            values = self._episode_values()
            # broken worlds end too, but their state (NaN, or flung kilometres) says nothing of the
            # policy: they are counted in Health/*, not averaged into the episode figures
            ok = ~self._broken_buf[reset_ids]
            n_ok = ok.float().sum()
            if n_ok > 0:  # (this path syncs anyway) no healthy episode ended: nothing to average
                extras["log"].update({k: torch.where(ok, v[reset_ids].float(), 0.0).sum() / n_ok
                                      for k, v in values.items()})
                extras["log"]["Episode/count"] = n_ok  # the logger weighs this step's means by it
            extras["log"].update(self.terrain.log())
            self.reward_manager.reset(reset_ids)
            self._reset_envs(reset_ids, values["Episode/success_rate"][reset_ids])
            self.sim.forward_kinematics()
            self.robot.invalidate()
            self._post_reset(reset_ids)
        self._run("observations", self._observe)
        extras["log"].update(self._monitor_log())
        return self._finish(extras)

    def _monitor_log(self) -> dict[str, torch.Tensor]:
        """Health counters and planner tracking figures (device tensors, no host sync)."""
        out = {"Health/overflow_resets": self._health_counts["overflow"],
               "Health/nonfinite_resets": self._health_counts["nonfinite"]}
        if self.reference is not None:
            out.update(self.reference.log())
        out.update(self.curriculum_manager.log())
        return out

    def _finish(self, extras: dict):
        self.extras = extras
        self.reset_buf = self._done_buf
        return self.obs_buf, self._reward_buf, self._done_buf, extras

    def _finish_step_masked(self):
        """Resets and observations as graphs, with no host sync; logs every few steps."""
        self._run("resets", self._reset_masked)
        self.sim.forward_kinematics()
        self._run("observations", self._observe)
        extras = {"time_outs": self._time_out_buf, "log": {}}
        self._steps_since_log += 1
        if self._steps_since_log >= self._episode_log_every:
            self._steps_since_log = 0
            extras["log"].update(self._episode_stats.emit())
            extras["log"].update(self.terrain.log())
            extras["log"].update(self._monitor_log())
        return self._finish(extras)

    def _reset_masked(self) -> None:
        """What the indexed path (episode log, ``_reset_envs``, ``_post_reset``) does, for the worlds in
        ``_done_buf``, with fixed shapes (graph-capturable). Kinematics are refreshed afterwards."""
        mask = self._done_buf
        values = self._episode_values()
        self._episode_stats.add(mask & ~self._broken_buf, values)  # broken worlds: Health/* only
        self.reward_manager.reset(mask)
        self.terrain.reset_masked(mask, values["Episode/success_rate"])
        self.sim.reset_masked(mask, self._spawn_qpos(self.terrain.table.spawn_pos_w))
        self.episode_length_buf.masked_fill_(mask, 0)
        self.action_manager.reset(mask)
        self.command_manager.reset(mask)
        if self.reference is not None:
            self.reference.reset_masked(mask)
        self.termination_manager.reset(mask)
        self.observation_manager.reset(mask)

    def _post_physics(self) -> None:
        """Everything between physics and resets; fixed shapes, no host sync (graph-capturable)."""
        self.robot.invalidate()
        self.episode_length_buf += 1
        bad, n_overflow, n_nonfinite = self.sim.check_health()
        self._health_counts["overflow"] += n_overflow
        self._health_counts["nonfinite"] += n_nonfinite
        self.command_manager.step(self.step_dt)
        if self.reference is not None:
            self.reference.update()
        terminated = self.termination_manager.compute()
        time_outs = self.termination_manager.time_outs | (self.episode_length_buf >= self.max_episode_length)
        reward = self.reward_manager.compute(self.step_dt)
        # a broken world's reward is meaningless; zero it rather than feed NaNs to PPO
        reward = torch.where(bad | ~torch.isfinite(reward), torch.zeros_like(reward), reward)
        self._reward_buf.copy_(reward)
        self._done_buf.copy_(terminated | time_outs | bad)
        self._broken_buf.copy_(bad)
        self._time_out_buf.copy_(time_outs & ~bad)

    def _observe(self) -> None:
        """Interval events (pushes) and observations into static buffers (graph-capturable)."""
        self.robot.invalidate()
        self.event_manager.apply("interval", dt=self.step_dt)
        for name, value in self.observation_manager.compute().items():
            self.obs_buf[name].copy_(value)

    def _run(self, name: str, fn) -> None:
        """Replay the CUDA graph of section ``fn`` (captured after 3 eager warm-up calls), or call it
        eagerly: on the CPU, with ``capture_graphs`` off, or when the capture failed."""
        if not self._use_graphs:
            fn()
            return
        if name not in self._graphs:
            self._warmup[name] = self._warmup.get(name, 0) + 1
            if self._warmup[name] <= 3:  # cuBLAS handles and allocator pools settle on this stream
                fn()
                return
            self._graphs[name] = self._capture(name, fn)
        graph = self._graphs[name]
        if graph is None:
            fn()
        else:
            graph.replay()  # a capture only records: the first replay runs the captured step

    def _capture(self, name: str, fn) -> torch.cuda.CUDAGraph | None:
        graph = torch.cuda.CUDAGraph()
        try:
            with torch.cuda.graph(graph, stream=torch.cuda.current_stream(self.device)):
                fn()
        except RuntimeError as err:  # an op that cannot be captured: keep this section eager
            log.warning("could not capture section '%s' as a CUDA graph (%s); it runs eagerly", name, err)
            torch.cuda.synchronize(self.device)
            return None
        log.info("captured CUDA graph '%s'", name)
        return graph

    def get_observations(self) -> dict[str, torch.Tensor]:
        return self.obs_buf

    # -- what a checkpoint keeps of the env -----------------------------------------------------

    def state_dict(self) -> dict:
        """The env state a resumed run needs to go on where it stopped: the terrain curriculum's
        per-world levels and streaks. (Step-driven curricula follow ``common_step_counter``, which
        the trainer sets from the iteration.)"""
        return {"terrain_curriculum": self.terrain.curriculum.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        """Continue from ``state_dict()``'s output, then reset every world so that its course is
        one of its loaded level (a resume starts new episodes anyway)."""
        unknown = set(state) - {"terrain_curriculum"}
        if unknown:
            raise ValueError(f"unknown env state entries {sorted(unknown)}; this env keeps 'terrain_curriculum'")
        if "terrain_curriculum" in state:
            gen = torch.Generator().manual_seed(self.seed + 23)
            self.terrain.curriculum.load_state_dict(state["terrain_curriculum"], generator=gen)
        self.reset()

    def reset(self):
        """Reset every world (new courses at their current levels); returns ``(obs groups, extras)``."""
        all_ids = torch.arange(self.num_envs, device=self.device)
        self._reset_envs(all_ids, success=None)
        self.sim.forward_kinematics()
        self.robot.invalidate()
        self._post_reset(all_ids)
        self.reward_manager.reset(all_ids)
        self._observe()
        return self.obs_buf, self.extras

    # -- resets ---------------------------------------------------------------------------------
    def past_goal(self) -> torch.Tensor:
        """Both midsoles beyond the world's success line (last stone + 1.2 m), ``[num_envs]`` bool."""
        return self.robot.foot_pos_w[:, :, 0].min(dim=-1).values >= self.terrain.table.goal_x

    def _episode_values(self) -> dict[str, torch.Tensor]:
        """What is logged of an episode that ends now, for every world (``[num_envs]`` each); both
        reset modes average these over their finished worlds."""
        values = self.reward_manager.episode_rates(self.episode_time_s)
        values.update(self.termination_manager.flags())
        values["Episode/success_rate"] = self.past_goal()
        values["Episode/length_s"] = self.episode_time_s
        values["Episode/distance_m"] = self.robot.root_pos_w[:, 0] - self.terrain.table.spawn_pos_w[:, 0]
        return values

    def _spawn_qpos(self, spawn_pos_w: torch.Tensor) -> torch.Tensor:
        """The keyframe pose (upright, default joints) with the pelvis above ``spawn_pos_w`` [k, 3]."""
        qpos = self.sim.init_qpos.expand(spawn_pos_w.shape[0], -1).clone()
        qpos[:, 0:3] = spawn_pos_w + self._spawn_offset
        return qpos

    def _reset_envs(self, env_ids: torch.Tensor, success: torch.Tensor | None) -> None:
        self.terrain.reset(env_ids, success)
        self.sim.reset(env_ids, qpos=self._spawn_qpos(self.terrain.table.spawn_pos_w[env_ids]))
        self.episode_length_buf[env_ids] = 0
        self.action_manager.reset(env_ids)
        self.command_manager.reset(env_ids)
        self.event_manager.apply("reset", env_ids)

    def _post_reset(self, env_ids: torch.Tensor) -> None:
        """Resets that need the new kinematics (planner initial state, term histories)."""
        if self.reference is not None:
            self.reference.reset(env_ids)
        self.termination_manager.reset(env_ids)
        self.observation_manager.reset(env_ids)

    def close(self) -> None:
        pass
