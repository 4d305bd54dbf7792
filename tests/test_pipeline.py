"""The three-stage pipeline on the CPU: hand-over of weights, manifest, resume of a killed stage."""

import json
import logging
from pathlib import Path

import pytest
import torch

from robot_rl.config import ConfigError
from robot_rl.training.checkpoints import latest_checkpoint
from robot_rl.training.pipeline import PipelineCfg, manifest_of, run_pipeline

COMMON = ["device=cpu", "env.num_envs=4", "agent.max_iterations=1", "agent.num_steps_per_env=4",
          "agent.save_interval=1"]


def test_pipeline_hands_weights_from_stage_to_stage(tmp_path, load_script):
    folder = run_pipeline(PipelineCfg(root=str(tmp_path), common=COMMON))
    manifest = json.loads((folder / "pipeline.json").read_text())
    runs = {s: manifest["stages"][s] for s in ("teacher", "distill", "finetune")}
    assert all(r["status"] == "done" for r in runs.values())
    ckpts = {s: latest_checkpoint(r["run_dir"]) for s, r in runs.items()}
    assert all(c is not None for c in ckpts.values())

    teacher = torch.load(ckpts["teacher"], weights_only=False)
    distill = torch.load(ckpts["distill"], weights_only=False)
    init = torch.load(folder / "finetune_init.pt", weights_only=False)
    # the distillation's teacher is the trained teacher's actor
    for k, v in teacher["actor_state_dict"].items():
        assert torch.equal(distill["teacher_state_dict"][k], v), k
    # the finetune starts from the distilled student's layers, the teacher's std and critic
    for k, v in distill["student_state_dict"].items():
        expected = teacher["actor_state_dict"][k] if k.startswith("distribution.") else v
        assert torch.equal(init["actor_state_dict"][k], expected), k
    for k, v in teacher["critic_state_dict"].items():
        assert torch.equal(init["critic_state_dict"][k], v), k
    assert runs["finetune"]["start_checkpoint"] == str(folder / "finetune_init.pt")
    # provenance of every stage: one session each, on this CPU, from this checkout
    for r in runs.values():
        (session,) = r["sessions"]
        assert session["device"] == "cpu" and session["iterations"] == [0, 1] and session["wall_s"] > 0
        assert session["num_envs"] == 4 and session["commit"]
    # a stage's checkpoint finds its pipeline's manifest (evaluate records it per column)
    assert manifest_of(ckpts["finetune"]) == manifest
    # the provenance table of scripts/provenance.py
    provenance = load_script("provenance")
    rows = provenance.table(manifest).splitlines()[2:]
    assert [r.split(" | ")[0] for r in rows] == ["| teacher", "| distill", "| finetune"]
    assert all(" | done | 1 | " in r and " | cpu | " in r and " | 4 |" in r for r in rows), rows


def test_killed_stage_resumes_from_its_last_checkpoint(tmp_path):
    folder = run_pipeline(PipelineCfg(root=str(tmp_path), common=COMMON))
    manifest_path = folder / "pipeline.json"
    manifest = json.loads(manifest_path.read_text())
    # pretend the finetune was killed after its first checkpoint
    manifest["stages"]["finetune"]["status"] = "running"
    manifest_path.write_text(json.dumps(manifest))
    run_dir = manifest["stages"]["finetune"]["run_dir"]
    before = latest_checkpoint(run_dir)
    again = run_pipeline(PipelineCfg(resume=str(folder), common=COMMON + [],
                                     stage_overrides={"finetune": ["agent.max_iterations=3"]}))
    assert again == folder
    after = json.loads(manifest_path.read_text())["stages"]["finetune"]
    assert after["status"] == "done" and after["run_dir"] == run_dir
    assert latest_checkpoint(run_dir).name == "model_2.pt" and before.name == "model_0.pt"


