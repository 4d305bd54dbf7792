"""``robot-rl sim2sim``: the exported student policy in plain MuJoCo (C) on a long mixed course.

    robot-rl export logs/<task>/<run> --out exported/
    robot-rl sim2sim exported/ --duration 90 --out sim2sim/

A second simulator for the same policy: ``mujoco.mj_step`` on one ``MjModel`` built from the same G1
builder (``robot_rl.assets.g1`` with the run's ``G1Config`` from ``policy.json``) and a static
course of boxes (``static_course.build_mixed_course``: flat and height-varying stones, stairs up
and down, narrow stones, at mid and high difficulty). Its own physics: time step 0.002 s, elliptic
friction cones, more solver iterations than training. The policy runs at ``policy.json``'s
control step; its observation is computed from the MuJoCo state exactly as the env computes it
(``student_obs.StudentObservation``, tested against the env). Pushes of +/-100 N for 0.2 s on the
pelvis (``xfrc_applied``) come every few seconds in a random horizontal direction.

Reported (printed and written to ``sim2sim.json``): distance walked (furthest pelvis progress
and where the first fall happened), falls by cause (the env's failure conditions), whether the
course was completed, the pushes, and foothold errors: at every touchdown on a stone or tread,
the midsole's xy offset from the nearest stone's top centre. After a fall the robot is put back
on the last foothold behind it (``--no-respawn`` stops instead). ``sim2sim.rrd`` holds the rerun
log (course, footholds, robot, touchdowns, pushes, plots).
"""

from __future__ import annotations

import argparse
import collections
import json
import logging
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np

from robot_rl.assets import g1
from robot_rl.config import from_dict
from robot_rl.tools.rerun_log import FOOTHOLD_COLOR, RerunScene, RobotGeoms
from robot_rl.tools.static_course import (
    KIND_PLATFORM,
    MixedCourseCfg,
    StaticCourse,
    add_course_to_spec,
    build_mixed_course,
)
from robot_rl.tools.student_obs import StudentObservation

log = logging.getLogger(__name__)


@dataclass
class Sim2SimCfg:
    """Physics, pushes and the run length of a sim2sim rollout."""

    duration_s: float = 90.0
    """Simulated time [s] (stops earlier at the goal or, without respawn, at the first fall)."""
    timestep: float = 0.002
    """MuJoCo time step [s]; the policy runs every ``step_dt`` of ``policy.json``."""
    cone: str = "elliptic"
    """Friction cone: 'elliptic' or 'pyramidal'."""
    solver_iterations: int = 100
    """Newton iterations of the plain-MuJoCo solver (more than training uses)."""
    ls_iterations: int = 50
    """Line-search iterations per solver iteration."""
    impratio: float = 1.0
    """Ratio of frictional to normal constraint impedance (elliptic cones)."""
    lin_vel_x: float | None = None
    """Forward command [m/s]; None takes the middle of the run's command range."""
    push_force: float = 100.0
    """Push magnitude [N] (horizontal, on the pelvis)."""
    push_duration_s: float = 0.2
    """How long each push lasts [s]."""
    push_interval_s: tuple[float, float] = (4.0, 6.0)
    """Time between pushes, uniform [s]; a push never starts before ``push_start_s``."""
    push_start_s: float = 3.0
    """No push before this time [s]."""
    pushes: bool = True
    """Apply pushes at all."""
    respawn: bool = True
    """Put the robot back on the last foothold behind it after a fall."""
    max_falls: int = 20
    """Stop after this many falls."""
    torso_mass_kg: float = 0.0
    """Extra torso mass [kg] (the training env adds 0.616 kg as randomisation)."""
    stall_s: float = 4.0
    """A fall ('stalled') when the pelvis advanced less than 0.1 m/s times this over the last this
    many seconds [s] (the training env's rule: mean progress, not the instantaneous speed)."""
    min_air_s: float = 0.1
    """A foot must be off the ground this long before its next contact counts as a touchdown [s]."""
    seed: int = 0
    """Seed of the course and the pushes."""
    log_every: int = 2
    """Log the robot to rerun every this many control steps (0: no rerun log)."""


