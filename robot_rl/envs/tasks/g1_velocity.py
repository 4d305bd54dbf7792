"""G1 velocity walking with the end-to-end baseline's rewards (Unitree RL Lab G1 terms).

Two tasks: on flat ground (the baseline's 2k-iteration pre-training) and on flat stepping
stones (the baseline's fine-tuning course). Observations are the student's deployable set:
base angular velocity, projected gravity, command, joint positions and velocities, last action
and the height scan.
"""

from __future__ import annotations

from robot_rl.envs.manager_based_env import EnvCfg
from robot_rl.envs.managers.event_manager import EventTermCfg
from robot_rl.envs.managers.observation_manager import ObsGroupCfg, ObsTermCfg
from robot_rl.envs.managers.reward_manager import RewardTermCfg
from robot_rl.envs.managers.termination_manager import TerminationTermCfg
from robot_rl.terrains import TerrainType
from robot_rl.training.agent_cfg import AgentCfg


def proprioception_terms() -> dict[str, ObsTermCfg]:
    """The base observation of the numbers page (72 values), with its noise half-widths."""
    return {
        "base_ang_vel": ObsTermCfg(func="base_ang_vel", noise=0.2),
        "projected_gravity": ObsTermCfg(func="projected_gravity", noise=0.05),
        # the numbers page lists the command as "(x2)", in the column of scales and noises: a scale of 2
        "velocity_command": ObsTermCfg(func="velocity_command", scale=2.0),
        "joint_pos": ObsTermCfg(func="joint_pos_rel", noise=0.01),
        "joint_vel": ObsTermCfg(func="joint_vel", scale=0.05, noise=1.5),
        "last_action": ObsTermCfg(func="last_action"),
    }


def student_observations(noise: bool = False) -> ObsGroupCfg:
    """Deployable observations (193): proprioception + 11 x 11 height scan."""
    terms = proprioception_terms()
    terms["height_scan"] = ObsTermCfg(func="height_scan", noise=0.1, clip=1.0)
    return ObsGroupCfg(terms=terms, enable_noise=noise)


def privileged_critic_observations() -> ObsGroupCfg:
    """Critic of the baseline: student observations plus base velocity, foot contacts and velocities."""
    terms = student_observations().terms
    terms["base_lin_vel"] = ObsTermCfg(func="base_lin_vel")
    terms["foot_contacts"] = ObsTermCfg(func="foot_contacts")
    terms["foot_lin_vel"] = ObsTermCfg(func="foot_lin_vel")
    return ObsGroupCfg(terms=terms, enable_noise=False)


def stepping_terminations() -> dict[str, TerminationTermCfg]:
    """Numbers page: off the lane, collapsed, fell into a gap, stalled 4 s, torso contact; success is a time-out."""
    return {
        "course_completed": TerminationTermCfg(func="course_completed", time_out=True),
        "off_course_lateral": TerminationTermCfg(func="off_course_lateral"),
        "com_below_feet": TerminationTermCfg(func="com_below_feet"),
        "fell_off_course": TerminationTermCfg(func="fell_off_course"),
        "stalled": TerminationTermCfg(func="stalled"),
        "torso_contact": TerminationTermCfg(func="torso_contact"),
    }


def domain_randomization_events(push: bool = True) -> dict[str, EventTermCfg]:
    """Numbers page: friction U(0.4, 1), pelvis mass x0.8-1.2 and CoM shift, +0.616 kg torso, pushes every 10-15 s."""
    events = {
        "foot_friction": EventTermCfg(func="randomize_foot_friction", mode="startup"),
        "pelvis_mass": EventTermCfg(func="randomize_pelvis_mass", mode="startup"),
        "pelvis_com": EventTermCfg(func="randomize_pelvis_com", mode="startup"),
        "torso_mass": EventTermCfg(func="add_torso_mass", mode="startup"),
    }
    if push:
        events["push"] = EventTermCfg(func="push_by_velocity", mode="interval", interval_range_s=(10.0, 15.0))
    return events


