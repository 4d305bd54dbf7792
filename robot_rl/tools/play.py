"""``robot-rl play``: run a checkpoint in a few worlds and log them to rerun.

    robot-rl play logs/G1-Stones-Baseline/<run> --num-worlds 4 --steps 750 --out play.rrd
    robot-rl play logs/G1-Stones-Baseline/<run> --terrain height --difficulty 1.0 --spawn

Headless by default: the recording goes to an ``.rrd`` file (``--out``; default ``<run>/play.rrd``)
that ``rerun play.rrd`` opens later; ``--spawn`` streams to a live viewer instead (or as well,
with ``--out``). All worlds share the simulation origin, so world ``i`` is drawn shifted by
``i * --world-spacing`` in y.

Logged per world (``world_<i>/...``, see ``rerun_log``): the robot's collision capsules (or its
meshes with ``--meshes``) and body origins, the course's stones as boxes and its planned footholds
(re-logged when the world's course changes on reset), the whole-body CoM and, when the task has a
planner, the CoM reference and the swing foot's target foothold; plots under ``plots/world_<i>/``: forward speed, CoM x and swing-foot x
desired vs actual, step time T_s and the CLF value V when the reference manager exposes them.
By default the worlds run under evaluation conditions (no pushes, no observation noise, constant
command); ``--train-conditions`` keeps the run's own settings.
"""

from __future__ import annotations

import argparse
import copy
import logging
from pathlib import Path
from typing import Sequence

import numpy as np
import torch

from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
from robot_rl.envs.vecenv import RslRlVecEnv
from robot_rl.sim import resolve_device
from robot_rl.tools.loading import evaluation_env_cfg, load_policy, parse_terrain
from robot_rl.tools.reference_view import COM_X, SWING_X, reference_signals
from robot_rl.tools.rerun_log import COM_COLOR, COM_REF_COLOR, RerunScene, RobotGeoms, terrain_colors
from robot_rl.utils.math import yaw_from_quat

log = logging.getLogger(__name__)


def _np(x: torch.Tensor) -> np.ndarray:
    return x.detach().cpu().numpy()


class EnvLogger:
    """Logs the first ``num_worlds`` worlds of a ``ManagerBasedRLEnv`` to a ``RerunScene``."""

    def __init__(self, env: ManagerBasedRLEnv, scene: RerunScene, num_worlds: int, world_spacing: float,
                 visual: bool | None = None):
        self.env, self.scene = env, scene
        self.worlds = list(range(min(num_worlds, env.num_envs)))
        self.geoms = RobotGeoms(env.mj_model, env.robot.root_body, visual)
        for i in self.worlds:
            scene.world_offset(self.prefix(i), (0.0, i * world_spacing, 0.0))
            self.geoms.log_static(scene.rec, self.prefix(i))

    @staticmethod
    def prefix(i: int) -> str:
        return f"world_{i}"

    def log_terrain(self, worlds: Sequence[int]) -> None:
        table = self.env.terrain.table
        colors = terrain_colors(table.cfg.num_boxes)
        for i in worlds:
            p = self.prefix(i)
            self.scene.boxes(f"{p}/terrain/stones", _np(table.box_center_w[i]), _np(table.box_half_size[i]), colors)
            self.scene.points(f"{p}/terrain/footholds", _np(table.footholds_w[i]), radii=0.025)

    def log_frame(self) -> None:
        env, d = self.env, self.env.sim.data
        ids = torch.tensor(self.worlds, device=env.device)
        geom_xpos, geom_xmat, xpos = _np(d.geom_xpos[ids]), _np(env.sim.geom_xmat()[ids]), _np(d.xpos[ids])
        com = _np(env.robot.com_pos_w[ids])
        vx = _np(env.robot.root_lin_vel_w[ids, 0])
        sig = reference_signals(env)
        com_ref = None
        if sig is not None and "stance_side" in sig:
            side = sig["stance_side"][ids].long()
            stance = env.robot.foot_pos_w[ids, side]
            yaw = yaw_from_quat(env.robot.foot_quat_w[ids, side])
            rel = sig["y_des"][ids, 0:3]
            c, s = torch.cos(yaw), torch.sin(yaw)
            com_ref = _np(stance + torch.stack((c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1],
                                                rel[:, 2]), dim=-1))
        for j, i in enumerate(self.worlds):
            p = self.prefix(i)
            self.geoms.log(self.scene.rec, p, geom_xpos[j], geom_xmat[j], xpos[j])
            self.scene.points(f"{p}/com/actual", com[j], colors=COM_COLOR, radii=0.03)
            self.scene.scalar(f"plots/{p}/vx", vx[j])
            if com_ref is not None:
                self.scene.points(f"{p}/com/reference", com_ref[j], colors=COM_REF_COLOR, radii=0.03)
            if sig is not None and "next_foothold_w" in sig:
                self.scene.points(f"{p}/reference/next_foothold", _np(sig["next_foothold_w"][i]),
                                  colors=COM_REF_COLOR, radii=0.04)
            if sig is not None:
                self.scene.scalar(f"plots/{p}/com_x/desired", sig["y_des"][i, COM_X])
                self.scene.scalar(f"plots/{p}/com_x/actual", sig["y_act"][i, COM_X])
                self.scene.scalar(f"plots/{p}/swing_x/desired", sig["y_des"][i, SWING_X])
                self.scene.scalar(f"plots/{p}/swing_x/actual", sig["y_act"][i, SWING_X])
                for key in ("T_s", "V"):
                    if key in sig:
                        self.scene.scalar(f"plots/{p}/{key}", sig[key][i])