class ExportedPolicy:
    """An exported policy (ONNX via onnxruntime, or TorchScript): ``actions [A] = policy(obs [D])``."""

    def __init__(self, export_dir: str | Path, backend: str = "onnx"):
        export_dir = Path(export_dir)
        self.layout = json.loads((export_dir / "policy.json").read_text())
        files = self.layout.get("files", {"onnx": "policy.onnx", "torchscript": "policy.pt"})
        self.backend = backend
        path = export_dir / files[backend]
        if backend == "onnx":
            import onnxruntime as ort

            self._session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
        elif backend == "torchscript":
            import torch

            self._torch = torch
            self._module = torch.jit.load(str(path), map_location="cpu").eval()
        else:
            raise ValueError(f"backend must be 'onnx' or 'torchscript', got '{backend}'")

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32).reshape(1, -1)
        if self.backend == "onnx":
            return self._session.run(None, {"obs": x})[0][0].astype(np.float64)
        with self._torch.inference_mode():
            return self._module(self._torch.from_numpy(x))[0].numpy().astype(np.float64)


def build_model(layout: dict, course: StaticCourse, cfg: Sim2SimCfg) -> mujoco.MjModel:
    """The G1 of ``layout['robot']`` on ``course`` (static boxes), with sim2sim's physics options."""
    robot_cfg = from_dict(g1.G1Config, layout.get("robot", {}))
    spec = g1.build_g1_spec(robot_cfg)
    terrain = layout.get("terrain", {})
    add_course_to_spec(spec, course, friction=terrain.get("friction", (1.0, 0.005, 0.0001)),
                       condim=terrain.get("condim", 3))
    if cfg.torso_mass_kg:
        torso = spec.body(g1.TORSO_BODY_NAME)
        torso.mass = torso.mass + cfg.torso_mass_kg
    g1.add_default_keyframe(spec, robot_cfg)
    model = spec.compile()
    model.opt.timestep = cfg.timestep
    model.opt.cone = {"elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC, "pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL}[cfg.cone]
    model.opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    model.opt.iterations = cfg.solver_iterations
    model.opt.ls_iterations = cfg.ls_iterations
    model.opt.impratio = cfg.impratio
    return model


@dataclass
class Sim2SimReport:
    """Outcome of one rollout (see the module docstring)."""

    sim_time_s: float
    """Simulated time [s]."""
    distance_m: float
    """Furthest pelvis x reached along the course [m]."""
    first_fall_distance_m: float | None
    """Pelvis x at the first fall [m] (None without a fall)."""
    completed: bool
    """Whether the end of the course was reached."""
    falls: list[dict] = field(default_factory=list)
    """One entry per fall: time, place and cause."""
    falls_by_cause: dict[str, int] = field(default_factory=dict)
    """Number of falls per failure condition."""
    falls_by_segment: dict[str, int] = field(default_factory=dict)
    """Number of falls per course segment (``kind:d``, ``StaticCourse.segment_at``), in course order."""
    pushes: list[dict] = field(default_factory=list)
    """One entry per push applied: time, force, duration."""
    touchdowns: int = 0
    """Touchdowns on stones and treads (those with a foothold error)."""
    touchdowns_on_platforms: int = 0
    """Touchdowns on platforms (no foothold error)."""
    foothold_error: dict[str, float] = field(default_factory=dict)
    """Over touchdowns on stones/treads: mean/median/max |xy error| [m], mean |dx|, |dy| [m], the fraction
    with the midsole inside the stone's top face, and the count."""
    wall_s: float = 0.0
    """Wall-clock time of the run [s]."""
    files: dict[str, str] = field(default_factory=dict)
    """Written files by kind (report, rerun)."""
    settings: dict = field(default_factory=dict)
    """The settings the run used."""


