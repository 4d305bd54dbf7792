"""Training runs end to end on the CPU: PPO iterations, checkpoints, resume, config errors."""

import subprocess
import sys
from pathlib import Path

import pytest
import torch

from robot_rl.config import ConfigError, load_yaml
from robot_rl.training.checkpoints import compose_ppo_checkpoint, inference_checkpoint, latest_checkpoint, resolve_checkpoint
from robot_rl.training.train import resolve_train_cfg, train


def _cfg(tmp_path, *extra):
    return resolve_train_cfg([], ["task=G1-Flat-Baseline", "env.num_envs=4", "agent.max_iterations=2",
                                  "agent.num_steps_per_env=4", "agent.save_interval=1", "device=cpu",
                                  f"log_root={tmp_path}", *extra])


def test_two_ppo_iterations_write_config_and_checkpoints(tmp_path):
    run = train(_cfg(tmp_path))
    assert (run / "config.yaml").is_file()
    saved = load_yaml(run / "config.yaml")
    assert saved["env"]["num_envs"] == 4 and saved["agent"]["max_iterations"] == 2
    # one read-out of the episode statistics per iteration (Episode/count = episodes per iteration)
    assert saved["env"]["episode_log_every"] == saved["agent"]["num_steps_per_env"] == 4
    ckpt = latest_checkpoint(run)
    assert ckpt is not None and ckpt.name == "model_1.pt"
    state = torch.load(ckpt, weights_only=False)
    assert {"actor_state_dict", "critic_state_dict", "optimizer_state_dict", "iter", "infos"} <= set(state)
    assert state["iter"] == 1 and "env_state" in state["infos"]  # resumable: the curriculum state is kept
    assert not list(run.glob(".*.tmp")), "atomic save left a temporary file"


def test_resume_continues_in_the_same_run_to_max_iterations(tmp_path):
    run = train(_cfg(tmp_path))
    resumed = train(_cfg(tmp_path, f"resume={run}", "agent.max_iterations=4"))
    assert resumed == run
    assert latest_checkpoint(run).name == "model_3.pt"
    a = torch.load(run / "model_1.pt", weights_only=False)["iter"]
    b = torch.load(run / "model_3.pt", weights_only=False)["iter"]
    assert (a, b) == (1, 3)


def test_the_time_budget_counts_the_setup_before_learning(tmp_path, monkeypatch):
    """``max_time_s`` is the invocation's budget: a setup (env build, first kernel compile) that spends
    it leaves one saved iteration, where a budget counted from the first iteration would train all."""
    import robot_rl.training.train as train_mod

    clock = {"offset": 0.0}
    monkeypatch.setattr(train_mod, "_clock", lambda: 1000.0 + clock["offset"])
    real_build = train_mod.build_runner

    def slow_build(*args, **kwargs):  # a 100 s setup on the budget's clock
        runner = real_build(*args, **kwargs)
        clock["offset"] += 100.0
        return runner

    monkeypatch.setattr(train_mod, "build_runner", slow_build)
    run = train(_cfg(tmp_path, "agent.max_iterations=3", "max_time_s=60"))
    assert latest_checkpoint(run).name == "model_0.pt"
    run = train(_cfg(tmp_path / "roomy", "agent.max_iterations=3", "max_time_s=160"))  # control
    assert latest_checkpoint(run).name == "model_2.pt"


def test_missing_checkpoint_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no model_<iteration>.pt"):
        resolve_checkpoint(tmp_path)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        resolve_checkpoint(tmp_path / "nope.pt")


def test_unknown_key_and_wrong_type_name_the_valid_keys(tmp_path):
    with pytest.raises(ConfigError, match="num_envs"):
        resolve_train_cfg([], ["env.num_env=4"])
    with pytest.raises(ConfigError, match="agent.max_iterations"):
        resolve_train_cfg([], ["agent.max_iterations=lots"])
    with pytest.raises(ConfigError, match="fixed_step_time"):
        resolve_train_cfg([], ["task=G1-Stones-Teacher", "env.reference.fixed_step_tme=0.4"])
    with pytest.raises(ConfigError, match="unknown task"):
        resolve_train_cfg([], ["task=G1-Nope"])


