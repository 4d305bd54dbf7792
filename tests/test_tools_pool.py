"""robot-rl pool: hand-made evaluate outputs of separate calls pooled per cell, checked by hand counts."""

import json

import pytest

from robot_rl.config import ConfigError
from robot_rl.tools.evaluate import wilson_interval
from robot_rl.tools.pool import main, pool_sources, read_case_results

MID, HIGH = "Height-varying (mid)", "Height-varying (high)"


def _case(label, row, successes, num_envs=100, seed=None, falls_cause="com_below_feet"):
    d = {"label": label, "row": row, "num_envs": num_envs, "successes": successes,
         "success_rate": successes / num_envs,
         "outcomes": {"course_completed": successes, falls_cause: num_envs - successes},
         "mean_episode_s": 20.0, "mean_distance_m": 9.0, "steps": 1000, "wall_s": 1.0}
    if seed is not None:
        d["seed"] = seed
    return d


def _results(path, details, settings_seed=0, iteration=9):
    labels = list(dict.fromkeys(d["label"] for d in details))
    path.write_text(json.dumps({
        "rows": list(dict.fromkeys(d["row"] for d in details)), "columns": labels,
        "success_rate": {lab: {d["row"]: d["success_rate"] for d in details if d["label"] == lab} for lab in labels},
        "details": details,
        "settings": {"seed": settings_seed, "evaluated_on": {"device": "Card X", "commit": "abc1234"},
                     "provenance": {lab: {"checkpoint": f"{lab}/model_{iteration}.pt", "iteration": iteration}
                                    for lab in labels}},
    }))
    return path


def test_sources_of_one_label_pool_their_worlds_and_labels_stay_apart(tmp_path, capsys):
    # run A: seed 0 with both rows in one call, seeds 1 and 2 of the mid row in another
    a0 = _results(tmp_path / "a0.json", [_case("run", MID, 98, seed=0), _case("run", HIGH, 90, seed=0)])
    a12 = _results(tmp_path / "a12.json", [_case("run", MID, 99, seed=1), _case("run", MID, 100, seed=2)])
    # run B: a file written before per-case seeds were recorded (settings.seed holds it), two columns
    b = _results(tmp_path / "b.json", [_case("x", MID, 95), _case("x", HIGH, 80), _case("y", MID, 1)],
                 settings_seed=0)
    out = tmp_path / "pooled"
    assert main([f"A={a0}", f"A={a12}", f"B={b}:x", "--spread", "--out", str(out)]) == 0
    text = (out / "table.md").read_text()
    assert text == capsys.readouterr().out
    lo, hi = wilson_interval(98 + 99 + 100, 300)
    assert f"| {MID} | {297 / 300:.3f} [{lo:.3f}, {hi:.3f}] | 0.950 [" in text
    assert "| 0.980 / 0.990 / 1.000 | 0.950 |" in text  # A's per-seed rates in seed order; B's one seed
    # the spread over the columns' pooled rates: mean, min, max
    assert f"| {MID} | {(0.99 + 0.95) / 2:.3f} | 0.950 | 0.990 |" in text
    assert f"| {HIGH} | {(0.90 + 0.80) / 2:.3f} | 0.800 | 0.900 |" in text
    data = json.loads((out / "results.json").read_text())
    cell = next(c for c in data["pooled"] if c["label"] == "A" and c["row"] == MID)
    assert (cell["num_envs"], cell["successes"], cell["seeds"]) == (300, 297, [0, 1, 2])
    assert cell["outcomes"] == {"com_below_feet": 3, "course_completed": 297}
    assert [s["seeds"] for s in data["settings"]["pooled_from"]] == [[0], [1, 2], [0]]
    assert data["settings"]["pooled_from"][2]["column"] == "x"  # column y was not taken


def test_the_same_courses_of_one_checkpoint_twice_are_refused(tmp_path):
    a = _results(tmp_path / "a.json", [_case("run", MID, 98, seed=0)])
    again = _results(tmp_path / "again.json", [_case("run", MID, 97, seed=0)])  # run/model_9.pt again
    with pytest.raises(ConfigError, match="course seed 0 of checkpoint run/model_9.pt is given twice"):
        pool_sources([("A", str(a)), ("A", str(again))])
    # under different labels the same seed is fine: two tables' columns on the same courses
    results, _ = pool_sources([("A", str(a)), ("B", str(again))])
    assert [(r.label, r.seed) for r in results] == [("A", 0), ("B", 0)]
    # files that do not record their checkpoint cannot be told apart, so they count as one
    for path in (a, again):
        data = json.loads(path.read_text())
        del data["settings"]["provenance"]
        path.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match="of a checkpoint the file does not record is given twice"):
        pool_sources([("A", str(a)), ("A", str(again))])


