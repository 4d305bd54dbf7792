"""scripts/step_trace.py on the shipped student: its step lines and the endings it reports."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
POLICY = ROOT / "policies" / "g1_stones_student_finetuned"


def test_step_lines_and_endings(capsys, load_script):
    ckpt = sorted(POLICY.glob("model_*.pt"))[-1]
    assert load_script("step_trace").main([str(ckpt), "--terrain", "flat", "--difficulty", "0.0", "--num-envs", "2",
                           "--worlds", "1", "--seconds", "0.6", "--every", "0", "--max-time-s", "0.8"]) == 0
    lines = capsys.readouterr().out.splitlines()
    steps = [ln for ln in lines if ln.startswith("world   1 t")]
    # the reset starts a step at the first update, and a step lasts T_s (0.2-0.5 s), so 0.6 s holds 2-4
    assert steps and steps[0].startswith("world   1 t  0.02 s switch index  0")
    assert 2 <= len(steps) <= 4 and all(" switch " in ln for ln in steps)
    endings = [ln for ln in lines if "first drop" in ln and ln.startswith("world")]
    assert len(endings) == 2
    # a flat level-0 course has no drop; 0.8 s is the episode limit, which no course is walked within
    assert all("first drop +0.000 m" in ln and "time limit at 0.8" in ln for ln in endings), endings


def test_worlds_outside_the_batch_are_refused(load_script):
    ckpt = sorted(POLICY.glob("model_*.pt"))[-1]
    with pytest.raises(SystemExit):
        load_script("step_trace").main([str(ckpt), "--num-envs", "2", "--worlds", "5"])