def test_iterations_of_a_call_killed_before_it_recorded_get_a_session_of_their_own(tmp_path, load_script):
    """A call killed at its time limit leaves checkpoints but no session record; the next session
    must start its range at its checkpoint, not claim the killed call's iterations (and wall time)."""
    from robot_rl.training.train import resolve_train_cfg, train

    common = [c for c in COMMON if not c.startswith("agent.max_iterations")] + ["agent.max_iterations=50"]
    folder = run_pipeline(PipelineCfg(root=str(tmp_path), common=common, stage_overrides={"teacher": ["max_time_s=0"]}))
    run_dir = json.loads((folder / "pipeline.json").read_text())["stages"]["teacher"]["run_dir"]
    # the killed call: it trained the teacher on (iterations 1 and 2) and died before recording them
    train(resolve_train_cfg([], [f"resume={run_dir}", "agent.max_iterations=3", "device=cpu"]))
    run_pipeline(PipelineCfg(resume=str(folder), common=common, stage_overrides={"teacher": ["max_time_s=0"]}))
    teacher = json.loads((folder / "pipeline.json").read_text())["stages"]["teacher"]
    assert [s["iterations"] for s in teacher["sessions"]] == [[0, 1], [1, 3], [3, 4]]
    assert "unrecorded" in teacher["sessions"][1] and "wall_s" not in teacher["sessions"][1]
    assert teacher["iterations"] == 4
    row = load_script("provenance").table({"stages": {"teacher": teacher}}).splitlines()[2]
    assert " | 4 | " in row and "+ unrecorded (2 iterations)" in row and " | cpu | " in row, row
    # the other way round: the last checkpoint gone, the next session starts where the one left does
    (Path(run_dir) / "model_3.pt").unlink()
    run_pipeline(PipelineCfg(resume=str(folder), common=common, stage_overrides={"teacher": ["max_time_s=0"]}))
    teacher = json.loads((folder / "pipeline.json").read_text())["stages"]["teacher"]
    assert [s["iterations"] for s in teacher["sessions"]][-1] == [3, 4]
    # a stage closed by its spent budget after another killed call: those iterations get theirs too
    train(resolve_train_cfg([], [f"resume={run_dir}", "agent.max_iterations=6", "device=cpu"]))
    run_pipeline(PipelineCfg(resume=str(folder), common=common, stage_budget_s={"teacher": 0.0},
                             stage_overrides={"distill": ["max_time_s=0"]}))
    teacher = json.loads((folder / "pipeline.json").read_text())["stages"]["teacher"]
    assert teacher["status"] == "done" and teacher["iterations"] == 6
    assert teacher["sessions"][-1]["iterations"] == [4, 6] and "unrecorded" in teacher["sessions"][-1]


def test_time_budgets_stop_or_close_a_stage(tmp_path):
    """``max_time_s`` stops a stage resumably (the pipeline halts); ``budget_s`` closes it and moves on."""
    common = [c for c in COMMON if not c.startswith("agent.max_iterations")] + ["agent.max_iterations=50"]
    folder = run_pipeline(PipelineCfg(root=str(tmp_path), common=common,
                                      stage_overrides={"teacher": ["max_time_s=0"]}))
    manifest = json.loads((folder / "pipeline.json").read_text())
    teacher = manifest["stages"]["teacher"]
    # a zero budget is spent by the first iteration: one iteration, a checkpoint, the stage left open
    assert teacher["status"] == "stopped" and teacher["iterations"] == 1
    assert latest_checkpoint(teacher["run_dir"]).name == "model_0.pt"
    assert "distill" not in manifest["stages"]

    # resumed with a small closing budget: one more iteration (model_1), then the stage is closed;
    # a zero budget closes the distillation after the one iteration it needs for a checkpoint
    run_pipeline(PipelineCfg(resume=str(folder), common=common,
                             stage_budget_s={"teacher": 1e-3, "distill": 0.0},
                             stage_overrides={"finetune": ["max_time_s=0"]}))
    stages = json.loads((folder / "pipeline.json").read_text())["stages"]
    assert stages["teacher"]["iterations"] == 2 and stages["teacher"]["closed_by"] == "budget_s=0.001"
    assert latest_checkpoint(stages["teacher"]["run_dir"]).name == "model_1.pt"
    assert stages["distill"]["status"] == "done" and stages["distill"]["iterations"] == 1
    assert stages["finetune"]["status"] == "stopped"

    # a spent budget closes a stage that has a checkpoint without training it further
    run_pipeline(PipelineCfg(resume=str(folder), common=common, stage_budget_s={"finetune": 0.0}))
    finetune = json.loads((folder / "pipeline.json").read_text())["stages"]["finetune"]
    assert finetune["status"] == "done" and finetune["iterations"] == 1
    assert latest_checkpoint(finetune["run_dir"]).name == "model_0.pt"


