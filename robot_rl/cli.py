"""``robot-rl`` command line: ``robot-rl <command> [config.yaml ...] [key=value ...]``.

Commands:
    train     train one stage (PPO or distillation) of a task
    pipeline  teacher PPO -> distillation -> student finetune, resumable (variant=proposed|fixed_T|no_momentum)
    list      list the registered tasks
    help      show every config key of ``train`` with its type, default and doc
    evaluate  success rates at fixed difficulty (Table I) of labelled checkpoints (``--help`` for options)
    play      run a checkpoint in a few worlds and log them to rerun (.rrd file or --spawn)
    export    actor/student with its normaliser as TorchScript + ONNX, checked, plus policy.json
    sim2sim   an exported policy in plain MuJoCo on a long mixed course with pushes
    table1    the paper's Table I from evaluate's results.json files, with the paper's figures and provenance
    pool      one table from evaluate's results.json files of separate calls, worlds pooled per cell
"""

from __future__ import annotations

import logging
import sys

from robot_rl.config import ConfigError, format_help

log = logging.getLogger("robot_rl")


def _split_args(args: list[str]) -> tuple[list[str], list[str]]:
    yamls = [a for a in args if a.endswith((".yaml", ".yml")) and "=" not in a]
    overrides = [a for a in args if a not in yamls]
    bad = [a for a in overrides if "=" not in a and not a.startswith("~")]
    if bad:
        raise ConfigError(f"arguments must be yaml files or key=value overrides, got {bad}")
    return yamls, overrides


def _setup_logging() -> None:
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s",
                        datefmt="%H:%M:%S")
    import warp as wp

    wp.config.quiet = True


def cmd_train(args: list[str]) -> int:
    from robot_rl.training.train import resolve_train_cfg, train

    yamls, overrides = _split_args(args)
    cfg = resolve_train_cfg(yamls, overrides)
    train(cfg)
    return 0


def cmd_pipeline(args: list[str]) -> int:
    """``robot-rl pipeline [variant=...] [root=...] [resume=<folder> [reopen=<stage>] | fork=<teacher checkpoint> seed=<n>] [<stage>.budget_s=<s>] [<stage>.min_completion=<0..1>] [seed=<n>] [teacher.k=v] [distill.k=v] [finetune.k=v] [k=v]``."""
    from robot_rl.training.pipeline import STAGES, PipelineCfg, run_pipeline

    _, overrides = _split_args(args)
    cfg = PipelineCfg()
    for o in overrides:
        # "~key" deletes and "+key=value" adds (robot_rl.config); the op stays in front of the key
        # a stage override passes on: "~finetune.env.curriculum.x" -> finetune's "~env.curriculum.x"
        op = o[0] if o[:1] in ("~", "+") else ""
        key, eq, value = o[len(op):].partition("=")
        head, _, rest = key.partition(".")
        if op or not eq:
            if head in STAGES and rest:
                cfg.stage_overrides.setdefault(head, []).append(f"{op}{rest}{eq}{value}")
            else:
                cfg.common.append(o)  # apply_overrides explains what is wrong with it, if anything
        elif key in ("variant", "root", "resume", "reopen", "fork"):
            setattr(cfg, key, value)
        elif head in STAGES and rest == "budget_s":
            try:
                cfg.stage_budget_s[head] = float(value)
            except ValueError:
                raise ConfigError(f"{key} must be a number of seconds, got '{value}'") from None
        elif head in STAGES and rest == "min_completion":
            try:
                share = float(value)
            except ValueError:
                share = float("nan")
            if not 0.0 <= share <= 1.0:
                raise ConfigError(f"{key} is a share of episodes that finished their course, in [0, 1]; "
                                  f"got '{value}'")
            cfg.stage_min_completion[head] = share
        elif key == "seed":
            try:
                cfg.seed = int(value)
            except ValueError:
                raise ConfigError(f"seed must be an integer, got '{value}'") from None
        elif key == "completion_window":
            if not value.isdigit() or int(value) < 1:
                raise ConfigError(f"completion_window is a number of iterations >= 1, got '{value}'")
            cfg.completion_window = int(value)
        elif head in STAGES and rest:
            cfg.stage_overrides.setdefault(head, []).append(f"{rest}={value}")
        else:
            cfg.common.append(o)
    from robot_rl.training.pipeline import VARIANT_OVERRIDES

    if cfg.variant is not None and cfg.variant not in VARIANT_OVERRIDES:  # None: proposed, or the resumed one
        raise ConfigError(f"unknown variant '{cfg.variant}'; variants: {sorted(VARIANT_OVERRIDES)}")
    folder = run_pipeline(cfg)
    # the invocation's last line, once its record (pipeline.json) is written, whatever its stages
    # did: scripts/device_run.sh reads it to tell a process stopped while exiting from a killed one
    log.info("pipeline record saved: %s", folder)
    return 0


def cmd_list(args: list[str]) -> int:
    from robot_rl.envs.tasks import task_names

    for name in task_names():
        print(name)
    return 0


def cmd_help(args: list[str]) -> int:
    """Every ``train`` key with its type, class default and doc (task defaults: see config.yaml of a run)."""
    from robot_rl.training.train import TrainCfg

    print(format_help(TrainCfg))
    return 0


def _tool(name: str):
    """A command backed by ``robot_rl.tools.<name>.main(argv)`` (argparse options, imported on use)."""

    def run(args: list[str]) -> int:
        import importlib

        return importlib.import_module(f"robot_rl.tools.{name}").main(args)

    return run


COMMANDS = {"train": cmd_train, "pipeline": cmd_pipeline, "list": cmd_list, "help": cmd_help,
            "evaluate": _tool("evaluate"), "play": _tool("play"), "export": _tool("export"),
            "sim2sim": _tool("sim2sim"), "table1": _tool("table1"),
            "pool": _tool("pool")}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0
    command, rest = argv[0], argv[1:]
    if command not in COMMANDS:
        print(f"unknown command '{command}'; commands: {sorted(COMMANDS)}", file=sys.stderr)
        return 2
    _setup_logging()
    try:
        return COMMANDS[command](rest)
    except (ConfigError, KeyError, FileNotFoundError) as err:
        log.error("%s", err)
        return 2


if __name__ == "__main__":
    sys.exit(main())
