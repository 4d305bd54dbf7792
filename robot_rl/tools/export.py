"""``robot-rl export``: the actor/student with its observation normaliser as TorchScript and ONNX.

    robot-rl export logs/G1-Stones-Student/<run> --out exported/

Writes into ``--out`` (default ``<run>/exported``):

* ``policy.pt``: TorchScript (``torch.jit.load``), ``actions [B, A] = f(obs [B, D])`` -- rsl-rl's
  ``MLPModel.as_jit()``: normaliser, MLP and the deterministic (mean) output.
* ``policy.onnx``: the same as ONNX (input ``obs``, output ``actions``, dynamic batch), from
  ``MLPModel.as_onnx()``.
* ``policy.json``: what a deployment needs to feed it: the observation layout (groups and terms in
  concatenation order, each with its offset, width, scale, clip and the env's observation
  function), action dimension, scale, clip and the joints they drive, the default joint pose, the
  PD gains, control and physics time steps, the height-scan grid, the command and the G1 builder
  settings (``sim2sim`` rebuilds the robot from them).

``--ship <folder>`` makes a folder to hand over or commit: the run's ``config.yaml``, the checkpoint
cut down to what acts (``inference_checkpoint``: the actor or student with its normaliser, ~1 MB
instead of ~7) under its own name, and the exports in ``<folder>/exported``; every tool that takes
a checkpoint takes the shipped one.

Both exported models are checked against the eager rsl-rl policy on observations from the env
and on random ones around the normaliser's statistics; the largest absolute action difference of
each is printed, and any above ``--atol`` (default 1e-5) times the largest eager action (at least
1: float32 round-off grows with the outputs) raises ``ExportMismatchError``.
"""

from __future__ import annotations

import argparse
import inspect
import json
import logging
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import torch
from tensordict import TensorDict

from robot_rl.config import to_dict
from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
from robot_rl.tools.loading import evaluation_env_cfg, load_policy
from robot_rl.training.checkpoints import atomic_torch_save, inference_checkpoint, resolve_checkpoint

log = logging.getLogger(__name__)

LAYOUT_VERSION = 1


class ExportMismatchError(RuntimeError):
    """An exported model's actions differ from the eager policy's by more than the tolerance."""


@dataclass
class ExportResult:
    out_dir: Path
    """Folder of the exported files."""
    files: dict[str, Path]
    """'torchscript', 'onnx', 'layout' -> path."""
    max_abs_diff: dict[str, float]
    """Largest |exported - eager| action difference per format."""
    layout: dict
    """Contents of policy.json."""


def observation_layout(env: ManagerBasedRLEnv, groups: Sequence[str]) -> list[dict]:
    """Terms of ``groups`` in concatenation order: group, name, func, offset, dim, scale, clip, noise."""
    out, offset = [], 0
    for group in groups:
        if group not in env.observation_manager.cfg:
            raise KeyError(f"policy reads observation group '{group}', the env has {list(env.observation_manager.cfg)}")
        dims = env.observation_manager.term_dims(group)
        for name, tc in env.observation_manager.cfg[group].terms.items():
            out.append({"group": group, "name": name, "func": tc.func, "params": dict(tc.params), "offset": offset,
                        "dim": dims[name], "scale": tc.scale, "clip": tc.clip, "noise": tc.noise})
            offset += dims[name]
    return out