class Sim2Sim:
    """One robot on one static course in plain MuJoCo, driven by an exported policy."""

    def __init__(self, layout: dict, course: StaticCourse, cfg: Sim2SimCfg | None = None):
        self.cfg = cfg = cfg or Sim2SimCfg()
        self.layout, self.course = layout, course
        self.model = build_model(layout, course, cfg)
        self.data = mujoco.MjData(self.model)
        self.obs = StudentObservation(layout, self.model, course)
        m = self.model
        self.robot_cfg = from_dict(g1.G1Config, layout.get("robot", {}))
        self.pelvis = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, g1.PELVIS_BODY_NAME)
        self.torso = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, g1.TORSO_BODY_NAME)
        self.sites = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, n) for n in g1.FOOT_SITE_NAMES]
        names = [m.geom(g).name for g in range(m.ngeom)]
        self.terrain_geoms = np.array([g for g, n in enumerate(names) if n.startswith("course_")])
        self.sole_geoms = [np.array([g for g, n in enumerate(names) if n.startswith(f"{side}_sole")])
                           for side in ("left", "right")]
        self.torso_geoms = np.array([g for g in range(m.ngeom)
                                     if m.geom_bodyid[g] == self.torso and m.geom_contype[g] == g1.ROBOT_CONTYPE])
        act_joints = [m.joint(m.actuator_trnid[a, 0]).name for a in range(m.nu)]
        if act_joints != list(layout["joint_names"]):
            raise ValueError(f"actuator order {act_joints} differs from the policy's joints {layout['joint_names']}")
        self.default_q = np.asarray(layout["default_joint_pos"], dtype=np.float64)
        self.action_scale = float(layout["action_scale"])
        self.action_clip = layout.get("action_clip")
        self.n_sub = int(round(layout["step_dt"] / cfg.timestep))
        if abs(self.n_sub * cfg.timestep - layout["step_dt"]) > 1e-9:
            raise ValueError(f"timestep {cfg.timestep} does not divide the control step {layout['step_dt']}")
        vx = cfg.lin_vel_x if cfg.lin_vel_x is not None else float(np.mean(layout["command"]["lin_vel_x"]))
        self.command = np.array([vx, 0.0, 0.0])
        self.last_action = np.zeros(len(self.default_q))
        self.rng = np.random.default_rng(cfg.seed)

    # -- state -------------------------------------------------------------------------------------
    def place(self, foothold: np.ndarray) -> None:
        """Default pose standing on ``foothold`` (the env's spawn), at rest; clears the last action."""
        m, d = self.model, self.data
        mujoco.mj_resetDataKeyframe(m, d, 0)
        d.qpos[0:3] = foothold + np.array([0.0, 0.0, self.robot_cfg.pelvis_height])
        d.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
        d.qvel[:] = 0.0
        d.ctrl[:] = self.default_q
        self.last_action[:] = 0.0
        mujoco.mj_forward(m, d)

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray, last_action: np.ndarray | None = None) -> None:
        self.data.qpos[:] = qpos
        self.data.qvel[:] = qvel
        if last_action is not None:
            self.last_action[:] = last_action
        mujoco.mj_forward(self.model, self.data)

    def observation(self) -> np.ndarray:
        return self.obs.compute(self.data, self.last_action, self.command)

    def apply_action(self, action: np.ndarray) -> None:
        a = np.asarray(action, dtype=np.float64)
        if self.action_clip is not None:
            a = np.clip(a, -self.action_clip, self.action_clip)
        self.last_action[:] = a
        self.data.ctrl[:] = self.default_q + self.action_scale * a

    def foot_pos(self) -> np.ndarray:
        return self.data.site_xpos[self.sites].copy()

    def contacts(self) -> tuple[np.ndarray, bool]:
        """([2] bool: left/right sole touches the course, torso touches the course)."""
        d = self.data
        n = d.ncon
        feet = np.zeros(2, dtype=bool)
        if n == 0:
            return feet, False
        g = np.stack([d.contact.geom1[:n], d.contact.geom2[:n]], axis=-1)
        valid = d.contact.dist[:n] <= 0.0
        on_terrain = np.isin(g, self.terrain_geoms)
        other = np.where(on_terrain[:, 0], g[:, 1], g[:, 0])
        touch = valid & on_terrain.any(-1)
        for side in range(2):
            feet[side] = bool((touch & np.isin(other, self.sole_geoms[side])).any())
        torso = bool((touch & np.isin(other, self.torso_geoms)).any())
        return feet, torso

    def failure(self, torso_contact: bool, stalled: bool) -> str | None:
        """The env's failure conditions on the current state (None when walking)."""
        d = self.data
        com = d.subtree_com[self.pelvis]
        feet = self.foot_pos()
        if abs(com[1]) > 0.5 * self.layout.get("terrain", {}).get("stone_width", 0.75):
            return "off_course_lateral"
        if com[2] < feet[:, 2].min() + 0.3:
            return "com_below_feet"
        x = d.qpos[0]
        c = self.course
        near = np.abs(c.box_center[:, 0] - x) <= c.box_half[:, 0] + 1.0
        lowest = c.box_top[near].min() if near.any() else c.box_top.min()
        if feet[:, 2].min() < lowest - 0.3:
            return "fell_off_course"
        if torso_contact:
            return "torso_contact"
        if stalled:
            return "stalled"
        return None

    # -- rollout -----------------------------------------------------------------------------------
    def run(self, policy, scene: RerunScene | None = None) -> Sim2SimReport:
        cfg, m, d, c = self.cfg, self.model, self.data, self.course
        t0 = time.time()
        dt = self.n_sub * cfg.timestep
        n_ctrl = int(round(cfg.duration_s / dt))
        geoms = RobotGeoms(m, self.pelvis, visual=None) if scene is not None else None
        if scene is not None:
            scene.set_time(0.0, 0)
            geoms.log_static(scene.rec, "world")
            scene.boxes("world/terrain/stones", c.box_center, c.box_half, static=True,
                        colors=[(120, 115, 105) if k == KIND_PLATFORM else (155, 140, 120) for k in c.box_kind])
            scene.points("world/terrain/footholds", c.footholds, colors=FOOTHOLD_COLOR, radii=0.025, static=True)

        self.place(c.spawn)
        start_x = float(d.qpos[0])
        best_x, first_fall = start_x, None
        falls, pushes, errors, on_top = [], [], [], []
        platform_touchdowns = 0
        air = np.full(2, 1e9)
        progress = collections.deque()  # (t, pelvis x) over the last stall_s seconds
        next_push = cfg.push_start_s + self.rng.uniform(*cfg.push_interval_s) if cfg.pushes else np.inf
        push_end, push_force = -1.0, np.zeros(3)
        completed = False
        t = 0.0
        k = 0
        for k in range(1, n_ctrl + 1):
            self.apply_action(policy(self.observation()))
            for _ in range(self.n_sub):
                if t >= next_push:
                    ang = self.rng.uniform(0.0, 2.0 * np.pi)
                    push_force = cfg.push_force * np.array([np.cos(ang), np.sin(ang), 0.0])
                    push_end = t + cfg.push_duration_s
                    pushes.append({"t": round(t, 4), "force": push_force.round(4).tolist(), "x": float(d.qpos[0])})
                    next_push = t + self.rng.uniform(*cfg.push_interval_s)
                    if scene is not None:
                        scene.set_time(t, k)
                        scene.arrow("world/push", d.xpos[self.pelvis] - push_force / cfg.push_force * 0.5,
                                    push_force / cfg.push_force * 0.5)
                d.xfrc_applied[self.pelvis, :3] = push_force if t < push_end else 0.0
                mujoco.mj_step(m, d)
                t += cfg.timestep
            mujoco.mj_forward(m, d)
            if scene is not None and t >= push_end > t - dt:
                scene.set_time(t, k)
                scene.clear("world/push")

            feet_touch, torso_touch = self.contacts()
            feet = self.foot_pos()
            for side in range(2):
                if feet_touch[side] and air[side] >= cfg.min_air_s:
                    box = c.box_at(feet[side, :2])
                    if box >= 0 and c.box_kind[box] == KIND_PLATFORM:
                        platform_touchdowns += 1
                    else:
                        stone = c.nearest_stone(feet[side, :2])
                        err = feet[side, :2] - c.box_center[stone, :2]
                        errors.append(err)
                        on_top.append(bool(np.all(np.abs(err) <= c.box_half[stone, :2])))
                        if scene is not None:
                            scene.set_time(t, k)
                            scene.points("world/touchdowns", np.array([[*feet[side, :2], c.box_top[stone]]]),
                                         colors=(60, 120, 250), radii=0.02)
                            scene.scalar("plots/foothold_error", float(np.linalg.norm(err)))
                air[side] = 0.0 if feet_touch[side] else air[side] + dt
            progress.append((t, float(d.qpos[0])))
            while len(progress) > 1 and progress[1][0] <= t - cfg.stall_s + 1e-9:
                progress.popleft()
            stalled = (progress[0][0] <= t - cfg.stall_s + 1e-9
                       and progress[-1][1] - progress[0][1] < 0.1 * cfg.stall_s)
            best_x = max(best_x, float(d.qpos[0]))
            if scene is not None and cfg.log_every and k % cfg.log_every == 0:
                scene.set_time(t, k)
                geoms.log(scene.rec, "world", d.geom_xpos, d.geom_xmat, d.xpos)
                scene.points("world/com", d.subtree_com[self.pelvis], colors=(40, 200, 90), radii=0.03)
                scene.scalar("plots/vx", d.qvel[0])
                scene.scalar("plots/pelvis_z", d.qpos[2])
                scene.scalar("plots/falls", len(falls))
            if feet[:, 0].min() >= c.goal_x:
                completed = True
                break
            why = self.failure(torso_touch, stalled)
            if why is not None:
                x = float(d.qpos[0])
                falls.append({"t": round(t, 3), "x": x, "cause": why, "segment": c.segment_at(x)})
                first_fall = x - start_x if first_fall is None else first_fall
                if scene is not None:
                    scene.set_time(t, k)
                    scene.text("world/events", f"fall at x = {x:.2f} m: {why}", level="WARN")
                if not cfg.respawn or len(falls) >= cfg.max_falls:
                    break
                behind = np.flatnonzero(c.footholds[:, 0] <= x)
                self.place(c.footholds[behind[-1] if behind.size else 0])
                air[:] = 1e9
                progress.clear()
                push_end = -1.0
                push_force = np.zeros(3)
        d.xfrc_applied[:] = 0.0
        errs = np.array(errors).reshape(-1, 2)
        norm = np.linalg.norm(errs, axis=-1)
        fe = {"count": int(len(errs))}
        if len(errs):
            fe.update(mean=float(norm.mean()), median=float(np.median(norm)), max=float(norm.max()),
                      mean_abs_dx=float(np.abs(errs[:, 0]).mean()), mean_abs_dy=float(np.abs(errs[:, 1]).mean()),
                      on_stone_fraction=float(np.mean(on_top)))
        by_cause: dict[str, int] = {}
        by_segment: dict[str, int] = {}
        for f in falls:
            by_cause[f["cause"]] = by_cause.get(f["cause"], 0) + 1
            by_segment[f["segment"]] = by_segment.get(f["segment"], 0) + 1
        return Sim2SimReport(sim_time_s=round(t, 4), distance_m=best_x - start_x, first_fall_distance_m=first_fall,
                             completed=completed, falls=falls, falls_by_cause=by_cause,
                             falls_by_segment=by_segment, pushes=pushes,
                             touchdowns=int(len(errs)) + platform_touchdowns,
                             touchdowns_on_platforms=platform_touchdowns, foothold_error=fe,
                             wall_s=time.time() - t0)


