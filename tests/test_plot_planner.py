"""scripts/plot_planner.py: the planner walked by an ideal point mass, its figure and per-step numbers."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("matplotlib")

@pytest.fixture(scope="module")
def plot_planner(load_script):
    return load_script("plot_planner")


def test_figure_and_regulated_energy_on_moderate_course(plot_planner, tmp_path, capsys):
    # Level 3 (d in [0.3, 0.4)): stone spacing U(0.3, 0.3 + 0.4 d) <= 0.46 m, height steps <= +/-0.08 m.
    # Spacing matters because u_des is clipped to +/-1 m/s (PlannerConfig.u_max): the pre-impact
    # vertical CoM velocity the impact map needs to land on E* grows in magnitude with the step length l,
    # roughly u = [z (sqrt(E* + lam^2 ((1 - eps) l)^2) - sqrt(E* + lam^2 (eps l)^2)) + h xdot] / l, which
    # is more negative for longer steps (and for steps down). On long steps u_des saturates at -1 m/s
    # near impact and E+ overshoots E*: with this driver by up to ~0.1 at level 6 and ~0.3 at level 9,
    # flat stones at level 9 (spacing up to 0.7 m, no height change) included. On this course u_des is
    # not saturated at any impact and E+ stays within ~0.02 of E*.
    out = tmp_path / "planner.png"
    rec = plot_planner.main(["--out", str(out), "--level", "3", "--seed", "3", "--steps", "8"])

    assert out.is_file()
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data) > 50_000  # three panels with curves, not an empty canvas

    # one foot switch per step, all recorded; the run ends on the landing of step 8
    assert len(rec.steps) == 9
    assert int(rec.foot_switch.sum()) == 9
    assert [s.stance_index for s in rec.steps] == list(range(9))
    assert np.all(np.diff(rec.t) > 0)

    # step times within [t_min, t_max] at every update
    assert np.all((rec.T_s >= 0.2 - 1e-9) & (rec.T_s <= 0.5 + 1e-9))
    assert np.all((rec.step_times >= 0.2 - 1e-9) & (rec.step_times <= 0.5 + 1e-9))
    # each step lasted exactly its T_s (exact switching)
    for a, b in zip(rec.steps[:-1], rec.steps[1:]):
        assert b.t - a.t == pytest.approx(a.T_s, abs=1e-6)

    # post-impact orbital energy of every step (the first one starts from rest) close to E* = 0.6
    E = rec.energies
    assert len(E) == 8
    assert np.all(np.abs(E - 0.6) < 0.03), E  # a saturated u_des overshoots by up to ~0.1 (above)
    u_at_impacts = rec.u_des[rec.foot_switch][1:]  # the first switch is the standing start
    assert len(u_at_impacts) == 8 and np.all(np.abs(u_at_impacts) < rec.u_max - 1e-6), u_at_impacts
    # the point-mass measurement agrees with the planner's own diagnostic (same state, impact map)
    np.testing.assert_allclose(E, [s.E_plus_planner for s in rec.steps[1:]], atol=1e-6)

    # the swing reference, tracked, brings the foot to the planned foothold (x, z) by the end of the
    # step (the script then places it there), and the CoM is behind the new stance foot
    for s in rec.steps[1:]:
        assert s.landing_gap < 1e-3, (s.k, s.landing_gap)
        i = np.flatnonzero(rec.foot_switch)[s.k]
        np.testing.assert_allclose(rec.stance_w[i, [0, 2]], s.foothold[[0, 2]], atol=1e-9)
        assert s.p_plus < 0

    printed = capsys.readouterr().out
    assert "E+" in printed and str(out) in printed
