"""Throughput benchmark: physics only, full env step (random actions), and PPO training iterations.

    python scripts/benchmark.py --task G1-Stones-Baseline --num-envs 1024 4096 8192 --out bench.json

For each ``num_envs`` it builds the task's env once and measures, after a warm-up, with device
synchronisation around each timed region (medians over repeats):

* physics: ``sim.step()`` alone (the CUDA graph of ``decimation`` physics steps + kinematics),
* env step: ``env.step(random actions)`` (managers, rewards, resets, observations included),
* PPO: whole rsl-rl iterations (``num_steps_per_env`` env steps with policy inference + update),
  without a log folder and again with one, as training runs (``ppo_logged_*``), once per
  ``--update-variants`` entry (agent-only overrides such as ``agent.tf32_matmul=true``),
  all on the same env so that they differ in the learner alone; one result row per variant.

Each learner row also carries ``sections_ms`` (one more iteration timed part by part as the device
runs it: policy inference, physics, the env's graphs, the update) and, on CUDA, ``host_syncs`` (the
synchronisations torch makes in one iteration, by source line).

It also records the largest number of contacts and constraint rows seen in any world (to size
``nconmax``/``njmax``), overflow resets, and GPU memory. Prints one table; writes one JSON.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import io
import json
import logging
import platform
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

import torch

log = logging.getLogger("benchmark")


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _rss_gb() -> float:
    """Resident memory of this process [GB] (Linux /proc; 0 where unavailable)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1e6
    except OSError:
        pass
    return 0.0


def _timeit(fn, n: int, repeats: int, device: torch.device) -> float:
    """Median seconds per call of ``fn`` over ``repeats`` blocks of ``n`` calls."""
    times = []
    for _ in range(repeats):
        _sync(device)
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        _sync(device)
        times.append((time.perf_counter() - t0) / n)
    return statistics.median(times)


def _ppo_timings(cfg, env, ppo_iters: int, repeats: int, physics_s: float) -> dict:
    """Whole rsl-rl iterations and the update alone, with a fresh runner built from ``cfg`` (for a
    distillation task the ``ppo_*`` figures are its learner's: a distillation iteration)."""
    dev = env.device
    runner = _runner(cfg, env, None)
    runner.learn(1)  # warm-up: allocations, first update (and compilation, where enabled)
    _sync(dev)
    t0 = time.perf_counter()
    runner.learn(ppo_iters)
    _sync(dev)
    iter_s = (time.perf_counter() - t0) / ppo_iters
    # the update alone, on the rollout left in storage
    update_s = _timeit(runner.alg.update, 1, max(repeats, 2), dev)
    n_steps = cfg.agent.num_steps_per_env
    sections = _iteration_sections(runner, env)
    syncs = _host_syncs(runner, env.device)
    del runner
    logged_s = _logged_iteration_s(cfg, env, ppo_iters)
    # the same floor from the sectioned iteration: its physics as that rollout ran it (policy
    # actions reach costlier states than the random ones physics_s was timed from) and its update
    floor_in_rollout = (sections["env_step/physics"] + sections["update"]) / sections["total"]
    return {
        "sections_ms": sections,
        "ppo_vs_floor_in_rollout": floor_in_rollout,
        "host_syncs": syncs,
        "ppo_iteration_s": iter_s,
        "ppo_env_steps_per_s": n_steps * env.num_envs / iter_s,
        "ppo_logged_iteration_s": logged_s,
        "ppo_logged_env_steps_per_s": n_steps * env.num_envs / logged_s,
        "ppo_update_s": update_s,
        "ppo_floor_s": n_steps * physics_s + update_s,
        "ppo_vs_floor": (n_steps * physics_s + update_s) / iter_s,
    }