def test_cpu_run_is_sized_down_unless_told_otherwise():
    cfg = resolve_train_cfg([], ["device=cpu"])
    assert cfg.env.num_envs <= 16 and cfg.agent.max_iterations <= 5
    cfg = resolve_train_cfg([], ["device=cpu", "env.num_envs=32"])
    assert cfg.env.num_envs == 32


def test_cli_reports_config_errors_without_a_traceback():
    out = subprocess.run([sys.executable, "-m", "robot_rl", "train", "env.num_env=4"],
                         capture_output=True, text=True, cwd=Path(__file__).parents[1])
    assert out.returncode == 2
    assert "Did you mean" in out.stderr and "Traceback" not in out.stderr


def test_shipped_yaml_configs_resolve(tmp_path):
    """Every file in configs/ layers cleanly over its task's defaults."""
    root = Path(__file__).parents[1] / "configs"
    for path in sorted(root.glob("*.yaml")):
        layers = [path] if not path.name.startswith("ablation") else [root / "teacher.yaml", path]
        cfg = resolve_train_cfg(layers, ["device=cpu"])
        assert cfg.agent.max_iterations >= 1
    cfg = resolve_train_cfg([root / "teacher.yaml", root / "ablation_fixed_T.yaml"], ["device=cpu"])
    assert cfg.env.reference.fixed_step_time == 0.4
    cfg = resolve_train_cfg([root / "teacher.yaml", root / "ablation_no_momentum.yaml"], ["device=cpu"])
    assert cfg.env.reference.zero_momentum_shaping is True


def test_rollout_storage_pairs_each_action_with_the_observation_it_was_sampled_from(tmp_path):
    """The env's outputs are static buffers the next step overwrites; rsl-rl keeps the observation
    of ``act`` across ``env.step`` and copies it into its storage afterwards. Each stored transition
    must hold the observation before its step and a log-probability that the stored actor
    reproduces (a PPO ratio of 1 before any update)."""
    from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
    from robot_rl.training.train import build_runner

    cfg = _cfg(tmp_path)
    env = ManagerBasedRLEnv(cfg.env, device="cpu")
    runner = build_runner(cfg, env, run_dir=None)
    alg, vec = runner.alg, runner.env
    obs = vec.get_observations()
    seen = []
    with torch.inference_mode():
        for _ in range(3):
            seen.append(obs.clone())
            actions = alg.act(obs)
            obs, rewards, dones, extras = vec.step(actions)
            alg.process_env_step(obs, rewards, dones, extras)
    for k, before in enumerate(seen):
        for group in before.keys():
            assert torch.equal(alg.storage.observations[k][group], before[group]), (k, group)
    # the observations really change from step to step, so the check above can fail
    assert not torch.equal(seen[0]["policy"], seen[2]["policy"])
    with torch.inference_mode():
        alg.actor(alg.storage.observations[1], stochastic_output=True)
        log_prob = alg.actor.get_output_log_prob(alg.storage.actions[1])
    assert torch.allclose(log_prob.view(-1), alg.storage.actions_log_prob[1].view(-1), atol=1e-5)
    env.close()


def test_resume_takes_the_task_and_settings_of_the_run(tmp_path):
    """`robot-rl train resume=<run>` alone continues that run as it was configured (here a task
    other than the default and a non-default rollout length); what is given still overrides."""
    run = train(_cfg(tmp_path, "task=G1-Stones-Baseline"))
    cfg = resolve_train_cfg([], [f"resume={run}", "agent.max_iterations=3", "device=cpu"])
    assert cfg.task == "G1-Stones-Baseline" != resolve_train_cfg([], ["device=cpu"]).task
    assert (cfg.env.num_envs, cfg.agent.num_steps_per_env, cfg.agent.max_iterations) == (4, 4, 3)
    assert cfg.resume == str(run) and cfg.max_time_s is None
    assert train(cfg) == run and latest_checkpoint(run).name == "model_2.pt"


def test_resume_of_a_folder_without_config_says_what_to_do(tmp_path):
    run = train(_cfg(tmp_path))
    (run / "config.yaml").unlink()
    with pytest.raises(ConfigError, match="no config.yaml"):
        resolve_train_cfg([], [f"resume={run}", "device=cpu"])


def test_two_runs_started_in_the_same_second_get_their_own_folders(tmp_path, monkeypatch):
    import time as time_module

    from robot_rl.training.train import make_run_dir
    monkeypatch.setattr(time_module, "strftime", lambda fmt, *a: "2026-01-01_00-00-00")
    first, second = make_run_dir(_cfg(tmp_path)), make_run_dir(_cfg(tmp_path))
    assert first != second and first.is_dir() and second.is_dir()
    assert second.name == first.name + "_1"


