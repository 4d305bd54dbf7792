"""Tests for robot_rl.config: typed dataclass configs <-> YAML, layering and CLI overrides."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Optional

import pytest
import yaml

from robot_rl.config import (
    ConfigError,
    apply_overrides,
    field_docs,
    format_help,
    from_dict,
    load_config,
    load_yaml,
    merge,
    parse_yaml_value,
    save_yaml,
    to_dict,
)


class Terrain(enum.Enum):
    FLAT = "flat"
    ROUGH = "rough"


@dataclass
class SimCfg:
    dt: float = 0.005
    """Physics time step [s]."""
    substeps: int = 4
    """Physics steps per policy step."""
    solver: Literal["newton", "cg"] = "newton"
    """Constraint solver."""


@dataclass
class RewardTermCfg:
    weight: float = 1.0
    """Scale applied to the term."""
    std: Optional[float] = None
    """Kernel width; None = term default."""


@dataclass
class PolicyCfg:
    hidden_dims: list[int] = field(default_factory=lambda: [256, 128])
    """Hidden layer sizes of the MLP."""
    activation: str = "elu"


def _default_rewards() -> dict[str, RewardTermCfg]:
    return {"track_vel": RewardTermCfg(weight=2.0), "alive": RewardTermCfg(weight=0.5)}


@dataclass
class TaskCfg:
    """A task config exercising every supported field type."""

    name: str = "walk"
    """Experiment name.

    Used as the log folder name."""
    seed: int = 0
    headless: bool = True
    """Run without a viewer."""
    num_envs: int = 4096
    sim: SimCfg = field(default_factory=lambda: SimCfg(dt=0.002))
    """Simulation settings (the task default dt differs from SimCfg's)."""
    policy: PolicyCfg = field(default_factory=PolicyCfg)
    rewards: dict[str, RewardTermCfg] = field(default_factory=_default_rewards)
    """Reward terms by name."""
    gains: dict[str, float] = field(default_factory=lambda: {"hip": 100.0, "knee": 150.0})
    command_range: tuple[float, ...] = (-1.0, 1.0)
    grid: tuple[int, int] = (8, 8)
    terrain: Terrain = Terrain.FLAT
    resume: str | None = None
    """Checkpoint to resume from."""
    log_dir: Path = Path("logs")
    curriculum: Optional[SimCfg] = None

    def __post_init__(self):
        if self.num_envs <= 0:
            raise ValueError(f"num_envs must be positive, got {self.num_envs}")


@dataclass
class RequiredCfg:
    robot: str
    """Robot name (required)."""
    lr: float = 1e-3


@dataclass
class ChildCfg(SimCfg):
    extra: int = 1
    """Only on the child."""


# ---------------------------------------------------------------------------- roundtrip


def _custom_task() -> TaskCfg:
    return TaskCfg(
        name="007",
        seed=3,
        headless=False,
        sim=SimCfg(dt=1e-3, substeps=2, solver="cg"),
        policy=PolicyCfg(hidden_dims=[64], activation="tanh"),
        rewards={"track_vel": RewardTermCfg(weight=3.0, std=0.25)},
        gains={"hip": 1.5},
        command_range=(0.0, 0.5, 1e-10),
        grid=(2, 3),
        terrain=Terrain.ROUGH,
        resume="yes",
        log_dir=Path("/tmp/x"),
        curriculum=SimCfg(dt=0.01),
    )


def test_roundtrip_through_yaml(tmp_path):
    cfg = _custom_task()
    path = save_yaml(cfg, tmp_path / "cfg.yaml")
    loaded = from_dict(TaskCfg, load_yaml(path))
    assert loaded == cfg
    # yaml-safe: plain yaml.safe_load reads the same data (tuples as lists, enums as values).
    plain = yaml.safe_load(path.read_text())
    assert plain == to_dict(cfg)
    assert plain["command_range"] == [0.0, 0.5, 1e-10]
    assert plain["terrain"] == "rough"
    assert plain["name"] == "007" and plain["resume"] == "yes"  # quoted, stay strings
    assert list(plain) == list(TaskCfg.__dataclass_fields__)  # declaration order kept


def test_to_dict_types():
    d = to_dict(TaskCfg())
    assert d["sim"] == {"dt": 0.002, "substeps": 4, "solver": "newton"}
    assert d["grid"] == [8, 8] and isinstance(d["grid"], list)
    assert d["terrain"] == "flat"
    assert d["log_dir"] == "logs"
    assert d["rewards"]["alive"] == {"weight": 0.5, "std": None}


def test_to_dict_rejects_unserializable():
    @dataclass
    class Bad:
        fn: object = print

    with pytest.raises(ConfigError, match="fn"):
        to_dict(Bad())


# ---------------------------------------------------------------------------- from_dict


def test_from_dict_partial_nested_uses_field_default_instance():
    cfg = from_dict(TaskCfg, {"sim": {"substeps": 8}})
    assert cfg.sim == SimCfg(dt=0.002, substeps=8)  # dt from TaskCfg's default_factory, not SimCfg
    assert cfg.policy == PolicyCfg()


def test_from_dict_dict_field_replaces_default():
    cfg = from_dict(TaskCfg, {"rewards": {"alive": {"weight": 1.0}}})
    assert cfg.rewards == {"alive": RewardTermCfg(weight=1.0)}


def test_int_to_float_coercion():
    cfg = from_dict(TaskCfg, {"sim": {"dt": 1}, "command_range": [0, 2], "gains": {"hip": 3}})
    assert cfg.sim.dt == 1.0 and type(cfg.sim.dt) is float
    assert cfg.command_range == (0.0, 2.0) and all(type(v) is float for v in cfg.command_range)
    assert type(cfg.gains["hip"]) is float


@pytest.mark.parametrize("bad", ["yes", "true", 1, 0, 1.0, None])
def test_bool_rejects_non_bool(bad):
    with pytest.raises(ConfigError) as info:
        from_dict(TaskCfg, {"headless": bad})
    msg = str(info.value)
    assert "headless" in msg and "bool" in msg


def test_int_rejects_float_and_bool_and_str():
    for bad in (1.5, 2.0, True, "3"):
        with pytest.raises(ConfigError, match="num_envs: expected int"):
            from_dict(TaskCfg, {"num_envs": bad})


def test_wrong_type_error_names_path_type_and_value():
    with pytest.raises(ConfigError) as info:
        from_dict(TaskCfg, {"sim": {"dt": "fast"}})
    msg = str(info.value)
    assert "sim.dt" in msg and "float" in msg and "'fast'" in msg
    assert info.value.path == "sim.dt"

    with pytest.raises(ConfigError, match=r"rewards\.alive\.weight: expected float"):
        from_dict(TaskCfg, {"rewards": {"alive": {"weight": [1]}}})
    with pytest.raises(ConfigError, match=r"policy\.hidden_dims\[1\]: expected int"):
        from_dict(TaskCfg, {"policy": {"hidden_dims": [1, "x"]}})
    with pytest.raises(ConfigError, match=r"grid: expected tuple\[int, int\] with exactly 2"):
        from_dict(TaskCfg, {"grid": [1, 2, 3]})
    with pytest.raises(ConfigError, match=r"resume: expected str \| None, got int 5"):
        from_dict(TaskCfg, {"resume": 5})
    with pytest.raises(ConfigError, match="sim: expected a mapping for SimCfg"):
        from_dict(TaskCfg, {"sim": 3})


def test_unknown_key_lists_valid_keys_and_suggests():
    with pytest.raises(ConfigError) as info:
        from_dict(TaskCfg, {"sim": {"dtt": 0.1}})
    msg = str(info.value)
    assert "'sim.dtt'" in msg
    assert "dt, substeps, solver" in msg
    assert "Did you mean 'sim.dt'?" in msg

    with pytest.raises(ConfigError) as info:
        from_dict(TaskCfg, {"num_env": 1})
    msg = str(info.value)
    assert "top level" in msg and "num_envs" in msg and "Did you mean 'num_envs'?" in msg

    with pytest.raises(ConfigError, match=r"unknown key 'rewards\.alive\.wieght'.*Did you mean 'rewards\.alive\.weight'"):
        from_dict(TaskCfg, {"rewards": {"alive": {"wieght": 1.0}}})


def test_path_prefix_and_missing_required():
    with pytest.raises(ConfigError, match=r"cfg\.sim\.dt"):
        from_dict(TaskCfg, {"sim": {"dt": "x"}}, path="cfg")
    with pytest.raises(ConfigError, match="missing required key.*robot"):
        from_dict(RequiredCfg, {})
    assert from_dict(RequiredCfg, {"robot": "g1"}) == RequiredCfg("g1")


def test_literal_and_enum():
    assert from_dict(TaskCfg, {"sim": {"solver": "cg"}}).sim.solver == "cg"
    with pytest.raises(ConfigError, match=r"sim\.solver: expected one of 'newton', 'cg', got str 'pcg'"):
        from_dict(TaskCfg, {"sim": {"solver": "pcg"}})
    assert from_dict(TaskCfg, {"terrain": "rough"}).terrain is Terrain.ROUGH
    assert from_dict(TaskCfg, {"terrain": "ROUGH"}).terrain is Terrain.ROUGH  # by name too
    with pytest.raises(ConfigError, match="terrain: expected Terrain"):
        from_dict(TaskCfg, {"terrain": "stairs"})


def test_optional_fields():
    cfg = from_dict(TaskCfg, {"resume": None, "curriculum": {"dt": 0.1}})
    assert cfg.resume is None and cfg.curriculum == SimCfg(dt=0.1)
    assert from_dict(TaskCfg, {"curriculum": None}).curriculum is None


def test_post_init_validation_runs():
    with pytest.raises(ConfigError, match="num_envs must be positive"):
        from_dict(TaskCfg, {"num_envs": -1})


def test_subclass_default_instance_keeps_its_type():
    @dataclass
    class Holder:
        sim: SimCfg = field(default_factory=lambda: ChildCfg(extra=5))

    out = from_dict(Holder, {"sim": {"dt": 0.1}})
    assert type(out.sim) is ChildCfg and out.sim.extra == 5 and out.sim.dt == 0.1


# ---------------------------------------------------------------------------- overrides


def test_overrides_on_dataclass_nested_list_optional_literal():
    base = TaskCfg()
    out = apply_overrides(
        base,
        [
            "sim.dt=1e-3",
            "sim.solver=cg",
            "policy.hidden_dims=[512, 256, 128]",
            "resume=runs/ckpt.pt",
            "headless=false",
            "command_range=[-2, 2]",
            "rewards.alive.weight=0.1",
            "rewards.track_vel.std=0.5",
            "gains.knee=80",
            "terrain=rough",
        ],
    )
    assert base == TaskCfg()  # input untouched
    assert out.sim == SimCfg(dt=1e-3, substeps=4, solver="cg")
    assert out.policy.hidden_dims == [512, 256, 128]
    assert out.resume == "runs/ckpt.pt"
    assert out.headless is False
    assert out.command_range == (-2.0, 2.0)
    assert out.rewards == {"track_vel": RewardTermCfg(2.0, 0.5), "alive": RewardTermCfg(0.1)}
    assert out.gains == {"hip": 100.0, "knee": 80.0}
    assert out.terrain is Terrain.ROUGH

    assert apply_overrides(out, ["resume=null"]).resume is None
    assert apply_overrides(base, ["curriculum.dt=0.02"]).curriculum == SimCfg(dt=0.02)


def test_override_yaml_values():
    for text, expected in [
        ("true", True), ("3", 3), ("1e-3", 1e-3), ("[1, 2]", [1, 2]), ("null", None),
        ("{kp: 1.0}", {"kp": 1.0}), ("yes", "yes"), ("off", "off"), ("007", "007"),
    ]:
        assert parse_yaml_value(text) == expected, text
    d = apply_overrides({"a": {"b": 1, "c": None}}, ["a.b=1e-3", "a.c=[1, 2]"])
    assert d == {"a": {"b": 1e-3, "c": [1, 2]}}


def test_override_type_errors_are_early_and_named():
    with pytest.raises(ConfigError, match=r"override 'sim\.substeps=2\.5'.*sim\.substeps: expected int, got float 2\.5"):
        apply_overrides(TaskCfg(), ["sim.substeps=2.5"])
    with pytest.raises(ConfigError, match=r"headless: expected bool, got str 'yes'"):
        apply_overrides(TaskCfg(), ["headless=yes"])
    with pytest.raises(ConfigError, match=r"headless: expected bool, got int 1"):
        apply_overrides(TaskCfg(), ["headless=1"])
    with pytest.raises(ConfigError, match="sim.solver: expected one of"):
        apply_overrides(TaskCfg(), ["sim.solver=pcg"])
    with pytest.raises(ConfigError, match="num_envs must be positive"):
        apply_overrides(TaskCfg(), ["num_envs=0"])


def test_override_str_field_keeps_text():
    out = apply_overrides(TaskCfg(), ["name=007", "resume=2024", "policy.activation=true"])
    assert out.name == "007" and out.resume == "2024" and out.policy.activation == "true"
    assert apply_overrides(TaskCfg(), ["name="]).name == ""


def test_override_unknown_key_lists_valid_and_suggests():
    with pytest.raises(ConfigError) as info:
        apply_overrides(TaskCfg(), ["sim.subteps=2"])
    msg = str(info.value)
    assert "sim.subteps" in msg and "dt, substeps, solver" in msg and "Did you mean 'sim.substeps'?" in msg

    with pytest.raises(ConfigError) as info:
        apply_overrides(TaskCfg(), ["rewards.trak_vel.weight=2"])
    msg = str(info.value)
    assert "track_vel, alive" in msg and "Did you mean 'rewards.track_vel'?" in msg and "'+'" in msg

    with pytest.raises(ConfigError, match=r"Valid keys at 'a': b"):
        apply_overrides({"a": {"b": 1}}, ["a.x=1"])


def test_override_traversal_into_scalar_fails_clearly():
    with pytest.raises(ConfigError, match=r"cannot set 'seed\.x'.*'seed' is int, not a mapping"):
        apply_overrides(TaskCfg(), ["seed.x=1"])
    with pytest.raises(ConfigError, match="not a mapping"):
        apply_overrides({"a": 1}, ["a.b=2"])


@pytest.mark.parametrize("bad", ["sim.dt", "sim.dt 0.1", "=3", "a..b=1", ".a=1", "a b=1"])
def test_malformed_override(bad):
    with pytest.raises(ConfigError) as info:
        apply_overrides(TaskCfg(), [bad])
    assert "malformed override" in str(info.value) and "key.subkey=value" in str(info.value)


def test_overrides_must_be_a_list():
    with pytest.raises(ConfigError, match="list of strings"):
        apply_overrides(TaskCfg(), "sim.dt=0.1")


def test_override_with_mapping_value():
    out = apply_overrides(TaskCfg(), ["sim={dt: 0.01, solver: cg}"])
    assert out.sim == SimCfg(dt=0.01, substeps=4, solver="cg")  # merged: substeps kept
    out = apply_overrides(TaskCfg(), ["rewards={alive: {std: 0.3}, feet: {weight: -1}}"])
    assert out.rewards["alive"] == RewardTermCfg(weight=0.5, std=0.3)
    assert out.rewards["feet"] == RewardTermCfg(weight=-1.0)
    assert out.rewards["track_vel"] == RewardTermCfg(weight=2.0)
    with pytest.raises(ConfigError, match=r"unknown key 'sim\.dtt'.*Did you mean 'sim\.dt'"):
        apply_overrides(TaskCfg(), ["sim={dtt: 0.01}"])
    assert apply_overrides(TaskCfg(), ["gains={}"]).gains == {}


def test_override_add_and_delete_dict_entries():
    out = apply_overrides(TaskCfg(), ["+rewards.feet.weight=-0.5", "+gains.ankle=40", "~rewards.alive"])
    assert out.rewards == {"track_vel": RewardTermCfg(2.0), "feet": RewardTermCfg(-0.5)}
    assert out.gains["ankle"] == 40.0
    with pytest.raises(ConfigError, match="unknown key 'sim.foo'"):
        apply_overrides(TaskCfg(), ["+sim.foo=1"])  # '+' never adds dataclass fields
    with pytest.raises(ConfigError, match="cannot delete 'sim.dt'"):
        apply_overrides(TaskCfg(), ["~sim.dt"])
    with pytest.raises(ConfigError, match="unknown key 'rewards.nope'"):
        apply_overrides(TaskCfg(), ["~rewards.nope"])
    assert apply_overrides({"a": 1}, ["+b.c=2", "~a"]) == {"b": {"c": 2}}


def test_override_dict_with_schema_does_not_mutate():
    data = to_dict(TaskCfg())
    snapshot = to_dict(TaskCfg())
    out = apply_overrides(data, ["sim.dt=0.1"], cls=TaskCfg)
    assert data == snapshot and out["sim"]["dt"] == 0.1 and isinstance(out, dict)


# ---------------------------------------------------------------------------- merge / layering


def test_merge_is_deep_and_pure():
    base = {"a": {"b": 1, "c": [1, 2]}, "d": 1}
    update = {"a": {"c": [3], "e": {"f": 1}}, "d": None}
    out = merge(base, update)
    assert out == {"a": {"b": 1, "c": [3], "e": {"f": 1}}, "d": None}
    assert base == {"a": {"b": 1, "c": [1, 2]}, "d": 1}
    out["a"]["e"]["f"] = 2
    assert update["a"]["e"]["f"] == 1


def test_load_config_layers_in_order(tmp_path):
    task = tmp_path / "task.yaml"
    task.write_text("name: run\nsim:\n  dt: 1e-3\n  substeps: 2\nrewards:\n  alive:\n    weight: 0.2\n")
    stage = tmp_path / "stage.yaml"
    stage.write_text("sim:\n  substeps: 8\npolicy:\n  hidden_dims: [32]\n")
    cfg = load_config(TaskCfg, [task, stage], ["sim.solver=cg", "seed=7"])
    assert cfg.name == "run" and cfg.seed == 7
    assert cfg.sim == SimCfg(dt=1e-3, substeps=8, solver="cg")
    assert cfg.policy.hidden_dims == [32]
    # layers patch the default dict entries instead of replacing the dict
    assert cfg.rewards == {"track_vel": RewardTermCfg(2.0), "alive": RewardTermCfg(0.2)}
    assert load_config(TaskCfg) == TaskCfg()


def test_load_config_reports_file_of_bad_key(tmp_path):
    bad = tmp_path / "stage.yaml"
    bad.write_text("sim:\n  dtt: 0.1\n")
    with pytest.raises(ConfigError) as info:
        load_config(TaskCfg, [bad])
    msg = str(info.value)
    assert "stage.yaml" in msg and "sim.dtt" in msg and "Did you mean 'sim.dt'?" in msg


def test_load_config_required_fields(tmp_path):
    p = tmp_path / "r.yaml"
    p.write_text("robot: g1\n")
    assert load_config(RequiredCfg, [p], ["lr=3e-4"]) == RequiredCfg("g1", 3e-4)
    with pytest.raises(ConfigError, match="missing required key.*robot"):
        load_config(RequiredCfg, [], ["lr=3e-4"])


# ---------------------------------------------------------------------------- files


def test_atomic_save_leaves_no_tmp_files(tmp_path):
    target = tmp_path / "sub" / "cfg.yaml"
    save_yaml(TaskCfg(), target)
    save_yaml(_custom_task(), target)  # overwrite in place
    assert sorted(p.name for p in target.parent.iterdir()) == ["cfg.yaml"]
    assert from_dict(TaskCfg, load_yaml(target)) == _custom_task()


def test_failed_save_keeps_old_file_and_leaves_no_tmp(tmp_path):
    target = tmp_path / "cfg.yaml"
    save_yaml(TaskCfg(), target)
    before = target.read_text()

    @dataclass
    class Bad:
        fn: object = print

    with pytest.raises(ConfigError):
        save_yaml(Bad(), target)
    assert target.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["cfg.yaml"]


def test_load_yaml_errors(tmp_path):
    with pytest.raises(ConfigError, match="config file not found.*missing.yaml"):
        load_yaml(tmp_path / "missing.yaml")
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="top level must be a mapping"):
        load_yaml(tmp_path / "list.yaml")
    (tmp_path / "broken.yaml").write_text("a: [1, 2\n")
    with pytest.raises(ConfigError, match="invalid YAML in .*broken.yaml"):
        load_yaml(tmp_path / "broken.yaml")
    (tmp_path / "empty.yaml").write_text("")
    assert load_yaml(tmp_path / "empty.yaml") == {}
    with pytest.raises(ConfigError, match="not a file"):
        load_yaml(tmp_path)