def resolve_export_dir(path: str | Path) -> Path:
    """An export folder (with ``policy.json``); a checkpoint or run folder is exported first."""
    p = Path(path)
    if p.is_file() and p.name == "policy.json":
        return p.parent
    if p.is_dir() and (p / "policy.json").is_file():
        return p
    if p.is_dir() and (p / "exported" / "policy.json").is_file():
        return p / "exported"
    from robot_rl.tools.export import export_policy

    log.info("no policy.json at %s: exporting the checkpoint first", p)
    return export_policy(p).out_dir


def sim2sim(policy_dir: str | Path, out_dir: str | Path | None = None, cfg: Sim2SimCfg | None = None,
            course_cfg: MixedCourseCfg | None = None, backend: str = "onnx", rerun: bool = True,
            spawn: bool = False) -> Sim2SimReport:
    """Run the exported policy in ``policy_dir`` on a mixed course; writes ``sim2sim.json`` (and ``.rrd``)."""
    cfg = cfg or Sim2SimCfg()
    export_dir = resolve_export_dir(policy_dir)
    policy = ExportedPolicy(export_dir, backend)
    course = build_mixed_course(course_cfg, seed=cfg.seed)
    sim = Sim2Sim(policy.layout, course, cfg)
    out_dir = Path(out_dir) if out_dir is not None else export_dir / "sim2sim"
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = RerunScene("robot_rl_sim2sim", out_dir / "sim2sim.rrd", spawn) if rerun else None
    report = sim.run(policy, scene)
    if scene is not None:
        scene.close()
        report.files["rerun"] = str(out_dir / "sim2sim.rrd")
    report.files["report"] = str(out_dir / "sim2sim.json")
    report.settings = {"sim": asdict(cfg), "course": asdict(course_cfg or MixedCourseCfg()), "backend": backend,
                       "policy": str(export_dir), "goal_x": course.goal_x, "segments": course.segments,
                       "control_dt": policy.layout["step_dt"], "substeps": sim.n_sub}
    Path(report.files["report"]).write_text(json.dumps(asdict(report), indent=2) + "\n")
    log.info("sim2sim: %.1f s simulated in %.1f s wall, distance %.2f m, %d falls, %d touchdowns",
             report.sim_time_s, report.wall_s, report.distance_m, len(report.falls), report.touchdowns)
    return report


