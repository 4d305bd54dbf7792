"""The analysis scripts: gait_stats, reward_by_step and touchdown_momentum on the shipped policies (CPU, 2 worlds),
plot_training on hand-written events."""

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
STUDENT = ROOT / "policies" / "g1_stones_student_finetuned" / "model_5981.pt"
BASELINE = ROOT / "policies" / "g1_stones_baseline" / "model_2469.pt"
NO_MOMENTUM = ROOT / "policies" / "g1_stones_no_momentum" / "model_4168.pt"


def test_gait_stats_counts_steps_of_two_policies(tmp_path, capsys, load_script):
    out = tmp_path / "gait.json"
    assert load_script("gait_stats").main([f"baseline={BASELINE}", f"student={STUDENT}", "--terrain", "flat",
                                       "--difficulty", "0.0", "--num-envs", "2", "--seconds", "3",
                                       "--min-steps", "2", "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    for label in ("baseline", "student"):
        s = report["policies"][label]["summary"]
        # 2 s after the settling second at 0.34-0.49 s per step: a few steps per world, of plausible size
        assert s["worlds"] == 2 and 4 <= s["steps"] <= 16, s
        assert 0.05 < s["step_length_m"] < 0.5 and 0.15 < s["step_time_s"] < 0.8, s
        assert len(report["policies"][label]["worlds"]) == 2
    assert "student" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        load_script("gait_stats").main([f"x={tmp_path / 'missing.pt'}"])


def test_reward_by_step_splits_the_planner_steps(capsys, load_script):
    # (a config override after the options: the planner rule the shipped student was not trained with)
    assert load_script("reward_by_step").main([str(STUDENT), "--difficulty", "0.0", "--num-envs", "2",
                                           "--seconds", "2.5", "--settle-s", "0.5",
                                           "env.reference.stance_index_rule=advance"]) == 0
    lines = capsys.readouterr().out.splitlines()
    head = next(ln for ln in lines if ln.startswith("flat at d = 0.0"))
    steps = int(head.split(": ")[1].split(" steps")[0])
    assert 4 <= steps <= 20  # 2 s of 0.2-0.5 s steps in 2 worlds
    clf = next(ln for ln in lines if ln.split()[:1] == ["clf"])
    # the CLF term pays at most its weight (10) per second
    paid = [float(v) for v in clf.split()[1:] if v != "nan"]
    assert paid and all(0.0 <= v <= 10.0 for v in paid)
    with pytest.raises(SystemExit):  # no planner, no steps to split by
        load_script("reward_by_step").main([str(BASELINE), "--num-envs", "1", "--seconds", "0.1"])


def test_touchdown_momentum_reads_u_des_at_real_touchdowns(tmp_path, load_script):
    out = tmp_path / "td.json"
    script = load_script("touchdown_momentum")
    assert script.main([f"proposed={STUDENT}", f"no_momentum={NO_MOMENTUM}", "--terrain", "flat", "--difficulty",
                        "0.0", "--num-envs", "2", "--seconds", "3", "--json", str(out)]) == 0
    report = json.loads(out.read_text())["policies"]
    for label in ("proposed", "no_momentum"):
        s = report[label]["summary"]
        # 2 s after the settling second at 0.34-0.49 s per step: a few touchdowns per world
        assert 4 <= s["touchdowns"] <= 16, s
        # the planner switches by time: a touchdown falls inside its step, not long after its end
        assert 0.0 <= s["phase_mean"] <= 1.1, s
        assert abs(s["com_vz_mean"]) < 1.5, s  # a walking CoM, not a fall
        # about one planner step start per touchdown, each with the orbital energy of a walking LIP
        assert s["E_star"] == 0.6 and abs(s["step_starts"] - s["touchdowns"]) <= 4, s
        assert 0.0 < s["energy_plus_mean"] < 3.0, s
    # the ablation's planner asks for no landing velocity at all; the proposed one does
    assert report["no_momentum"]["summary"]["u_des_abs_mean"] == 0.0
    assert report["no_momentum"]["summary"]["correlation"] != report["no_momentum"]["summary"]["correlation"]  # nan
    assert report["proposed"]["summary"]["u_des_abs_mean"] > 0.01
    with pytest.raises(SystemExit):  # no planner, no u_des
        script.main([str(BASELINE), "--num-envs", "1", "--seconds", "0.1"])


def test_plot_training_draws_two_runs_into_one_figure(tmp_path, load_script):
    from torch.utils.tensorboard import SummaryWriter

    for name, value in (("a", 0.25), ("b", 0.75)):
        with SummaryWriter(log_dir=str(tmp_path / name)) as writer:
            for step in range(5):
                writer.add_scalar("Episode_Termination/course_completed", value, step)
                writer.add_scalar("Train/mean_reward", 10 * value, step)
    out = tmp_path / "cmp.png"
    plot = load_script("plot_training")
    assert plot.main([str(tmp_path / "a"), "--label", "A", "--also", f"B={tmp_path / 'b'}", "--out", str(out),
                      "--tags", "Episode_Termination/course_completed"]) == 0
    assert out.stat().st_size > 0
    rows = out.with_suffix(".csv").read_text().splitlines()
    assert rows[0] == "step,A:Episode_Termination/course_completed,B:Episode_Termination/course_completed"
    assert rows[1:] == [f"{step},0.25,0.75" for step in range(5)]
    with pytest.raises(SystemExit):
        plot.main([str(tmp_path / "a"), "--also", "no-label", "--out", str(out)])


def test_a_run_of_rsl_rl_5x_and_one_of_6x_share_the_renamed_tags(tmp_path, load_script):
    """rsl-rl-lib 6.x writes Train/mean_reward as Training/mean_reward: one tag list reads both runs,
    each under its own name, and the pipeline's reader finds either."""
    from torch.utils.tensorboard import SummaryWriter

    from robot_rl.training.curves import recent_mean

    for name, tag in (("five", "Train/mean_reward"), ("six", "Training/mean_reward")):
        with SummaryWriter(log_dir=str(tmp_path / name)) as writer:
            for step in range(4):
                writer.add_scalar(tag, step + (0.5 if name == "six" else 0.0), step)
    out = tmp_path / "both.png"
    assert load_script("plot_training").main([str(tmp_path / "five"), "--label", "5x", "--also", f"6x={tmp_path / 'six'}",
                                          "--out", str(out), "--tags", "Training/mean_reward"]) == 0
    rows = out.with_suffix(".csv").read_text().splitlines()
    assert rows[0] == "step,5x:Train/mean_reward,6x:Train/mean_reward"  # the first run's name for the column
    assert rows[1:] == [f"{step},{step:g},{step + 0.5:g}" for step in range(4)]
    assert recent_mean(tmp_path / "six", "Train/mean_reward", 2) == pytest.approx(3.0)
    assert recent_mean(tmp_path / "five", "Training/mean_reward", 2) == pytest.approx(2.5)
    assert recent_mean(tmp_path / "five", "Episode/distance_m", 2) is None


def test_plot_training_reads_a_run_back_from_its_csv(tmp_path, load_script):
    """``--also LABEL=FILE.csv``: a run whose events are gone is redrawn from the CSV a figure left."""
    from torch.utils.tensorboard import SummaryWriter

    for name, value in (("a", 0.25), ("b", 0.75)):
        with SummaryWriter(log_dir=str(tmp_path / name)) as writer:
            for step in range(0, 10, 2 if name == "a" else 3):  # different iterations: empty cells
                writer.add_scalar("Train/mean_reward", value * step, step)
    plot = load_script("plot_training")
    first = tmp_path / "first.png"
    assert plot.main([str(tmp_path / "a"), "--label", "A", "--also", f"B (old)={tmp_path / 'b'}",
                      "--out", str(first), "--tags", "Train/mean_reward"]) == 0
    (tmp_path / "b").rename(tmp_path / "b_gone")
    again = tmp_path / "again.png"
    assert plot.main([str(tmp_path / "a"), "--label", "A", "--also", f"B (old)={first.with_suffix('.csv')}",
                      "--out", str(again), "--tags", "Train/mean_reward"]) == 0
    assert again.with_suffix(".csv").read_text() == first.with_suffix(".csv").read_text()
    from robot_rl.training.curves import load_curve_csv

    assert load_curve_csv(first.with_suffix(".csv"), "B (old)") == {"Train/mean_reward": [(0, 0.0), (3, 2.25), (6, 4.5), (9, 6.75)]}
    with pytest.raises(ValueError, match=r"its runs: \['A', 'B \(old\)'\]"):
        load_curve_csv(first.with_suffix(".csv"), "C")
    with pytest.raises(SystemExit):  # a wrong label is a usage error that names the CSV's runs
        plot.main([str(tmp_path / "a"), "--also", f"C={first.with_suffix('.csv')}", "--out", str(again)])


def test_a_one_run_figure_csv_is_read_back_as_that_run(tmp_path, load_script):
    """A figure of one run writes a long CSV (tag,step,value); ``--also LABEL=FILE.csv`` draws it
    under LABEL (the fifteenth session drew the no-momentum finetune against the proposed one's
    ninth-session CSV, whose events are gone)."""
    from torch.utils.tensorboard import SummaryWriter

    with SummaryWriter(log_dir=str(tmp_path / "old")) as writer:
        for step in range(4):
            writer.add_scalar("Train/mean_reward", 2.0 * step, step)
            writer.add_scalar("Episode/distance_m", 0.5 + step, step)
    plot = load_script("plot_training")
    single = tmp_path / "single.png"
    assert plot.main([str(tmp_path / "old"), "--out", str(single), "--tags", "Train/mean_reward", "Episode/distance_m"]) == 0
    assert single.with_suffix(".csv").read_text().splitlines()[0] == "tag,step,value"
    from robot_rl.training.curves import load_curve_csv

    assert load_curve_csv(single.with_suffix(".csv"), "anything") == {
        "Train/mean_reward": [(0, 0.0), (1, 2.0), (2, 4.0), (3, 6.0)],
        "Episode/distance_m": [(0, 0.5), (1, 1.5), (2, 2.5), (3, 3.5)]}
    with SummaryWriter(log_dir=str(tmp_path / "new")) as writer:
        writer.add_scalar("Train/mean_reward", 1.0, 0)
    both = tmp_path / "both.png"
    assert plot.main([str(tmp_path / "new"), "--label", "new", "--also", f"old={single.with_suffix('.csv')}",
                      "--out", str(both), "--tags", "Train/mean_reward"]) == 0
    assert "old:Train/mean_reward" in both.with_suffix(".csv").read_text().splitlines()[0]


def test_warp_and_plain_mujoco_agree_step_by_step_to_rounding(load_script):
    """scripts/compare_warp_mujoco.py: MuJoCo-Warp stays within ten times what a float32-sized start
    offset moves plain MuJoCo by, the robot standing on the start platform (4.0 and 4.1 alike; 4.1 was
    1e3 times off at step 0 only from the old start half inside the platform, where the 5-iteration
    solve is cut short)."""
    rows = load_script("compare_warp_mujoco").compare(steps=2)
    assert [r["step"] for r in rows] == [0, 1]
    for r in rows:
        assert 0 < r["c_vs_perturbed_c"] < 1e-4 and r["ncon_c"] > 0
        assert r["warp_vs_c"] < 10 * r["c_vs_perturbed_c"], r


def test_stall_diagnostics_reports_each_failed_world_with_its_timeline(tmp_path, capsys, load_script):
    # a 1.5 s time limit: every world's first episode ends unfinished ('time_limit', a failure)
    visits_json = tmp_path / "visits.json"
    assert load_script("stall_diagnostics").main([str(STUDENT), "--num-envs", "2", "--max-time-s", "1.5",
                                              "--timeline-s", "0.6", "--timeline-every-s", "0.2",
                                              "--json", str(visits_json)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert any("2 worlds" in ln and "time_limit 2" in ln for ln in lines)
    rows = {int(ln.split()[0]): ln.split() for ln in lines if ln.split()[1:2] == ["time_limit"]}
    assert sorted(rows) == [0, 1]
    for w, row in rows.items():
        t, x, stance = float(row[2]), float(row[3]), int(row[4])
        assert 1.3 <= t <= 1.5 and stance >= 0 and 0.2 <= float(row[8]) <= 0.5  # T_s within its bounds
        timeline = lines[lines.index(f"world {w} (time_limit), every 0.2 s: t x v_x stance T_s phase riser") + 1:][:4]
        # the timeline ends at the world's last step before its ending, the state the table row shows
        last = timeline[-1].split()
        assert float(last[0]) == pytest.approx(t, abs=0.05) and float(last[1]) == pytest.approx(x, abs=0.006)
    # the visits: every world failed once, on the stone its row shows
    visits = json.loads(visits_json.read_text())["visits"]
    assert len(visits["riser_steps"]) == len(visits["world"]) and min(visits["riser_steps"]) >= 0
    failed_at = sorted((w, i) for w, i, f in zip(visits["world"], visits["stone"], visits["failed"]) if f)
    assert failed_at == [(w, int(rows[w][4])) for w in (0, 1)]
    assert all(i <= int(rows[w][4]) for w, i in zip(visits["world"], visits["stone"]))
    # pooling the file twice doubles every count of the two tables (by rise, by gap)
    assert load_script("stall_diagnostics").main(["--pool", str(visits_json), str(visits_json)]) == 0
    total = [ln.split() for ln in capsys.readouterr().out.splitlines() if ln.split()[:1] == ["all"]]
    assert total == [["all", str(2 * len(visits["world"])), "4"]] * 2
    with pytest.raises(SystemExit):  # no planner: no stance stone to read
        load_script("stall_diagnostics").main([str(BASELINE), "--num-envs", "1", "--max-time-s", "0.1"])


def test_stone_visits_of_a_hand_made_history(load_script):
    import torch
    sd = load_script("stall_diagnostics")
    x = torch.tensor([0.0, 0.4, 0.8, 1.2]).expand(2, 4)
    z = torch.tensor([[0.0, 0.05, 0.0, 0.1], [0.0, -0.04, 0.02, 0.02]])
    footholds = torch.stack((x, torch.zeros(2, 4), z), -1)
    # world 0 fails on stone 1 at step 3 (its history runs on after its ending); world 1 finishes
    stance = torch.tensor([[0, 0, 1, 1, 2], [0, 1, 2, 3, 3]])
    v = sd.stone_visits(stance, torch.tensor([3, 4]), torch.tensor([False, True]), footholds)
    got = {(int(w), int(i)): (round(float(r), 4), round(float(g), 4), bool(f))
           for w, i, r, g, f in zip(v["world"], v["stone"], v["rise"], v["gap"], v["failed"])}
    # the last foothold (no next one) is no visit; stone 2 of world 0 came after its ending
    assert got == {(0, 0): (0.05, 0.4, False), (0, 1): (-0.05, 0.4, True),
                   (1, 0): (-0.04, 0.4, False), (1, 1): (0.06, 0.4, False), (1, 2): (0.0, 0.4, False)}


def test_stone_visits_count_riser_contact_steps_per_visit_until_the_ending(load_script):
    import torch
    sd = load_script("stall_diagnostics")
    x = torch.tensor([0.0, 0.4, 0.8, 1.2]).expand(1, 4)
    footholds = torch.stack((x, torch.zeros(1, 4), torch.zeros(1, 4)), -1)
    stance = torch.tensor([[0, 0, 1, 1, 1, 2]])
    riser = torch.tensor([[True, False, True, True, False, True]])  # the last one after the ending (step 4)
    v = sd.stone_visits(stance, torch.tensor([4]), torch.tensor([False]), footholds, riser_hist=riser)
    assert dict(zip(v["stone"].tolist(), v["riser_steps"].tolist())) == {0: 1, 1: 2}


def test_riser_contact_reads_side_contacts_of_robot_geoms_only(load_script):
    import math
    from types import SimpleNamespace

    import torch
    sd = load_script("stall_diagnostics")

    def frame(tilt_deg):  # contact normal tilted from vertical by tilt_deg, in the x-z plane
        t = math.radians(tilt_deg)
        return [[math.sin(t), 0.0, math.cos(t)], [0.0, 1.0, 0.0], [math.cos(t), 0.0, -math.sin(t)]]

    # geom roles: 0 terrain (-1), 1 left sole (0), 2 torso (2), 3 shin (3)
    roles = torch.tensor([-1, 0, 2, 3])
    slots = [  # (geom pair, world, dist, tilt): which world it should flag
        ((0, 1), 0, -0.001, 85.0),  # sole on a stone's side: world 0
        ((0, 1), 1, -0.001, 10.0),  # sole on a top: no
        ((0, 2), 1, -0.001, 90.0),  # torso on a side: no (the torso's own termination)
        ((3, 0), 2, -0.002, 70.0),  # shin on an edge, geoms in the other order: world 2
        ((0, 1), 3, +0.004, 90.0),  # within the margin, not touching: no
        ((0, 1), 3, -0.001, 90.0),  # an unused slot past nacon: no
    ]
    contact = SimpleNamespace(geom=torch.tensor([p for p, *_ in slots], dtype=torch.int32),
                              worldid=torch.tensor([w for _, w, *_ in slots], dtype=torch.int32),
                              dist=torch.tensor([d for *_, d, _ in slots]),
                              frame=torch.tensor([frame(t) for *_, t in slots]))
    sim = SimpleNamespace(contact=contact, data=SimpleNamespace(nacon=torch.tensor([5], dtype=torch.int32)),
                          num_envs=4)
    # the real Robot's contact scan over this buffer (its index tables set by hand, no model)
    from robot_rl.envs.robot import Robot
    robot = Robot.__new__(Robot)
    robot.sim, robot.geom_role, robot.num_contact_roles, robot._contact_slots = sim, roles, 4, None
    env = SimpleNamespace(num_envs=4, robot=robot)
    assert sd.riser_contact(env).tolist() == [True, False, True, False]


def test_wilson_interval_closed_forms(load_script):
    sd = load_script("stall_diagnostics")
    lo, hi = sd.wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(1.96**2 / (10 + 1.96**2))  # no failures: z^2 / (n + z^2)
    lo, hi = sd.wilson_interval(5, 10)
    assert lo + hi == pytest.approx(1.0) and 0.2 < lo < 0.3  # symmetric about 1/2 (0.2366)
    assert sd.wilson_interval(0, 0) == (0.0, 1.0)


def test_curve_windows_weighs_episode_means_by_episodes(tmp_path, capsys, load_script):
    """Two windows of 5 iterations: in the first, four iterations with one failed episode each and
    one with 16 episodes, 12 of them completed; the printed share is 12 / 20, not the mean of the
    per-iteration shares (0.15). The action std is a plain mean."""
    from torch.utils.tensorboard import SummaryWriter

    shares = [0.0, 0.0, 0.0, 0.0, 0.75, 1.0, 1.0, 0.5, 1.0, 1.0]
    counts = [1, 1, 1, 1, 16, 10, 10, 2, 10, 8]
    with SummaryWriter(log_dir=str(tmp_path)) as writer:
        for step, (share, count) in enumerate(zip(shares, counts)):
            writer.add_scalar("Episode_Termination/course_completed", share, step)
            writer.add_scalar("Episode/count", count, step)
            writer.add_scalar("Policy/mean_std", 0.5 - 0.01 * step, step)
    windows = load_script("curve_windows")
    assert windows.main([str(tmp_path), "--window", "5", "--tags", "Episode_Termination/course_completed",
                         "Policy/mean_std", "Episode/count"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "| iterations | Episode_Termination/course_completed | Policy/mean_std | Episode/count |"
    # second window: (10 + 10 + 1 + 10 + 8) / 40 completed = 0.975; std mean of 0.45..0.41 = 0.43
    assert lines[2:] == ["| 0-4 | 0.600 | 0.480 | 4.000 |", "| 5-9 | 0.975 | 0.430 | 8.000 |"]
    assert windows.main([str(tmp_path), "--window", "5", "--rows", "5", "--tags", "Policy/mean_std"]) == 0
    assert capsys.readouterr().out.splitlines()[2:] == ["| 5-9 | 0.430 |"]
    with pytest.raises(SystemExit):
        windows.main([str(tmp_path), "--tags", "No/such_tag"])
    with pytest.raises(SystemExit):
        windows.main([str(tmp_path / "missing")])


def test_rolling_mean_weighs_episode_means_and_plot_training_draws_it(tmp_path, load_script):
    from torch.utils.tensorboard import SummaryWriter

    from robot_rl.training.curves import load_scalars, rolling_mean

    shares = [1.0, 0.0, 0.0, 1.0]
    counts = [100, 1, 1, 50]
    with SummaryWriter(log_dir=str(tmp_path / "run")) as writer:
        for step, (share, count) in enumerate(zip(shares, counts)):
            writer.add_scalar("Episode_Termination/course_completed", share, step)
            writer.add_scalar("Episode/count", count, step)
            writer.add_scalar("Policy/mean_std", float(step), step)
    series = load_scalars(tmp_path / "run")
    smoothed = rolling_mean(series, "Episode_Termination/course_completed", 2)
    # trailing pairs: (100*1)/100, (100*1 + 0)/101, 0/2, (0 + 50)/51
    assert [s for s, _ in smoothed] == [0, 1, 2, 3]
    assert [v for _, v in smoothed] == pytest.approx([1.0, 100 / 101, 0.0, 50 / 51])
    assert [v for _, v in rolling_mean(series, "Policy/mean_std", 3)] == pytest.approx([0.0, 0.5, 1.0, 2.0])
    assert rolling_mean(series, "No/such_tag", 3) == []
    out = tmp_path / "fig.png"
    assert load_script("plot_training").main([str(tmp_path / "run"), "--out", str(out), "--smooth", "2", "--tags",
                                          "Episode_Termination/course_completed", "Policy/mean_std"]) == 0
    assert out.stat().st_size > 0
    raw = [line.split(",") for line in out.with_suffix(".csv").read_text().splitlines()[1:]]
    assert [float(v) for tag, _, v in raw if tag == "Episode_Termination/course_completed"] == shares  # the CSV stays raw
    with pytest.raises(SystemExit):
        load_script("plot_training").main([str(tmp_path / "run"), "--out", str(out), "--smooth", "0"])
