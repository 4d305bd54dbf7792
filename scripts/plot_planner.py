"""Plot the stepping planner's references on one course, driven by an ideal point-mass model.

    python scripts/plot_planner.py --out docs/figures/planner_height_stones.png --level 6 --seed 3
    python scripts/plot_planner.py --out docs/figures/planner_up_stairs.png --terrain up_stairs --level 6 --seed 3

No simulator: one course is drawn with :class:`robot_rl.terrains.CourseTable` (``TerrainConfig``
defaults), and a :class:`robot_rl.references.SteppingPlanner` (``PlannerConfig`` defaults unless
``--fixed-step-time`` / ``--zero-momentum-shaping``) is driven by a point mass that tracks its
references exactly:

* after every planner update at time ``t`` the CoM is put where the reference says it will be at the
  next update, ``stance foot + y_des + h ydot_des + h^2/2 a`` (``a`` the change of the desired rate
  over the last interval, 0 right after a switch), with ``h`` the time to the next update; its
  velocity is ``ydot_des + h a``. The stance yaw stays 0, so "relative to the stance midsole in the
  stance-yaw frame" is a plain world offset.
* the swing foot follows the swing reference the same way, and on the update that ends the step it is
  placed exactly on the planned foothold (x, z of ``next_foothold_w``; y the HLIP lateral target).
* the angular momentum handed to the planner is the point-mass one about the stance foot,
  ``L = (z - z_st) xdot - (x - x_st) zdot``.

The planner is updated every ``--dt`` (default 0.005 s, the physics step; the env updates it every
0.02 s) and, in addition, exactly at the end of each step (``t_step_start + T_s``), so a step lasts
exactly its ``T_s`` instead of being rounded up to the next tick (``--no-exact-switch`` turns this
off). Every update is recorded. Why finer than the control period: ``u_des`` is re-planned every
update and still moves fast in the last few hundredths of a second of a step (about -16 m/s^2 at the
end of the first step of the default course), while the ideal point mass lands with the ``u_des`` of
the last update before the switch; at 0.02 s that lag alone lifts the post-impact energy by about
+0.07 to +0.1 above ``E*`` even on flat ground, at 0.005 s by about 0.01 (see ``docs/planner.md``).

The post-impact orbital energy of every step is measured on the point mass right after each switch,
``E+ = (L+ / z+)^2 - (g / z+) p+^2`` with ``p+``, ``z+`` the CoM relative to the new stance foot, and
printed next to ``E* = 0.6``.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from robot_rl.references.planner import PlannerConfig, SteppingPlanner  # noqa: E402
from robot_rl.terrains.config import TerrainConfig, TerrainType  # noqa: E402
from robot_rl.terrains.courses import CourseTable  # noqa: E402

TERRAINS = {
    "height_stones": TerrainType.HEIGHT_STONES,
    "flat_stones": TerrainType.FLAT_STONES,
    "up_stairs": TerrainType.UP_STAIRS,
    "down_stairs": TerrainType.DOWN_STAIRS,
}
DTYPE = torch.float64
HALF_STANCE_WIDTH = 0.125  # feet at +/- this y at spawn [m]


# ---------------------------------------------------------------------------------------- course
def make_course(
    terrain: str = "height_stones", level: int = 6, seed: int = 3, cfg: TerrainConfig | None = None
) -> CourseTable:
    """One course (``TerrainConfig`` defaults) of the given type, drawn at ``level`` with a seeded generator."""
    cfg = cfg or TerrainConfig()
    table = CourseTable(cfg, 1)
    gen = torch.Generator().manual_seed(seed)
    table.generate(None, level, types=torch.tensor([int(TERRAINS[terrain])]), generator=gen)
    return table


# ---------------------------------------------------------------------------------------- driver
@dataclass
class StepRecord:
    """One foot switch (the start of step ``k``; step 0 starts at t = 0 from rest)."""

    k: int
    t: float
    stance_index: int
    stance_side: int
    T_s: float
    l_des: float
    h_des: float
    p_plus: float
    E_plus: float
    """Orbital energy measured on the point mass right after the switch [m^2/s^2]."""
    E_plus_planner: float
    """The planner's own diagnostic ``energy_plus`` (same state, impact-mapped momentum)."""
    foothold: np.ndarray
    """Stance foothold of this step (world) [m]."""
    landing_gap: float = float("nan")
    """Distance (x, z) from the tracked swing foot to this step's foothold at the landing that began
    the step, before the foot is placed on it [m] (nan for step 0, which starts standing)."""