def policy_layout(env: ManagerBasedRLEnv, obs_groups: Sequence[str], task: str = "", checkpoint: str = "",
                  iteration: int = -1) -> dict:
    """The ``policy.json`` content (see the module docstring) for a policy reading ``obs_groups`` of ``env``."""
    cfg, m = env.cfg, env.mj_model
    terms = observation_layout(env, obs_groups)
    gain = m.actuator_gainprm[:, 0].tolist()
    damping = (-m.actuator_biasprm[:, 2]).tolist()
    return {
        "version": LAYOUT_VERSION,
        "task": task,
        "checkpoint": str(checkpoint),
        "iteration": iteration,
        "obs_groups": list(obs_groups),
        "obs_dim": sum(t["dim"] for t in terms),
        "obs_terms": terms,
        "action_dim": env.num_actions,
        "action_scale": cfg.actions.scale,
        "action_clip": cfg.actions.clip,
        "joint_names": list(env.robot.joint_names),
        "default_joint_pos": env.robot.default_joint_pos.cpu().tolist(),
        "kp": gain,
        "kd": damping,
        "effort_limit": env.robot.effort_limits.cpu().tolist(),
        "step_dt": env.step_dt,
        "physics_dt": env.physics_dt,
        "decimation": cfg.sim.decimation,
        "height_scan": to_dict(cfg.terrain.height_scan),
        "command": {"lin_vel_x": list(cfg.commands.lin_vel_x), "lin_vel_y": list(cfg.commands.lin_vel_y),
                    "ang_vel_z": list(cfg.commands.ang_vel_z)},
        "robot": to_dict(cfg.robot),
        "terrain": {k: v for k, v in to_dict(cfg.terrain).items()
                    if k in ("stone_length", "stone_width", "stone_thickness", "friction", "condim",
                             "floor_clearance", "spawn_offset", "start_platform_length", "platform_width")},
        "files": {"torchscript": "policy.pt", "onnx": "policy.onnx"},
    }


def _split(policy, env_groups_dims: dict[str, int], x: torch.Tensor) -> TensorDict:
    parts, start = {}, 0
    for g in policy.obs_groups:
        parts[g] = x[:, start:start + env_groups_dims[g]]
        start += env_groups_dims[g]
    return TensorDict(parts, batch_size=[x.shape[0]])


def _check_inputs(policy, env: ManagerBasedRLEnv, num_random: int, seed: int) -> torch.Tensor:
    """Env observations plus random ones around the normaliser's mean and std, ``[B, D]``."""
    obs = env.get_observations()
    real = torch.cat([obs[g] for g in policy.obs_groups], dim=-1).cpu()
    gen = torch.Generator().manual_seed(seed)
    d = real.shape[-1]
    norm = policy.obs_normalizer
    mean = norm.mean if hasattr(norm, "mean") else torch.zeros(d)
    std = norm.std if hasattr(norm, "std") else torch.ones(d)
    rand = mean + std * torch.randn(num_random, d, generator=gen)
    return torch.cat([real, rand.float()], dim=0)


def onnx_module(policy: torch.nn.Module) -> torch.nn.Module:
    """rsl-rl's ONNX-ready copy of the actor: ``as_onnx(verbose=...)`` up to rsl-rl-lib 5.5.1 (the
    GPU machine's), ``as_onnx()`` from 5.5.2, which dropped the argument."""
    if "verbose" in inspect.signature(policy.as_onnx).parameters:
        return policy.as_onnx(verbose=False)
    return policy.as_onnx()


def export_policy(checkpoint: str | Path, out_dir: str | Path | None = None, atol: float = 1e-5,
                  num_random: int = 256, seed: int = 0, overrides: Sequence[str] = ()) -> ExportResult:
    """Export a checkpoint's actor/student (CPU, float32) and check it; see the module docstring."""
    import onnxruntime as ort

    for name in ("onnx_ir", "onnxscript"):  # their INFO lines drown the export log
        logging.getLogger(name).setLevel(logging.WARNING)
    loaded = load_policy(checkpoint, "cpu", overrides=overrides)
    policy = loaded.policy.cpu().eval()
    out_dir = Path(out_dir) if out_dir is not None else loaded.checkpoint.parent / "exported"
    out_dir.mkdir(parents=True, exist_ok=True)
    env = ManagerBasedRLEnv(evaluation_env_cfg(loaded.run_cfg.env, 2, lin_vel_x=None, max_time_s=None),
                            device="cpu")
    layout = policy_layout(env, loaded.obs_groups, loaded.run_cfg.task, str(loaded.checkpoint), loaded.iteration)
    dims = env.observation_manager.group_dims
    x = _check_inputs(policy, env, num_random, seed)
    env.close()

    files = {"torchscript": out_dir / "policy.pt", "onnx": out_dir / "policy.onnx", "layout": out_dir / "policy.json"}
    scripted = torch.jit.script(policy.as_jit())
    scripted.save(str(files["torchscript"]))
    onnx_model = onnx_module(policy).eval()
    dummy = torch.zeros(2, layout["obs_dim"])
    torch.onnx.export(onnx_model, (dummy,), str(files["onnx"]), input_names=onnx_model.input_names,
                      output_names=onnx_model.output_names, opset_version=18, external_data=False,
                      dynamic_shapes=({0: torch.export.Dim("batch")},), verbose=False)
    files["layout"].write_text(json.dumps(layout, indent=2) + "\n")

    with torch.inference_mode():
        eager = policy(_split(policy, dims, x)).float()
        jit_out = torch.jit.load(str(files["torchscript"]))(x)
    session = ort.InferenceSession(str(files["onnx"]), providers=["CPUExecutionProvider"])
    onnx_out = torch.from_numpy(session.run(None, {"obs": x.numpy().astype(np.float32)})[0])
    diffs = {"torchscript": float((jit_out - eager).abs().max()), "onnx": float((onnx_out - eager).abs().max())}
    # float32 round-off grows with the outputs: random inputs can drive a policy's actions to ~10
    tolerance = atol * max(1.0, float(eager.abs().max()))
    log.info("export check on %d observations: max |torchscript - eager| = %.3e, max |onnx - eager| = %.3e "
             "(tolerance %.1e = %.0e x largest action)", x.shape[0], diffs["torchscript"], diffs["onnx"],
             tolerance, atol)
    bad = {k: v for k, v in diffs.items() if not v <= tolerance}
    if bad:
        raise ExportMismatchError(f"exported policy differs from the eager one: {bad} > {tolerance:.1e}")
    log.info("exported %s (obs %d -> actions %d) to %s", loaded.checkpoint, layout["obs_dim"], layout["action_dim"],
             out_dir)
    return ExportResult(out_dir=out_dir, files=files, max_abs_diff=diffs, layout=layout)


