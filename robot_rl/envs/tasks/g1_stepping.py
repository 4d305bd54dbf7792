"""PLANC tasks: the G1 on stepping stones with planner references and CLF rewards, in three stages.

    G1-Stones-Teacher   privileged teacher (PPO): phase, stone deltas; flat ground + level-0 courses
    G1-Stones-Distill   behaviour cloning of the teacher into the student: random levels, no curriculum
    G1-Stones-Finetune  student PPO on the full curriculum with observation noise

Observation groups (dims with the default terrain):
    policy   (193) student: proprioception (72) + height scan (121); noise only in the finetune
    teacher  (201) proprioception + sin/cos of the phase + two stone deltas + height scan
    critic   (296) teacher + base linear velocity + foot contacts + foot velocities + y, y_des, ydot, ydot_des

The numbers page gives 201 / 193 / 306; the critic here has 10 values fewer because the stones
enter it once (the teacher's two stone deltas), not again as absolute positions.
"""

from __future__ import annotations

from robot_rl.envs.manager_based_env import EnvCfg
from robot_rl.envs.managers.curriculum_manager import CurriculumTermCfg
from robot_rl.envs.managers.observation_manager import ObsGroupCfg, ObsTermCfg
from robot_rl.envs.managers.reward_manager import RewardTermCfg
from robot_rl.envs.tasks.g1_velocity import (
    domain_randomization_events,
    proprioception_terms,
    stepping_terminations,
    student_observations,
)
from robot_rl.references.planner import PlannerConfig
from robot_rl.terrains import TerrainType
from robot_rl.training.agent_cfg import AgentCfg, PolicyCfg, PPOCfg


def teacher_observations() -> ObsGroupCfg:
    terms = proprioception_terms()
    terms["phase"] = ObsTermCfg(func="reference_phase")
    terms["stone_deltas"] = ObsTermCfg(func="reference_stone_deltas")
    terms["height_scan"] = ObsTermCfg(func="height_scan", noise=0.1, clip=1.0)
    return ObsGroupCfg(terms=terms, enable_noise=False)


def critic_observations() -> ObsGroupCfg:
    terms = teacher_observations().terms
    terms["base_lin_vel"] = ObsTermCfg(func="base_lin_vel")
    terms["foot_contacts"] = ObsTermCfg(func="foot_contacts")
    terms["foot_lin_vel"] = ObsTermCfg(func="foot_lin_vel")
    terms["outputs"] = ObsTermCfg(func="reference_outputs")
    return ObsGroupCfg(terms=terms, enable_noise=False)


def clf_rewards() -> dict[str, RewardTermCfg]:
    """Numbers page, "Rewards (teacher, finetune)"."""
    R = RewardTermCfg
    return {
        "clf": R(func="clf_tracking", weight=10.0),
        "clf_decrease": R(func="clf_decrease", weight=-2.0),
        "holonomic": R(func="holonomic_stance_position", weight=4.0, params={"sigma": 0.05}),
        "holonomic_velocity": R(func="holonomic_stance_velocity", weight=2.0, params={"sigma": 0.1}),
        "torques": R(func="joint_torques_l2", weight=-1e-5),
        "joint_limits": R(func="joint_pos_limits", weight=-1.0, params={"soft_ratio": 0.9}),
        "action_rate": R(func="action_rate_l2", weight=-0.01),
    }


def _stepping_base() -> EnvCfg:
    cfg = EnvCfg()
    cfg.reference = PlannerConfig()
    cfg.commands.lin_vel_x = (0.6, 0.6)
    cfg.commands.standing_fraction = 0.02
    cfg.observations = {"policy": student_observations(), "teacher": teacher_observations(),
                        "critic": critic_observations()}
    cfg.rewards = clf_rewards()
    cfg.terminations = stepping_terminations()
    cfg.events = domain_randomization_events(push=True)
    return cfg


def g1_stones_teacher_cfg() -> EnvCfg:
    """Teacher: half the worlds on flat ground, half on level-0 courses of every type."""
    cfg = _stepping_base()
    weights = list(cfg.terrain.type_proportions)
    weights[TerrainType.FLAT_GROUND] = sum(weights[:TerrainType.FLAT_GROUND])
    cfg.terrain.type_proportions = tuple(weights)
    cfg.levels.mode = "fixed"
    cfg.levels.fixed_level = 0
    return cfg


def g1_stones_distill_cfg() -> EnvCfg:
    """Distillation: random levels of every course type, no curriculum, no noise."""
    cfg = _stepping_base()
    cfg.levels.mode = "random"
    return cfg


def g1_stones_finetune_cfg() -> EnvCfg:
    """Finetune: the full curriculum, observation noise on the student's inputs."""
    cfg = _stepping_base()
    cfg.levels.mode = "curriculum"
    cfg.observations["policy"].enable_noise = True
    # the noise rises from 0 over the first 600 iterations (24 steps each): at full noise from the
    # start the distilled student falls on most level-0 courses (docs/training.md)
    cfg.curriculum["policy_noise"] = CurriculumTermCfg(
        func="observation_noise_ramp", params={"group": "policy", "ramp_steps": 600 * 24})
    return cfg


def teacher_agent_cfg() -> AgentCfg:
    return AgentCfg(runner="ppo", max_iterations=3000, num_steps_per_env=24,
                    obs_groups={"actor": ["teacher"], "critic": ["critic"]},
                    ppo=PPOCfg(learning_rate=1e-3, entropy_coef=0.008, clip_param=0.2))


def distill_agent_cfg() -> AgentCfg:
    """Student on 'policy' (init std 0.1); the teacher model mirrors the teacher's actor."""
    return AgentCfg(runner="distillation", max_iterations=500, num_steps_per_env=120,
                    obs_groups={"student": ["policy"], "teacher": ["teacher"]},
                    actor=PolicyCfg(init_std=0.1), critic=PolicyCfg(init_std=1.0))


def finetune_agent_cfg() -> AgentCfg:
    """The distilled student as PPO actor, its input statistics frozen (``PolicyCfg.freeze_normalizer``)."""
    return AgentCfg(runner="ppo", max_iterations=16000, num_steps_per_env=24,
                    obs_groups={"actor": ["policy"], "critic": ["critic"]},
                    actor=PolicyCfg(freeze_normalizer=True),
                    ppo=PPOCfg(learning_rate=1e-4, entropy_coef=0.003, clip_param=0.1))
