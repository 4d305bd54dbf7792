"""robot-rl evaluate: exact-difficulty courses, first-episode success counting, Table I files, plots."""

import csv
import json

import pytest
import torch

from robot_rl.cli import main as cli_main
from robot_rl.config import ConfigError
from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
from robot_rl.envs.tasks import task_cfg_factory
from robot_rl.terrains import CourseTable, TerrainConfig, TerrainType
from robot_rl.tools.evaluate import (
    CaseResult,
    EvalCase,
    default_cases,
    evaluate,
    plot_tracking,
    pool_results,
    run_first_episodes,
    wilson_interval,
)
from robot_rl.tools.loading import evaluation_env_cfg, load_policy
from robot_rl.tools.reference_view import reference_signals
from robot_rl.training.train import resolve_train_cfg, train

ROWS = ["Flat (mid)", "Flat (high)", "Height-varying (mid)", "Height-varying (high)",
        "Stairs up (mid)", "Stairs up (high)", "Stairs down (mid)", "Stairs down (high)"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A freshly initialised checkpoint: one PPO iteration of G1-Flat-Baseline on 4 worlds."""
    root = tmp_path_factory.mktemp("runs")
    return train(resolve_train_cfg([], ["task=G1-Flat-Baseline", "env.num_envs=4", "agent.max_iterations=1",
                                        "agent.num_steps_per_env=4", "device=cpu", f"log_root={root}"]))


def test_course_generation_at_an_exact_difficulty():
    cfg = TerrainConfig()
    table = CourseTable(cfg, 64)
    gen = torch.Generator().manual_seed(0)
    for d in (0.5, 1.0):
        table.generate(None, 9, torch.full((64,), int(TerrainType.HEIGHT_STONES)), gen, difficulty=d)
        assert torch.all(table.difficulty == d)
        x = table.footholds_w[:, : cfg.num_stones + 1, 0]
        spacing = x[:, 1:] - x[:, :-1]
        assert spacing.min() >= cfg.spacing_min - 1e-5
        assert spacing.max() <= cfg.spacing_min + cfg.spacing_range * d + 1e-5
        dz = table.footholds_w[:, 1: cfg.num_stones + 1, 2].diff(dim=1)
        assert dz.abs().max() <= cfg.height_step_range * d + 1e-5
        assert dz.abs().max() > 0.5 * cfg.height_step_range * d  # the full range is used
    # without the override the level's random d in [l/10, (l+1)/10) is kept
    table.generate(None, 3, None, gen)
    assert torch.all((table.difficulty >= 0.3) & (table.difficulty < 0.4))


def test_evaluation_env_is_fixed_noise_free_and_push_free():
    base = task_cfg_factory("G1-Stones-Baseline")()
    assert base.observations["policy"].enable_noise and "push" in base.events
    cfg = evaluation_env_cfg(base, 3, TerrainType.UP_STAIRS, 0.5)
    assert not any(g.enable_noise for g in cfg.observations.values())
    assert all(ev.mode != "interval" for ev in cfg.events.values())
    assert cfg.commands.standing_fraction == 0.0 and cfg.commands.lin_vel_x == (0.6, 0.6)
    env = ManagerBasedRLEnv(cfg, device="cpu")
    table = env.terrain.table
    assert torch.all(table.terrain_type == int(TerrainType.UP_STAIRS)) and torch.all(table.difficulty == 0.5)
    env.step(torch.zeros(3, env.num_actions))
    assert torch.all(table.difficulty == 0.5)  # also for courses drawn on later resets


def test_pushes_kept_on_request_move_the_robot(tmp_path):
    """`--pushes` keeps the run's push event as trained; pushed every control step, the pelvis
    velocities part from a push-free run of the same courses, where two push-free runs agree."""
    import dataclasses

    base = task_cfg_factory("G1-Stones-Baseline")()
    kept = evaluation_env_cfg(base, 2, TerrainType.FLAT_STONES, 0.5, pushes=True, seed=0)
    assert kept.events["push"] == base.events["push"]

    def pelvis_velocity(pushes: bool) -> torch.Tensor:
        cfg = evaluation_env_cfg(base, 2, TerrainType.FLAT_STONES, 0.5, pushes=pushes, seed=0)
        if pushes:
            cfg.events["push"] = dataclasses.replace(cfg.events["push"], interval_range_s=(0.0, 0.0))
        env = ManagerBasedRLEnv(cfg, device="cpu")
        for _ in range(3):
            env.step(torch.zeros(2, env.num_actions))
        return env.robot.root_lin_vel_w.clone()

    still, again, pushed = pelvis_velocity(False), pelvis_velocity(False), pelvis_velocity(True)
    assert torch.equal(still, again)
    assert (pushed - still).abs().max() > 0.05  # U(-0.5, 0.5) m/s in x per push, three pushes


def test_an_evaluation_with_pushes_says_so(run_dir, tmp_path):
    res = evaluate([("a", run_dir)], [EvalCase("flat", "mid", 0.5)], tmp_path, num_envs=2, device="cpu",
                   plots=False, pushes=True, overrides=["env.events.push.interval_range_s=[2,4]"])
    assert json.loads(res["paths"]["json"].read_text())["settings"]["pushes"] is True
    md = res["paths"]["md"].read_text()
    assert "termination; the run's pushes (its interval events), no observation noise" in md
    assert "Overrides of the runs' configs: `env.events.push.interval_range_s=[2,4]`." in md


def test_evaluate_writes_the_table_with_all_rows(run_dir, tmp_path):
    res = evaluate([("baseline", run_dir)], default_cases(), tmp_path / "eval", num_envs=2, device="cpu")
    md = res["paths"]["md"].read_text()
    for row in ROWS:
        assert f"| {row} |" in md
    assert md.splitlines()[0] == "| Terrain | baseline |"
    with open(res["paths"]["csv"]) as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["Terrain", "baseline"] and [r[0] for r in rows[1:]] == ROWS
    data = json.loads(res["paths"]["json"].read_text())
    assert data["rows"] == ROWS and data["columns"] == ["baseline"]
    for detail in data["details"]:
        assert sum(detail["outcomes"].values()) == detail["num_envs"] == 2  # one ending per world
        # success is the completed course as the first ending; a one-iteration policy falls first
        assert detail["success_rate"] == detail["outcomes"].get("course_completed", 0) / 2 == 0.0
        assert detail["successes"] == 0 and set(detail["outcomes"]) - {"time_out"}, detail["outcomes"]
    assert not res["plots"]  # no planner in this task: no tracking plot
    # provenance: which checkpoint and iteration made the column, where the evaluation ran
    prov = data["settings"]["provenance"]["baseline"]
    assert prov["checkpoint"].endswith(".pt") and prov["iteration"] >= 0 and prov["pipeline_stages"] is None
    assert data["settings"]["evaluated_on"]["device"] == "cpu"


def test_each_world_counts_its_first_episode_once(run_dir, tmp_path):
    """A success line behind the spawn: every world completes at its first step, and only that counts."""
    case = EvalCase("flat", "mid", 0.5)
    res = evaluate([("a", run_dir), ("b", run_dir)], [case], tmp_path, num_envs=3, device="cpu",
                   overrides=["env.terrain.num_stones=1", "env.terrain.goal_distance=-1.0"], plots=False)
    for r in res["results"]:
        assert r.success_rate == 1.0 and r.outcomes == {"course_completed": 3} and r.steps <= 25
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["success_rate"] == {"a": {"Flat (mid)": 1.0}, "b": {"Flat (mid)": 1.0}}


def test_wilson_interval_closed_forms():
    z2 = 1.96 ** 2
    # no successes / all successes: one end at the bound, the other at z^2 / (n + z^2) from it
    assert wilson_interval(0, 10) == pytest.approx((0.0, z2 / (10 + z2)))
    assert wilson_interval(10, 10) == pytest.approx((10 / (10 + z2), 1.0))
    # half: symmetric about 1/2, the textbook 0.2366-0.7634 for 5 of 10
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    # Table I's scale: 4092 of 4096 lies within ~0.001 below the rate, and more worlds narrow it
    lo, hi = wilson_interval(4092, 4096)
    assert lo < 4092 / 4096 < hi and 0.997 < lo and hi < 1.0
    lo3, hi3 = wilson_interval(3 * 4092, 3 * 4096)
    assert hi3 - lo3 < hi - lo
    with pytest.raises(ValueError):
        wilson_interval(5, 4)


def _case(label, row, seed, successes, n=4, outcomes=None):
    return CaseResult(label=label, row=row, num_envs=n, successes=successes, success_rate=successes / n,
                      outcomes=outcomes or {"course_completed": successes, "stalled": n - successes},
                      mean_episode_s=1.0, mean_distance_m=1.0, steps=10, wall_s=0.1, seed=seed)


def test_pool_results_sums_the_worlds_of_each_cell_over_seeds():
    results = [_case("a", "Flat (mid)", 0, 4), _case("a", "Flat (mid)", 1, 2), _case("b", "Flat (mid)", 0, 1)]
    a, b = pool_results(results)
    assert (a.label, a.num_envs, a.successes, a.success_rate) == ("a", 8, 6, 0.75)
    assert a.seeds == [0, 1] and a.seed_rates == [1.0, 0.5]
    assert a.outcomes == {"course_completed": 6, "stalled": 2}
    assert a.ci95 == pytest.approx(wilson_interval(6, 8))
    assert (b.num_envs, b.seeds) == (4, [0])


def test_several_seeds_pool_their_worlds_per_cell(run_dir, tmp_path):
    """Every world completes at its first step (success line behind the spawn), on each seed's courses."""
    case = EvalCase("height", "high", 1.0)
    res = evaluate([("a", run_dir)], [case], tmp_path, num_envs=2, device="cpu", seed=[5, 3], plots=False,
                   overrides=["env.terrain.num_stones=1", "env.terrain.goal_distance=-1.0"])
    assert [r.seed for r in res["results"]] == [5, 3]  # in the order given
    (cell,) = res["pooled"]
    assert (cell.num_envs, cell.successes, cell.seeds) == (4, 4, [5, 3])
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["settings"]["seeds"] == [5, 3] and [d["seed"] for d in data["details"]] == [5, 3]
    assert data["pooled"][0]["num_envs"] == 4 and data["ci95"]["a"]["Height-varying (high)"][1] == 1.0
    md = (tmp_path / "table.md").read_text()
    assert "| Height-varying (high) | 1.000 [0.510, 1.000] |" in md  # 4 of 4: Wilson's 4 / (4 + z^2)
    assert "2 seeds of courses pooled: 5, 3" in md and "in the order 5, 3" in md and "| Height-varying (high) | 1.000 / 1.000 |" in md
    with pytest.raises(ConfigError):
        evaluate([("a", run_dir)], [case], tmp_path, num_envs=2, device="cpu", seed=[1, 1])


def test_seeds_draw_other_courses(run_dir):
    loaded = load_policy(run_dir, "cpu")
    footholds = []
    for seed in (0, 1):
        env = ManagerBasedRLEnv(evaluation_env_cfg(loaded.run_cfg.env, 2, TerrainType.HEIGHT_STONES, 1.0,
                                                   seed=seed), device="cpu")
        footholds.append(env.terrain.table.footholds_w.clone())
        env.close()
    assert not torch.allclose(footholds[0], footholds[1])


class _StubReference:
    """Stands in for a reference manager: desired/actual outputs that follow the robot."""

    def __init__(self, env):
        self.env = env
        self.y_act = torch.zeros(env.num_envs, 21)
        self.y_des = torch.zeros(env.num_envs, 21)
        self.V = torch.zeros(env.num_envs)

    def update(self):
        self.y_act[:, 0] = self.env.robot.com_pos_w[:, 0] - self.env.robot.foot_pos_w[:, 0, 0]
        self.y_des[:, 0] = self.y_act[:, 0] + 0.05
        self.V.fill_(1.0)

    def reset(self, env_ids):
        pass

    def reset_masked(self, mask):
        pass

    def log(self):
        return {}


def test_tracking_trace_and_plot_from_a_reference(run_dir, tmp_path):
    loaded = load_policy(run_dir, "cpu")
    env = ManagerBasedRLEnv(evaluation_env_cfg(loaded.run_cfg.env, 2, TerrainType.FLAT_STONES, 0.5), device="cpu")
    assert reference_signals(env) is None
    env.reference = _StubReference(env)
    assert set(reference_signals(env)) >= {"y_des", "y_act", "V"}
    out = run_first_episodes(env, loaded.policy, max_steps=30)
    trace = out["trace"]
    assert len(trace["t"]) >= 2 and trace["V"][-1] == 1.0
    assert trace["com_x_des"][-1] == pytest.approx(trace["com_x_act"][-1] + 0.05, abs=1e-6)
    png = plot_tracking(trace, "stub", tmp_path / "tracking.png")
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_before_step_sees_each_world_last_state_before_its_ending(run_dir):
    """The hook's ``where(finished, kept, current)`` pelvis x is the one the distance is measured from."""
    loaded = load_policy(run_dir, "cpu")
    env = ManagerBasedRLEnv(evaluation_env_cfg(loaded.run_cfg.env, 3, TerrainType.FLAT_STONES, 0.5,
                                               max_time_s=1.0), device="cpu")
    calls, kept = [], env.robot.root_pos_w[:, 0].clone()

    def before_step(env, finished):
        nonlocal kept
        assert not calls or bool((finished >= calls[-1]).all()), "a finished world came back"
        calls.append(finished.clone())
        kept = torch.where(finished, kept, env.robot.root_pos_w[:, 0])

    out = run_first_episodes(env, loaded.policy, track_env=None, before_step=before_step)
    spawn_x = env.terrain.table.spawn_pos_w[:, 0]
    env.close()
    assert len(calls) == out["steps"] and not bool(calls[0].any())
    torch.testing.assert_close(kept - spawn_x, out["distance_m"])


def test_cli_evaluate(run_dir, tmp_path, capsys):
    rc = cli_main(["evaluate", f"baseline={run_dir}", "--terrains", "height", "--difficulties", "high=1.0",
                   "--num-envs", "2", "--device", "cpu", "--out", str(tmp_path), "--no-plots"])
    assert rc == 0
    assert "| Height-varying (high) |" in capsys.readouterr().out
    assert (tmp_path / "table.csv").is_file()


def test_the_real_reference_manager_exposes_every_signal():
    from robot_rl.envs.tasks import task_cfg_factory
    from robot_rl.tools.reference_view import SIGNALS

    cfg = task_cfg_factory("G1-Stones-Teacher")()
    cfg.num_envs = 2
    env = ManagerBasedRLEnv(cfg, device="cpu")
    env.step(torch.zeros(2, env.num_actions))
    assert set(reference_signals(env)) == set(SIGNALS)


def test_an_evaluation_stopped_midway_keeps_the_cases_it_ran(tmp_path, monkeypatch):
    """A device call's deadline stops `robot-rl evaluate` between cases (the forty-seventh session's
    1024-world check lost all four finished cases that way): the tables are rewritten after every
    case, marked incomplete, and the finished file says complete."""
    import types

    import robot_rl.tools.evaluate as ev

    def fake_case(loaded, case, num_envs, dev, **kw):
        if case.terrain == "height":
            raise KeyboardInterrupt  # what `timeout`'s signal does to the run, in effect
        return CaseResult(label=loaded.label, row=case.row, num_envs=num_envs, successes=num_envs - 1,
                          success_rate=(num_envs - 1) / num_envs, outcomes={}, mean_episode_s=1.0,
                          mean_distance_m=1.0, steps=1, wall_s=0.1, seed=kw["seed"])

    monkeypatch.setattr(ev, "load_policy", lambda path, dev, label, overrides: types.SimpleNamespace(
        label=label, checkpoint=tmp_path / "model_7.pt", iteration=7))
    monkeypatch.setattr(ev, "evaluate_case", fake_case)
    cases = [EvalCase("flat", "mid", 0.5), EvalCase("flat", "high", 1.0), EvalCase("height", "mid", 0.5)]
    with pytest.raises(KeyboardInterrupt):
        evaluate([("a", "x.pt")], cases, tmp_path / "out", num_envs=4, device="cpu", plots=False)
    data = json.loads((tmp_path / "out" / "results.json").read_text())
    assert data["success_rate"] == {"a": {"Flat (mid)": 0.75, "Flat (high)": 0.75}}
    assert (data["settings"]["complete"], data["settings"]["runs_done"], data["settings"]["runs_total"]) == (False, 2, 3)
    md = (tmp_path / "out" / "table.md").read_text()
    assert "| Height-varying (mid) | - |" in md and "Partial: 2 of 3 case runs done" in md
    evaluate([("a", "x.pt")], cases[:2], tmp_path / "out", num_envs=4, device="cpu", plots=False)
    data = json.loads((tmp_path / "out" / "results.json").read_text())
    assert data["settings"]["complete"] is True and "Partial" not in (tmp_path / "out" / "table.md").read_text()
