"""Helper of scripts/device_run.sh: merge one benchmark JSON into a session file, or print its table.

    python scripts/device_bench_merge.py <variant label> <new.json> <session.json>   # prints PPO env steps/s at 4096
    python scripts/device_bench_merge.py --table <session.json>
"""

from __future__ import annotations

import json
import os
import sys

COLUMNS = ("variant", "num_envs", "physics_step_ms", "physics_in_rollout_ms", "env_step_ms", "env_vs_physics", "post_physics_ms",
           "observations_ms", "resets_and_rest_ms", "ppo_iteration_s", "ppo_env_steps_per_s", "ppo_vs_floor",
           "max_contacts_per_world", "max_penetration_mm", "overflow_resets")


def merge(label: str, new_path: str, session_path: str) -> float:
    rows = json.load(open(session_path))["results"] if os.path.exists(session_path) else []
    new = json.load(open(new_path))
    for r in new["results"]:
        r["variant"] = label
    rows += new["results"]
    tmp = session_path + ".tmp"
    json.dump({"meta": new["meta"], "results": rows}, open(tmp, "w"), indent=2)
    os.replace(tmp, session_path)
    at_4096 = [r["ppo_env_steps_per_s"] for r in new["results"] if r["num_envs"] == 4096]
    return at_4096[0] if at_4096 else 0.0


def table(session_path: str) -> str:
    rows = json.load(open(session_path))["results"]
    out = [" | ".join(COLUMNS)]
    for r in rows:
        out.append(" | ".join(f"{r.get(c):.3g}" if isinstance(r.get(c), float) else str(r.get(c)) for c in COLUMNS))
    return "\n".join(out)


if __name__ == "__main__":
    if sys.argv[1] == "--table":
        print(table(sys.argv[2]))
    else:
        print(f"{merge(*sys.argv[1:4]):.0f}")
