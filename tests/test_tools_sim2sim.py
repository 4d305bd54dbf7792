"""robot-rl sim2sim: the numpy student observation equals the env's; a plain-MuJoCo rollout with pushes."""

import json

import numpy as np
import pytest
import torch

from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
from robot_rl.envs.tasks import task_cfg_factory
from robot_rl.terrains import TerrainType
from robot_rl.tools.export import export_policy, policy_layout
from robot_rl.tools.loading import evaluation_env_cfg
from robot_rl.tools.rerun_log import recorded_entities
from robot_rl.tools.sim2sim import ExportedPolicy, Sim2Sim, Sim2SimCfg, sim2sim
from robot_rl.tools.static_course import KIND_PLATFORM, KIND_TREAD, MixedCourseCfg, StaticCourse, build_mixed_course
from robot_rl.training.train import resolve_train_cfg, train


@pytest.fixture(scope="module")
def export_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    run = train(resolve_train_cfg([], ["task=G1-Flat-Baseline", "env.num_envs=4", "agent.max_iterations=1",
                                       "agent.num_steps_per_env=4", "device=cpu", f"log_root={root}"]))
    return export_policy(run, root / "exported").out_dir


@pytest.mark.parametrize("terrain", [TerrainType.HEIGHT_STONES, TerrainType.DOWN_STAIRS])
def test_observation_equals_the_env_observation(terrain):
    """Same state, same course: the MuJoCo-side observation is the env's (noise off) to 1e-5."""
    cfg = evaluation_env_cfg(task_cfg_factory("G1-Stones-Baseline")(), 2, terrain, 1.0)
    env = ManagerBasedRLEnv(cfg, device="cpu")
    gen = torch.Generator().manual_seed(0)
    for _ in range(15):  # move away from the spawn pose: joint velocities, a tilted pelvis, a scan over gaps
        env.step(0.5 * torch.randn(2, env.num_actions, generator=gen))
    layout = policy_layout(env, ["policy"])
    d = env.sim.data
    for i in range(2):
        sim = Sim2Sim(layout, StaticCourse.from_table(env.terrain.table, i), Sim2SimCfg())
        assert sim.model.nq == env.mj_model.nq and sim.model.nv == env.mj_model.nv
        sim.set_state(d.qpos[i].double().numpy(), d.qvel[i].double().numpy(),
                      env.action_manager.action[i].double().numpy())
        sim.command = env.command_manager.command[i].double().numpy()
        mine = sim.observation()
        ref = env.obs_buf["policy"][i].numpy()
        assert mine.shape == ref.shape == (193,)
        for t in layout["obs_terms"]:
            s = slice(t["offset"], t["offset"] + t["dim"])
            np.testing.assert_allclose(mine[s], ref[s], atol=1e-5, rtol=0, err_msg=t["name"])
        scan = mine[-121:]
        assert scan.std() > 0.01  # the scan sees the course, not a flat floor


def test_mixed_course_geometry():
    cfg = MixedCourseCfg(stones_per_segment=5)
    c = build_mixed_course(cfg, seed=3)
    assert [s["kind"] for s in c.segments] == [s.split(":")[0] for s in cfg.segments]
    lo, hi = c.box_center[:, 0] - c.box_half[:, 0], c.box_center[:, 0] + c.box_half[:, 0]
    assert np.all(lo[1:] >= hi[:-1] - 1e-9), "boxes overlap along x"
    assert c.box_top.min() == pytest.approx(cfg.floor_clearance)
    assert np.all(c.box_center[:, 2] - c.box_half[:, 2] >= -1e-9)  # nothing below the floor
    assert c.box_kind[0] == c.box_kind[-1] == KIND_PLATFORM and (c.box_kind == KIND_TREAD).sum() == 4 * 5
    narrow = np.isclose(c.box_half[:, 0], cfg.narrow_length / 2)
    assert narrow.sum() == 2 * 5
    # footholds lie on top of their boxes, in walking order
    np.testing.assert_allclose(c.footholds[:, 2], c.box_top[c.foothold_box])
    assert np.all(np.diff(c.footholds[:, 0]) > 0)
    assert c.goal_x < c.box_center[-1, 0] + c.box_half[-1, 0]
    assert build_mixed_course(cfg, seed=3).box_center.tolist() == c.box_center.tolist()
    # a point belongs to the segment whose stones it has reached, rest platform included
    first, second = c.segments[0], c.segments[1]
    assert c.segment_at(first["x_start"] - 0.01) == "start"
    assert c.segment_at(first["x_start"] + 0.01) == cfg.segments[0]
    assert c.segment_at(0.5 * (first["x_end"] + second["x_start"])) == cfg.segments[0]  # its rest platform
    assert c.segment_at(second["x_start"] + 0.01) == cfg.segments[1]
    assert c.segment_at(1e3) == cfg.segments[-1]


def test_rollout_with_pushes_writes_report_and_recording(export_dir, tmp_path):
    cfg = Sim2SimCfg(duration_s=3.0, push_start_s=0.3, push_interval_s=(0.8, 0.8), seed=1)
    course = MixedCourseCfg(segments=("flat:0.5", "up_stairs:1.0"), stones_per_segment=3)
    report = sim2sim(export_dir, tmp_path, cfg, course)
    assert report.sim_time_s == pytest.approx(3.0, abs=0.03) or report.completed
    assert len(report.pushes) >= 2 and all(abs(np.linalg.norm(p["force"]) - 100.0) < 1e-2 for p in report.pushes)
    assert sum(report.falls_by_cause.values()) == len(report.falls)
    assert sum(report.falls_by_segment.values()) == len(report.falls)
    assert set(report.falls_by_segment) <= {"start", "flat:0.5", "up_stairs:1.0"}
    saved = json.loads((tmp_path / "sim2sim.json").read_text())
    assert saved["settings"]["substeps"] == 10 and saved["settings"]["sim"]["cone"] == "elliptic"
    entities = recorded_entities(tmp_path / "sim2sim.rrd")
    for name in ("/world/robot/capsules", "/world/terrain/stones", "/world/terrain/footholds", "/plots/vx"):
        assert name in entities, name


def test_backends_agree_and_physics_settings(export_dir):
    onnx, jit = ExportedPolicy(export_dir, "onnx"), ExportedPolicy(export_dir, "torchscript")
    sim = Sim2Sim(onnx.layout, build_mixed_course(), Sim2SimCfg())
    sim.place(sim.course.spawn)
    obs = sim.observation()
    np.testing.assert_allclose(onnx(obs), jit(obs), atol=1e-5)
    assert sim.model.opt.timestep == 0.002 and sim.model.opt.cone == 1 and sim.model.opt.iterations == 100
    # standing on the spawn foothold: the feet are on the start platform's top
    np.testing.assert_allclose(sim.foot_pos()[:, 2], sim.course.box_top[0], atol=0.01)


def test_a_robot_standing_still_is_stalled_after_stall_s(export_dir):
    """The env's rule: too little pelvis progress over the window, whatever the sway."""
    layout = ExportedPolicy(export_dir, "onnx").layout
    cfg = Sim2SimCfg(duration_s=3.0, pushes=False, respawn=False, stall_s=0.6)
    sim = Sim2Sim(layout, build_mixed_course(), cfg)
    hold = np.zeros(len(layout["joint_names"]), dtype=np.float32)  # the default pose under PD
    report = sim.run(lambda obs: hold)
    assert [f["cause"] for f in report.falls] == ["stalled"]
    assert report.falls[0]["t"] == pytest.approx(0.6, abs=0.021)  # one control step of slack
