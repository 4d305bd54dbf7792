"""robot-rl table1: hand-made evaluate outputs assembled into the paper's Table I."""

import json

import pytest

from robot_rl.config import ConfigError
from robot_rl.tools.table1 import ROWS, main, read_column

RATES = {"Flat (mid)": 1.0, "Flat (high)": 0.75, "Height-varying (mid)": 0.5, "Height-varying (high)": 0.25,
         "Stairs up (mid)": 0.1}


def _results(path, label, rates, provenance, num_envs=64):
    path.write_text(json.dumps({
        "rows": list(rates), "columns": [label], "success_rate": {label: rates},
        "details": [{"label": label, "row": r, "num_envs": num_envs} for r in rates],
        "settings": {"evaluated_on": {"device": "Card X", "commit": "abc1234"}, "provenance": {label: provenance}},
    }))
    return path


def _pipeline(teacher_it, finetune_it):
    session = {"device": "Card X", "commit": "c0ffee0", "started": "2026-12-13 10:00:00", "wall_s": 100.0}
    return {"checkpoint": "x/model_9.pt", "iteration": 9, "pipeline_stages": {
        "teacher": {"iterations": teacher_it, "sessions": [session]},
        "distill": {"iterations": 50, "sessions": [session]},
        "finetune": {"iterations": finetune_it, "sessions": [session, dict(session, device="Card Y")]}}}


def test_columns_in_the_papers_order_with_its_figures_and_the_training_each_got(tmp_path, capsys):
    proposed = _results(tmp_path / "p.json", "proposed", RATES, _pipeline(1000, 3000))
    ablation = _results(tmp_path / "t.json", "fixed_T", {r: 1.0 for r in ROWS}, _pipeline(1000, 1000))
    out = tmp_path / "table1.md"
    assert main([f"proposed={proposed}", f"fixed_T={ablation}", "--out", str(out)]) == 0
    text = out.read_text()
    assert text == capsys.readouterr().out
    lines = text.splitlines()
    assert lines[0] == "| terrain | end-to-end baseline | fixed u_des = 0 | fixed T = 0.4 | proposed |"
    assert lines[2] == "| Flat (mid) | not trained (0.929) | not trained (1) | 1.000 (1) | 1.000 (1) |"
    assert lines[5] == "| Height-varying (high) | not trained (0) | not trained (0.941) | 1.000 (0.879) | 0.250 (0.972) |"
    assert "Stairs" not in text  # only Table I's rows
    fixed_t = next(ln for ln in lines if ln.startswith("- **fixed T = 0.4**"))
    # teacher + finetune are the PPO iterations: 2000 against the proposed column's 4000
    assert "PPO iterations: 2000, 50% of the proposed column's 4000" in fixed_t
    assert "finetune 1000 iterations (Card X, Card Y; c0ffee0; 2026-12-13; 200 s)" in fixed_t
    assert "64 worlds per case on Card X, commit abc1234" in fixed_t


def test_a_stage_with_iterations_of_a_killed_call_says_their_time_is_unknown(tmp_path, capsys):
    from robot_rl.training.stage_sessions import unrecorded_session

    killed = _pipeline(1000, 3000)
    killed["pipeline_stages"]["teacher"]["sessions"].insert(0, unrecorded_session(0, 400))
    proposed = _results(tmp_path / "p.json", "proposed", RATES, killed)
    main([f"proposed={proposed}"])
    line = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("- **proposed**"))
    # the recorded session's card and time, the killed call's iterations named apart
    assert "teacher 1000 iterations (Card X; c0ffee0; 2026-12-13; 100 s + 400 iterations of unrecorded time)" in line


def test_a_plain_run_and_an_iteration_override(tmp_path, capsys):
    proposed = _results(tmp_path / "p.json", "proposed", RATES, _pipeline(1000, 3000))
    plain = {"checkpoint": "runs/baseline_stones/model_1999.pt", "iteration": 1999, "pipeline_stages": None}
    baseline = _results(tmp_path / "b.json", "stones", {r: 0.5 for r in ROWS}, plain)
    main([f"proposed={proposed}", f"baseline={baseline}:stones"])
    assert "PPO iterations: 2000, 50%" in capsys.readouterr().out
    # its flat-ground stage is not in the evaluation's record: say it
    main([f"proposed={proposed}", f"baseline={baseline}", "--ppo-iterations", "baseline=4000"])
    assert "PPO iterations: 4000, 100% of the proposed column's 4000" in capsys.readouterr().out
    # ... and a note says what trained that stage
    main([f"proposed={proposed}", f"baseline={baseline}", "--note", "baseline=Started from flat run F."])
    line = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("- **end-to-end baseline**"))
    assert line.endswith("of the proposed column's 4000. Started from flat run F.")
    with pytest.raises(SystemExit):  # a note for a column not in the table
        main([f"proposed={proposed}", "--note", "baseline=x"])


