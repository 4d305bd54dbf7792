"""robot_rl.tools.gait on hand-made contact records: touchdowns, steps and their asymmetry."""

import numpy as np
import pytest

from robot_rl.tools.gait import summarise, touchdowns, world_gaits

DT = 0.02


def _record(landings, T, n_worlds=1):
    """Contacts [T, N, 2] and midsole x [T, N, 2] from per-world lists of (step, foot, x): a foot
    is down from its landing until 8 steps after the other foot's next landing (double support),
    and its x is the landing spot from then on."""
    contact = np.zeros((T, n_worlds, 2), dtype=bool)
    x = np.zeros((T, n_worlds, 2))
    for w, events in enumerate(landings):
        events = sorted(events)
        for j, (t, f, xf) in enumerate(events):
            # down from t until 8 steps after the other foot's next landing (or the end)
            other_next = next((t2 for t2, f2, _ in events[j + 1:] if f2 != f), T)
            up = min(T, other_next + 8)
            contact[t:up, w, f] = True
            x[t:, w, f] = xf
    return contact, x


def test_touchdowns_need_air_time_before_them():
    c = np.zeros((12, 1, 2), dtype=bool)
    c[0:3, 0, 0] = True  # in contact at the start: not a touchdown
    c[4, 0, 0] = True  # one step of air: chatter, not a touchdown (min_air_steps 2)
    c[8:, 0, 0] = True  # three steps of air before it: a touchdown at 8
    c[5:, 0, 1] = True  # right: off from the start for 5 steps -> touchdown at 5
    ev = touchdowns(c, min_air_steps=2)
    assert np.nonzero(ev[:, 0, 0])[0].tolist() == [8]
    assert np.nonzero(ev[:, 0, 1])[0].tolist() == [5]
    with pytest.raises(ValueError, match="left, right"):
        touchdowns(np.zeros((4, 1, 3), dtype=bool))
    with pytest.raises(ValueError, match="min_air_steps"):
        touchdowns(c, min_air_steps=0)


def test_a_symmetric_gait_and_a_step_to_gait():
    # world 0: step-through, 0.5 m and 20 steps (0.4 s) every step on either foot
    through = [(20 * k + 10, k % 2, 0.5 * k) for k in range(1, 9)]
    # world 1: step-to, the left foot 0.6 m ahead of the right's spot, the right foot brought up
    # 0.15 m past the left; left steps 0.45 m, right steps 0.15 m; times 0.5 s and 0.3 s
    step_to, t, xr = [], 10, 0.0
    for _ in range(4):
        t += 25
        xl = xr + 0.45
        step_to.append((t, 0, xl))
        t += 15
        xr = xl + 0.15
        step_to.append((t, 1, xr))
    contact, x = _record([through, step_to], T=220, n_worlds=2)
    ev = touchdowns(contact, min_air_steps=3)
    g0, g1 = world_gaits(ev, x, np.ones(ev.shape[:2], dtype=bool), DT)
    assert g0.steps == 7 and g0.repeats == 0
    assert g0.step_length_left_m == pytest.approx(0.5) and g0.step_length_right_m == pytest.approx(0.5)
    assert g0.step_time_left_s == pytest.approx(0.4) and g0.time_asymmetry == pytest.approx(0.0)
    assert g0.length_asymmetry == pytest.approx(0.0)
    # world 1's first landing starts the sequence: 7 steps, left 0.45 m in 0.5 s, right 0.15 m in 0.3 s
    assert g1.steps == 7
    assert g1.step_length_left_m == pytest.approx(0.45) and g1.step_length_right_m == pytest.approx(0.15)
    assert g1.step_time_left_s == pytest.approx(0.5) and g1.step_time_right_s == pytest.approx(0.3)
    assert g1.length_asymmetry == pytest.approx(0.30 / 0.30)  # |0.45 - 0.15| / 0.30
    assert g1.time_asymmetry == pytest.approx(0.2 / 0.4)
    s = summarise([g0, g1], min_steps=6, asymmetric_above=0.2)
    assert s.worlds == 2 and s.steps == 14
    assert s.asymmetric_worlds == pytest.approx(0.5)
    assert s.length_asymmetry_median == pytest.approx(0.5)  # median of 0 and 1
    assert s.step_length_m == pytest.approx(0.5 * (0.5 + 0.3))


def test_repeats_invalid_steps_and_too_few_steps():
    # left, left again (a repeat), right, then a landing after the world ended (not valid)
    events = [(10, 0, 0.0), (30, 0, 0.1), (50, 1, 0.5), (70, 0, 1.0), (90, 1, 1.5)]
    contact = np.zeros((100, 1, 2), dtype=bool)
    x = np.zeros((100, 1, 2))
    for t, f, xf in events:
        contact[t:t + 12, 0, f] = True
        x[t:, 0, f] = xf
    valid = np.ones((100, 1), dtype=bool)
    valid[80:] = False
    (g,) = world_gaits(touchdowns(contact, 3), x, valid, DT)
    assert g.repeats == 1 and g.steps == 2  # right after left (0.4 m), left after right (0.5 m)
    assert g.step_length_right_m == pytest.approx(0.4) and g.step_length_left_m == pytest.approx(0.5)
    s = summarise([g], min_steps=6)
    assert s.worlds == 0 and np.isnan(s.step_length_m)  # too few steps to summarise
    with pytest.raises(ValueError, match="shapes differ"):
        world_gaits(touchdowns(contact, 3), x[:50], valid, DT)
