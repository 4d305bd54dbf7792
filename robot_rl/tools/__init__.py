"""Tools around trained checkpoints: evaluation (Table I), rerun playback, export, sim2sim.

* ``evaluate``: success rates at fixed terrain difficulty, written as the paper's Table I.
* ``play``: a few worlds of a checkpoint logged to rerun (``.rrd`` file or live viewer).
* ``export``: the actor/student with its observation normaliser as TorchScript and ONNX, plus
  ``policy.json`` (observation layout, action scale, default pose, timing) for deployment.
* ``sim2sim``: the exported policy in plain MuJoCo (C) on a long mixed course with pushes.

Each module has a ``main(argv)`` used by ``robot-rl <tool>`` and by ``scripts/<tool>.py``.
"""