def test_a_frozen_actor_normaliser_keeps_the_statistics_it_was_loaded_with(tmp_path):
    """agent.actor.freeze_normalizer (the finetune's setting): the actor's input statistics stay
    those of the init checkpoint while the critic's go on learning; unfrozen, both move."""
    first = train(_cfg(tmp_path / "a"))
    init = torch.load(latest_checkpoint(first), weights_only=False)
    runs = {flag: train(_cfg(tmp_path / flag, f"init_checkpoint={latest_checkpoint(first)}",
                             f"agent.actor.freeze_normalizer={flag}")) for flag in ("true", "false")}
    after = {flag: torch.load(latest_checkpoint(run), weights_only=False) for flag, run in runs.items()}
    key = "obs_normalizer._mean"
    assert torch.equal(after["true"]["actor_state_dict"][key], init["actor_state_dict"][key])
    assert after["true"]["actor_state_dict"]["obs_normalizer.count"] == init["actor_state_dict"]["obs_normalizer.count"]
    assert not torch.equal(after["true"]["critic_state_dict"][key], init["critic_state_dict"][key])
    assert not torch.equal(after["false"]["actor_state_dict"][key], init["actor_state_dict"][key])


def test_a_composed_start_state_trains_with_one_runs_actor_and_the_others_critic(tmp_path):
    """compose_ppo_checkpoint: a shipped (actor-only) policy plus a sibling run's critic is a
    start state that init_checkpoint loads strictly; the first update starts from exactly those
    weights (the actor normaliser is frozen, so its statistics are the actor run's)."""
    runs = {seed: train(_cfg(tmp_path / f"s{seed}", f"seed={seed}")) for seed in (1, 2)}
    states = {seed: torch.load(latest_checkpoint(run), weights_only=False) for seed, run in runs.items()}
    shipped = tmp_path / "shipped.pt"
    torch.save(inference_checkpoint(states[1]), shipped)
    with pytest.raises(ValueError, match="no critic_state_dict"):
        compose_ppo_checkpoint(shipped, shipped, tmp_path / "bad.pt")
    with pytest.raises(FileNotFoundError):
        compose_ppo_checkpoint(tmp_path / "missing.pt", latest_checkpoint(runs[2]), tmp_path / "bad.pt")
    start = torch.load(compose_ppo_checkpoint(shipped, latest_checkpoint(runs[2]), tmp_path / "start.pt"),
                       weights_only=False)
    assert start["iter"] == 0 and start["infos"] is None
    for role, seed in (("actor", 1), ("critic", 2)):
        for k, v in states[seed][f"{role}_state_dict"].items():
            assert torch.equal(start[f"{role}_state_dict"][k], v), (role, k)
    assert not torch.equal(start["critic_state_dict"]["mlp.0.weight"], states[1]["critic_state_dict"]["mlp.0.weight"])
    run = train(_cfg(tmp_path / "c", f"init_checkpoint={tmp_path / 'start.pt'}", "agent.actor.freeze_normalizer=true"))
    after = torch.load(latest_checkpoint(run), weights_only=False)["actor_state_dict"]
    assert torch.equal(after["obs_normalizer._mean"], states[1]["actor_state_dict"]["obs_normalizer._mean"])


def test_the_all_levels_continuation_draws_random_levels_at_full_noise():
    root = Path(__file__).parents[1] / "configs"
    cfg = resolve_train_cfg([root / "finetune.yaml", root / "finetune_all_levels.yaml"], ["device=cpu"])
    assert cfg.env.levels.mode == "random" and cfg.agent.actor.freeze_normalizer
    assert cfg.env.curriculum["policy_noise"].params == {"group": "policy", "ramp_steps": 0}
    assert cfg.env.observations["policy"].enable_noise


def test_the_half_top_continuation_weights_level_nine_like_the_other_nine_together():
    root = Path(__file__).parents[1] / "configs"
    files = [root / "finetune.yaml", root / "finetune_all_levels.yaml", root / "finetune_levels_half_top.yaml"]
    cfg = resolve_train_cfg(files, ["device=cpu"])
    w = cfg.env.levels.random_weights
    assert cfg.env.levels.mode == "random" and len(w) == cfg.env.terrain.max_level + 1
    assert w[-1] == sum(w[:-1]) and len(set(w[:-1])) == 1  # half at the top, the rest uniform


