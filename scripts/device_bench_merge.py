"""Helper of scripts/device_run.sh: merge one benchmark JSON into a session file, or print its table.

    python scripts/device_bench_merge.py <variant label> <new.json> <session.json>
        # prints the fastest 4096-env row: "<PPO env steps/s> <its learner overrides>"
    python scripts/device_bench_merge.py --table <session.json>
"""

from __future__ import annotations

import json
import os
import sys

from robot_rl.utils.files import atomic_write_text

COLUMNS = ("variant", "num_envs", "physics_step_ms", "physics_in_rollout_ms", "env_step_ms", "env_vs_physics", "post_physics_ms",
           "observations_ms", "resets_and_rest_ms", "ppo_iteration_s", "ppo_env_steps_per_s", "ppo_logged_env_steps_per_s", "ppo_vs_floor",
           "max_contacts_per_world", "max_penetration_mm", "overflow_resets")


def read_json(path: str) -> dict:
    with open(path) as f:
        return json.load(f)


def merge(label: str, new_path: str, session_path: str) -> tuple[float, str]:
    """Append the new rows (labelled ``label`` plus their learner overrides); the fastest at 4096."""
    rows = read_json(session_path)["results"] if os.path.exists(session_path) else []
    new = read_json(new_path)
    for r in new["results"]:
        r["variant"] = " ".join(x for x in (label, r.get("agent_variant", "")) if x)
    rows += new["results"]
    atomic_write_text(session_path, json.dumps({"meta": new["meta"], "results": rows}, indent=2))
    at_4096 = [r for r in new["results"] if r["num_envs"] == 4096 and "error" not in r]
    if not at_4096:
        return 0.0, ""
    best = max(at_4096, key=lambda r: r["ppo_env_steps_per_s"])
    return best["ppo_env_steps_per_s"], best.get("agent_variant", "")


def table(session_path: str) -> str:
    rows = read_json(session_path)["results"]
    out = [" | ".join(COLUMNS)]
    for r in rows:
        out.append(" | ".join(f"{r.get(c):.3g}" if isinstance(r.get(c), float) else str(r.get(c)) for c in COLUMNS))
    return "\n".join(out)


if __name__ == "__main__":
    if sys.argv[1] == "--table":
        print(table(sys.argv[2]))
    else:
        rate, learner = merge(*sys.argv[1:4])
        print(f"{rate:.0f} {learner}".rstrip())
