"""robot-rl export: TorchScript and ONNX agree with the eager rsl-rl policy; policy.json describes the inputs."""

import json

import numpy as np
import onnxruntime as ort
import pytest
import torch
from tensordict import TensorDict

from robot_rl.tools.export import ExportMismatchError, export_policy
from robot_rl.tools.loading import load_policy
from robot_rl.training.train import resolve_train_cfg, train


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    run = train(resolve_train_cfg([], ["task=G1-Flat-Baseline", "env.num_envs=4", "agent.max_iterations=1",
                                       "agent.num_steps_per_env=4", "device=cpu", f"log_root={root}"]))
    return run, export_policy(run, root / "exported")


def test_exported_models_match_the_eager_policy(exported):
    run, res = exported
    assert res.max_abs_diff["torchscript"] <= 1e-5 and res.max_abs_diff["onnx"] <= 1e-5
    policy = load_policy(run, "cpu").policy
    gen = torch.Generator().manual_seed(1)
    norm = policy.obs_normalizer  # inputs spread like the training observations
    x = norm.mean + 2.0 * norm.std * torch.randn(64, 193, generator=gen)
    with torch.inference_mode():
        eager = policy(TensorDict({"policy": x}, batch_size=[64]))
        jit = torch.jit.load(str(res.files["torchscript"]))(x)
    onnx = ort.InferenceSession(str(res.files["onnx"])).run(None, {"obs": x.numpy()})[0]
    assert eager.shape == (64, 21)
    assert (jit - eager).abs().max() <= 1e-5
    assert np.abs(onnx - eager.numpy()).max() <= 1e-5
    # the normaliser (updated by the training iteration) is part of the exported models
    assert policy.obs_normalization and not torch.allclose(norm.mean, torch.zeros(193))


def test_policy_json_layout(exported):
    _, res = exported
    layout = json.loads(res.files["layout"].read_text())
    assert layout == res.layout
    assert layout["obs_dim"] == 193 and layout["action_dim"] == 21 and layout["obs_groups"] == ["policy"]
    names = [t["name"] for t in layout["obs_terms"]]
    assert names == ["base_ang_vel", "projected_gravity", "velocity_command", "joint_pos", "joint_vel",
                     "last_action", "height_scan"]
    offsets = [t["offset"] for t in layout["obs_terms"]]
    dims = [t["dim"] for t in layout["obs_terms"]]
    assert offsets == list(np.cumsum([0] + dims[:-1])) and sum(dims) == 193
    scan = layout["obs_terms"][-1]
    assert scan["clip"] == 1.0 and layout["height_scan"]["num_x"] == 11
    assert layout["obs_terms"][4]["scale"] == 0.05 and layout["obs_terms"][2]["scale"] == 2.0
    assert layout["action_scale"] == 0.25 and layout["step_dt"] == pytest.approx(0.02)
    assert len(layout["default_joint_pos"]) == 21 and layout["default_joint_pos"][3] == pytest.approx(0.46)
    assert layout["kp"][3] == pytest.approx(150.0) and layout["kd"][3] == pytest.approx(4.0)


def test_mismatch_raises(exported, tmp_path):
    run, _ = exported
    with pytest.raises(ExportMismatchError):
        export_policy(run, tmp_path, atol=-1.0, num_random=4)


def test_ship_writes_a_small_checkpoint_that_acts_like_the_run(exported, tmp_path):
    from robot_rl.tools.export import main, ship_policy

    run, _ = exported
    res = ship_policy(run, tmp_path / "shipped")
    shipped = sorted(p.name for p in (tmp_path / "shipped").iterdir())
    assert shipped == ["config.yaml", "exported", "model_0.pt"]
    saved = torch.load(tmp_path / "shipped" / "model_0.pt", weights_only=False)
    assert set(saved) == {"actor_state_dict", "iter", "infos"} and saved["infos"] is None
    full = sorted(run.glob("model_*.pt"))[-1]
    assert (tmp_path / "shipped" / "model_0.pt").stat().st_size < full.stat().st_size / 2
    # the shipped checkpoint gives the same actions as the run's own
    x = torch.randn(8, 193, generator=torch.Generator().manual_seed(3))
    with torch.inference_mode():
        a = load_policy(run, "cpu").policy(TensorDict({"policy": x}, batch_size=[8]))
        b = load_policy(tmp_path / "shipped", "cpu").policy(TensorDict({"policy": x}, batch_size=[8]))
    assert torch.equal(a, b)
    assert res.out_dir == tmp_path / "shipped" / "exported" and res.files["onnx"].is_file()
    with pytest.raises(ValueError, match="run folder itself"):
        ship_policy(run, run)
    with pytest.raises(SystemExit):
        main([str(run), "--ship", str(tmp_path / "a"), "--out", str(tmp_path / "b")])


def test_inference_checkpoint_refuses_a_dict_without_a_policy():
    from robot_rl.training.checkpoints import inference_checkpoint

    with pytest.raises(ValueError, match="not an rsl-rl checkpoint"):
        inference_checkpoint({"iter": 3, "optimizer_state_dict": {}})
    assert set(inference_checkpoint({"student_state_dict": {}, "teacher_state_dict": {}, "iter": 1})) == \
        {"student_state_dict", "iter", "infos"}