def test_bad_inputs_say_what_to_do(tmp_path):
    partial = _results(tmp_path / "x.json", "proposed", {"Flat (mid)": 1.0}, {})
    with pytest.raises(ConfigError, match="lacks Table I rows"):
        read_column("proposed", str(partial))
    full = _results(tmp_path / "y.json", "proposed", RATES, {})
    with pytest.raises(ConfigError, match="unknown column 'fixed_u'"):
        read_column("fixed_u", str(full))
    with pytest.raises(ConfigError, match="no column 'other'"):
        read_column("proposed", f"{full}:other")
    with pytest.raises(FileNotFoundError, match="robot-rl evaluate --out"):
        read_column("proposed", str(tmp_path / "missing.json"))
    with pytest.raises(SystemExit):
        main([f"proposed={full}", f"proposed={full}"])


def test_a_checkpoint_newer_than_the_record_beside_it_is_flagged(tmp_path, capsys):
    """The fifteenth session's no-momentum checkpoint 1005 was trained in a folder whose
    pipeline.json still ended the finetune at 622 iterations: the evaluation notes it and the table
    prints the warning instead of passing the stale count off as the column's training."""
    from robot_rl.training.pipeline import manifest_behind_checkpoint

    manifest = {"stages": {"finetune": {"run_dir": "/root/pl/x/finetune/2026-12-17_08-50-53", "iterations": 622}}}
    ckpt = tmp_path / "x" / "finetune" / "2026-12-17_08-50-53" / "model_1005.pt"
    behind = manifest_behind_checkpoint(manifest, ckpt, 1005)
    assert behind and "622 iterations" in behind and "iteration 1005" in behind
    assert manifest_behind_checkpoint(manifest, ckpt.with_name("model_621.pt"), 621) is None  # the recorded last one
    assert manifest_behind_checkpoint(manifest, tmp_path / "x" / "finetune" / "other" / "model_1005.pt", 1005) is None
    assert manifest_behind_checkpoint(None, ckpt, 1005) is None
    proposed = _results(tmp_path / "p.json", "proposed", RATES, _pipeline(1000, 3000))
    stale = dict(_pipeline(1000, 622), record_behind=behind)
    ablation = _results(tmp_path / "m.json", "no_momentum", {r: 1.0 for r in ROWS}, stale)
    main([f"proposed={proposed}", f"no_momentum={ablation}"])
    line = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("- **fixed u_des = 0**"))
    assert "warning: the pipeline record beside it ends the finetune stage at 622 iterations" in line


def test_a_several_seed_evaluation_counts_its_pooled_worlds(tmp_path):
    """Two seeds of 64 worlds: the column is over 128 worlds per case, not one seed's 64."""
    path = _results(tmp_path / "s.json", "proposed", RATES, _pipeline(1000, 3000))
    data = json.loads(path.read_text())
    data["details"] = [dict(d, seed=s) for d in data["details"] for s in (0, 1)]
    data["pooled"] = [{"label": "proposed", "row": r, "num_envs": 128} for r in RATES]
    path.write_text(json.dumps(data))
    assert set(read_column("proposed", str(path)).num_envs.values()) == {128}


def test_a_variant_column_follows_the_column_it_varies_with_its_figures_title_note_and_budget(tmp_path, capsys):
    """``fixed_T/slow_noise_ramp``: another recipe of the fixed-T ablation shown beside its column."""
    proposed = _results(tmp_path / "p.json", "proposed", RATES, _pipeline(1000, 3000))
    ablation = _results(tmp_path / "t.json", "fixed_T", {r: 0.0 for r in ROWS}, _pipeline(1000, 1000))
    plain = {"checkpoint": "runs/slow/model_2999.pt", "iteration": 2999, "pipeline_stages": None}
    slow = _results(tmp_path / "s.json", "slow", {r: 0.9 for r in ROWS}, plain)
    notes = tmp_path / "notes.yaml"
    notes.write_text("fixed_T/slow_noise_ramp: Noise over 3000 iterations.\n")
    # given before its column and the proposed one, it still prints right after fixed T
    main([f"fixed_T/slow_noise_ramp={slow}:slow", f"proposed={proposed}", f"fixed_T={ablation}",
          "--ppo-iterations", "fixed_T/slow_noise_ramp=3500", "--notes", str(notes)])
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == ("| terrain | end-to-end baseline | fixed u_des = 0 | fixed T = 0.4 | "
                        "fixed T = 0.4, slow noise ramp | proposed |")
    assert lines[1] == "| --- |" + " ---: |" * 5
    # the fixed-T column's paper figures beside the variant's own rates
    assert lines[5] == ("| Height-varying (high) | not trained (0) | not trained (0.941) | 0.000 (0.879) | "
                        "0.900 (0.879) | 0.250 (0.972) |")
    line = next(ln for ln in lines if ln.startswith("- **fixed T = 0.4, slow noise ramp**"))
    assert "PPO iterations: 3500, 88% of the proposed column's 4000" in line
    assert line.endswith("Noise over 3000 iterations.")
    # without variants the table keeps the paper's four columns
    main([f"proposed={proposed}"])
    assert capsys.readouterr().out.splitlines()[0].count("|") == 6