@dataclass
class Recording:
    """Per-update references (world frame) and per-step data of one run."""

    t: np.ndarray
    com_w: np.ndarray  # [T, 3] CoM reference, world
    swing_w: np.ndarray  # [T, 3] swing-foot reference, world
    stance_w: np.ndarray  # [T, 3] stance foot, world
    stance_side: np.ndarray  # [T] 0 left, 1 right
    T_s: np.ndarray
    u_des: np.ndarray
    phase: np.ndarray
    l_des: np.ndarray
    h_des: np.ndarray
    foot_switch: np.ndarray
    steps: list[StepRecord] = field(default_factory=list)
    E_star: float = 0.6
    u_max: float = 1.0

    @property
    def energies(self) -> np.ndarray:
        """Post-impact energies of steps 1.. (step 0 starts from rest, E = 0)."""
        return np.array([s.E_plus for s in self.steps[1:]])

    @property
    def step_times(self) -> np.ndarray:
        """``T_s`` of every step."""
        return np.array([s.T_s for s in self.steps])


def simulate(
    footholds_w: torch.Tensor,
    num_steps: int = 10,
    cfg: PlannerConfig | None = None,
    dt: float = 0.005,
    exact_switch: bool = True,
) -> Recording:
    """Walk ``num_steps`` steps over ``footholds_w`` [M, 3] with the ideal point mass (see module docstring).

    The run stops on the update that starts step ``num_steps`` (that switch is recorded, so the last
    step's landing and its post-impact energy are included).
    """
    cfg = cfg or PlannerConfig()
    fh = footholds_w.to(DTYPE).reshape(1, -1, 3)
    planner = SteppingPlanner(1, fh.shape[1], cfg, dtype=DTYPE)
    planner.reset(None, fh, stance_side=torch.zeros(1, dtype=torch.long), standing=torch.zeros(1, dtype=torch.bool))

    spawn = fh[0, 0]
    feet = spawn.repeat(2, 1)  # 0 left, 1 right
    feet[0, 1] += HALF_STANCE_WIDTH
    feet[1, 1] -= HALF_STANCE_WIDTH
    com = spawn.clone()
    com[2] += cfg.z0
    vel = torch.zeros(3, dtype=DTYPE)
    quat = torch.tensor([[1.0, 0.0, 0.0, 0.0]], dtype=DTYPE)

    keys = ("t", "com", "swing", "stance", "side", "T_s", "u_des", "phase", "l_des", "h_des", "switch")
    rec: dict[str, list] = {k: [] for k in keys}
    steps: list[StepRecord] = []
    t = 0.0
    t_grid = 0.0  # next control tick
    yd_prev: torch.Tensor | None = None
    t_prev = 0.0
    landing_gap = float("nan")  # of the landing the next recorded step begins with
    max_updates = 2 * int(math.ceil((num_steps + 1) * cfg.t_max / dt)) + 100
    for _ in range(max_updates):
        side = int(planner.stance_side[0])
        st, sw = feet[side], feet[1 - side]
        r = com - st
        L = r[2] * vel[0] - r[0] * vel[2]
        out = planner.update(
            torch.tensor([t], dtype=DTYPE), com[None], vel[None], L.reshape(1), st[None], sw[None], quat, quat
        )
        side = int(out.stance_side[0])
        st = feet[side]
        y, yd = out.y_des[0].clone(), out.ydot_des[0].clone()

        if bool(out.foot_switch[0]):
            p, z = float(com[0] - st[0]), float(com[2] - st[2])
            Lp = z * float(vel[0]) - p * float(vel[2])
            steps.append(
                StepRecord(
                    k=len(steps),
                    t=t,
                    stance_index=int(out.stance_index[0]),
                    stance_side=side,
                    T_s=float(out.T_s[0]),
                    l_des=float(out.l_des[0]),
                    h_des=float(out.h_des[0]),
                    p_plus=p,
                    E_plus=(Lp / z) ** 2 - cfg.g / z * p**2,
                    E_plus_planner=float(out.energy_plus[0]),
                    foothold=out.stance_foothold_w[0].numpy().copy(),
                    landing_gap=landing_gap,
                )
            )
        rec["t"].append(t)
        rec["com"].append((st + y[0:3]).numpy().copy())
        rec["swing"].append((st + y[6:9]).numpy().copy())
        rec["stance"].append(st.numpy().copy())
        rec["side"].append(side)
        for key in ("T_s", "u_des", "phase", "l_des", "h_des"):
            rec[key].append(float(getattr(out, key)[0]))
        rec["switch"].append(bool(out.foot_switch[0]))
        if len(steps) > num_steps:
            break

        # time of the next update: the next control tick, or the end of this step if that comes first
        # (a tick closer than dt / 4 after an off-grid switch is skipped)
        while t_grid <= t + 0.25 * dt:
            t_grid += dt
        t_end = float(out.t_step_start[0] + out.T_s[0])
        t_next = min(t_grid, t_end) if exact_switch and t_end > t + 1e-9 else t_grid
        h = t_next - t

        # ideal tracking: second-order prediction of the references to t_next
        if yd_prev is None or bool(out.foot_switch[0]):
            acc = torch.zeros_like(yd)
        else:
            acc = (yd - yd_prev) / max(t - t_prev, 1e-9)
        yd_prev, t_prev = yd, t
        com = st + y[0:3] + h * yd[0:3] + 0.5 * h * h * acc[0:3]
        vel = yd[0:3] + h * acc[0:3]
        swing = st + y[6:9] + h * yd[6:9] + 0.5 * h * h * acc[6:9]
        if t_next >= t_end - 1e-9:
            # the step ends on the next update: land exactly on the planned foothold
            target = out.next_foothold_w[0]
            landing_gap = float(torch.linalg.vector_norm(swing[[0, 2]] - target[[0, 2]]))
            swing = torch.stack((target[0], st[1] + out.swing_target[0, 1], target[2]))
        feet[1 - side] = swing
        t = t_next
    else:
        raise RuntimeError(f"simulate: only {len(steps) - 1} of {num_steps} steps within {max_updates} updates")

    a = {k: np.asarray(v) for k, v in rec.items()}
    return Recording(
        t=a["t"], com_w=a["com"], swing_w=a["swing"], stance_w=a["stance"], stance_side=a["side"],
        T_s=a["T_s"], u_des=a["u_des"], phase=a["phase"], l_des=a["l_des"], h_des=a["h_des"],
        foot_switch=a["switch"], steps=steps, E_star=cfg.E_star, u_max=cfg.u_max,
    )