def test_training_seeds_of_a_recipe_pool_on_the_same_courses(tmp_path):
    # two checkpoints (say training seeds 42 and 1) evaluated in one call on course seed 0
    both = _results(tmp_path / "both.json", [_case("seed42", MID, 90, seed=0), _case("seed1", MID, 96, seed=0)])
    results, sources = pool_sources([("recipe", f"{both}:seed42"), ("recipe", f"{both}:seed1")])
    assert [(r.label, r.seed, r.successes) for r in results] == [("recipe", 0, 90), ("recipe", 0, 96)]
    assert [s["checkpoint"] for s in sources] == ["seed42/model_9.pt", "seed1/model_9.pt"]
    out = tmp_path / "pooled"
    assert main([f"recipe={both}:seed42", f"recipe={both}:seed1", "--out", str(out)]) == 0
    cell = json.loads((out / "results.json").read_text())["pooled"][0]
    assert (cell["num_envs"], cell["successes"]) == (200, 186)


def test_a_label_pooling_different_iterations_is_warned_about(tmp_path, caplog):
    early = _results(tmp_path / "early.json", [_case("run", MID, 90, seed=0)], iteration=100)
    late = _results(tmp_path / "late.json", [_case("run", MID, 99, seed=1)], iteration=900)
    same = _results(tmp_path / "same.json", [_case("run", MID, 98, seed=2)], iteration=900)
    with caplog.at_level("WARNING", logger="robot_rl.tools.pool"):
        pool_sources([("A", str(late)), ("A", str(same))])
    assert not caplog.records
    with caplog.at_level("WARNING", logger="robot_rl.tools.pool"):
        pool_sources([("A", str(early)), ("A", str(late))])
    assert "different iterations [100, 900]" in caplog.text


def test_bad_sources_say_what_to_give(tmp_path):
    two = _results(tmp_path / "two.json", [_case("x", MID, 1), _case("y", MID, 2)])
    with pytest.raises(ConfigError, match="name one"):
        read_case_results(str(two), "A")
    with pytest.raises(ConfigError, match="no column 'z'"):
        read_case_results(f"{two}:z", "A")
    with pytest.raises(FileNotFoundError, match="no such results.json"):
        read_case_results(str(tmp_path / "missing.json"), "A")
    with pytest.raises(SystemExit):
        main(["no-equals-sign", "--out", str(tmp_path / "o")])


def _with_settings(path, **settings):
    data = json.loads(path.read_text())
    data["settings"].update(settings)
    path.write_text(json.dumps(data))
    return path


def test_evaluations_made_under_other_conditions_are_not_pooled(tmp_path):
    """Pushed worlds pooled with push-free ones (or other overrides) would give a cell measured two
    ways under one footnote: refused, naming the condition and both values."""
    calm = _results(tmp_path / "calm.json", [_case("run", MID, 98, seed=0)])
    pushed = _with_settings(_results(tmp_path / "pushed.json", [_case("run", MID, 60, seed=1)]), pushes=True)
    with pytest.raises(ConfigError, match=r"pushes True where .*calm.json had pushes False"):
        pool_sources([("A", str(calm)), ("A", str(pushed))])
    harder = _with_settings(_results(tmp_path / "harder.json", [_case("run", MID, 50, seed=2)]), pushes=True,
                            overrides=["env.events.push.interval_range_s=[2,4]"])
    with pytest.raises(ConfigError, match=r"overrides \['env.events.push.interval_range_s=\[2,4\]'\] where"):
        pool_sources([("A", str(pushed)), ("B", str(harder))])  # across labels too: one table, one footnote


def test_a_pool_of_pushed_evaluations_says_so(tmp_path):
    a = _with_settings(_results(tmp_path / "a.json", [_case("run", MID, 60, seed=0)]), pushes=True,
                       overrides=["env.events.push.interval_range_s=[2,4]"])
    b = _with_settings(_results(tmp_path / "b.json", [_case("run", MID, 70, seed=1)]), pushes=True,
                       overrides=["env.events.push.interval_range_s=[2,4]"])
    assert main([f"A={a}", f"A={b}", "--out", str(tmp_path / "o")]) == 0
    md = (tmp_path / "o" / "table.md").read_text()
    assert f"| {MID} | 0.650 [" in md  # 130 of 200
    assert "the run's pushes (its interval events)" in md
    assert "Overrides of the runs' configs: `env.events.push.interval_range_s=[2,4]`." in md
    saved = json.loads((tmp_path / "o" / "results.json").read_text())["settings"]
    assert saved["pushes"] is True and len(saved["pooled_from"]) == 2
