"""Typed rsl-rl runner configurations (converted to the plain dicts rsl-rl expects)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal


@dataclass
class PolicyCfg:
    """An MLP model (actor, critic, student or teacher)."""

    hidden_dims: tuple[int, ...] = (512, 256, 128)
    """Hidden layer widths (numbers page: 512-256-128)."""

    activation: str = "elu"
    """Activation function name understood by rsl-rl."""

    obs_normalization: bool = True
    """Running mean/std normalisation of the model's inputs."""

    freeze_normalizer: bool = False
    """Keep the input statistics the model was loaded with (init or resumed checkpoint) instead of
    updating them from new rollouts. The finetune sets it for its actor: the distilled student's
    statistics come from the distillation's rollouts (last-action std ~20), and updating them from
    4096 worlds' PPO rollouts replaces them within ~60 iterations, rescaling the student's inputs
    up to 20x outside PPO's trust region (the H100 finetune of the sixth session diverged so)."""

    init_std: float | None = 1.0
    """Initial action std of a Gaussian output; None for deterministic models (critic)."""


@dataclass
class PPOCfg:
    """PPO hyperparameters (numbers page, teacher column by default)."""

    num_learning_epochs: int = 5
    """Passes over the rollout per iteration."""
    num_mini_batches: int = 4
    """Mini-batches per pass."""
    clip_param: float = 0.2
    """PPO ratio clip (teacher 0.2, finetune 0.1)."""
    gamma: float = 0.99
    """Discount factor."""
    lam: float = 0.95
    """GAE lambda."""
    value_loss_coef: float = 1.0
    """Weight of the value loss."""
    entropy_coef: float = 0.008
    """Entropy bonus (teacher 0.008, finetune 0.003)."""
    learning_rate: float = 1e-3
    """Adam learning rate (teacher 1e-3, finetune 1e-4); adapted by the KL schedule."""
    max_grad_norm: float = 1.0
    """Gradient norm clip."""
    use_clipped_value_loss: bool = True
    """Clip the value update like the policy ratio."""
    schedule: Literal["adaptive", "fixed"] = "adaptive"
    """Learning-rate schedule; 'adaptive' keeps the KL near ``desired_kl``."""
    desired_kl: float = 0.01
    """Target KL divergence of the adaptive schedule."""


@dataclass
class DistillationCfg:
    """Behaviour-cloning hyperparameters (numbers page, distillation column)."""

    num_learning_epochs: int = 10
    """Passes over the collected data per iteration."""
    gradient_length: int = 2
    """Steps accumulated per gradient update."""
    learning_rate: float = 5e-4
    """Adam learning rate."""
    max_grad_norm: float = 2.0
    """Gradient norm clip."""
    loss_type: Literal["mse", "huber"] = "huber"
    """Behaviour-cloning loss between student and teacher actions."""