# ------------------------------------------------------------------------------------------ plot
SIDE_NAME = ("left", "right")
SIDE_COLOR = ("tab:blue", "tab:red")


def _plot_com_swing_stance(ax, rec, axis: int, name: str) -> None:
    """CoM, per-side swing foot and stance foot coordinate ``axis`` over time."""
    ax.plot(rec.t, rec.com_w[:, axis], color="tab:green", lw=2, label=f"CoM {name}")
    seen = set()
    for sd, sl in _swing_segments(rec):
        ax.plot(rec.t[sl], rec.swing_w[sl, axis], color=SIDE_COLOR[sd], lw=1.4,
                label=f"{SIDE_NAME[sd]} swing {name}" if sd not in seen else None)
        seen.add(sd)
    ax.step(rec.t, rec.stance_w[:, axis], where="post", color="0.4", ls=":", lw=1.2, label=f"stance foot {name}")


def _swing_segments(rec: Recording):
    """(side of the swinging foot, index slice) per step, split at the switches."""
    starts = list(np.flatnonzero(rec.foot_switch)) + [len(rec.t)]
    for a, b in zip(starts[:-1], starts[1:]):
        yield 1 - int(rec.stance_side[a]), slice(a, b)


def plot(rec: Recording, course: CourseTable, out: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    fig, axes = plt.subplots(
        3, 1, figsize=(15, 12.5), gridspec_kw=dict(height_ratios=[1.25, 1, 1]), layout="constrained"
    )
    leg = dict(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9, borderaxespad=0.0)
    ax0, ax1, ax2 = axes
    switch_idx = np.flatnonzero(rec.foot_switch)
    t_sw = rec.t[switch_idx]
    last = rec.steps[-1]

    # (1) side view
    x_lo = float(rec.com_w[:, 0].min()) - 0.4
    x_hi = float(max(rec.com_w[:, 0].max(), last.foothold[0])) + 0.4
    centers = course.box_center_w[0].numpy()
    halves = course.box_half_size[0].numpy()
    first_box = True
    for c, hs in zip(centers, halves):
        if c[0] + hs[0] < x_lo or c[0] - hs[0] > x_hi:
            continue
        ax0.add_patch(
            Rectangle((c[0] - hs[0], c[2] - hs[2]), 2 * hs[0], 2 * hs[2], facecolor="0.82", edgecolor="0.35",
                      lw=0.8, zorder=0, label="stones / platforms" if first_box else None)
        )
        first_box = False
    fh = np.array([s.foothold for s in rec.steps])
    ax0.plot(fh[:, 0], fh[:, 2], "k^", ms=8, zorder=4, label="planned footholds (stance of step k)")
    for s in rec.steps:
        ax0.annotate(str(s.k), (s.foothold[0], s.foothold[2]), textcoords="offset points", xytext=(0, -14),
                     ha="center", fontsize=8)
    ax0.plot(rec.com_w[:, 0], rec.com_w[:, 2], color="tab:green", lw=2, label="CoM reference")
    ax0.plot(rec.com_w[switch_idx, 0], rec.com_w[switch_idx, 2], "o", color="tab:green", ms=4,
             label="CoM at foot switch")
    seen = set()
    for sd, sl in _swing_segments(rec):
        ax0.plot(rec.swing_w[sl, 0], rec.swing_w[sl, 2], color=SIDE_COLOR[sd], lw=1.4,
                 label=f"{SIDE_NAME[sd]} swing foot" if sd not in seen else None)
        seen.add(sd)
    z_top = np.concatenate([fh[:, 2], rec.com_w[:, 2]])
    ax0.set_xlim(x_lo, x_hi)
    ax0.set_ylim(float(fh[:, 2].min()) - 0.25, float(z_top.max()) + 0.15)
    ax0.set_aspect("equal")
    ax0.set_xlabel("world x [m]")
    ax0.set_ylabel("world z [m]")
    ax0.set_title(title)
    ax0.legend(**leg)
    ax0.grid(alpha=0.3)

    # (2) horizontal references over time
    _plot_com_swing_stance(ax1, rec, 0, "x")
    for s in rec.steps[:-1]:
        ax1.axvline(s.t, color="0.6", lw=0.8, ls="--")
        ax1.text(s.t + 0.5 * s.T_s, 0.03, f"$T_s$={s.T_s:.2f}", transform=ax1.get_xaxis_transform(), ha="center",
                 fontsize=8, bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8))
    ax1.axvline(last.t, color="0.6", lw=0.8, ls="--")
    ax1.set_xlabel("time [s]")
    ax1.set_ylabel("world x [m]")
    ax1.set_title("horizontal references (dashed: foot switches, label: duration of the step)")
    ax1.legend(**leg)
    ax1.grid(alpha=0.3)

    # (3) vertical references and u_des
    _plot_com_swing_stance(ax2, rec, 2, "z")
    for tt in t_sw:
        ax2.axvline(tt, color="0.6", lw=0.8, ls="--")
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("world z [m]")
    ax2.grid(alpha=0.3)
    ax2b = ax2.twinx()
    ax2b.plot(rec.t, rec.u_des, color="tab:purple", lw=1.2, label=r"$u_{des}$ (pre-impact $\dot z_{CoM}$)")
    ax2b.axhline(0.0, color="tab:purple", lw=0.5, alpha=0.5)
    for sgn in (-1, 1):
        ax2b.axhline(sgn * rec.u_max, color="tab:purple", lw=0.8, ls=":", alpha=0.7,
                     label=rf"$u_{{des}}$ clip $\pm${rec.u_max:g} m/s" if sgn > 0 else None)
    ax2b.set_ylabel(r"$u_{des}$ [m/s]", color="tab:purple")
    ax2b.tick_params(axis="y", colors="tab:purple")
    u_lim = 1.15 * max(rec.u_max, float(np.abs(rec.u_des).max()))
    ax2b.set_ylim(-u_lim, u_lim)
    h1, l1 = ax2.get_legend_handles_labels()
    h2, l2 = ax2b.get_legend_handles_labels()
    E = rec.energies
    ax2.set_title(
        "vertical references and $u_{des}$; post-impact $E^+$ per step: "
        + " ".join(f"{e:.2f}" for e in E)
        + f"  ($E^*$={rec.E_star:g})",
        fontsize=10,
    )
    ax2.legend(h1 + h2, l1 + l2, **{**leg, "bbox_to_anchor": (1.07, 1.0)})

    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------------------------------- cli