def test_cli_rejects_a_budget_that_is_not_a_number():
    import pytest

    from robot_rl.cli import cmd_pipeline
    from robot_rl.config import ConfigError

    with pytest.raises(ConfigError, match="teacher.budget_s must be a number of seconds"):
        cmd_pipeline(["teacher.budget_s=ten"])
    # reopen= is the pipeline's own key, not a config override passed to every stage
    with pytest.raises(ConfigError, match="give resume=<folder> too"):
        cmd_pipeline(["reopen=distill"])


def test_reopen_trains_a_closed_stage_on_and_restarts_the_stages_after_it(tmp_path):
    folder = run_pipeline(PipelineCfg(root=str(tmp_path), common=COMMON))
    first = json.loads((folder / "pipeline.json").read_text())["stages"]
    old_finetune_run = first["finetune"]["run_dir"]
    again = run_pipeline(PipelineCfg(resume=str(folder), reopen="distill", common=COMMON,
                                     stage_overrides={"distill": ["agent.max_iterations=3"]}))
    manifest = json.loads((again / "pipeline.json").read_text())
    distill, finetune = manifest["stages"]["distill"], manifest["stages"]["finetune"]
    # the distillation went on in its own run folder, from model_0 to model_2
    assert distill["status"] == "done" and distill["run_dir"] == first["distill"]["run_dir"]
    assert latest_checkpoint(distill["run_dir"]).name == "model_2.pt"
    assert distill["reopened"][0]["iterations"] == 1
    assert [s["iterations"] for s in distill["sessions"]] == [[0, 1], [1, 3]]
    # the finetune started again from the new student; the old one is kept as superseded
    assert finetune["from_student"].endswith("model_2.pt") and finetune["run_dir"] != old_finetune_run
    assert [s["stage"] for s in manifest["superseded"]] == ["finetune"]
    assert manifest["superseded"][0]["run_dir"] == old_finetune_run and Path(old_finetune_run).is_dir()
    student = torch.load(latest_checkpoint(distill["run_dir"]), weights_only=False)["student_state_dict"]
    init = torch.load(folder / "finetune_init.pt", weights_only=False)["actor_state_dict"]
    assert all(torch.equal(init[k], v) for k, v in student.items() if not k.startswith("distribution."))


def test_reopen_needs_an_existing_stage_with_a_checkpoint(tmp_path):
    import pytest

    from robot_rl.config import ConfigError
    with pytest.raises(ConfigError, match="resume=<folder>"):
        run_pipeline(PipelineCfg(root=str(tmp_path), reopen="distill", common=COMMON))
    folder = run_pipeline(PipelineCfg(root=str(tmp_path), common=COMMON))
    with pytest.raises(ConfigError, match="not a stage"):
        run_pipeline(PipelineCfg(resume=str(folder), reopen="student", common=COMMON))


def test_the_graphed_learners_run_every_stage(tmp_path, monkeypatch):
    """agent.graphed_update=true (the CUDA default) through rsl-rl's runners: GraphedPPO for the
    teacher and finetune, GraphedDistillation for the student (eager on the CPU)."""
    from robot_rl.training.graphed_distillation import GraphedDistillation
    from robot_rl.training.graphed_ppo import GraphedPPO

    calls = []
    for cls in (GraphedPPO, GraphedDistillation):
        original = cls.update
        monkeypatch.setattr(cls, "update", lambda self, _o=original, _n=cls.__name__: (calls.append(_n), _o(self))[1])
    folder = run_pipeline(PipelineCfg(root=str(tmp_path), common=COMMON + ["agent.graphed_update=true"]))
    stages = json.loads((folder / "pipeline.json").read_text())["stages"]
    assert all(stages[s]["status"] == "done" for s in ("teacher", "distill", "finetune"))
    assert calls == ["GraphedPPO", "GraphedDistillation", "GraphedPPO"]  # one iteration per stage
    distill = torch.load(stages["distill"]["final_checkpoint"], weights_only=False)
    assert set(distill) >= {"student_state_dict", "teacher_state_dict", "optimizer_state_dict"}


