"""Read the planner's desired and actual outputs off an env, whatever shape its reference manager has.

The tools only read: ``env.reference`` (None for tasks without the planner) is expected to expose
desired outputs ``y_des [N, 21]`` and actual outputs ``y_act [N, 21]`` (order
``robot_rl.references.outputs.OUTPUT_NAMES``), and optionally the CLF value ``V [N]``, the step
time ``T_s [N]``, the stance side ``stance_side [N]`` and the swing foot's target
``next_foothold_w [N, 3]``. Each is looked up under a few names
(directly on the manager, on its ``output`` / ``planner.output``); a missing one is reported once
and the dependent plot or log is skipped.
"""

from __future__ import annotations

import logging

import torch

from robot_rl.references.outputs import OUTPUT_NAMES

log = logging.getLogger(__name__)

_CANDIDATES: dict[str, tuple[str, ...]] = {
    "y_des": ("y_des", "output.y_des", "planner.output.y_des"),
    "y_act": ("y_act", "y_actual", "actual_outputs", "outputs.y_act", "output.y_act"),
    "V": ("V", "clf_V", "clf.V", "output.V"),
    "T_s": ("T_s", "output.T_s", "planner.output.T_s"),
    "stance_side": ("stance_side", "output.stance_side", "planner.output.stance_side"),
    "next_foothold_w": ("next_foothold_w", "output.next_foothold_w", "planner.output.next_foothold_w"),
}
REQUIRED = ("y_des", "y_act")
COM_X = OUTPUT_NAMES.index("com_x")
SWING_X = OUTPUT_NAMES.index("swing_x")

_warned: set[str] = set()


def _lookup(obj, dotted: str):
    for part in dotted.split("."):
        obj = getattr(obj, part, None)
        if obj is None:
            return None
        if callable(obj) and not isinstance(obj, torch.Tensor):
            try:
                obj = obj()
            except TypeError:
                return None
    return obj if isinstance(obj, torch.Tensor) else None


def _note(key: str, message: str) -> None:
    if key not in _warned:
        _warned.add(key)
        log.info("%s", message)


def reference_signals(env) -> dict[str, torch.Tensor] | None:
    """The reference tensors found on ``env.reference`` (keys of ``_CANDIDATES``), or None.

    None (with a logged note, once) when the env has no planner or its manager lacks desired or
    actual outputs; optional signals that are missing are simply absent from the dict.
    """
    ref = getattr(env, "reference", None)
    if ref is None:
        _note("none", "env has no reference (planner): tracking plots and reference logs are skipped")
        return None
    out = {}
    for key, names in _CANDIDATES.items():
        for name in names:
            value = _lookup(ref, name)
            if value is not None:
                out[key] = value
                break
    missing = [k for k in REQUIRED if k not in out]
    if missing:
        _note("missing:" + ",".join(missing),
              f"env.reference ({type(ref).__name__}) exposes no {missing} (looked for "
              f"{[_CANDIDATES[k] for k in missing]}): tracking plots and reference logs are skipped")
        return None
    return out
