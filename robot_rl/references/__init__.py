"""Model-based references: LIP/HLIP stepping planner, splines and Bezier curves, outputs and CLF.

* :mod:`.lip` -- closed forms of the sagittal LIP (propagation, orbital energy, step time, impact map,
  vertical-velocity target).
* :mod:`.curves` -- Hermite cubic and Bezier polynomials in the step phase.
* :mod:`.outputs` -- the 21 tracked outputs: layout, actual outputs from simulator tensors, ``eta``.
* :mod:`.clf` -- CARE gain, ``V = eta^T P eta``, the numbers-page weights, the ``V``/``Vdot`` tracker.
* :mod:`.planner` -- the batched stepping planner that emits ``y_des`` / ``ydot_des`` and step data.
"""

from robot_rl.references.clf import PLANC_CLF_WEIGHTS, CLFTracker, CLFWeights, care_gain, clf_value, planc_clf_matrix
from robot_rl.references.curves import bezier, bezier_derivative, cubic
from robot_rl.references.lip import (
    impact_momentum,
    lip_propagate,
    orbital_energy,
    step_time,
    vertical_velocity_target,
)
from robot_rl.references.outputs import NUM_OUTPUTS, OUTPUT_NAMES, UPPER_BODY_JOINTS, actual_outputs, output_error
from robot_rl.references.planner import PlannerConfig, PlannerOutput, SteppingPlanner, hlip_period2_orbit

__all__ = [
    "CLFTracker",
    "CLFWeights",
    "NUM_OUTPUTS",
    "OUTPUT_NAMES",
    "PLANC_CLF_WEIGHTS",
    "PlannerConfig",
    "PlannerOutput",
    "SteppingPlanner",
    "UPPER_BODY_JOINTS",
    "actual_outputs",
    "bezier",
    "bezier_derivative",
    "care_gain",
    "clf_value",
    "cubic",
    "hlip_period2_orbit",
    "impact_momentum",
    "lip_propagate",
    "orbital_energy",
    "output_error",
    "planc_clf_matrix",
    "step_time",
    "vertical_velocity_target",
]
