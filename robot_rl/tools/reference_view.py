"""Read the planner's desired and actual outputs off an env for plots and logs.

The tools only read ``env.reference`` (``robot_rl.envs.managers.reference_manager.ReferenceManager``,
None for tasks without the planner): desired outputs ``y_des [N, 21]`` and actual outputs
``y_act [N, 21]`` (order ``robot_rl.references.outputs.OUTPUT_NAMES``), and optionally the CLF
value ``V [N]``, the step time ``T_s [N]``, the stance side ``stance_side [N]`` and the swing
foot's target ``next_foothold_w [N, 3]``. A missing one is reported once and the dependent plot
or log is skipped.
"""

from __future__ import annotations

import logging

import torch

from robot_rl.references.outputs import OUTPUT_NAMES

log = logging.getLogger(__name__)

SIGNALS = ("y_des", "y_act", "V", "T_s", "stance_side", "next_foothold_w")
"""Tensors the tools read from ``env.reference`` (``ReferenceManager`` attributes)."""
REQUIRED = ("y_des", "y_act")
COM_X = OUTPUT_NAMES.index("com_x")
SWING_X = OUTPUT_NAMES.index("swing_x")

_warned: set[str] = set()


def _note(key: str, message: str) -> None:
    if key not in _warned:
        _warned.add(key)
        log.info("%s", message)


def reference_signals(env) -> dict[str, torch.Tensor] | None:
    """The reference tensors of ``env.reference`` (names in ``SIGNALS``), or None.

    None (with a logged note, once) when the env has no planner or its manager lacks desired or
    actual outputs; optional signals that are missing are simply absent from the dict.
    """
    ref = getattr(env, "reference", None)
    if ref is None:
        _note("none", "env has no reference (planner): tracking plots and reference logs are skipped")
        return None
    out = {k: v for k in SIGNALS if isinstance(v := getattr(ref, k, None), torch.Tensor)}
    missing = [k for k in REQUIRED if k not in out]
    if missing:
        _note("missing:" + ",".join(missing),
              f"env.reference ({type(ref).__name__}) exposes no {missing}: tracking plots and reference "
              "logs are skipped")
        return None
    return out