def test_a_session_records_the_code_it_started_with(tmp_path, monkeypatch):
    """A commit made while a stage trains (hours on a CPU) must not be credited with its result:
    each stage's provenance is taken before its training starts."""
    import robot_rl.training.pipeline as pipeline

    trained = []
    real_train = pipeline.train

    def train(*args, **kwargs):
        trained.append(1)
        return real_train(*args, **kwargs)

    monkeypatch.setattr(pipeline, "train", train)
    monkeypatch.setattr(pipeline, "provenance", lambda device: {"device": "cpu", "commit": f"after {len(trained)} runs"})
    folder = run_pipeline(PipelineCfg(root=str(tmp_path), common=COMMON))
    stages = json.loads((folder / "pipeline.json").read_text())["stages"]
    assert [stages[s]["sessions"][0]["commit"] for s in ("teacher", "distill", "finetune")] == \
        ["after 0 runs", "after 1 runs", "after 2 runs"]


def test_stage_overrides_may_delete_or_add_keys(monkeypatch):
    """``~finetune.<key>`` deletes a key of the finetune's config only (e.g. its noise ramp), and
    ``+finetune.<key>=v`` adds one; both reach that stage's config and no other."""
    from robot_rl import cli
    from robot_rl.training import pipeline
    from robot_rl.training.train import resolve_train_cfg

    seen = {}
    monkeypatch.setattr(pipeline, "run_pipeline", lambda cfg: seen.setdefault("cfg", cfg))
    cli.cmd_pipeline(["~finetune.env.curriculum.policy_noise", "finetune.env.observations.policy.enable_noise=false",
                      "+finetune.env.curriculum.policy_noise.params.start_steps=5", "env.num_envs=2"])
    cfg = seen["cfg"]
    assert cfg.stage_overrides["finetune"][:2] == ["~env.curriculum.policy_noise",
                                                   "env.observations.policy.enable_noise=false"]
    assert cfg.common == ["env.num_envs=2"] and "teacher" not in cfg.stage_overrides
    ft = resolve_train_cfg([], ["task=G1-Stones-Finetune", *cfg.stage_overrides["finetune"][:2]])
    assert ft.env.curriculum == {} and not ft.env.observations["policy"].enable_noise


def test_the_cli_logs_the_record_saved_last_and_only_then(monkeypatch, caplog, tmp_path):
    """``robot-rl pipeline`` ends with "pipeline record saved: <folder>" once run_pipeline has
    returned (scripts/device_run.sh relies on it), and a pipeline that fails does not log it."""
    from robot_rl import cli
    from robot_rl.training import pipeline

    monkeypatch.setattr(pipeline, "run_pipeline", lambda cfg: tmp_path / "2026-12-23_proposed")
    with caplog.at_level(logging.INFO, logger="robot_rl"):
        assert cli.cmd_pipeline(["env.num_envs=2"]) == 0
    assert caplog.records[-1].getMessage() == f"pipeline record saved: {tmp_path / '2026-12-23_proposed'}"
    caplog.clear()

    def fails(cfg):
        raise ConfigError("stage teacher of x recorded the checkpoint y, which is not there")

    monkeypatch.setattr(pipeline, "run_pipeline", fails)
    with caplog.at_level(logging.INFO, logger="robot_rl"), pytest.raises(ConfigError):
        cli.cmd_pipeline(["env.num_envs=2"])
    assert not any("record saved" in r.getMessage() for r in caplog.records)


def test_an_explicit_commit_wins_over_the_trees_git_state(monkeypatch):
    """The GPU machine's copy of the tree answered ``git rev-parse`` with an older session's commit;
    ROBOT_RL_COMMIT, set by whoever launched the run, is what gets recorded; without it, git's."""
    from robot_rl.training.pipeline import provenance

    monkeypatch.setenv("ROBOT_RL_COMMIT", "abc1234")
    assert provenance("cpu") == {"device": "cpu", "commit": "abc1234"}
    monkeypatch.delenv("ROBOT_RL_COMMIT")
    commit = provenance("cpu")["commit"]
    if not (Path(__file__).parents[1] / ".git").exists():
        pytest.skip("not a git checkout: no commit to read")
    assert commit is not None and commit != "abc1234" and len(commit.split("+")[0]) >= 7


