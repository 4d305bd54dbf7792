"""Every registered task's config is consistent with itself (no simulator)."""

import pytest

from robot_rl.envs.tasks import task_cfg_factory, task_names


@pytest.mark.parametrize("task", task_names())
def test_lane_tasks_command_no_lateral_speed(task):
    """Courses are 0.75 m lanes whose off_course_lateral termination fires 0.375 m off the centre
    line: a task that commands a lateral speed and ends episodes there asks for the impossible."""
    cfg = task_cfg_factory(task)()
    if "off_course_lateral" not in cfg.terminations:
        pytest.skip("no lane termination")
    assert tuple(cfg.commands.lin_vel_y) == (0.0, 0.0), (
        f"{task}: lin_vel_y {cfg.commands.lin_vel_y} on a lane; drop the lateral command or the termination")


@pytest.mark.parametrize("task", task_names())
def test_forward_commands_are_not_negative(task):
    """The stall test, the course's goal line and the progress metrics all assume walking towards +x."""
    cfg = task_cfg_factory(task)()
    assert cfg.commands.lin_vel_x[0] >= 0.0, f"{task}: lin_vel_x {cfg.commands.lin_vel_x}"
