"""scripts/device_run.sh end to end on the CPU (its dry run): a broken device script wastes GPU time."""

from __future__ import annotations

import gzip
import io
import json
import os
import re
import shutil
import subprocess
import tarfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _carry(tmp_path, name, parts):
    """The returned parts copied into a folder, as the next call carries them."""
    carried = tmp_path / name
    carried.mkdir()
    for p in parts:
        shutil.copy(p, carried / p.name)
    return carried


def _run(phase_args, work, out, run_dir=None, **extra_env):
    env = dict(os.environ, SKIP_BENCH="1", NUM_ENVS="2", EVAL_ENVS="2", DIAG_S="0.5", DIAG_ENVS="2",
               DIAG_TIMEOUT_S="60", WORK_DIR=str(work), OUT=str(out), ROBOT_RL_DEVICE="cpu", ROBOT_RL_COMMIT="test",
               # not the checkout's .device/warp_cache.tgz (the GPU machine's kernels) into ~/.cache
               WARP_CACHE_IN=str(work.parent / "no_warp_cache.tgz"))
    env.update(extra_env)
    # without RUN_DIR the script resumes .device/run_<RUN_NAME> of the checkout, which holds the real
    # device runs: a new run gets an empty folder instead
    if run_dir is None:
        run_dir = work.parent / f"no_parts_{work.name}"
        run_dir.mkdir(parents=True, exist_ok=True)
    env["RUN_DIR"] = str(run_dir)
    out.mkdir(parents=True, exist_ok=True)
    return subprocess.run(["bash", "scripts/device_run.sh", *phase_args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=900)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_start_then_continue_closes_all_stages_and_returns_parts(tmp_path, load_script):
    # a machine with no kernel cache to restore returns the one its run used: a scratch cache
    # folder, seeded from this machine's so that warp need not compile everything again
    cache = tmp_path / "cache"
    if (Path.home() / ".cache" / "warp").is_dir():
        shutil.copytree(Path.home() / ".cache" / "warp", cache / "warp")
    first = _run(["start", "85"], tmp_path / "w1", tmp_path / "out1", WARP_CACHE_PARENT=str(cache),
                 WARP_CACHE_IN=str(tmp_path / "none.tgz"))
    assert first.returncode == 0, first.stdout[-2000:] + first.stderr[-2000:]
    returned_cache = tmp_path / "out1" / "warp_cache.tgz"
    assert returned_cache.is_file(), first.stdout[-2000:]
    with tarfile.open(returned_cache) as tar:
        assert any(n.startswith("warp/") and n.endswith((".o", ".cubin", ".meta")) for n in tar.getnames())
    parts = sorted((tmp_path / "out1").glob("pipeline.tar.part.*"))
    assert parts and all(p.stat().st_size <= 15 * 2**20 for p in parts)
    joined = b"".join(p.read_bytes() for p in parts)
    assert joined[:2] == b"\x1f\x8b"  # the parts are a gzip-compressed tar
    # parts packed before they were compressed (a plain tar) still unpack: the next call gets those
    plain = tmp_path / "plain_parts"
    plain.mkdir()
    (plain / "pipeline.tar.part.aa").write_bytes(gzip.decompress(joined))
    parts = [plain / "pipeline.tar.part.aa"]
    # teacher only: it stays open, and the call rolls its last checkpoint out (mean action, noisy)
    # ... and a machine given that cache restores it and returns none
    middle = _run(["continue", "250", "2"], tmp_path / "wm", tmp_path / "outm", run_dir=_carry(tmp_path, "outm0", parts),
                  WARP_CACHE_PARENT=str(tmp_path / "cache2"), WARP_CACHE_IN=str(returned_cache), RUN_CHECK="1")
    assert middle.returncode == 0, middle.stdout[-2000:] + middle.stderr[-2000:]
    check = json.loads((tmp_path / "outm" / "gpu_check.json").read_text())  # RUN_CHECK: both learners compared
    assert check["graphed_update"]["ok"] and check["graphed_distillation"]["ok"]
    assert "warp kernel cache restored" in middle.stdout and (tmp_path / "cache2" / "warp").is_dir()
    assert not (tmp_path / "outm" / "warp_cache.tgz").exists()
    rollout = (tmp_path / "outm" / "teacher_rollout.txt").read_text()
    assert rollout.count("terminations over") == 2, rollout
    parts = sorted((tmp_path / "outm").glob("pipeline.tar.part.*"))
    # a teacher that finishes no course stays open under the default completion gate: no distillation
    # (and its rollout, given 1 s, is killed: the call says so and goes on)
    gated = _run(["continue", "250", "0", "2"], tmp_path / "wg", tmp_path / "outg", run_dir=_carry(tmp_path, "outg0", parts),
                 DIAG_TIMEOUT_S="1")
    assert gated.returncode == 0, gated.stdout[-2000:] + gated.stderr[-2000:]
    assert (tmp_path / "outg" / "teacher_rollout.txt").read_text().count("rollout exited 124") == 2
    assert "stage teacher stays open" in (tmp_path / "wg" / "train.log").read_text()
    with tarfile.open(fileobj=io.BytesIO(b"".join(p.read_bytes() for p in sorted((tmp_path / "outg").glob("pipeline.tar.part.*"))))) as tar:
        stages = json.load(tar.extractfile(next(n for n in tar.getnames() if n.endswith("pipeline.json"))))["stages"]
    assert stages["teacher"]["status"] == "stopped" and "distill" not in stages
    # without the gate: teacher closed, distillation trained and left open (the calls that wait for a walking student)
    third = _run(["continue", "250", "0", "2"], tmp_path / "wd", tmp_path / "outd", run_dir=_carry(tmp_path, "outd0", parts),
                 TEACHER_MIN_COMPLETION="")
    assert third.returncode == 0, third.stdout[-2000:] + third.stderr[-2000:]
    parts = sorted((tmp_path / "outd").glob("pipeline.tar.part.*"))
    with tarfile.open(fileobj=io.BytesIO(b"".join(p.read_bytes() for p in parts))) as tar:
        stages = json.load(tar.extractfile(next(n for n in tar.getnames() if n.endswith("pipeline.json"))))["stages"]
    assert stages["teacher"]["status"] == "done" and stages["distill"]["status"] == "stopped"
    assert "finetune" not in stages
    # the closed teacher's events stay behind (scripts/slim_parts.py): the next call resumes without them
    slimmed = tmp_path / "carry"
    assert load_script("slim_parts").main([str(tmp_path / "outd"), str(slimmed)]) == 0
    with tarfile.open(fileobj=io.BytesIO(b"".join(p.read_bytes() for p in sorted(slimmed.glob("pipeline.tar.part.*"))))) as tar:
        slim_names = tar.getnames()
    assert not any("/teacher/" in n and "tfevents" in n for n in slim_names)
    assert any("/distill/" in n and "tfevents" in n for n in slim_names)
    # then every stage closed: distillation, finetune (stopped by the iteration limit given in
    # EXTRA_OVERRIDES, which wins over the script's own), the Table I evaluation
    second = _run(["continue", "400", "0", "2", "2"], tmp_path / "w2", tmp_path / "out2", run_dir=slimmed,
                  EXTRA_OVERRIDES="finetune.agent.max_iterations=1")
    assert second.returncode == 0, second.stdout[-2000:] + second.stderr[-2000:]
    assert not (tmp_path / "out2" / "teacher_rollout.txt").exists()  # a closed teacher is not rolled out
    joined = tmp_path / "back.tar"
    with open(joined, "wb") as f:
        for p in sorted((tmp_path / "out2").glob("pipeline.tar.part.*")):
            f.write(p.read_bytes())
    with tarfile.open(joined) as tar:
        names = tar.getnames()
        manifest = json.load(tar.extractfile(next(n for n in names if n.endswith("pipeline.json"))))
    assert all(manifest["stages"][s]["status"] == "done" for s in ("teacher", "distill", "finetune"))
    finetune = manifest["stages"]["finetune"]
    assert (finetune["closed_by"], finetune["iterations"]) == ("max_iterations", 1), finetune
    assert any(n.endswith("eval/table.md") for n in names)  # the Table I evaluation travels in the parts
    assert sum(n.endswith(".pt") and "/finetune/" in n for n in names) == 1  # only the last checkpoint


def _parts_runs(out: Path) -> dict:
    """Run folder -> checkpoint names in the parts a call returned."""
    parts = sorted(out.glob("pipeline.tar.part.*"))
    assert parts, "no parts came back"
    with tarfile.open(fileobj=io.BytesIO(b"".join(p.read_bytes() for p in parts))) as tar:
        names = tar.getnames()
    runs: dict = {}
    for n in names:
        if n.endswith(".pt"):
            runs.setdefault(str(Path(n).parent), []).append(Path(n).name)
    return runs


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_train_phase_runs_resumes_and_starts_a_run_from_another(tmp_path):
    """The end-to-end baseline's calls: a new run, the same run resumed from its returned parts,
    then its second stage started from the first one's checkpoint (INIT_FROM)."""
    # 75 s calls: 15 s of training budget (the rest is kept for packing), one iteration or a few on a
    # CPU; the guard stops a training still running 30 s before the call's end (a shorter call is
    # cut before its env is built)
    flat = _run(["train", "75"], tmp_path / "w1", tmp_path / "out1", RUN_NAME="baseline_flat",
                TRAIN_ARGS="configs/baseline_flat.yaml")
    assert flat.returncode == 0, flat.stdout[-2000:] + flat.stderr[-2000:]
    # the log spells out where the call's seconds went, and says when little is left to train
    assert re.search(r"baseline_flat: \d+ s of training \(\d+ s left in the call - 60 s kept for packing - EVAL_S 0 s;",
                     flat.stdout), flat.stdout[-2000:]
    assert "warning: only" in flat.stdout
    (run, ckpts), = _parts_runs(tmp_path / "out1").items()
    assert run.startswith("baseline_flat/baseline_flat/") and len(ckpts) == 1  # the last checkpoint only
    first_it = int(ckpts[0][len("model_"):-3])
    carried = _carry(tmp_path, "carry_flat", sorted((tmp_path / "out1").glob("pipeline.tar.part.*")))
    again = _run(["train", "75"], tmp_path / "w2", tmp_path / "out2", run_dir=carried, RUN_NAME="baseline_flat")
    assert again.returncode == 0, again.stdout[-2000:] + again.stderr[-2000:]
    assert "resume=" in again.stdout
    (run2, ckpts2), = _parts_runs(tmp_path / "out2").items()
    assert run2 == run and int(ckpts2[0][len("model_"):-3]) > first_it  # the same run, further on
    # the stones stage, with its Table I evaluation at the end of the call (EVAL_S)
    stones = _run(["train", "150"], tmp_path / "w3", tmp_path / "out3", RUN_NAME="baseline_stones",
                  TRAIN_ARGS="configs/baseline_stones.yaml", INIT_FROM="baseline_flat",
                  INIT_DIR=str(_carry(tmp_path, "carry_flat2", sorted((tmp_path / "out2").glob("pipeline.tar.part.*")))),
                  EVAL_S="50", EVAL_TERRAINS="flat", EVAL_DIFFICULTIES="high=1.0", EVAL_MAX_TIME_S="2")
    assert stones.returncode == 0, stones.stdout[-2000:] + stones.stderr[-2000:]
    assert "init_checkpoint=" in stones.stdout
    (run3, _), = _parts_runs(tmp_path / "out3").items()
    assert run3.startswith("baseline_stones/baseline_stones/")
    parts = sorted((tmp_path / "out3").glob("pipeline.tar.part.*"))
    with tarfile.open(fileobj=io.BytesIO(b"".join(p.read_bytes() for p in parts))) as tar:
        table = next(n for n in tar.getnames() if n.endswith("/eval/results.json"))
        results = json.load(tar.extractfile(table))
    assert table.startswith(run3 + "/eval/")
    assert results["columns"] == ["baseline_stones"] and results["rows"] == ["Flat (high)"]
    # the stones run resumed and evaluated again: the new tables replace the carried ones
    more = _run(["train", "120"], tmp_path / "w4", tmp_path / "out4", run_dir=_carry(tmp_path, "carry_stones", parts),
                RUN_NAME="baseline_stones", EVAL_S="50", EVAL_TERRAINS="flat", EVAL_DIFFICULTIES="high=1.0",
                EVAL_MAX_TIME_S="2", EVAL_OVERRIDES="env.terrain.stone_length_hard=0.13", EVAL_SEEDS="0 3",
                EVAL_PUSHES="1")
    assert more.returncode == 0, more.stdout[-2000:] + more.stderr[-2000:]
    parts4 = sorted((tmp_path / "out4").glob("pipeline.tar.part.*"))
    with tarfile.open(fileobj=io.BytesIO(b"".join(p.read_bytes() for p in parts4))) as tar:
        tables = [n for n in tar.getnames() if n.endswith("/results.json")]
        assert tables == [run3 + "/eval/results.json"], tables  # one table, not nested in eval/eval
        again_results = json.load(tar.extractfile(tables[0]))
    evaluated = again_results["settings"]["provenance"]["baseline_stones"]["iteration"]
    assert evaluated > results["settings"]["provenance"]["baseline_stones"]["iteration"]
    assert again_results["settings"]["overrides"] == ["env.terrain.stone_length_hard=0.13"]  # EVAL_OVERRIDES
    assert again_results["settings"]["seeds"] == [0, 3]  # EVAL_SEEDS: both drawn, their worlds pooled
    assert again_results["settings"]["pushes"] is True  # EVAL_PUSHES
    assert again_results["pooled"][0]["num_envs"] == 2 * again_results["details"][0]["num_envs"]


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_a_training_that_overruns_its_call_is_stopped_in_time_to_pack_its_last_checkpoint(tmp_path):
    """A budget past the call's end (here forced by an override) must not let the device tool kill
    the call, which returns nothing: the script stops the training PACK_RESERVE_S early and packs."""
    overrun = _run(["train", "60"], tmp_path / "w1", tmp_path / "out1", RUN_NAME="baseline_flat",
                   TRAIN_ARGS="configs/baseline_flat.yaml", PACK_RESERVE_S="20",
                   EXTRA_OVERRIDES="max_time_s=1000 agent.max_iterations=100000 agent.save_interval=1")
    assert overrun.returncode == 4, overrun.stdout[-2000:] + overrun.stderr[-2000:]
    assert "training killed 20 s before the call's end" in overrun.stdout
    (run, ckpts), = _parts_runs(tmp_path / "out1").items()  # the parts came back, with a checkpoint
    assert run.startswith("baseline_flat/baseline_flat/") and len(ckpts) == 1


def _continue_each(args, parts_root, **extra_env):
    env = dict(os.environ, PARTS_ROOT=str(parts_root), ROBOT_RL_DEVICE="cpu", ROBOT_RL_COMMIT="test")
    env.update(extra_env)
    return subprocess.run(["bash", "scripts/device_continue_each.sh", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=900)


@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_continue_each_refuses_missing_budgets_parts_and_unknown_variants(tmp_path):
    """What device_continue_each.sh checks before it spends device time."""
    no_budget = _continue_each(["100"], tmp_path, OUT=str(tmp_path / "out"))
    assert no_budget.returncode == 2 and "stage budgets" in no_budget.stdout
    typo = _continue_each(["100", "40"], tmp_path, OUT=str(tmp_path / "out"), VARIANTS="propsed")
    assert typo.returncode == 2 and "got 'propsed'" in typo.stdout
    (tmp_path / "run_proposed_seed1").mkdir()
    (tmp_path / "run_proposed_seed1" / "pipeline.tar.part.aa").write_bytes(b"")
    missing = _continue_each(["100", "40"], tmp_path, OUT=str(tmp_path / "out"), RUN_SUFFIX="_seed1")
    # the proposed parts are there, the no-momentum ones are not: the call names the folder it looked in
    assert missing.returncode == 2 and f"no parts of 'no_momentum' in {tmp_path}/run_no_momentum_seed1" in missing.stdout
    assert not (tmp_path / "out").exists()  # nothing ran
    # a share too short to unpack, train and pack is skipped with a word, and the call fails
    (tmp_path / "run_no_momentum_seed1").mkdir()
    (tmp_path / "run_no_momentum_seed1" / "pipeline.tar.part.aa").write_bytes(b"")
    # (the last variant gets what is left; its parts, empty files here, cannot be unpacked, and
    # device_run.sh says so instead of starting a new pipeline)
    short = _continue_each(["100", "40"], tmp_path, OUT=str(tmp_path / "out"), RUN_SUFFIX="_seed1",
                           WORK_BASE=str(tmp_path / "work"))
    assert short.returncode != 0
    assert "proposed skipped: 50 s" in short.stdout and "no_momentum: exit 2" in short.stdout
    assert "could not unpack the carried parts" in short.stdout
    assert not (tmp_path / "work" / "w_no_momentum" / "train.log").exists()  # no training started


def _guard(tmp_path, command: str) -> tuple[str, str]:
    """The script's ``guarded`` function alone, with 3 s left in the call and 1 s kept for packing
    (so the command gets 2 s), on a shell command whose output goes to $W/train.log as the callers'
    does (the guard's own words with it). Returns the exit status and that log."""
    source = (ROOT / "scripts" / "device_run.sh").read_text()
    guarded = re.search(r"^guarded\(\) \{.*?^\}$", source, re.S | re.M).group(0)
    script = (f"left() {{ echo 3; }}\nW={tmp_path}\nPACK_RESERVE_S=1\n{guarded}\n"
              f"guarded bash -c '{command}' > {tmp_path}/train.log 2>&1\necho $?\n")
    run = subprocess.run(["bash", "-c", script], capture_output=True, text=True, timeout=60)
    return run.stdout.strip(), (tmp_path / "train.log").read_text()


@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_the_guard_tells_a_pipeline_stopped_while_exiting_from_a_killed_training(tmp_path):
    """A command past its time is killed and the call exits 4 (its last checkpoint packed), unless
    it is a pipeline that had logged its record saved and was only still ending: that lost nothing."""
    rc, log = _guard(tmp_path, "echo iteration 7; sleep 20")
    assert rc == "4" and "training killed 1 s before the call's end" in log, (rc, log)
    rc, log = _guard(tmp_path, "echo INFO robot_rl: pipeline record saved: /root/pl/x; sleep 20")
    assert rc == "0" and "still ending" in log and "nothing lost" in log, (rc, log)
    rc, log = _guard(tmp_path, "echo done")
    assert (rc, log) == ("0", "done\n")


@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_a_call_without_the_commit_to_record_stops_before_any_work(tmp_path, monkeypatch):
    """Without ROBOT_RL_COMMIT the record would carry the device copy's git state (the forty-seventh
    session's fourth call recorded `+dirty` code that was the checkout's HEAD): the script refuses."""
    monkeypatch.delenv("ROBOT_RL_COMMIT", raising=False)
    for phase in ("start", "continue", "train", "eval"):
        r = _run([phase, "100"], tmp_path / phase, tmp_path / f"out_{phase}", ROBOT_RL_COMMIT="")
        assert r.returncode == 2 and "ROBOT_RL_COMMIT is not set" in r.stdout, (phase, r.stdout[-500:])
        assert not (tmp_path / phase).exists() and not any((tmp_path / f"out_{phase}").iterdir())


@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_train_phase_stops_on_broken_parts_instead_of_training_a_new_run(tmp_path):
    """The train phase's resume and INIT_FROM unpack carried parts as continue does, and fail the same way."""
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "pipeline.tar.part.aa").write_bytes(b"not a tar")
    resumed = _run(["train", "100"], tmp_path / "w1", tmp_path / "out1", run_dir=broken, RUN_NAME="baseline_flat")
    assert resumed.returncode == 2 and "could not unpack the carried parts in" in resumed.stderr
    init = _run(["train", "100"], tmp_path / "w2", tmp_path / "out2", RUN_NAME="baseline_stones",
                TRAIN_ARGS="configs/baseline_stones.yaml", INIT_FROM="baseline_flat", INIT_DIR=str(broken))
    assert init.returncode == 2 and "could not unpack the carried parts in" in init.stderr
    for work in ("w1", "w2"):
        assert not (tmp_path / work / "train.log").exists()  # no training started


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_continue_each_resumes_two_variants_started_with_another_seed(tmp_path):
    """The second-seed plan: two teachers started by `device_run.sh start` (seed 1), then both
    resumed in one call of device_continue_each.sh, each into its own folder of $OUT."""
    parts_root = tmp_path / "parts"
    iterations = {}
    for variant in ("proposed", "no_momentum"):
        started = _run(["start", "80"], tmp_path / f"w_{variant}", tmp_path / f"out_{variant}",
                       VARIANT=variant, SKIP_CHECK="1", EXTRA_OVERRIDES="seed=1")
        assert started.returncode == 0, started.stdout[-2000:] + started.stderr[-2000:]
        parts = sorted((tmp_path / f"out_{variant}").glob("pipeline.tar.part.*"))
        parts_root.mkdir(exist_ok=True)
        _carry(parts_root, f"run_{variant}_seed1", parts)
        (run, ckpts), = _parts_runs(tmp_path / f"out_{variant}").items()
        iterations[variant] = int(ckpts[0][len("model_"):-3])
    out = tmp_path / "out_each"
    both = _continue_each(["200", "20"], parts_root, OUT=str(out), RUN_SUFFIX="_seed1", NUM_ENVS="2",
                          WORK_BASE=str(tmp_path / "each"))
    assert both.returncode == 0, both.stdout[-3000:] + both.stderr[-2000:]
    for variant in ("proposed", "no_momentum"):
        assert (out / variant / "train_tail.txt").is_file()
        assert not (out / variant / "teacher_rollout.txt").exists()  # DIAG_TIMEOUT_S=400 leaves it to the CPU
        (run, ckpts), = _parts_runs(out / variant).items()
        assert f"_{variant}_seed1/teacher/" in run
        assert int(ckpts[0][len("model_"):-3]) > iterations[variant]  # trained on, from its own parts
        parts = sorted((out / variant).glob("pipeline.tar.part.*"))
        with tarfile.open(fileobj=io.BytesIO(b"".join(p.read_bytes() for p in parts))) as tar:
            manifest = json.load(tar.extractfile(next(n for n in tar.getnames() if n.endswith("pipeline.json"))))
        assert manifest["variant"] == variant and manifest["seed"] == 1
        assert manifest["stages"]["teacher"]["status"] == "stopped"
    assert sum(f.is_file() for f in out.rglob("*")) <= 8  # what the device returns from $OUT


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_continue_forks_a_teacher_from_a_checkpoint_under_a_new_seed(tmp_path):
    """The plateau-branch plan: a fixed-T teacher started (seed 1), then a call that branches a new
    pipeline from its checkpoint kept as a file of the tree (FORK_CHECKPOINT, seed 3) and returns
    only the fork's parts."""
    started = _run(["start", "80"], tmp_path / "w1", tmp_path / "out1", VARIANT="fixed_T", SKIP_CHECK="1",
                   EXTRA_OVERRIDES="seed=1")
    assert started.returncode == 0, started.stdout[-2000:] + started.stderr[-2000:]
    parts = sorted((tmp_path / "out1").glob("pipeline.tar.part.*"))
    (run, (ckpt,)), = _parts_runs(tmp_path / "out1").items()
    parent_it = int(ckpt[len("model_"):-3])
    # the checkpoint kept beside the parts, as runs/<parent>/model_<k>.pt is in the tree
    with tarfile.open(fileobj=io.BytesIO(b"".join(p.read_bytes() for p in parts))) as tar:
        kept = tmp_path / "kept" / ckpt
        kept.parent.mkdir()
        kept.write_bytes(tar.extractfile(f"{run}/{ckpt}").read())
    carried = _carry(tmp_path, "carry", parts)
    refused = _run(["continue", "200", "20"], tmp_path / "w0", tmp_path / "out0", run_dir=carried,
                   VARIANT="fixed_T", FORK_CHECKPOINT=str(kept))
    assert refused.returncode == 2 and "needs EXTRA_OVERRIDES" in refused.stdout, refused.stdout[-2000:]
    forked = _run(["continue", "200", "20"], tmp_path / "w2", tmp_path / "out2", run_dir=carried,
                  VARIANT="fixed_T", FORK_CHECKPOINT=str(kept), EXTRA_OVERRIDES="seed=3", DIAG_TIMEOUT_S="400")
    assert forked.returncode == 0, forked.stdout[-2000:] + forked.stderr[-2000:]
    (fork_run, (fork_ckpt,)), = _parts_runs(tmp_path / "out2").items()
    assert "_fixed_T_seed3_fork/teacher/" in fork_run
    assert int(fork_ckpt[len("model_"):-3]) > parent_it  # trained on from the parent's checkpoint
    with tarfile.open(fileobj=io.BytesIO(b"".join(p.read_bytes() for p in sorted((tmp_path / "out2").glob("pipeline.tar.part.*"))))) as tar:
        manifest = json.load(tar.extractfile(next(n for n in tar.getnames() if n.endswith("pipeline.json"))))
    assert manifest["variant"] == "fixed_T" and manifest["seed"] == 3
    assert manifest["forked_from"]["seed"] == 1 and manifest["forked_from"]["iterations"] == parent_it + 1
    sessions = manifest["stages"]["teacher"]["sessions"]
    assert "inherited_from" in sessions[0] and "inherited_from" not in sessions[-1]
    # the next call on the same (warm) machine: a second branch, its checkpoint named as it is in
    # the carried parts; only that fork comes back
    again = _run(["continue", "200", "20"], tmp_path / "w2", tmp_path / "out3", run_dir=carried,
                 VARIANT="fixed_T", FORK_CHECKPOINT=ckpt, EXTRA_OVERRIDES="seed=4", DIAG_TIMEOUT_S="400")
    assert again.returncode == 0, again.stdout[-2000:] + again.stderr[-2000:]
    (second_run, (second_ckpt,)), = _parts_runs(tmp_path / "out3").items()
    assert "_fixed_T_seed4_fork/teacher/" in second_run
    # a third call on the warm machine trains that fork on from the folder it left there, nothing
    # carried, although the machine also holds the parent pipeline (unpacked for the forks)
    fork_folder, = (tmp_path / "w2" / "forks_fixed_T").iterdir()
    assert f"RUN_DIR={fork_folder}" in again.stdout
    resumed = _run(["continue", "200", "20"], tmp_path / "w2", tmp_path / "out4", run_dir=fork_folder,
                   VARIANT="fixed_T", DIAG_TIMEOUT_S="400")
    assert resumed.returncode == 0, resumed.stdout[-2000:] + resumed.stderr[-2000:]
    (resumed_run, (resumed_ckpt,)), = _parts_runs(tmp_path / "out4").items()
    assert resumed_run == second_run
    assert int(resumed_ckpt[len("model_"):-3]) > int(second_ckpt[len("model_"):-3])
    # and a fourth from where the third left it: the pipeline folder the continue itself trained in,
    # with a budget past the call's end, which the script cuts so that the training stops itself
    # (rc 0, saved) before the guard would kill it (rc 4)
    trained_in = tmp_path / "w2" / "pl_fixed_T" / fork_folder.name
    again_on = _run(["continue", "120", "500"], tmp_path / "w2", tmp_path / "out5", run_dir=trained_in,
                    VARIANT="fixed_T", DIAG_TIMEOUT_S="400")
    assert again_on.returncode == 0, again_on.stdout[-2000:] + again_on.stderr[-2000:]
    assert "stage budgets 500 - - s outrun the call's" in again_on.stdout
    (last_run, (last_ckpt,)), = _parts_runs(tmp_path / "out5").items()
    assert last_run == second_run and int(last_ckpt[len("model_"):-3]) > int(resumed_ckpt[len("model_"):-3])


@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_eval_phase_returns_the_tables_of_two_carried_checkpoints(tmp_path):
    """The eval phase on the shipped student and baseline (2 worlds, one level-0 flat case): both in
    one table; a checkpoint not carried, or carried without its config, is refused before anything runs."""
    student = ROOT / "policies" / "g1_stones_student_finetuned" / "model_5981.pt"
    baseline = ROOT / "policies" / "g1_stones_baseline" / "model_2469.pt"
    cases = dict(EVAL_TERRAINS="flat", EVAL_DIFFICULTIES="easy=0", EVAL_MAX_TIME_S="2")
    done = _run(["eval", "300"], tmp_path / "w1", tmp_path / "out1",
                EVAL_CHECKPOINTS=f"student={student} baseline={baseline}", **cases)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    results = json.loads((tmp_path / "out1" / "eval_results.json").read_text())
    assert results["columns"] == ["student", "baseline"] and results["rows"] == ["Flat (easy)"]
    assert all(d["num_envs"] == 2 for d in results["details"])
    assert "| Flat (easy) |" in (tmp_path / "out1" / "eval_table.md").read_text()
    # the same warm machine, an evaluation that fails (an unknown config key): no tables come back,
    # not even the first call's
    failed = _run(["eval", "300"], tmp_path / "w1", tmp_path / "out1b", EVAL_CHECKPOINTS=f"student={student}",
                  EVAL_OVERRIDES="env.events.push.params.no_such_key=1", **cases)
    assert failed.returncode == 5 and "unknown key" in failed.stdout, failed.stdout[-2000:]
    assert not (tmp_path / "out1b" / "eval_results.json").exists()
    lone = tmp_path / "lone"
    lone.mkdir()
    shutil.copy(student, lone / student.name)
    for checkpoints, says in ((f"x={tmp_path / 'missing.pt'}", "no checkpoint"),
                              (f"x={lone / student.name}", "no config.yaml beside")):
        refused = _run(["eval", "300"], tmp_path / "w2", tmp_path / "out2", EVAL_CHECKPOINTS=checkpoints, **cases)
        assert refused.returncode == 2 and says in refused.stdout, refused.stdout[-2000:]
        assert not (tmp_path / "w2" / "eval.log").exists()
    unnamed = _run(["eval", "300"], tmp_path / "w3", tmp_path / "out3", **cases)
    assert unnamed.returncode == 2 and "EVAL_CHECKPOINTS" in unnamed.stdout