def test_a_continued_ablation_keeps_its_planner_in_the_stages_it_starts_again(tmp_path):
    """resume= without variant= continues the recorded variant: a stage that starts again (here
    the finetune after reopen=distill) gets the ablation's overrides, and the manifest keeps its
    variant; a different variant for the same pipeline is refused."""
    import pytest

    from robot_rl.config import ConfigError, load_yaml

    folder = run_pipeline(PipelineCfg(root=str(tmp_path), variant="fixed_T", common=COMMON))
    assert folder.name.endswith("_fixed_T")
    again = run_pipeline(PipelineCfg(resume=str(folder), reopen="distill", common=COMMON))
    manifest = json.loads((again / "pipeline.json").read_text())
    assert manifest["variant"] == "fixed_T"
    finetune_cfg = load_yaml(Path(manifest["stages"]["finetune"]["run_dir"]) / "config.yaml")
    assert finetune_cfg["env"]["reference"]["fixed_step_time"] == 0.4
    with pytest.raises(ConfigError, match="recorded as 'fixed_T'"):
        run_pipeline(PipelineCfg(resume=str(folder), variant="proposed", common=COMMON))


def test_a_pipeline_seed_reaches_the_stages_a_later_invocation_starts(tmp_path):
    """seed= of a new pipeline is recorded: a resume without it gives the stages it starts again
    (here the finetune after reopen=distill) the same seed; another seed for it is refused, as is a
    seed that is not an integer."""
    import pytest

    from robot_rl import cli
    from robot_rl.config import ConfigError, load_yaml

    folder = run_pipeline(PipelineCfg(root=str(tmp_path), seed=7, common=COMMON))
    assert folder.name.endswith("_proposed_seed7")
    manifest = json.loads((folder / "pipeline.json").read_text())
    assert manifest["seed"] == 7
    assert load_yaml(Path(manifest["stages"]["teacher"]["run_dir"]) / "config.yaml")["seed"] == 7
    old_finetune = manifest["stages"]["finetune"]["run_dir"]
    again = run_pipeline(PipelineCfg(resume=str(folder), reopen="distill", common=COMMON))
    manifest = json.loads((again / "pipeline.json").read_text())
    assert manifest["stages"]["finetune"]["run_dir"] != old_finetune
    assert load_yaml(Path(manifest["stages"]["finetune"]["run_dir"]) / "config.yaml")["seed"] == 7
    with pytest.raises(ConfigError, match="recorded with seed=7"):
        run_pipeline(PipelineCfg(resume=str(folder), seed=8, common=COMMON))
    with pytest.raises(ConfigError, match="seed must be an integer"):
        cli.cmd_pipeline(["seed=one"])


def _log_course_completion(run_dir: Path, steps: range, value: float, session_time: int) -> None:
    """An events file as a training session writes it, named as if its writer started at
    ``session_time`` (the unix time in the name orders a run's sessions)."""
    from torch.utils.tensorboard import SummaryWriter

    scratch = run_dir / f"scratch_{session_time}"
    with SummaryWriter(log_dir=str(scratch)) as writer:
        for step in steps:
            writer.add_scalar("Episode_Termination/course_completed", value, step)
    (written,) = scratch.glob("events.out.tfevents.*")
    written.rename(run_dir / f"events.out.tfevents.{session_time}.host.1.0")
    scratch.rmdir()


def test_a_later_session_wins_where_two_logged_the_same_iteration(tmp_path):
    from robot_rl.training.curves import load_scalars, recent_mean

    _log_course_completion(tmp_path, range(0, 10), 1.0, session_time=2_000_000_000)
    _log_course_completion(tmp_path, range(5, 15), 0.25, session_time=2_000_000_100)
    (series,) = load_scalars(tmp_path).values()
    assert [s for s, _ in series] == list(range(15))
    assert dict(series)[4] == 1.0 and dict(series)[5] == 0.25  # the resumed session's value
    assert recent_mean(tmp_path, "Episode_Termination/course_completed", 5) == 0.25
    assert abs(recent_mean(tmp_path, "Episode_Termination/course_completed", 15) - (5 + 10 * 0.25) / 15) < 1e-6
    assert recent_mean(tmp_path, "Train/mean_reward", 5) is None
    assert recent_mean(tmp_path / "empty", "Episode_Termination/course_completed", 5) is None


