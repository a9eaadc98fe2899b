"""The evaluation schedule, the final-policy evaluation, what progress.csv records, the
recorded code version and the TorchScript export."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
import torch

from deimos.study.analysis.stats import paper_aggregate
from deimos.tasks import make_env
from deimos.train import EvalConfig, PPOConfig, TrainConfig, latest_checkpoint, load_policy, train
from deimos.train.config import saved_iterations, tail_iterations
from deimos.train.progress import progress_column
from deimos.train.trainer import export_policy

PPO = PPOConfig(num_steps_per_env=8, actor_hidden_dims=(16,), critic_hidden_dims=(16,),
                num_learning_epochs=1, num_mini_batches=1)
CELLS = (("easy", 0.5), ("medium", 0.5))
EVAL = EvalConfig(env_steps=4 * 40, num_envs=4, cells=CELLS)


def tiny(out: Path, iterations: int, **kw) -> TrainConfig:  # type: ignore[no-untyped-def]
    base = {"task": "quad", "sampler": "deimos", "num_envs": 16, "out": str(out),
            "checkpoint_every": 5, "eval_every": 10, "eval_tail": 14, "eval_tail_every": 2,
            "eval": EVAL, "ppo": PPO, "progress": False, "steps": 16 * 8 * iterations,
            "goal_period": 0.1, "sampler_kwargs": {"min_samples": 4, "num_candidates": 8}}
    return TrainConfig(**{**base, **kw})


def jsonl(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_schedule_is_a_sparse_series_plus_a_tail_ending_at_the_final_iteration() -> None:
    cfg = TrainConfig(num_envs=1, steps=24 * 100, eval_every=48, eval_tail=14, eval_tail_every=2)
    assert cfg.iterations == 100
    tail = [73, 75, 77, 79, 81, 83, 85, 87, 89, 91, 93, 95, 97, 99]
    assert cfg.eval_iterations == (47, *tail)  # 95 is in both series, evaluated once
    short = TrainConfig(num_envs=1, steps=24 * 5, eval_every=0, eval_tail=14, eval_tail_every=2)
    assert short.eval_iterations == (0, 2, 4)  # a tail longer than the run stops at iteration 0
    assert TrainConfig(num_envs=1, steps=24 * 5, eval_every=0, eval_tail=0).eval_iterations == ()
    assert tail_iterations(100, 14, 2) == tuple(tail) and tail_iterations(5, 14, 2) == (0, 2, 4)


def test_a_saved_config_gives_the_iterations_its_run_trains_for(tmp_path: Path) -> None:
    # 1000 env-steps on 4 envs of 24 steps: 96 per iteration, 10.4 -> 11 iterations.
    cfg = TrainConfig(num_envs=4, steps=1000, out=str(tmp_path))
    saved = json.loads(json.dumps(dataclasses.asdict(cfg), default=str))
    assert saved_iterations(saved) == cfg.iterations == 11
    with pytest.raises(KeyError):
        saved_iterations({k: v for k, v in saved.items() if k != "steps"})


@pytest.mark.parametrize("field,value", [("eval_every", -1), ("eval_tail", -2), ("steps", 0),
                                         ("eval_tail_every", 0), ("num_envs", 0),
                                         ("final_eval_factor", 1.5), ("threads", -1)])
def test_bad_counts_are_refused_naming_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=f"{field}={value!r}"):
        TrainConfig(**{field: value})


def test_a_run_evaluates_every_cell_at_least_14_times_and_the_final_policy_once(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    train(tiny(out, 30, progress=True))
    evals = jsonl(out / "eval.jsonl")
    expected_its = [9, 19, 29, *range(3, 30, 2)]
    for cell in CELLS:
        series = [e for e in evals if (e["terrain"], e["goal_period"]) == cell]
        assert [e["iteration"] for e in series] == sorted(set(expected_its))
        assert len(series) >= 14
        # The paper's aggregation over this series: rolling mean of 5, sum of the last 10.
        x = [e["crashes"] for e in series]
        rolled = [sum(x[max(0, i - 4):i + 1]) / len(x[max(0, i - 4):i + 1])
                  for i in range(len(x))]
        assert paper_aggregate(x) == pytest.approx(sum(rolled[-10:]))
    final = jsonl(out / "final_eval.jsonl")
    assert [(f["iteration"], f["terrain"], f["goal_period"]) for f in final] == \
        [(29, *cell) for cell in CELLS]
    assert all(f["env_steps"] == 5 * EVAL.env_steps for f in final)
    # With progress on, the final evaluation reports itself cell by cell, after the bar.
    lines = capsys.readouterr().err.splitlines()
    start = lines.index("final evaluation: 2 cell(s) of 800 env-steps each")
    cells = [line.split(" crashes (")[0] for line in lines[start + 1:]]
    assert cells == [f"  [{i + 1}/2] {f['terrain']}, T = {f['goal_period']:g} s: "
                     f"{f['crashes']:.0f}" for i, f in enumerate(final)]
    # A resume of the finished run evaluates nothing again.
    before = (out / "eval.jsonl").read_text(), (out / "final_eval.jsonl").read_text()
    train(tiny(out, 30, resume=True))
    assert ((out / "eval.jsonl").read_text(), (out / "final_eval.jsonl").read_text()) == before


def test_progress_csv_holds_the_fear_diagnostics_and_training_crash_rates(
        tmp_path: Path) -> None:
    out = tmp_path / "run"
    # Task v1's robot falls often enough for the fear network to warm up within 12 iterations.
    train(tiny(out, 12, eval_every=0, eval_tail=0, final_eval_factor=0,
               task_version="v1"))
    with (out / "progress.csv").open() as f:
        rows = list(csv.DictReader(f))
    header = set(rows[0])
    assert {"sampler/pass_fraction", "sampler/fallback_fraction", "sampler/heldout_auc",
            "sampler/buffer_auc", "sampler/mean_candidate_score", "director/mean_chosen_score",
            "train/crashes_per_1k_steps", "train/crash_share", "train/terrain_level",
            "train/base_tracking"} <= header
    warm = [r for r in rows if r["sampler/warm"] == "1.0"]
    assert warm, "the sampler never became warm in 12 iterations at T = 5 steps"
    later = warm[1:]  # the iteration after warming up is the first to choose with the fear
    assert later and all(0.0 <= float(r["sampler/pass_fraction"]) <= 1.0 for r in later)
    assert all(float(r["train/terrain_level"]) >= 0.0 for r in rows)
    assert all(float(r["train/crashes_per_1k_steps"]) >= 0.0 for r in rows)
    assert all(0.0 <= float(r["train/base_tracking"]) <= 1.0 for r in rows)


def test_config_records_the_code_that_ran(tmp_path: Path) -> None:
    out = tmp_path / "run"
    train(tiny(out, 1, eval_tail=0, final_eval_factor=0))
    code = json.loads((out / "config.json").read_text())["code"]
    assert code["torch"] == torch.__version__.split("+")[0] or code["torch"] == torch.__version__
    import mujoco
    assert code["mujoco"] == mujoco.__version__
    assert set(code) == {"git_commit", "git_dirty", "package", "torch", "mujoco", "rsl_rl", "cpu",
                         "cpu_kernels"}
    assert code["cpu_kernels"] == torch.backends.cpu.get_cpu_capability()


def test_the_recorded_commit_is_that_of_the_checkout_the_package_runs_from(
        tmp_path: Path) -> None:
    import deimos
    repo = Path(deimos.__file__).resolve().parents[2]
    if subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True,
                      check=False).returncode:
        pytest.skip("the package is not running from a git checkout")
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", "--no-local", str(repo), str(clone)], check=True)
    git = ["git", "-C", str(clone), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "commit", "-q", "--allow-empty", "-m", "a commit only the clone has"],
                   check=True)
    head = subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True,
                          check=True).stdout.strip()
    probe = ("import json, deimos.provenance as p; "
             "print(json.dumps([p.__file__, p.code_version()]))")

    def version() -> tuple[str, dict]:
        done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                              check=True, env={**os.environ, "PYTHONPATH": str(clone / "src")})
        return tuple(json.loads(done.stdout))  # type: ignore[return-value]
    path, code = version()
    assert Path(path).is_relative_to(clone)
    assert code["git_commit"] == head and code["git_dirty"] is False
    (clone / "README.md").write_text("changed\n")
    assert version()[1]["git_dirty"] is True


def test_exported_torchscript_policy_matches_the_checkpoint(tmp_path: Path) -> None:
    out = tmp_path / "run"
    train(tiny(out, 2, eval_tail=0, final_eval_factor=0))
    ckpt = latest_checkpoint(out)
    path = export_policy(ckpt, tmp_path / "exported" / "policy.pt")
    scripted = torch.jit.load(str(path))
    obs = torch.randn(5, make_env("quad", 1).num_obs)
    with torch.no_grad():
        assert torch.allclose(scripted(obs), load_policy(ckpt)(obs), atol=1e-6)
    assert not list(path.parent.glob("*.tmp")) and path.stat().st_size < 2_000_000


@pytest.mark.parametrize("flag,value,message", [
    ("--steps", "nan", "steps 'nan' must be a finite number >= 1"),
    ("--steps", "inf", "steps 'inf' must be a finite number >= 1"),
    ("--steps", "-5", "steps '-5' must be a finite number >= 1"),
    ("--eval-every", "-1", "eval_every=-1"),
    ("--num-envs", "0", "num_envs=0"),
])
def test_cli_refuses_bad_budgets_before_writing(tmp_path: Path, flag: str, value: str,
                                                message: str, cli_error: Callable[[], str],
                                                ) -> None:
    from deimos.cli import main
    with pytest.raises(SystemExit) as info:
        main(["train", "--task", "quad", flag, value, "--out", str(tmp_path / "run")])
    assert message in f"{info.value} {cli_error()}"
    assert not (tmp_path / "run").exists()


def test_an_unwritable_run_directory_is_named(tmp_path: Path) -> None:
    from deimos.cli import main
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(SystemExit, match="cannot create the run directory"):
        main(["train", "--task", "quad", "--out", str(blocker / "run")])


def test_cli_export_writes_a_loadable_policy(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    from deimos.cli import main
    out = tmp_path / "run"
    train(tiny(out, 1, eval_tail=0, final_eval_factor=0))
    main(["export", "--checkpoint", str(latest_checkpoint(out)), "--out",
          str(tmp_path / "exported")])
    assert "policy written to" in capsys.readouterr().out
    env = make_env("quad", 1)
    policy = torch.jit.load(str(tmp_path / "exported" / "policy.pt"))
    assert policy(torch.zeros(2, env.num_obs)).shape == (2, env.num_actions)
    meta = json.loads((tmp_path / "exported" / "policy.json").read_text())
    assert meta["file"] == "policy.pt" and meta["observation"]["size"] == env.num_obs
    with pytest.raises(SystemExit, match="does not exist"):
        main(["export", "--checkpoint", str(tmp_path / "none.pt")])
    with pytest.raises(SystemExit, match="unknown --format 'tflite'"):
        main(["export", "--checkpoint", str(latest_checkpoint(out)), "--format", "tflite"])


def test_progress_column_reads_one_columns_values_and_names_what_is_wrong(
        tmp_path: Path) -> None:
    path = tmp_path / "progress.csv"
    # Iteration 1 repeated by a resume (the later row counts), an empty field at 2 (not logged
    # then) and a last row cut mid-write.
    path.write_text("iteration,time,auc\n0,1.0,0.5\n1,2.0,0.6\n1,3.0,0.7\n2,4.0,\n3,5.0")
    assert progress_column(path, "auc") == {0: 0.5, 1: 0.7}
    assert progress_column(path, "time") == {0: 1.0, 1: 3.0, 2: 4.0}
    with pytest.raises(ValueError, match=r"progress.csv: no 'loss' column"):
        progress_column(path, "loss")
    path.write_text("iteration,auc\n0,0.5\n1,high\n")
    with pytest.raises(ValueError, match=r"iteration 1, column 'auc': 'high' is not a number"):
        progress_column(path, "auc")
