"""One training run: resolve the config, build the env and the rsl-rl runner, learn, checkpoint.

Run folders are ``<log_root>/<experiment>/<YYYY-mm-dd_HH-MM-SS>[_<run_name>]/`` and hold the resolved
``config.yaml``, tensorboard events and ``model_<it>.pt`` checkpoints (written atomically).
``resume=<run folder or checkpoint>`` continues a run in its own folder up to ``agent.max_iterations``.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import torch

from robot_rl.config import (ConfigError, apply_overrides, from_dict, load_yaml, merge, parse_yaml_value,
                             save_yaml, to_dict)
from robot_rl.envs.manager_based_env import EnvCfg, ManagerBasedRLEnv
from robot_rl.envs.tasks import agent_cfg_factory, task_cfg_factory, task_names
from robot_rl.envs.vecenv import RslRlVecEnv
from robot_rl.sim import resolve_device
from robot_rl.training.agent_cfg import AgentCfg, resolve_auto_flags, to_rsl_rl
from robot_rl.training.checkpoints import resolve_checkpoint
from robot_rl.training.distributed import configure_for_rank
from robot_rl.training.rsl_rl_version import set_next_iteration
from robot_rl.training.runners import ENV_STATE_KEY, BCRunner, PPORunner
from robot_rl.training.sampling import make_sampling_host_free

log = logging.getLogger(__name__)

CPU_NUM_ENVS = 8
"""Worlds used on a CPU-only machine when ``env.num_envs`` is not set explicitly."""
CPU_MAX_ITERATIONS = 3
"""Iterations on a CPU-only machine when ``agent.max_iterations`` is not set explicitly."""


@dataclass
class TrainCfg:
    """A training run: which task, on which device, where to log, and the env and agent settings."""

    task: str = "G1-Flat-Baseline"
    """Registered task name (see ``robot-rl list``)."""

    device: str = "auto"
    """'auto' (GPU if present, else CPU), 'cpu' or 'cuda:<i>'."""

    seed: int = 42
    """Seed of torch, the env and the runner."""

    log_root: str = "logs"
    """Folder that holds one sub-folder per experiment."""

    run_name: str = ""
    """Suffix of the run folder name."""

    resume: str | None = None
    """Run folder or checkpoint to continue from (in that run's folder)."""

    init_checkpoint: str | None = None
    """Checkpoint whose weights start a new run (no optimiser state, iteration 0)."""

    max_time_s: float | None = None
    """Wall-clock budget [s] of this invocation, counted from the call of ``train`` so that it
    covers the env build and warp's first kernel compile (~76 s on a fresh GPU machine) as well as
    learning: learning stops after the iteration that spends it, a checkpoint is written and
    ``resume=<run folder>`` continues. None: run to ``agent.max_iterations``."""

    env: EnvCfg = field(default_factory=EnvCfg)
    """Environment settings (defaults come from the task)."""

    agent: AgentCfg = field(default_factory=AgentCfg)
    """Runner settings (defaults come from the task)."""


def _task_from(yaml_layers: list[dict], overrides: list[str]) -> str:
    task = TrainCfg.task
    for layer in yaml_layers:
        task = layer.get("task", task)
    for o in overrides:
        if o.startswith("task="):
            task = o.split("=", 1)[1]
    if task not in task_names():
        raise ConfigError(f"unknown task '{task}'; tasks: {task_names()}")
    return task


def resolve_train_cfg(yaml_paths: list[str | Path] = (), overrides: list[str] = ()) -> TrainCfg:
    """Task defaults, then each yaml file, then ``key=value`` overrides; validated.

    With ``resume=<run>`` the run's own ``config.yaml`` comes first (its task, env and agent settings),
    so a run continues as it was started; what is given here still overrides it.
    On a CPU-only machine ``env.num_envs`` and ``agent.max_iterations`` shrink to a miniature run
    unless the yaml files, the resumed run or overrides set them.
    """
    overrides = list(overrides)
    layers = [load_yaml(p) for p in yaml_paths]
    resume = next((parse_yaml_value(o.split("=", 1)[1]) for o in reversed(overrides) if o.startswith("resume=")),
                  None)
    if resume is not None:
        layers.insert(0, _run_layer(str(resume)))
    task = _task_from(layers, overrides)
    base = {"task": task, "env": to_dict(task_cfg_factory(task)()), "agent": to_dict(agent_cfg_factory(task)())}
    for layer in layers:
        base = merge(base, layer)
    cfg = from_dict(TrainCfg, apply_overrides(base, overrides, cls=TrainCfg))
    explicit = {o.split("=", 1)[0] for o in overrides} | _flat_keys(layers)
    if resolve_device(cfg.device) == "cpu":
        if "env.num_envs" not in explicit:
            cfg.env.num_envs = CPU_NUM_ENVS
        if "agent.max_iterations" not in explicit:
            cfg.agent.max_iterations = CPU_MAX_ITERATIONS
    return cfg


PER_INVOCATION_KEYS = ("resume", "init_checkpoint", "max_time_s", "device")
"""Keys of a run's saved config that belong to the invocation that wrote it, not to the run."""


def _run_layer(resume: str) -> dict:
    """The resumed run's saved config, less the per-invocation keys."""
    run_dir = resolve_checkpoint(resume).parent
    path = run_dir / "config.yaml"
    if not path.is_file():
        raise ConfigError(f"resume={resume}: {run_dir} has no config.yaml to continue from; "
                          "pass task=... (and the run's settings) explicitly")
    layer = load_yaml(path)
    for key in PER_INVOCATION_KEYS:
        layer.pop(key, None)
    return layer


def _flat_keys(layers: list[dict]) -> set[str]:
    keys: set[str] = set()

    def walk(d: dict, prefix: str) -> None:
        for k, v in d.items():
            keys.add(prefix + k)
            if isinstance(v, dict):
                walk(v, prefix + k + ".")

    for layer in layers:
        walk(layer, "")
    return keys


def make_run_dir(cfg: TrainCfg) -> Path:
    if cfg.resume:
        ckpt = resolve_checkpoint(cfg.resume)
        return ckpt.parent
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S")
    name = stamp + (f"_{cfg.run_name}" if cfg.run_name else "")
    parent = Path(cfg.log_root) / (cfg.agent.experiment_name or cfg.task)
    parent.mkdir(parents=True, exist_ok=True)
    # a second run started within the same second (a pipeline stage restarted at once) gets a
    # numbered sibling; mkdir without exist_ok is the atomic claim of the name
    for attempt in range(1000):
        run_dir = parent / (name if attempt == 0 else f"{name}_{attempt}")
        try:
            run_dir.mkdir()
            return run_dir
        except FileExistsError:
            continue
    raise FileExistsError(f"{parent}: no free run folder name for {name}")


def build_runner(cfg: TrainCfg, env: ManagerBasedRLEnv, run_dir: Path | None):
    if env.device.type == "cuda":
        torch.backends.cuda.matmul.allow_tf32 = cfg.agent.tf32_matmul
        torch.backends.cudnn.allow_tf32 = cfg.agent.tf32_matmul
    vec = RslRlVecEnv(env)
    # auto switches (None) decided for this device; WORLD_SIZE is what torchrun and rsl-rl read
    agent = resolve_auto_flags(cfg.agent, str(env.device), int(os.environ.get("WORLD_SIZE", "1")))
    rsl_cfg = to_rsl_rl(agent)
    rsl_cfg["seed"] = cfg.seed
    runner_cls = PPORunner if cfg.agent.runner == "ppo" else BCRunner
    runner = runner_cls(vec, rsl_cfg, log_dir=str(run_dir) if run_dir else None, device=str(env.device))
    if cfg.agent.runner == "ppo":  # rsl-rl's PPO too (multi-GPU runs): no host read per action sample
        make_sampling_host_free(runner.alg.actor)
    return runner


def freeze_loaded_normalizers(runner, agent: AgentCfg) -> None:
    """Stop the input normalisers of the models whose ``PolicyCfg.freeze_normalizer`` is set from
    learning further: rsl-rl's ``EmpiricalNormalization`` learns only while its sample count is
    below ``until``, so ``until`` becomes the count the loaded weights came with."""
    models = {"actor": agent.actor, "critic": agent.critic}
    for name, pcfg in models.items():
        if not pcfg.freeze_normalizer:
            continue
        model = getattr(runner.alg, name if agent.runner == "ppo" else {"actor": "student", "critic": "teacher"}[name])
        norm = getattr(model, "obs_normalizer", None)
        if norm is None or not hasattr(norm, "until"):
            raise ConfigError(f"agent.{name}.freeze_normalizer=true needs agent.{name}.obs_normalization=true")
        norm.until = int(norm.count)
        if norm.until == 0:
            log.warning("agent.%s.freeze_normalizer: the loaded model has no input statistics (no "
                        "init_checkpoint?); its inputs stay unnormalised", name)
        log.info("%s input normaliser frozen at %d samples", name, norm.until)


def train(cfg: TrainCfg, on_run_dir=None) -> Path | None:
    """Run (or continue) one training run; returns the run folder (None on ranks other than 0).

    ``on_run_dir(path)`` is called as soon as the run folder exists (the pipeline records it so
    that a run killed mid-way can be resumed).
    """
    invoked = _clock()  # max_time_s counts from here, setup included
    ranks = configure_for_rank(cfg)
    if ranks.distributed:
        torch.cuda.set_device(ranks.local_rank)
    torch.manual_seed(cfg.seed)
    cfg.env.seed = cfg.seed
    if cfg.env.episode_log_every is None:  # one read-out of the episode statistics per iteration
        cfg.env.episode_log_every = cfg.agent.num_steps_per_env
    run_dir = make_run_dir(cfg) if ranks.is_main else None
    if run_dir is not None:
        if on_run_dir is not None:
            on_run_dir(run_dir)
        save_yaml(cfg, run_dir / ("config.yaml" if not cfg.resume else "config_resume.yaml"))
        logging.getLogger().addHandler(_file_handler(run_dir / "train.log"))
        log.info("run folder %s", run_dir)

    env = ManagerBasedRLEnv(cfg.env, device=cfg.device)
    runner = build_runner(cfg, env, run_dir)
    start_it = 0
    if cfg.resume:
        ckpt = resolve_checkpoint(cfg.resume)  # every rank loads the same checkpoint
        infos = runner.load(str(ckpt), map_location=str(env.device))
        if isinstance(infos, dict) and ENV_STATE_KEY in infos:
            env.load_state_dict(infos[ENV_STATE_KEY])  # the terrain levels the run had reached
            log.info("terrain curriculum resumed at mean level %.2f",
                     float(env.terrain.curriculum.levels.float().mean()))
        else:
            log.warning("%s keeps no env state (written before checkpoints did): the terrain curriculum "
                        "starts again from its initial level", ckpt)
        start_it = runner.current_learning_iteration + 1  # the checkpoint's iteration was complete
        set_next_iteration(runner, start_it)
        # step-driven curricula (the finetune's noise ramp) go on where the run stopped
        env.common_step_counter = start_it * cfg.agent.num_steps_per_env
        env.curriculum_manager.update()
        log.info("resumed from %s at iteration %d", ckpt, start_it)
    elif cfg.init_checkpoint:
        ckpt = resolve_checkpoint(cfg.init_checkpoint)
        # PPO: actor and critic weights (no optimiser state). Distillation: rsl-rl recognises a PPO
        # checkpoint and loads its actor as the teacher.
        load_cfg = {"actor": True, "critic": True} if cfg.agent.runner == "ppo" else None
        runner.load(str(ckpt), load_cfg=load_cfg, strict=True, map_location=str(env.device))
        set_next_iteration(runner, 0)  # a new run from loaded weights: iteration 0, not the checkpoint's
        log.info("initialised weights from %s", ckpt)
    freeze_loaded_normalizers(runner, cfg.agent)
    remaining = cfg.agent.max_iterations - start_it
    if remaining <= 0:
        log.info("nothing to do: run already at %d of %d iterations", start_it, cfg.agent.max_iterations)
        return run_dir
    t0 = time.time()
    if cfg.max_time_s is not None:
        setup_s = _clock() - invoked
        log.info("setup (env build, kernel compile, checkpoint load) took %.1f s of the %.0f s budget",
                 setup_s, cfg.max_time_s)
        _stop_after(runner, invoked + cfg.max_time_s, distributed=ranks.distributed)
    try:
        runner.learn(remaining, init_at_random_ep_len=cfg.agent.init_at_random_ep_len and not cfg.resume)
    except TimeBudgetSpent:
        if run_dir is not None:
            runner.save(str(run_dir / f"model_{runner.current_learning_iteration}.pt"))
        runner.logger.stop_logging_writer()
        log.info("time budget of %.0f s spent after iteration %d of %d; resume=%s continues",
                 cfg.max_time_s, runner.current_learning_iteration, cfg.agent.max_iterations, run_dir)
    writer = getattr(runner.logger, "writer", None)
    if writer is not None and hasattr(writer, "flush"):
        writer.flush()  # the pipeline's completion gate reads the events back in this process
    dt = time.time() - t0
    done = runner.current_learning_iteration - start_it + 1
    steps = done * cfg.agent.num_steps_per_env * env.num_envs
    log.info("trained %d iterations in %.1f s (%.0f env steps/s) -> %s", done, dt, steps / dt, run_dir)
    env.close()
    return run_dir


class TimeBudgetSpent(Exception):
    """Raised inside the learning loop, after an iteration is logged, when ``max_time_s`` is spent."""


def _clock() -> float:
    """Monotonic seconds; one name for the budget's clock (tests move it forward)."""
    return time.monotonic()


def _stop_after(runner, deadline: float, distributed: bool) -> None:
    """Make the runner stop after the first iteration that ends past ``deadline`` (``_clock`` seconds).

    A deadline already past when learning starts still lets one iteration run and be saved.

    The check sits after rsl-rl's per-iteration log call, so the iteration's update and log are
    complete and ``current_learning_iteration`` names it. Under torchrun the ranks agree (max of
    their flags) so that none is left waiting in a collective.
    """
    log_iteration = runner.logger.log

    def log_then_check(*args, **kwargs):
        log_iteration(*args, **kwargs)
        spent = _clock() >= deadline
        if distributed:
            flag = torch.tensor([float(spent)], device=runner.device)
            torch.distributed.all_reduce(flag, op=torch.distributed.ReduceOp.MAX)
            spent = bool(flag.item())
        if spent:
            raise TimeBudgetSpent

    runner.logger.log = log_then_check


def _file_handler(path: Path) -> logging.Handler:
    h = logging.FileHandler(path)
    h.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    return h


def load_run_cfg(run_dir: str | os.PathLike) -> TrainCfg:
    """The resolved config a run folder was started with."""
    return from_dict(TrainCfg, load_yaml(Path(run_dir) / "config.yaml"))