def test_course_completion_is_weighted_by_the_episodes_that_ended(tmp_path, caplog):
    """After a resume every world starts together: a few iterations see one early failure each, then
    one sees a crowd of finished courses. The gate's mean is the share over all those episodes
    (closed form below), not the mean of per-iteration shares."""
    from torch.utils.tensorboard import SummaryWriter

    from robot_rl.training.curves import load_scalars, recent_mean, window_mean

    # iterations 0-8: one episode each, a failure; iteration 9: 91 episodes, 90 completed
    shares = [0.0] * 9 + [90 / 91]
    counts = [1] * 9 + [91]
    with SummaryWriter(log_dir=str(tmp_path)) as writer:
        for step, (share, count) in enumerate(zip(shares, counts)):
            writer.add_scalar("Episode_Termination/course_completed", share, step)
            writer.add_scalar("Episode/count", count, step)
            writer.add_scalar("Policy/mean_std", 0.1 * step, step)
    weighted = recent_mean(tmp_path, "Episode_Termination/course_completed", 10)
    assert weighted == pytest.approx(90 / 100)  # 90 completed of 100 episodes
    assert sum(shares) / 10 < 0.1  # the per-iteration mean the gate used to read
    # the gate lets a budget close this teacher (0.9 >= 0.8), says so in the log and records it
    from robot_rl.training.pipeline import completion_gate

    entry = {"run_dir": str(tmp_path)}
    with caplog.at_level("INFO", logger="robot_rl.training.pipeline"):
        assert completion_gate(PipelineCfg(stage_min_completion={"teacher": 0.8}, completion_window=10),
                               "teacher", entry) is None
    assert entry["course_completed"] == 0.9
    assert "0.900 of the episodes of its last 10 iterations completed their course" in caplog.text
    why = completion_gate(PipelineCfg(stage_min_completion={"teacher": 0.95}, completion_window=10), "teacher", entry)
    assert why is not None and "0.900, below teacher.min_completion=0.95" in why
    series = load_scalars(tmp_path)
    assert window_mean(series, "Episode_Termination/course_completed", 0, 8) == 0.0
    assert window_mean(series, "Episode_Termination/course_completed", 20, 30) is None
    # not an episode mean: a plain mean over the iterations, whatever the counts
    assert window_mean(series, "Policy/mean_std", 0, 9) == pytest.approx(0.45)
    # a count missing for an iteration of the window: no weighting, rather than a wrong one
    del series["Episode/count"][3]
    assert window_mean(series, "Episode_Termination/course_completed", 0, 9) == pytest.approx(sum(shares) / 10)


def test_a_budget_closes_a_stage_only_once_it_completes_courses(tmp_path):
    """``teacher.min_completion``: a spent budget leaves a teacher that does not yet finish its
    courses open (the pipeline stops before the distillation) and closes it once it does."""
    gate = {"teacher": 0.8}
    common = [c for c in COMMON if not c.startswith("agent.max_iterations")] + ["agent.max_iterations=50"]
    folder = run_pipeline(PipelineCfg(root=str(tmp_path), common=common, stage_budget_s={"teacher": 1e-3},
                                      stage_min_completion=gate))
    manifest = json.loads((folder / "pipeline.json").read_text())
    teacher = manifest["stages"]["teacher"]
    # an iteration of four envs finishes no course: the stage stays open, the distillation waits
    assert teacher["status"] == "stopped" and "closed_by" not in teacher
    assert teacher["course_completed"] is None or teacher["course_completed"] < 0.8
    assert "distill" not in manifest["stages"]

    # later sessions that finish 85 % of their courses
    _log_course_completion(Path(teacher["run_dir"]), range(100, 160), 0.85, session_time=4_000_000_000)
    # a spent budget does not close it below a stricter bar either...
    run_pipeline(PipelineCfg(resume=str(folder), common=common, stage_budget_s={"teacher": 0.0},
                             stage_min_completion={"teacher": 0.9}))
    teacher = json.loads((folder / "pipeline.json").read_text())["stages"]["teacher"]
    assert teacher["status"] == "stopped" and teacher["course_completed"] == 0.85
    # ...and closes it at 0.8, after which the other stages run as before
    run_pipeline(PipelineCfg(resume=str(folder), common=COMMON, stage_budget_s={"teacher": 0.0},
                             stage_min_completion=gate))
    stages = json.loads((folder / "pipeline.json").read_text())["stages"]
    assert stages["teacher"]["status"] == "done" and stages["teacher"]["closed_by"] == "budget_s=0.0"
    assert stages["teacher"]["course_completed"] == 0.85
    assert stages["distill"]["status"] == stages["finetune"]["status"] == "done"