# ---------------------------------------------------------------------------- docs


def test_field_docs_reads_attribute_docstrings():
    docs = field_docs(TaskCfg)
    assert docs["headless"] == "Run without a viewer."
    assert docs["name"] == "Experiment name.\n\nUsed as the log folder name."
    assert docs["resume"] == "Checkpoint to resume from."
    assert "seed" not in docs and "num_envs" not in docs  # no docstring
    assert list(docs)[:2] == ["name", "headless"]  # field order
    assert field_docs(SimCfg) == {
        "dt": "Physics time step [s].",
        "substeps": "Physics steps per policy step.",
        "solver": "Constraint solver.",
    }
    assert field_docs(ChildCfg)["dt"] == "Physics time step [s]." and field_docs(ChildCfg)["extra"] == "Only on the child."
    assert field_docs(TaskCfg) is not field_docs(TaskCfg)  # callers get a copy of the cached result
    docs["headless"] = "mutated"
    assert field_docs(TaskCfg)["headless"] == "Run without a viewer."


def test_field_docs_local_class_and_no_source():
    @dataclass
    class Local:
        x: int = 1
        """Local x."""

    assert field_docs(Local) == {"x": "Local x."}
    import dataclasses

    Made = dataclasses.make_dataclass("Made", [("y", int, 0)])
    assert field_docs(Made) == {}