@dataclass
class AgentCfg:
    """One training stage's runner settings."""

    runner: Literal["ppo", "distillation"] = "ppo"
    """rsl-rl runner: OnPolicyRunner (PPO) or DistillationRunner."""

    max_iterations: int = 2000
    """Learning iterations of this run."""

    num_steps_per_env: int = 24
    """Rollout length per iteration (numbers page: 24 for PPO, 120 for distillation)."""

    save_interval: int = 100
    """Checkpoint every this many iterations (and always at the end)."""

    experiment_name: str = ""
    """Folder under the log root; empty uses the task name."""

    obs_groups: dict[str, list[str]] = field(default_factory=lambda: {"actor": ["policy"], "critic": ["critic"]})
    """Which env observation groups feed which model (rsl-rl obs_groups)."""

    actor: PolicyCfg = field(default_factory=PolicyCfg)
    """Actor (PPO) or student (distillation)."""

    critic: PolicyCfg = field(default_factory=lambda: PolicyCfg(init_std=None))
    """Critic (PPO) or teacher (distillation; then init_std is the teacher's)."""

    ppo: PPOCfg = field(default_factory=PPOCfg)
    """PPO settings (runner='ppo')."""

    distillation: DistillationCfg = field(default_factory=DistillationCfg)
    """Distillation settings (runner='distillation')."""

    torch_compile_mode: str | None = None
    """rsl-rl's torch.compile mode for the update (e.g. 'max-autotune-no-cudagraphs'); None is eager."""

    init_at_random_ep_len: bool = False
    """Start episodes at random lengths (spreads resets over time)."""

    tf32_matmul: bool = True
    """On CUDA, let float32 matrix products use TF32 tensor cores (``torch.backends.cuda.matmul.
    allow_tf32``): the policy, critic and update, and, the flag being process-wide, the env's few
    matmuls (10-bit mantissa products, float32 sums). Measured on an H100 at 4096 envs (fifth
    session, docs/benchmarks.md): with the graphed update 321 k -> 347 k env steps/s; alone, no
    gain. The session-5 teacher trained 1770 of its iterations with it. No effect on the CPU."""

    graphed_update: bool | None = None
    """Run each step of the learner's update as one replayed CUDA graph: PPO's minibatch step
    (``robot_rl.training.graphed_ppo.GraphedPPO``: rsl-rl's losses and learning-rate rule) or
    distillation's gradient step (``robot_rl.training.graphed_distillation.GraphedDistillation``:
    rsl-rl's loss), with no host reads inside the update; eager and identical on the CPU. None
    (auto): on for one CUDA device, off on the CPU and for multi-GPU runs (which neither supports).
    Measured for PPO on an H100 at 4096 envs: update 0.133 -> 0.041 s, iteration 279 k -> 321 k env
    steps/s, weights within 3e-6 of rsl-rl's update (``scripts/gpu_check.py``); distillation (sixth
    session): iteration 2.70 -> 1.42 s, weights within 6e-7."""

    graphed_act: bool | None = None
    """With ``graphed_update`` (GraphedPPO): also run the rollout's policy and value inference
    (rsl-rl's ``PPO.act``: actor, action sample, critic, log-prob) as one replayed CUDA graph. None
    (auto): on wherever ``graphed_update`` is. Measured on an H100 at 4096 envs (eighth session,
    docs/benchmarks.md): ``act`` 8.0 -> 4.6 ms per iteration, 405 k -> 409 k env steps/s; equal to
    rsl-rl's ``act`` in values and distribution (``scripts/gpu_check.py``); the finetune trained
    812 iterations with it. Eager, and identical to rsl-rl's, on the CPU."""


def resolve_auto_flags(cfg: AgentCfg, device: str, world_size: int = 1) -> AgentCfg:
    """``cfg`` with its auto (None) switches decided for a run on ``device`` over ``world_size``
    processes: ``graphed_update`` on for a single process on CUDA."""
    if cfg.graphed_update is not None:
        return cfg
    on = str(device).startswith("cuda") and world_size == 1
    return replace(cfg, graphed_update=on)


def _model_dict(cfg: PolicyCfg, stochastic: bool) -> dict:
    out = {
        "class_name": "rsl_rl.models.MLPModel",
        "hidden_dims": list(cfg.hidden_dims),
        "activation": cfg.activation,
        "obs_normalization": cfg.obs_normalization,
    }
    if stochastic and cfg.init_std is not None:
        out["distribution_cfg"] = {"class_name": "rsl_rl.modules.GaussianDistribution", "init_std": cfg.init_std,
                                   "std_type": "scalar"}
    return out


def to_rsl_rl(cfg: AgentCfg) -> dict:
    """The plain-dict configuration that rsl-rl's runners take."""
    base = {
        "num_steps_per_env": cfg.num_steps_per_env,
        "save_interval": cfg.save_interval,
        "obs_groups": {k: list(v) for k, v in cfg.obs_groups.items()},
        "logger": "tensorboard",
        "check_for_nan": False,  # the env resets non-finite worlds itself; this check syncs every step
        "torch_compile_mode": cfg.torch_compile_mode,
    }
    if cfg.runner == "ppo":
        ppo = dict(vars(cfg.ppo))
        algorithm = "robot_rl.training.graphed_ppo:GraphedPPO" if cfg.graphed_update else "rsl_rl.algorithms.PPO"
        base["algorithm"] = {"class_name": algorithm, **ppo}
        if cfg.graphed_update:
            base["algorithm"]["graphed_act"] = cfg.graphed_act is not False  # None: with the update
        elif cfg.graphed_act:
            raise ValueError("agent.graphed_act=true needs agent.graphed_update (GraphedPPO); "
                             "set agent.graphed_update=true or drop agent.graphed_act")
        base["actor"] = _model_dict(cfg.actor, stochastic=True)
        base["critic"] = _model_dict(cfg.critic, stochastic=False)
    else:
        algorithm = ("robot_rl.training.graphed_distillation:GraphedDistillation" if cfg.graphed_update
                     else "rsl_rl.algorithms.Distillation")
        base["algorithm"] = {"class_name": algorithm, **vars(cfg.distillation)}
        base["student"] = _model_dict(cfg.actor, stochastic=True)
        base["teacher"] = _model_dict(cfg.critic, stochastic=True)
    return base