def test_cli_checks_the_completion_bar():
    import pytest

    from robot_rl.cli import cmd_pipeline
    from robot_rl.config import ConfigError

    with pytest.raises(ConfigError, match=r"teacher.min_completion is a share .* in \[0, 1\]"):
        cmd_pipeline(["teacher.min_completion=80"])
    with pytest.raises(ConfigError, match="teacher.min_completion"):
        cmd_pipeline(["teacher.min_completion=most"])
    with pytest.raises(ConfigError, match="completion_window is a number of iterations"):
        cmd_pipeline(["completion_window=0"])


def test_a_copied_pipeline_trains_in_the_copy_while_the_original_is_still_there(tmp_path):
    """The fifteenth session resumed a copy of a pipeline in a second work folder on a warm GPU
    machine that still held the original: the copy's recorded paths existed, so the stage trained
    on in the original and the copy recorded a checkpoint it did not hold. The copy must train in
    itself and leave the original as it was."""
    import shutil

    folder = run_pipeline(PipelineCfg(root=str(tmp_path / "first"), common=COMMON,
                                      stage_overrides={"teacher": ["agent.max_iterations=2", "max_time_s=0.001"]}))
    original_manifest = (folder / "pipeline.json").read_text()
    original_files = sorted(p.relative_to(folder) for p in folder.rglob("*") if p.is_file())
    copy = tmp_path / "second" / folder.name
    shutil.copytree(folder, copy)
    run_pipeline(PipelineCfg(resume=str(copy), common=COMMON, stage_overrides={"teacher": ["agent.max_iterations=2"]}))
    teacher = json.loads((copy / "pipeline.json").read_text())["stages"]["teacher"]
    assert teacher["status"] == "done" and teacher["iterations"] == 2
    for key in ("run_dir", "final_checkpoint"):
        assert teacher[key].startswith(str(copy.resolve())), (key, teacher[key])
    assert Path(teacher["final_checkpoint"]).exists()
    assert (folder / "pipeline.json").read_text() == original_manifest  # the original untouched
    assert sorted(p.relative_to(folder) for p in folder.rglob("*") if p.is_file()) == original_files


def test_a_moved_pipeline_resumes_from_its_own_checkpoints(tmp_path):
    """Paths in pipeline.json are absolute; a pipeline unpacked elsewhere (the GPU machine's
    /root/pl copied to a workstation) continues its open stage instead of training it from scratch,
    and one whose checkpoints are gone says so."""
    import shutil

    import pytest

    from robot_rl.config import ConfigError

    folder = run_pipeline(PipelineCfg(root=str(tmp_path / "gpu"), common=COMMON,
                                      stage_overrides={"teacher": ["agent.max_iterations=2", "max_time_s=0.001"]}))
    old = json.loads((folder / "pipeline.json").read_text())["stages"]["teacher"]
    assert old["status"] == "stopped" and old["iterations"] == 1  # its time ran out after one, left open
    moved = tmp_path / "workstation" / folder.name
    shutil.copytree(folder, moved)
    shutil.rmtree(tmp_path / "gpu")
    run_pipeline(PipelineCfg(resume=str(moved), common=COMMON, stage_overrides={"teacher": ["agent.max_iterations=2"]}))
    teacher = json.loads((moved / "pipeline.json").read_text())["stages"]["teacher"]
    assert teacher["run_dir"].startswith(str(moved.resolve()))
    assert teacher["status"] == "done" and teacher["iterations"] == 2
    assert [s["iterations"] for s in teacher["sessions"]] == [[0, 1], [1, 2]]  # resumed, not restarted
    # checkpoints deleted: an error that says what is missing, not a silent fresh start
    for ckpt in Path(teacher["run_dir"]).glob("model_*.pt"):
        ckpt.unlink()
    manifest = json.loads((moved / "pipeline.json").read_text())
    manifest["stages"]["teacher"]["status"] = "stopped"
    (moved / "pipeline.json").write_text(json.dumps(manifest))
    with pytest.raises(ConfigError, match="recorded the checkpoint .* which is not there"):
        run_pipeline(PipelineCfg(resume=str(moved), common=COMMON))