def _iteration_sections(runner, env) -> dict[str, float]:
    """One more iteration with every part timed as the device runs it (``SectionClock``): the
    learner's act / process_env_step / compute_returns / update, and inside each env step the
    action processing, physics, the three graphs, the kinematics refresh after resets, and the
    step's own remainder. Milliseconds per iteration; ``unattributed`` is the iteration's time
    outside the learner's sections and env steps (the runner's loop, rsl-rl's bookkeeping);
    ``vecenv_step/rest`` is the adapter's own part of a step (observation copies)."""
    from robot_rl.utils.section_clock import SectionClock

    clock = SectionClock(env.device)
    for attr in ("act", "process_env_step", "compute_returns", "update"):
        if hasattr(runner.alg, attr):
            clock.wrap(runner.alg, attr, attr)
    clock.wrap(runner.env, "step", "vecenv_step")  # rsl-rl's adapter: observation copies around env.step
    clock.wrap(env, "step", "env_step")
    clock.wrap(env.action_manager, "process", "env_step/action")
    clock.wrap(env.sim, "step", "env_step/physics")
    clock.wrap(env.sim, "forward_kinematics", "env_step/refresh")
    clock.wrap(env, "_run", lambda name, fn: f"env_step/{name}")
    with clock.timing():
        runner.learn(1)
    t = clock.totals()
    ms = {k: 1e3 * v for k, v in t.items() if not k.startswith("calls/")}
    parts = [k for k in ms if k.startswith("env_step/")]
    ms["env_step/rest"] = ms["env_step"] - sum(ms[k] for k in parts)
    ms["vecenv_step/rest"] = ms["vecenv_step"] - ms["env_step"]
    top = [k for k in ("act", "vecenv_step", "process_env_step", "compute_returns", "update") if k in ms]
    ms["unattributed"] = ms["total"] - sum(ms[k] for k in top)
    ms["env_steps"] = t.get("calls/env_step", 0)
    return ms


def summarise_syncs(caught: list[warnings.WarningMessage], top: int = 5) -> dict:
    """Count torch's sync-debug warnings and the Python lines that raised most of them."""
    syncs = [w for w in caught if "synchroniz" in str(w.message).lower()]
    sites = collections.Counter(f"{Path(w.filename).name}:{w.lineno}" for w in syncs)
    return {"count": len(syncs), "sites": dict(sites.most_common(top))}


def _host_syncs(runner, device) -> dict | None:
    """Host synchronisations torch makes during one more iteration (``set_sync_debug_mode``: each
    ``.item()``, ``nonzero``, blocking copy...), per iteration, with where they come from. A sync
    inside the rollout makes the host wait for the GPU at every env step, and every launch after
    it then shows up as GPU idle time (the sections' ``act`` above all). Warp's own
    synchronisations are not seen. CUDA only (None elsewhere)."""
    if device.type != "cuda":
        return None
    torch.cuda.synchronize(device)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        torch.cuda.set_sync_debug_mode("warn")
        try:
            runner.learn(1)
        finally:
            torch.cuda.set_sync_debug_mode(0)
    return summarise_syncs(caught)


def _runner(cfg, env, run_dir):
    """rsl-rl's runner for ``cfg``; a distillation runner gets its (untrained) teacher marked as
    loaded: its weights do not change what an iteration costs, and no checkpoint is needed."""
    from robot_rl.training.train import build_runner

    runner = build_runner(cfg, env, run_dir=run_dir)
    if cfg.agent.runner == "distillation":
        runner.alg.teacher_loaded = True
    return runner


def _logged_iteration_s(cfg, env, ppo_iters: int) -> float:
    """Seconds per iteration as a training run has them: with a log folder, so rsl-rl's logger
    (episode bookkeeping every env step, tensorboard scalars) run too. Timed between consecutive
    per-iteration log calls (median), which leaves out what a run does once (writer set-up, rsl-rl's
    git state, the final checkpoint) and, starting off the save interval, the periodic checkpoint."""
    from robot_rl.training.rsl_rl_version import set_next_iteration

    with tempfile.TemporaryDirectory() as log_dir:
        runner = _runner(cfg, env, Path(log_dir))
        stamps: list[float] = []
        log_iteration = runner.logger.log

        def stamped(*args, **kwargs):
            log_iteration(*args, **kwargs)
            _sync(env.device)
            stamps.append(time.perf_counter())

        runner.logger.log = stamped
        set_next_iteration(runner, 1)  # off the save interval: no checkpoint inside the timing
        with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints a block per iteration
            runner.learn(ppo_iters + 1)
        del runner
    return statistics.median(b - a for a, b in zip(stamps, stamps[1:]))


