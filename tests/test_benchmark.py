"""scripts/benchmark.py's learner variants and scripts/device_bench_merge.py's pick, on the CPU."""

from __future__ import annotations

import json

import pytest


@pytest.fixture(scope="module")
def rows(load_script):
    bench = load_script("benchmark")
    return bench.bench_one("G1-Stones-Teacher", 2, steps=1, repeats=1, ppo_iters=1, device="cpu", overrides=[],
                           update_variants=("", "agent.num_steps_per_env=8"))


def test_each_learner_variant_is_measured_on_the_shared_env(rows):
    assert [r["agent_variant"] for r in rows] == ["", "agent.num_steps_per_env=8"]
    # env figures are measured once and shared
    assert rows[0]["env_step_ms"] == rows[1]["env_step_ms"] > 0
    # the variant's own rollout length is what its iteration collected (24 is the teacher's)
    steps_per_iteration = [r["ppo_env_steps_per_s"] * r["ppo_iteration_s"] / r["num_envs"] for r in rows]
    assert steps_per_iteration == pytest.approx([24, 8])
    assert rows[1]["ppo_floor_s"] == pytest.approx(8 * rows[1]["physics_step_ms"] / 1e3 + rows[1]["ppo_update_s"])
    # the logged iteration (a training run's: logger, tensorboard) is timed too, per variant
    assert all(r["ppo_logged_iteration_s"] > 0 for r in rows)
    logged_steps = [r["ppo_logged_env_steps_per_s"] * r["ppo_logged_iteration_s"] / r["num_envs"] for r in rows]
    assert logged_steps == pytest.approx([24, 8])


def test_update_variants_refuse_env_overrides(load_script):
    bench = load_script("benchmark")
    with pytest.raises(ValueError, match="agent"):
        bench.bench_one("G1-Stones-Teacher", 2, 1, 1, 1, "cpu", [], update_variants=("env.num_envs=4",))


def test_merge_labels_rows_and_returns_the_fastest_learner_at_4096(tmp_path, load_script):
    merge = load_script("device_bench_merge")
    base = {"num_envs": 4096, "ppo_env_steps_per_s": 1.0}
    new = {"meta": {"device": "x"}, "results": [
        {**base, "agent_variant": "", "ppo_env_steps_per_s": 200e3},
        {**base, "agent_variant": "agent.tf32_matmul=true", "ppo_env_steps_per_s": 250e3},
        {**base, "num_envs": 8192, "agent_variant": "agent.x=1", "ppo_env_steps_per_s": 400e3},
    ]}
    (tmp_path / "new.json").write_text(json.dumps(new))
    session = tmp_path / "session.json"
    rate, learner = merge.merge("env.a=1", str(tmp_path / "new.json"), str(session))
    assert (rate, learner) == (250e3, "agent.tf32_matmul=true")
    labels = [r["variant"] for r in json.loads(session.read_text())["results"]]
    assert labels == ["env.a=1", "env.a=1 agent.tf32_matmul=true", "env.a=1 agent.x=1"]


def test_a_distillation_task_is_timed_with_its_own_learner(load_script):
    """The student stage: 120 steps per iteration and the (graphed or rsl-rl) distillation update."""
    bench = load_script("benchmark")
    rows = bench.bench_one("G1-Stones-Distill", 2, steps=1, repeats=1, ppo_iters=1, device="cpu",
                           overrides=["agent.num_steps_per_env=6"],
                           update_variants=("", "agent.graphed_update=true"))
    assert all("error" not in r for r in rows), rows
    steps_per_iteration = [r["ppo_env_steps_per_s"] * r["ppo_iteration_s"] / r["num_envs"] for r in rows]
    assert steps_per_iteration == pytest.approx([6, 6])
    assert all(r["ppo_update_s"] > 0 for r in rows)


def test_each_variant_reports_where_its_iteration_went(rows):
    """The section breakdown covers the iteration: one env step per rollout step, every part of the
    env step timed, and the parts add up to their parents (on the CPU, wall time)."""
    # counted by the timed env step itself, not derived from the config's rollout length
    assert [r["sections_ms"]["env_steps"] for r in rows] == [24, 8]
    s = rows[1]["sections_ms"]
    for key in ("act", "process_env_step", "compute_returns", "update", "env_step/physics",
                "env_step/post_physics", "env_step/observations", "env_step/action"):
        assert s[key] > 0, key
    assert s["env_step/rest"] >= 0 and s["vecenv_step/rest"] >= 0 and s["unattributed"] >= 0
    top = s["act"] + s["vecenv_step"] + s["process_env_step"] + s["compute_returns"] + s["update"]
    assert top + s["unattributed"] == pytest.approx(s["total"])
    assert s["total"] <= 1e3 * rows[1]["ppo_iteration_s"] * 3  # one iteration, not several
    assert rows[1]["ppo_vs_floor_in_rollout"] == pytest.approx(
        (s["env_step/physics"] + s["update"]) / s["total"])


def test_section_clock_restores_what_it_wrapped():
    from robot_rl.utils.section_clock import SectionClock

    class Thing:
        def f(self, x):
            return 2 * x

    thing, other = Thing(), Thing()
    other.f = lambda x: 3 * x  # an instance attribute of its own
    clock = SectionClock("cpu")
    clock.wrap(thing, "f", lambda x: f"f{x}")
    clock.wrap(other, "f", "g")
    with clock.timing():
        assert thing.f(1) == 2 and thing.f(2) == 4 and other.f(1) == 3
    assert "f" not in vars(thing) and other.f(1) == 3
    t = clock.totals()
    assert t["calls/f1"] == t["calls/f2"] == t["calls/g"] == 1 and t["total"] >= t["f1"] + t["f2"]
    with pytest.raises(AttributeError, match="no attribute"):
        clock.wrap(thing, "missing", "m")


def test_host_syncs_are_counted_by_the_line_that_made_them(load_script):
    """The CUDA-only sync count of the benchmark, on hand-made warnings: only sync warnings count,
    grouped by file and line, most frequent first."""
    import warnings

    bench = load_script("benchmark")

    def caught(message, filename, lineno):
        return warnings.WarningMessage(UserWarning(message), UserWarning, filename, lineno)

    ws = [caught("called a synchronizing CUDA operation", "/x/ppo.py", 10)] * 3 + \
         [caught("called a synchronizing CUDA operation", "/y/env.py", 5),
          caught("some other warning", "/x/ppo.py", 10)]
    out = bench.summarise_syncs(ws)
    assert out == {"count": 4, "sites": {"ppo.py:10": 3, "env.py:5": 1}}
    assert list(out["sites"]) == ["ppo.py:10", "env.py:5"]