@pytest.mark.parametrize("name, message", [
    ("fixed_u/slow", "unknown column 'fixed_u/slow'"),
    ("fixed_T/Slow Ramp", "lower-case words joined by '_'"),
    ("fixed_T/", "lower-case words joined by '_'"),
])
def test_a_bad_variant_name_is_refused_saying_what_to_give(tmp_path, name, message):
    full = _results(tmp_path / "y.json", "proposed", RATES, {})
    with pytest.raises(ConfigError, match=message):
        read_column(name, str(full))


def test_a_notes_file_gives_each_column_its_note_and_a_note_replaces_an_entry(tmp_path, capsys):
    proposed = _results(tmp_path / "p.json", "proposed", RATES, _pipeline(1000, 3000))
    ablation = _results(tmp_path / "t.json", "fixed_T", {r: 1.0 for r in ROWS}, _pipeline(1000, 1000))
    notes = tmp_path / "notes.yaml"
    # a folded entry over three lines comes out as one sentence run
    notes.write_text("fixed_T: >-\n  Its teacher was forked\n  from a plateau.\nproposed: Seed 42.\n")
    main([f"proposed={proposed}", f"fixed_T={ablation}", "--notes", str(notes)])
    lines = capsys.readouterr().out.splitlines()
    assert next(ln for ln in lines if ln.startswith("- **fixed T = 0.4**")).endswith(
        "of the proposed column's 4000. Its teacher was forked from a plateau.")
    assert next(ln for ln in lines if ln.startswith("- **proposed**")).endswith(" Seed 42.")
    main([f"proposed={proposed}", f"fixed_T={ablation}", "--notes", str(notes), "--note", "proposed=Seed 1."])
    line = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("- **proposed**"))
    assert line.endswith(" Seed 1.") and "Seed 42" not in line


@pytest.mark.parametrize("content, message", [
    ("baseline: a column not in the table\n", "'baseline' is not a column given"),
    ("- a list\n", "top level must be a mapping"),
    ("proposed: ''\n", "must be non-empty text"),
    ("proposed: [unclosed\n", "invalid YAML"),
    (None, "config file not found"),
])
def test_a_bad_notes_file_is_refused_saying_why(tmp_path, capsys, content, message):
    proposed = _results(tmp_path / "p.json", "proposed", RATES, _pipeline(1000, 3000))
    notes = tmp_path / "notes.yaml"
    if content is not None:
        notes.write_text(content)
    with pytest.raises(SystemExit):
        main([f"proposed={proposed}", "--notes", str(notes)])
    assert message in capsys.readouterr().err


def test_the_shipped_table_is_rebuilt_from_the_repositorys_files(tmp_path, monkeypatch):
    """docs/table1.md is what the command at the top of docs/table1_notes.yaml prints from the
    evaluations and notes in the repository: an edit by hand, or a note changed without the table,
    fails here (rebuild it with that command)."""
    import itertools
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    monkeypatch.chdir(root)  # the table names its sources by their paths in the repository
    lines = Path("docs/table1_notes.yaml").read_text().splitlines()
    header = [ln[1:].strip() for ln in itertools.takewhile(lambda ln: ln.startswith("#"), lines)]
    start = next(i for i, ln in enumerate(header) if ln.startswith("robot-rl table1 "))
    command = " ".join(header[start:]).split()[2:]  # past "robot-rl table1"
    out = tmp_path / "table1.md"
    command[command.index("--out") + 1] = str(out)
    assert main(command) == 0
    assert out.read_text() == Path("docs/table1.md").read_text()


