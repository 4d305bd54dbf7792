"""Every folder in policies/ is what `robot-rl export --ship` promises: a checkpoint, its config, a
README, and TorchScript / ONNX files that act like the checkpoint and a policy.json that names it."""

import json
from pathlib import Path

import numpy as np
import onnxruntime as ort
import pytest
import torch
from tensordict import TensorDict

from robot_rl.tools.loading import load_policy

POLICIES = Path(__file__).resolve().parents[1] / "policies"
SHIPPED = sorted(p for p in POLICIES.iterdir() if p.is_dir()) if POLICIES.is_dir() else []


def test_there_are_shipped_policies():
    names = {p.name for p in SHIPPED}
    assert {"g1_stones_student_finetuned", "g1_stones_baseline", "g1_stones_no_momentum"} <= names


@pytest.mark.parametrize("folder", SHIPPED, ids=lambda p: p.name)
def test_a_shipped_folder_is_complete_and_its_exports_act_like_its_checkpoint(folder):
    checkpoints = sorted(folder.glob("model_*.pt"))
    assert len(checkpoints) == 1, f"{folder}: one model_<it>.pt expected, found {checkpoints}"
    for name in ("README.md", "config.yaml", "exported/policy.pt", "exported/policy.onnx", "exported/policy.json"):
        assert (folder / name).is_file(), f"{folder / name} is missing"
    layout = json.loads((folder / "exported" / "policy.json").read_text())
    iteration = int(checkpoints[0].stem.split("_")[1])
    assert layout["iteration"] == iteration and layout["checkpoint"].endswith(checkpoints[0].name)
    # the README names the checkpoint it describes
    assert checkpoints[0].name in (folder / "README.md").read_text()

    policy = load_policy(checkpoints[0], "cpu").policy
    dim = layout["obs_dim"]
    norm = policy.obs_normalizer  # inputs spread like the training observations
    x = norm.mean + 2.0 * norm.std * torch.randn(32, dim, generator=torch.Generator().manual_seed(0))
    with torch.inference_mode():
        eager = policy(TensorDict({"policy": x}, batch_size=[32]))
        jit = torch.jit.load(str(folder / "exported" / "policy.pt"))(x)
    onnx = ort.InferenceSession(str(folder / "exported" / "policy.onnx")).run(None, {"obs": x.numpy()})[0]
    scale = eager.abs().max().item()
    assert eager.shape == (32, 21) and torch.isfinite(eager).all()
    assert (jit - eager).abs().max().item() <= 1e-5 * max(scale, 1.0)
    assert np.abs(onnx - eager.numpy()).max() <= 1e-5 * max(scale, 1.0)