def test_format_help_lists_nested_fields():
    text = format_help(TaskCfg)
    assert "sim.dt: float = 0.002" in text
    assert "Physics time step [s]." in text
    assert "headless: bool = True" in text
    assert "resume: str | None = None" in text
    assert "curriculum.substeps: int = 4" in text
    assert "robot: str  (required)" in format_help(RequiredCfg)


def test_atomic_torch_save_gives_the_file_the_umask_mode(tmp_path):
    import os
    import stat

    import torch

    from robot_rl.training.checkpoints import atomic_torch_save

    old = os.umask(0o027)
    try:
        path = atomic_torch_save({"iter": 1}, tmp_path / "model_1.pt")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o640  # the umask's, not mkstemp's 0600
    assert torch.load(path)["iter"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model_1.pt"]


def test_an_atomic_overwrite_keeps_the_old_files_mode(tmp_path):
    import os
    import stat

    from robot_rl.training.checkpoints import atomic_torch_save
    from robot_rl.utils.files import current_umask

    old = os.umask(0o077)
    try:
        assert current_umask() == 0o077  # read back without changing it
    finally:
        os.umask(old)
    target = tmp_path / "model_2.pt"
    atomic_torch_save({"iter": 1}, target)
    os.chmod(target, 0o600)  # the owner made it private
    atomic_torch_save({"iter": 2}, target)
    assert stat.S_IMODE(target.stat().st_mode) == 0o600
    save_yaml(TaskCfg(), tmp_path / "c.yaml")
    os.chmod(tmp_path / "c.yaml", 0o640)
    save_yaml(TaskCfg(), tmp_path / "c.yaml")
    assert stat.S_IMODE((tmp_path / "c.yaml").stat().st_mode) == 0o640


def test_a_failed_atomic_write_keeps_the_previous_file_and_leaves_no_temp_file(tmp_path):
    import torch

    from robot_rl.training.checkpoints import atomic_torch_save

    target = tmp_path / "model_3.pt"
    atomic_torch_save({"iter": 1}, target)

    class Unpicklable:
        def __reduce__(self):
            raise RuntimeError("cannot pickle this")

    with pytest.raises(RuntimeError, match="cannot pickle"):
        atomic_torch_save({"iter": 2, "bad": Unpicklable()}, target)
    assert torch.load(target)["iter"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model_3.pt"]