def _check_agent_only(variant: str) -> list[str]:
    keys = variant.split()
    bad = [k for k in keys if not k.startswith("agent.")]
    if bad:
        raise ValueError(f"--update-variants take agent.* overrides only (the env is shared), got {bad}")
    return keys


def bench_one(task: str, num_envs: int, steps: int, repeats: int, ppo_iters: int, device: str | None,
              overrides: list[str], update_variants: tuple[str, ...] = ("",)) -> list[dict]:
    """Measure one env size; one row per update variant (the env figures are shared)."""
    from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
    from robot_rl.training.train import resolve_train_cfg

    base = [f"task={task}", f"env.num_envs={num_envs}", "agent.max_iterations=1",
            *([f"device={device}"] if device else []), *overrides]
    variant_keys = [_check_agent_only(v) for v in update_variants]
    cfg = resolve_train_cfg([], base)
    t0 = time.perf_counter()
    env = ManagerBasedRLEnv(cfg.env, device=cfg.device)
    build_s = time.perf_counter() - t0
    dev = env.device
    if dev.type == "cuda":
        torch.cuda.reset_peak_memory_stats(dev)

    # physics only
    env.sim.step()
    physics_s = _timeit(env.sim.step, steps, repeats, dev)
    env.reset()

    # full env step with random actions
    actions = torch.empty(num_envs, env.num_actions, device=dev)

    def env_step():
        actions.uniform_(-1.0, 1.0)
        env.step(actions)

    for _ in range(10):
        env_step()
    env_s = _timeit(env_step, steps, repeats, dev)
    # where an env step's time goes: each fixed-shape section alone (graphs replayed when enabled)
    post_s = _timeit(lambda: env._run("post_physics", env._post_physics), steps, repeats, dev)
    obs_s = _timeit(lambda: env._run("observations", env._observe), steps, repeats, dev)
    max_con = int(env.sim.max_contacts_per_world())
    # contact quality over a few more env steps (solver settings trade it against speed); syncs
    deepest = 0.0
    for _ in range(10):
        env_step()
        deepest = max(deepest, env.sim.max_penetration())
    penetration_mm = 1e3 * deepest
    # physics alone again, from the states random actions lead to (fallen robots, more contacts):
    # the first figure is from robots standing after the reset, which favours physics over the env
    rollout_physics_s = _timeit(env.sim.step, steps, repeats, dev)
    max_efc = int(env.sim.max_constraints_per_world())
    overflow = float(env._health_counts["overflow"])
    nonfinite = float(env._health_counts["nonfinite"])

    # PPO iterations (collection + update) through rsl-rl, once per learner variant
    ppo = []
    for variant, keys in zip(update_variants, variant_keys):
        try:
            ppo.append(_ppo_timings(resolve_train_cfg([], base + keys), env, ppo_iters, repeats, physics_s))
        except Exception as err:  # noqa: BLE001 - keep the rows measured so far; a broken context ends here
            log.exception("learner variant %r failed", variant)
            ppo.append({"error": f"{type(err).__name__}: {err}"})
            break

    out = {
        "task": task,
        "num_envs": num_envs,
        "build_s": build_s,
        "physics_step_ms": physics_s * 1e3,
        "physics_env_steps_per_s": num_envs / physics_s,
        "env_step_ms": env_s * 1e3,
        "env_steps_per_s": num_envs / env_s,
        "env_vs_physics": physics_s / env_s,
        "physics_in_rollout_ms": rollout_physics_s * 1e3,
        "env_vs_physics_in_rollout": rollout_physics_s / env_s,
        "post_physics_ms": post_s * 1e3,
        "observations_ms": obs_s * 1e3,
        "resets_and_rest_ms": (env_s - physics_s - post_s - obs_s) * 1e3,
        "capture_graphs": bool(env._use_graphs),
        "graphs_captured": sorted(k for k, g in env._graphs.items() if g is not None),
        "max_contacts_per_world": max_con,
        "max_penetration_mm": penetration_mm,
        "max_constraints_per_world": max_efc,
        "nconmax": cfg.env.sim.nconmax,
        "njmax": cfg.env.sim.njmax,
        "overflow_resets": overflow,
        "nonfinite_resets": nonfinite,
    }
    if dev.type == "cuda":
        out["gpu_peak_mem_gb"] = torch.cuda.max_memory_allocated(dev) / 1e9  # torch's allocator only
        free, total = torch.cuda.mem_get_info(dev)
        out["gpu_used_gb"] = (total - free) / 1e9  # everything on the card, warp's arrays included
        out["gpu_used_gb_per_1k_envs"] = out["gpu_used_gb"] / (num_envs / 1000)
    out["host_rss_gb"] = _rss_gb()
    out["host_rss_gb_per_1k_envs"] = out["host_rss_gb"] / (num_envs / 1000)
    try:
        env.close()
    except Exception:  # noqa: BLE001 - after a failed learner the device may be unusable; rows first
        log.exception("closing the env failed")
    del env
    if dev.type == "cuda":
        torch.cuda.empty_cache()
    return [{**out, "agent_variant": v, **t} for v, t in zip(update_variants, ppo)]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="G1-Stones-Baseline")
    p.add_argument("--num-envs", type=int, nargs="+", default=[4096])
    p.add_argument("--steps", type=int, default=50, help="timed calls per repeat")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--ppo-iters", type=int, default=5)
    p.add_argument("--device", default=None)
    p.add_argument("--out", default="benchmark.json")
    p.add_argument("--update-variants", nargs="+", default=[""], metavar="OVERRIDES",
                   help="agent-only override strings, one PPO measurement each on the same env; "
                        "'' is the config as given (e.g. '' 'agent.tf32_matmul=true')")
    p.add_argument("overrides", nargs="*", help="extra key=value config overrides")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s", datefmt="%H:%M:%S")
    import warp as wp

    wp.config.quiet = True
    rows = []
    for n in args.num_envs:
        log.info("benchmarking %s at %d envs", args.task, n)
        rows += bench_one(args.task, n, args.steps, args.repeats, args.ppo_iters, args.device, args.overrides,
                          tuple(args.update_variants))
    meta = {
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "device": torch.cuda.get_device_name(0) if torch.cuda.is_available() else platform.processor() or "cpu",
        "torch": torch.__version__,
        "warp": wp.__version__,
        "command": " ".join(sys.argv),
    }
    Path(args.out).write_text(json.dumps({"meta": meta, "results": rows}, indent=2))
    hdr = (f"{'envs':>6} {'graphs':>6} {'phys ms':>8} {'post ms':>8} {'obs ms':>7} {'env ms':>7} {'env/phys':>9} "
           f"{'PPO it s':>9} {'upd s':>6} {'PPO k/s':>8} {'logged k/s':>10} {'floor%':>7} {'maxcon':>7} {'maxefc':>7} {'ovfl':>5}  learner")
    print(f"# {meta['device']}  {meta['date']}")
    print(hdr)
    for r in rows:
        if "error" in r:
            print(f"{r['num_envs']:>6}  learner {r['agent_variant'] or 'as configured'} FAILED: {r['error']}")
            continue
        print(f"{r['num_envs']:>6} {str(r['capture_graphs']):>6} {r['physics_step_ms']:>8.2f} {r['post_physics_ms']:>8.2f} "
              f"{r['observations_ms']:>7.2f} {r['env_step_ms']:>7.2f} {r['env_vs_physics']:>9.2f} "
              f"{r['ppo_iteration_s']:>9.3f} {r['ppo_update_s']:>6.3f} {r['ppo_env_steps_per_s'] / 1e3:>8.1f} "
              f"{r['ppo_logged_env_steps_per_s'] / 1e3:>10.1f} "
              f"{100 * r['ppo_vs_floor']:>6.0f}% {r['max_contacts_per_world']:>7} {r['max_constraints_per_world']:>7} "
              f"{r['overflow_resets']:>5.0f}  {r['agent_variant'] or 'as configured'}")
        sec = r.get("sections_ms", {})
        print("        ms per iteration: " + ", ".join(f"{k} {v:.1f}" for k, v in sec.items() if k != "env_steps"))
        if r.get("host_syncs") is not None:
            print(f"        host syncs per iteration: {r['host_syncs']['count']} {r['host_syncs']['sites']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