def energy_table(rec: Recording) -> str:
    lines = [
        f"{'step':>4} {'t [s]':>6} {'stone':>5} {'side':>5} {'T_s [s]':>7} {'l_des':>6} {'h_des':>6} "
        f"{'p+ [m]':>7} {'E+':>6} {'E+ - E*':>8} {'planner E+':>10}"
    ]
    for s in rec.steps:
        lines.append(
            f"{s.k:>4} {s.t:>6.3f} {s.stance_index:>5} {SIDE_NAME[s.stance_side]:>5} {s.T_s:>7.3f} {s.l_des:>6.3f} "
            f"{s.h_des:>+6.3f} {s.p_plus:>+7.3f} {s.E_plus:>6.3f} {s.E_plus - rec.E_star:>+8.3f} "
            f"{s.E_plus_planner:>10.3f}"
        )
    lines.append("(step 0 starts from rest; E+ is measured on the point mass right after each switch, E* = "
                 f"{rec.E_star:g}; the last row is the landing of the last step, whose own T_s is not walked)")
    return "\n".join(lines)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--out", type=Path, default=REPO / "docs/figures/planner_height_stones.png", help="PNG to write")
    ap.add_argument("--terrain", choices=sorted(TERRAINS), default="height_stones")
    ap.add_argument("--level", type=int, default=6, help="curriculum level (difficulty d = (level + U(0,1)) / 10)")
    ap.add_argument("--seed", type=int, default=3, help="seed of the course generator")
    ap.add_argument("--steps", type=int, default=10, help="number of steps to walk")
    ap.add_argument("--dt", type=float, default=0.005, help="period of the planner updates [s] (env: 0.02)")
    ap.add_argument("--no-exact-switch", action="store_true",
                    help="update only on the control grid (steps are rounded up to the next tick)")
    ap.add_argument("--fixed-step-time", type=float, default=None, help="ablation: every step lasts this long [s]")
    ap.add_argument("--zero-momentum-shaping", action="store_true", help="ablation: u_des = 0")
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> Recording:
    args = parse_args(argv)
    course = make_course(args.terrain, args.level, args.seed)
    cfg = PlannerConfig(fixed_step_time=args.fixed_step_time, zero_momentum_shaping=args.zero_momentum_shaping)
    rec = simulate(course.footholds_w[0], args.steps, cfg, dt=args.dt, exact_switch=not args.no_exact_switch)
    d = float(course.difficulty[0])
    ablation = ""
    if args.fixed_step_time is not None:
        ablation += f", fixed T = {args.fixed_step_time:g} s"
    if args.zero_momentum_shaping:
        ablation += ", u_des = 0"
    title = (f"{args.terrain}, level {args.level} (d = {d:.2f}), seed {args.seed}: planner references tracked "
             f"by an ideal point mass{ablation}")
    plot(rec, course, args.out, title)
    print(f"course: {args.terrain}, level {args.level}, seed {args.seed}, d = {d:.3f}")
    print(energy_table(rec))
    E = rec.energies
    print(f"post-impact E+ over steps 1..{len(E)}: min {E.min():.3f}, max {E.max():.3f}, "
          f"max |E+ - E*| = {np.abs(E - rec.E_star).max():.3f}")
    print(f"wrote {args.out}")
    return rec


if __name__ == "__main__":
    main()