def format_report(r: Sim2SimReport) -> str:
    fe = r.foothold_error
    lines = [f"simulated {r.sim_time_s:.1f} s: distance {r.distance_m:.2f} m, completed {r.completed}",
             f"falls: {len(r.falls)} {r.falls_by_cause}" + (f", first at {r.first_fall_distance_m:.2f} m"
                                                          if r.first_fall_distance_m is not None else ""),
             *([f"falls by segment: {r.falls_by_segment}"] if r.falls_by_segment else []),
             f"pushes: {len(r.pushes)}",
             f"touchdowns: {r.touchdowns} ({r.touchdowns_on_platforms} on platforms)"]
    if fe.get("count"):
        lines.append(f"foothold error over {fe['count']} stone touchdowns: mean {fe['mean']:.3f} m, median "
                     f"{fe['median']:.3f} m, max {fe['max']:.3f} m (|dx| {fe['mean_abs_dx']:.3f}, |dy| "
                     f"{fe['mean_abs_dy']:.3f}); on the stone {fe['on_stone_fraction']:.2%}")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="robot-rl sim2sim", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    d = Sim2SimCfg()
    p.add_argument("policy", help="export folder with policy.json (or a checkpoint / run folder to export first)")
    p.add_argument("--backend", choices=("onnx", "torchscript"), default="onnx")
    p.add_argument("--out", default=None, help="output folder (default <export>/sim2sim)")
    p.add_argument("--duration", type=float, default=d.duration_s, help="simulated seconds")
    p.add_argument("--timestep", type=float, default=d.timestep)
    p.add_argument("--cone", choices=("elliptic", "pyramidal"), default=d.cone)
    p.add_argument("--iterations", type=int, default=d.solver_iterations)
    p.add_argument("--vx", type=float, default=None, help="forward command [m/s] (default: the run's)")
    p.add_argument("--no-pushes", action="store_true")
    p.add_argument("--push-force", type=float, default=d.push_force)
    p.add_argument("--push-duration", type=float, default=d.push_duration_s)
    p.add_argument("--push-interval", type=float, nargs=2, default=list(d.push_interval_s))
    p.add_argument("--no-respawn", action="store_true", help="stop at the first fall")
    p.add_argument("--torso-mass", type=float, default=d.torso_mass_kg, help="extra torso mass [kg]")
    p.add_argument("--segments", nargs="+", default=None, help="course segments kind:d, e.g. flat:0.5 up_stairs:1.0")
    p.add_argument("--stones-per-segment", type=int, default=MixedCourseCfg.stones_per_segment)
    p.add_argument("--seed", type=int, default=d.seed)
    p.add_argument("--log-every", type=int, default=d.log_every, help="rerun frame every N control steps")
    p.add_argument("--no-rerun", action="store_true")
    p.add_argument("--spawn", action="store_true", help="also stream to a live rerun viewer")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    a = build_parser().parse_args(argv)
    cfg = Sim2SimCfg(duration_s=a.duration, timestep=a.timestep, cone=a.cone, solver_iterations=a.iterations,
                     lin_vel_x=a.vx, pushes=not a.no_pushes, push_force=a.push_force,
                     push_duration_s=a.push_duration, push_interval_s=tuple(a.push_interval),
                     respawn=not a.no_respawn, torso_mass_kg=a.torso_mass, seed=a.seed, log_every=a.log_every)
    course = MixedCourseCfg(stones_per_segment=a.stones_per_segment)
    if a.segments:
        course.segments = tuple(a.segments)
    report = sim2sim(a.policy, a.out, cfg, course, backend=a.backend, rerun=not a.no_rerun, spawn=a.spawn)
    print(format_report(report))
    print(f"report: {report.files['report']}" + (f", rerun: {report.files['rerun']}" if "rerun" in report.files else ""))
    return 0
