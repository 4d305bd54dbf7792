"""Curriculum terms ``f(env, **params) -> float`` (see ``managers/curriculum_manager.py``)."""

from __future__ import annotations

from robot_rl.envs.managers.terms import register_term


@register_term("curriculum")
def observation_noise_ramp(env, group: str, ramp_steps: int, start_steps: int = 0) -> float:
    """Observation noise of ``group`` off for ``start_steps`` env steps, then raised linearly to the
    configured noise over ``ramp_steps`` more. Returns the scale now applied (0..1).

    Why: a student distilled from noise-free observations falls on most level-0 courses once the
    finetune's full noise is switched on at once (the +/-0.1 m height-scan noise above all); the
    ramp lets PPO adapt it while it still walks."""
    if ramp_steps < 0 or start_steps < 0:
        raise ValueError(f"observation_noise_ramp: ramp_steps and start_steps must be >= 0, got "
                         f"{ramp_steps} and {start_steps}")
    done = env.common_step_counter - start_steps
    scale = 1.0 if ramp_steps == 0 and done >= 0 else min(max(done / max(ramp_steps, 1), 0.0), 1.0)
    env.observation_manager.set_noise_scale(group, scale)
    return scale