def play(checkpoint: str | Path, out: str | Path | None = None, spawn: bool = False, num_worlds: int = 4,
         steps: int = 500, device: str = "auto", terrain: str | None = None, difficulty: float | None = None,
         lin_vel_x: float = 0.6, world_spacing: float = 1.5, train_conditions: bool = False, log_every: int = 1,
         meshes: bool = False, seed: int = 0, overrides: Sequence[str] = ()) -> Path | None:
    """Run ``steps`` control steps of ``num_worlds`` worlds and log them; returns the ``.rrd`` path."""
    dev = resolve_device(device)
    loaded = load_policy(checkpoint, dev, overrides=overrides)
    if out is None and not spawn:
        out = loaded.checkpoint.parent / "play.rrd"
    if train_conditions:
        cfg = copy.deepcopy(loaded.run_cfg.env)
        cfg.num_envs, cfg.seed = num_worlds, seed
    else:
        cfg = evaluation_env_cfg(loaded.run_cfg.env, num_worlds, parse_terrain(terrain) if terrain else None,
                                 difficulty, lin_vel_x=lin_vel_x, seed=seed)
    if meshes:
        cfg.robot.visual_meshes = True
    env = ManagerBasedRLEnv(cfg, device=dev)
    vec = RslRlVecEnv(env)
    scene = RerunScene("robot_rl_play", out, spawn)
    logger = EnvLogger(env, scene, num_worlds, world_spacing, visual=True if meshes else None)
    scene.set_time(0.0, 0)
    logger.log_terrain(logger.worlds)
    logger.log_frame()
    obs = vec.get_observations()
    episodes = successes = 0
    with torch.inference_mode():
        for k in range(1, steps + 1):
            obs, _, dones, extras = vec.step(loaded.policy(obs))
            scene.set_time(k * env.step_dt, k)
            done = _np(dones.bool())
            ended = [i for i in logger.worlds if done[i]]
            if ended:
                ok = _np(extras["time_outs"].bool())
                terms = {name: _np(v) for name, v in env.termination_manager.values.items()}
                completed = terms.get("course_completed")
                for i in ended:
                    why = [name for name, v in terms.items() if v[i]] or ["time_limit"]
                    episodes += 1
                    successes += int(bool(ok[i]) and completed is not None and bool(completed[i]))
                    scene.text(f"{logger.prefix(i)}/events", f"episode ended: {', '.join(why)}")
                logger.log_terrain(ended)
            if k % log_every == 0 or ended:
                logger.log_frame()
    scene.close()
    env.close()
    log.info("played %d steps in %d worlds: %d episodes ended, %d completed the course%s", steps,
             len(logger.worlds), episodes, successes, f"; recording {out}" if out else "")
    return Path(out) if out is not None else None


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="robot-rl play", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", help="model_<it>.pt or a run folder (latest checkpoint)")
    p.add_argument("--out", default=None, help="rerun recording to write (default <run>/play.rrd unless --spawn)")
    p.add_argument("--spawn", action="store_true", help="stream to a live rerun viewer")
    p.add_argument("--num-worlds", type=int, default=4)
    p.add_argument("--steps", type=int, default=500, help="control steps (50 per second)")
    p.add_argument("--device", default="auto")
    p.add_argument("--terrain", default=None, help="flat, height, up_stairs, down_stairs or flat_ground "
                                                   "(default: the run's mix)")
    p.add_argument("--difficulty", type=float, default=None, help="exact d in [0, 1] (default: the run's levels)")
    p.add_argument("--vx", type=float, default=0.6, help="forward command [m/s]")
    p.add_argument("--world-spacing", type=float, default=1.5, help="y offset between drawn worlds [m]")
    p.add_argument("--train-conditions", action="store_true", help="keep the run's noise, pushes and commands")
    p.add_argument("--log-every", type=int, default=1, help="log a frame every this many control steps")
    p.add_argument("--meshes", action="store_true", help="draw the visual meshes (needs the G1 mesh files)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--override", nargs="*", default=[], metavar="KEY=VALUE", help="changes to the run's config")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    a = build_parser().parse_args(argv)
    play(a.checkpoint, out=a.out, spawn=a.spawn, num_worlds=a.num_worlds, steps=a.steps, device=a.device,
         terrain=a.terrain, difficulty=a.difficulty, lin_vel_x=a.vx, world_spacing=a.world_spacing,
         train_conditions=a.train_conditions, log_every=a.log_every, meshes=a.meshes, seed=a.seed,
         overrides=a.override)
    return 0
