"""The three-stage pipeline on the CPU: hand-over of weights, manifest, resume of a killed stage."""

import json

import torch

from robot_rl.training.checkpoints import latest_checkpoint
from robot_rl.training.pipeline import PipelineCfg, run_pipeline

COMMON = ["device=cpu", "env.num_envs=4", "agent.max_iterations=1", "agent.num_steps_per_env=4",
          "agent.save_interval=1"]


def test_pipeline_hands_weights_from_stage_to_stage(tmp_path):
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