def baseline_rewards() -> dict[str, RewardTermCfg]:
    """Unitree RL Lab G1 velocity rewards with the numbers page's weights."""
    R = RewardTermCfg
    return {
        "track_lin_vel_xy": R(func="track_lin_vel_xy_exp", weight=1.0, params={"std": 0.5}),
        "track_ang_vel_z": R(func="track_ang_vel_z_exp", weight=0.5, params={"std": 0.5}),
        "alive": R(func="alive", weight=0.15),
        "lin_vel_z": R(func="lin_vel_z_l2", weight=-2.0),
        "ang_vel_xy": R(func="ang_vel_xy_l2", weight=-0.05),
        "joint_vel": R(func="joint_vel_l2", weight=-1e-3),
        "joint_acc": R(func="joint_acc_l2", weight=-2.5e-7),
        "action_rate": R(func="action_rate_l2", weight=-0.05),
        "joint_limits": R(func="joint_pos_limits", weight=-5.0),
        "energy": R(func="energy", weight=-2e-5),
        "arm_deviation": R(func="joint_deviation_l1", weight=-0.1,
                           params={"joints": [".*_shoulder_.*_joint", ".*_elbow_joint"]}),
        "waist_deviation": R(func="joint_deviation_l1", weight=-1.0, params={"joints": ["waist_yaw_joint"]}),
        "hip_deviation": R(func="joint_deviation_l1", weight=-1.0,
                           params={"joints": [".*_hip_roll_joint", ".*_hip_yaw_joint"]}),
        "flat_orientation": R(func="flat_orientation_l2", weight=-5.0),
        "base_height": R(func="base_height_l2", weight=-10.0, params={"target": 0.78}),
        "gait": R(func="gait_phase_contact", weight=0.5, params={"period": 0.8, "offsets": [0.0, 0.5]}),
        "feet_slide": R(func="feet_slide", weight=-0.2),
        "feet_clearance": R(func="feet_clearance", weight=1.0),
        "undesired_contacts": R(func="undesired_contacts", weight=-1.0),
    }


def g1_flat_baseline_cfg() -> EnvCfg:
    """Baseline pre-training: velocity walking on flat ground (contiguous level-0 stones)."""
    cfg = EnvCfg()
    cfg.terrain.flat_ground = True
    cfg.levels.mode = "fixed"
    cfg.commands.lin_vel_x = (0.0, 1.0)
    # no lateral command: the "flat ground" is a 0.75 m lane of contiguous boxes, and
    # off_course_lateral ends an episode 0.375 m off its centre line, so a world tracking
    # 0.3 m/s sideways ended within ~1.3 s (the first GPU run: 97 % of its endings at iteration 50)
    cfg.commands.lin_vel_y = (0.0, 0.0)
    cfg.commands.ang_vel_z = (-0.0, 0.0)
    cfg.commands.resample_s = 10.0
    cfg.observations = {"policy": student_observations(), "critic": privileged_critic_observations()}
    cfg.rewards = baseline_rewards()
    cfg.terminations = stepping_terminations()
    cfg.events = domain_randomization_events()
    return cfg


def g1_stones_baseline_cfg() -> EnvCfg:
    """Baseline fine-tuning: flat stepping stones only, curriculum over 10 levels, v_x = 0.6 m/s."""
    cfg = g1_flat_baseline_cfg()
    cfg.terrain.flat_ground = False
    proportions = [0.0] * len(TerrainType)
    proportions[TerrainType.FLAT_STONES] = 1.0
    cfg.terrain.type_proportions = tuple(proportions)
    cfg.levels.mode = "curriculum"
    cfg.commands.lin_vel_x = (0.6, 0.6)
    cfg.commands.lin_vel_y = (0.0, 0.0)
    cfg.commands.resample_s = 0.0
    cfg.observations["policy"].enable_noise = True
    return cfg


def baseline_agent_cfg() -> AgentCfg:
    """PPO with the teacher-column hyperparameters; actor on 'policy', critic on 'critic'."""
    return AgentCfg(runner="ppo", max_iterations=2000, obs_groups={"actor": ["policy"], "critic": ["critic"]})
