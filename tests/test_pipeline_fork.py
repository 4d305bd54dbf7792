"""``robot-rl pipeline fork=<teacher checkpoint> seed=<n>``: a new pipeline that goes on from another's teacher."""

import json
from pathlib import Path

import pytest
import torch

from robot_rl.config import ConfigError, load_yaml
from robot_rl.training.checkpoints import latest_checkpoint
from robot_rl.training.fork import INHERITED_EVENTS, inherited_sessions
from robot_rl.training.pipeline import PipelineCfg, run_pipeline

COMMON = ["device=cpu", "env.num_envs=4", "agent.num_steps_per_env=4", "agent.save_interval=1"]
TAG = "Loss/value"
"""A scalar every PPO iteration logs."""


def _series(events_file: Path, tag: str) -> dict[int, float]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(events_file), size_guidance={"scalars": 0})
    acc.Reload()
    return {e.step: e.value for e in acc.Scalars(tag)}


@pytest.fixture(scope="module")
def parent(tmp_path_factory) -> Path:
    """A pipeline of seed 5 whose teacher trained 3 iterations (checkpoints 0, 1, 2), then stopped."""
    root = tmp_path_factory.mktemp("parent")
    return run_pipeline(PipelineCfg(root=str(root), seed=5, common=COMMON + ["agent.max_iterations=3"],
                                    stage_overrides={"distill": ["max_time_s=0"]}))


def test_a_fork_goes_on_from_the_parents_checkpoint_under_its_own_seed(parent, tmp_path, load_script):
    from robot_rl.training.curves import load_scalars

    parent_manifest = (parent / "pipeline.json").read_text()
    parent_run = Path(json.loads(parent_manifest)["stages"]["teacher"]["run_dir"])
    fork_point = parent_run / "model_1.pt"  # an earlier checkpoint than the parent's last (model_2)
    folder = run_pipeline(PipelineCfg(root=str(tmp_path), fork=str(fork_point), seed=6,
                                      common=COMMON + ["agent.max_iterations=4"],
                                      stage_overrides={"distill": ["max_time_s=0"]}))
    assert folder.name.endswith("_proposed_seed6_fork")
    manifest = json.loads((folder / "pipeline.json").read_text())
    assert manifest["seed"] == 6 and manifest["variant"] == "proposed"
    assert manifest["forked_from"]["pipeline"] == parent.name
    assert manifest["forked_from"]["seed"] == 5 and manifest["forked_from"]["iterations"] == 2
    assert manifest["forked_from"]["checkpoint"] == f"teacher/{parent_run.name}/model_1.pt"

    teacher = manifest["stages"]["teacher"]
    run_dir = Path(teacher["run_dir"])
    assert run_dir.parent == folder / "teacher" and teacher["iterations"] == 4 and teacher["status"] == "done"
    inherited, own = teacher["sessions"]
    # the parent's one session [0, 3) cut at the checkpoint: two thirds of its iterations and wall time
    parent_session = json.loads(parent_manifest)["stages"]["teacher"]["sessions"][0]
    assert inherited["iterations"] == [0, 2] and inherited["inherited_from"] == parent.name
    assert inherited["wall_s_share"] == pytest.approx(2 / 3, abs=1e-4)
    assert inherited["wall_s"] == pytest.approx(parent_session["wall_s"] * 2 / 3, abs=0.1)
    assert own["iterations"] == [2, 4] and own["device"] == "cpu" and "inherited_from" not in own

    # the resume started from the parent's weights at iteration 2 under seed 6
    assert load_yaml(run_dir / "config_resume.yaml")["seed"] == 6
    assert load_yaml(run_dir / "config.yaml")["seed"] == 5  # the parent's, as copied
    start = torch.load(run_dir / "model_1.pt", weights_only=False)
    original = torch.load(fork_point, weights_only=False)
    for k, v in original["actor_state_dict"].items():
        assert torch.equal(start["actor_state_dict"][k], v), k
    assert latest_checkpoint(run_dir).name == "model_3.pt"

    # the inherited scalars stop at the fork's checkpoint, though the parent logged iteration 2 too
    parent_steps = sorted(load_scalars(parent_run)[TAG])
    assert [s for s, _ in parent_steps] == [0, 1, 2]
    inherited_values = _series(run_dir / INHERITED_EVENTS, TAG)
    assert sorted(inherited_values) == [0, 1]
    assert all(inherited_values[s] == pytest.approx(v) for s, v in parent_steps[:2])
    assert [s for s, _ in load_scalars(run_dir)[TAG]] == [0, 1, 2, 3]

    # the parent is untouched
    assert (parent / "pipeline.json").read_text() == parent_manifest
    assert latest_checkpoint(parent_run).name == "model_2.pt"

    # provenance names the inherited iterations
    rows = load_script("provenance").table(manifest).splitlines()
    (row,) = [r for r in rows if r.startswith("| teacher")]
    assert f"| 4 (2 of them trained in {parent.name} before the fork) |" in row, row


def test_a_fork_is_refused_without_a_new_seed_or_with_another_variant(parent, tmp_path):
    from robot_rl import cli

    run = Path(json.loads((parent / "pipeline.json").read_text())["stages"]["teacher"]["run_dir"])
    ckpt = str(run / "model_1.pt")
    with pytest.raises(ConfigError, match="needs seed=<n>"):
        cli.cmd_pipeline([f"fork={ckpt}", f"root={tmp_path}", *COMMON])
    with pytest.raises(ConfigError, match="the parent's own"):
        run_pipeline(PipelineCfg(root=str(tmp_path), fork=ckpt, seed=5, common=COMMON))
    with pytest.raises(ConfigError, match="drop variant="):
        run_pipeline(PipelineCfg(root=str(tmp_path), fork=ckpt, seed=6, variant="fixed_T", common=COMMON))
    with pytest.raises(ConfigError, match="give one"):
        run_pipeline(PipelineCfg(root=str(tmp_path), fork=ckpt, seed=6, resume=str(parent), common=COMMON))
    distill_run = json.loads((parent / "pipeline.json").read_text())["stages"]["distill"]["run_dir"]
    with pytest.raises(ConfigError, match="not a teacher checkpoint"):
        run_pipeline(PipelineCfg(root=str(tmp_path), fork=distill_run, seed=6, common=COMMON))
    assert list(tmp_path.iterdir()) == []  # nothing was created by a refused fork


def test_inherited_sessions_are_cut_at_the_fork_and_later_ones_dropped():
    sessions = [{"iterations": [0, 100], "wall_s": 50.0, "device": "A", "inherited_from": "grandparent"},
                {"iterations": [100, 300], "wall_s": 80.0, "device": "B"},
                {"iterations": [300, 400], "wall_s": 40.0, "device": "C"}]
    kept = inherited_sessions(sessions, 150, "parent")
    assert [s["iterations"] for s in kept] == [[0, 100], [100, 150]]
    assert kept[0]["wall_s"] == 50.0 and "wall_s_share" not in kept[0]
    assert kept[1]["wall_s"] == 20.0 and kept[1]["wall_s_share"] == 0.25 and kept[1]["device"] == "B"
    # a parent that was a fork itself: its inherited iterations keep naming where they ran
    assert [s["inherited_from"] for s in kept] == ["grandparent", "parent"]
    assert sessions[1]["iterations"] == [100, 300]  # the parent's records are not changed