def test_the_finetune_freezes_its_actor_normaliser():
    cfg = resolve_train_cfg([], ["task=G1-Stones-Finetune"])
    assert cfg.agent.actor.freeze_normalizer and not cfg.agent.critic.freeze_normalizer


def test_a_resumed_run_keeps_its_terrain_levels(tmp_path, caplog):
    """The checkpoint carries the curriculum's per-world levels; a resume starts from them (and
    builds each world's course at its level) instead of from level 0."""
    import logging

    from robot_rl.envs.manager_based_env import ManagerBasedRLEnv

    stones = ("task=G1-Stones-Teacher", "env.levels.mode=curriculum")
    run = train(_cfg(tmp_path, *stones))
    state = torch.load(latest_checkpoint(run), weights_only=True)["infos"]["env_state"]
    assert state["terrain_curriculum"]["levels"].shape == (4,)
    # as if the run had climbed: levels 3, 1, 4, 2 (streaks 1, 0, 0, 2)
    ckpt = torch.load(run / "model_1.pt", weights_only=False)
    ckpt["infos"]["env_state"]["terrain_curriculum"] = {"levels": torch.tensor([3, 1, 4, 2]),
                                                        "streak": torch.tensor([1, 0, 0, 2])}
    torch.save(ckpt, run / "model_1.pt")
    seen = {}
    load = ManagerBasedRLEnv.load_state_dict

    def spy(self, state):
        load(self, state)
        seen["levels"] = self.terrain.curriculum.levels.clone()
        seen["course_levels"] = self.terrain.table.level.clone()

    ManagerBasedRLEnv.load_state_dict = spy
    try:
        with caplog.at_level(logging.INFO):
            train(_cfg(tmp_path, *stones, f"resume={run}", "agent.max_iterations=3"))
    finally:
        ManagerBasedRLEnv.load_state_dict = load
    assert seen["levels"].tolist() == [3, 1, 4, 2]
    assert seen["course_levels"].tolist() == [3, 1, 4, 2]  # the courses were rebuilt at those levels
    assert "terrain curriculum resumed at mean level 2.50" in caplog.text
    later = torch.load(latest_checkpoint(run), weights_only=True)["infos"]["env_state"]["terrain_curriculum"]
    assert (later["levels"] >= torch.tensor([3, 1, 4, 2])).all()  # levels never go down


def test_an_old_checkpoint_gets_the_logged_levels_back(tmp_path, load_script):
    """scripts/restore_curriculum_levels.py: a checkpoint without env state gets per-world levels
    whose histogram is the Terrain/level_frac_* the run logged at that iteration."""
    restore = load_script("restore_curriculum_levels")
    levels = restore.levels_from_fractions([0.0005, 0.052, 0.459, 0.465, 0.0235], 4096)
    assert levels.numel() == 4096 and torch.bincount(levels).tolist() == [2, 213, 1880, 1905, 96]
    run = train(_cfg(tmp_path, "task=G1-Stones-Teacher", "env.levels.mode=curriculum"))
    ckpt_path = latest_checkpoint(run)
    ckpt = torch.load(ckpt_path, weights_only=False)
    ckpt["infos"] = None  # as written before checkpoints kept the env state
    torch.save(ckpt, ckpt_path)
    from torch.utils.tensorboard import SummaryWriter

    it = torch.load(ckpt_path, weights_only=False)["iter"]
    with SummaryWriter(str(run)) as writer:  # what a run that had climbed would have logged
        for level, frac in enumerate([0.25, 0.5, 0.25, 0.0]):
            writer.add_scalar(f"Terrain/level_frac_{level}", frac, it)
            writer.add_scalar(f"Terrain/level_frac_{level}", 1.0 - frac, it + 1)  # a later iteration
    got = restore.restore(ckpt_path, num_envs=8)
    kept = torch.load(ckpt_path, weights_only=True)["infos"]["env_state"]["terrain_curriculum"]
    assert torch.equal(kept["levels"], got) and torch.bincount(got).tolist() == [2, 4, 2]
    with pytest.raises(SystemExit, match="already keeps"):
        restore.restore(ckpt_path, num_envs=8)