def test_a_column_given_twice_pools_its_policies_worlds_and_lists_each(tmp_path, capsys):
    """Two training seeds of the proposed recipe, 64 and 192 worlds per case: each cell is the
    pooled successes over the pooled worlds (64 x 0.5 + 192 x 0.25 = 80 of 256 = 0.3125 on
    height-varying mid), each policy keeps its own line, and the other columns' PPO budgets are
    compared with the mean of the two policies' (4000 and 6000 -> 5000)."""
    seed42 = _results(tmp_path / "a.json", "proposed", RATES, _pipeline(1000, 3000), num_envs=64)
    other = {r: v / 2 for r, v in RATES.items()}
    seed1 = _results(tmp_path / "b.json", "proposed_seed1", other, _pipeline(2000, 4000), num_envs=192)
    ablation = _results(tmp_path / "t.json", "fixed_T", {r: 1.0 for r in ROWS}, _pipeline(1000, 1500))
    main([f"proposed={seed42}", f"proposed={seed1}", f"fixed_T={ablation}"])
    lines = capsys.readouterr().out.splitlines()
    assert lines[2] == "| Flat (mid) | not trained (0.929) | not trained (1) | 1.000 (1) | 0.625 (1) |"
    assert lines[4].endswith("| 0.312 (1) |") and lines[5].endswith("| 0.156 (0.972) |")
    line = next(ln for ln in lines if ln.startswith("- **proposed**"))
    assert line.startswith("- **proposed**: 2 policies pooled, 256 worlds per case in all. (1) teacher 1000 iterations")
    assert f"(`{seed42}:proposed`): 1.000 / 0.750 / 0.500 / 0.250. (2) teacher 2000 iterations" in line
    assert f"(`{seed1}:proposed_seed1`): 0.500 / 0.375 / 0.250 / 0.125." in line
    fixed_t = next(ln for ln in lines if ln.startswith("- **fixed T = 0.4**"))
    assert "PPO iterations: 2500, 50% of the proposed column's 5000 (the mean of its 2 policies)." in fixed_t


def test_pooling_refuses_the_same_evaluation_twice_and_one_without_world_counts(tmp_path, capsys, monkeypatch):
    seed42 = _results(tmp_path / "a.json", "proposed", RATES, _pipeline(1000, 3000))
    with pytest.raises(SystemExit):
        main([f"proposed={seed42}", f"proposed={seed42}:proposed"])
    err = capsys.readouterr().err
    assert f"column 'proposed' is given {seed42}:proposed twice" in err, err
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit):  # the same file under another spelling of its path
        main([f"proposed={seed42}", "proposed=a.json"])
    assert "is given a.json:proposed twice" in capsys.readouterr().err
    bare = tmp_path / "c.json"
    data = json.loads(_results(bare, "proposed", RATES, _pipeline(1000, 3000)).read_text())
    data["details"] = []
    bare.write_text(json.dumps(data))
    with pytest.raises(SystemExit):
        main([f"proposed={seed42}", f"proposed={bare}"])
    assert "cannot be pooled" in capsys.readouterr().err


PROTOCOL_SETTINGS = {"lin_vel_x": 0.6, "max_time_s": 60.0, "randomization": True, "pushes": False, "overrides": [],
                     "cases": [{"terrain": t, "level": lv, "difficulty": d} for t in ("flat", "height")
                               for lv, d in (("mid", 0.5), ("high", 1.0))]}


@pytest.mark.parametrize("change, named", [
    ({"pushes": True}, "pushes True (the protocol's: False)"),
    ({"overrides": ["env.terrain.stone_length_hard=0.13"]}, "overrides ['env.terrain.stone_length_hard=0.13']"),
    ({"lin_vel_x": 0.8}, "lin_vel_x 0.8 (the protocol's: 0.6)"),
    ({"max_time_s": 30.0}, "max_time_s 30.0"),
    ({"randomization": False}, "randomization False"),
    ({"cases": [{"terrain": "height", "level": "mid", "difficulty": 0.3}]},
     "'Height-varying (mid)' at d = 0.3 (the protocol's: 0.5)"),
])
def test_an_evaluation_off_the_protocol_is_refused_and_says_what_differs(tmp_path, change, named):
    """Rows named 'mid' and 'high' at other difficulties, pushes, other commands or changed configs
    would put numbers measured another way beside the paper's; the protocol's own settings pass."""
    path = _results(tmp_path / "p.json", "proposed", RATES, _pipeline(1000, 3000))
    data = json.loads(path.read_text())
    data["settings"].update(PROTOCOL_SETTINGS)
    path.write_text(json.dumps(data))
    assert read_column("proposed", str(path)).rates["Height-varying (mid)"] == 0.5
    data["settings"].update(change)
    path.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match="not evaluated on Table I's protocol") as err:
        read_column("proposed", str(path))
    assert named in str(err.value)


def test_the_protocol_is_what_robot_rl_evaluate_does_by_default():
    """table1 refuses what departs from results_file.PROTOCOL, so evaluate's defaults must be it."""
    from robot_rl.tools.evaluate import build_parser
    from robot_rl.tools.results_file import PROTOCOL

    args = build_parser().parse_args(["x.pt"])
    assert (args.vx, args.max_time_s, not args.no_randomization, args.pushes, args.override) == (
        PROTOCOL["lin_vel_x"], PROTOCOL["max_time_s"], PROTOCOL["randomization"], PROTOCOL["pushes"],
        PROTOCOL["overrides"])