def ship_policy(checkpoint: str | Path, dest: str | Path, **export_kwargs) -> ExportResult:
    """Copy a run's ``config.yaml`` and its checkpoint's inference part (``model_<it>.pt``) into
    ``dest`` (created; files already there are replaced, others kept), then export it into
    ``dest/exported``. ``export_kwargs`` go to ``export_policy``."""
    ckpt = resolve_checkpoint(checkpoint)
    config = ckpt.parent / "config.yaml"
    if not config.is_file():
        raise FileNotFoundError(f"no config.yaml next to {ckpt}: ship a checkpoint from its run folder")
    dest = Path(dest)
    if dest.resolve() == ckpt.parent.resolve():
        raise ValueError(f"--ship {dest} is the run folder itself; name a new folder")
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(config, dest / "config.yaml")
    saved = torch.load(ckpt, map_location="cpu", weights_only=False)
    atomic_torch_save(inference_checkpoint(saved), dest / ckpt.name)
    log.info("shipped %s (%.1f MB -> %.1f MB) to %s", ckpt, ckpt.stat().st_size / 1e6,
             (dest / ckpt.name).stat().st_size / 1e6, dest)
    return export_policy(dest / ckpt.name, dest / "exported", **export_kwargs)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="robot-rl export", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", help="model_<it>.pt or a run folder (latest checkpoint)")
    p.add_argument("--out", default=None, help="output folder (default <run>/exported)")
    p.add_argument("--ship", default=None, metavar="FOLDER",
                   help="a folder to hand over: config.yaml, the checkpoint's inference part, exported/ (not with --out)")
    p.add_argument("--atol", type=float, default=1e-5, help="largest allowed |exported - eager| action difference, per unit of the largest action (at least 1)")
    p.add_argument("--num-random", type=int, default=256, help="random observations in the check")
    p.add_argument("--override", nargs="*", default=[], metavar="KEY=VALUE", help="changes to the run's config")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    a = parser.parse_args(argv)
    if a.ship is not None and a.out is not None:
        parser.error("--ship writes its exports into <FOLDER>/exported; leave out --out")
    if a.ship is not None:
        res = ship_policy(a.checkpoint, a.ship, atol=a.atol, num_random=a.num_random, overrides=a.override)
    else:
        res = export_policy(a.checkpoint, a.out, atol=a.atol, num_random=a.num_random, overrides=a.override)
    print(f"max |torchscript - eager| = {res.max_abs_diff['torchscript']:.3e}, "
          f"max |onnx - eager| = {res.max_abs_diff['onnx']:.3e} (tolerance {a.atol:.0e} x the largest action)")
    for kind, path in res.files.items():
        print(f"{kind}: {path}")
    return 0
