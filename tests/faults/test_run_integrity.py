"""Faults against a run directory: two processes, refused resumes, cut logs, broken checkpoints,
a process killed mid-run. Each checks that nothing is lost, nothing repeated, and that the user
is told what happened."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from deimos.cli import main
from deimos.rundir import RunLock, RunLockedError, check_resume, checkpoint_iteration, truncate_logs
from deimos.study import StudyConfig, run_study
from deimos.train import EvalConfig, PPOConfig, TrainConfig, latest_checkpoint, train

PPO = PPOConfig(num_steps_per_env=8, actor_hidden_dims=(16,), critic_hidden_dims=(16,),
                num_learning_epochs=1, num_mini_batches=1)
EVAL = EvalConfig(env_steps=4 * 30, num_envs=4, cells=(("easy", 0.5),))


def tiny(out: Path, iterations: int, **kw) -> TrainConfig:  # type: ignore[no-untyped-def]
    base = {"task": "quad", "sampler": "deimos", "num_envs": 8, "out": str(out),
            "checkpoint_every": 5, "eval_every": 1, "eval_tail": 0, "final_eval_factor": 0,
            "eval": EVAL, "ppo": PPO, "progress": False, "steps": 8 * 8 * iterations,
            "sampler_kwargs": {"min_samples": 4}}
    return TrainConfig(**{**base, **kw})


def iterations(out: Path) -> tuple[list[int], list[int]]:
    with (out / "progress.csv").open() as f:
        progress = [int(r["iteration"]) for r in csv.DictReader(f)]
    evals = [json.loads(line)["iteration"] for line in
             (out / "eval.jsonl").read_text().splitlines()]
    return progress, evals


def test_a_second_process_on_a_run_directory_is_refused_naming_the_holder(
        tmp_path: Path) -> None:
    out = tmp_path / "run"
    with RunLock(out), pytest.raises(RunLockedError, match=f"PID {os.getpid()}"):
        train(tiny(out, 1))
    assert not (out / "config.json").exists()
    train(tiny(out, 1))  # released: the next process may go on


def test_a_lock_left_by_a_killed_process_does_not_block(tmp_path: Path) -> None:
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from deimos.rundir import RunLock; "
         f"lock = RunLock({str(tmp_path)!r}); lock.__enter__(); print('held', flush=True); "
         "time.sleep(60)"],
        stdout=subprocess.PIPE, text=True)
    assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
    with pytest.raises(RunLockedError, match=f"PID {holder.pid}"), RunLock(tmp_path):
        pass
    holder.send_signal(signal.SIGKILL)
    holder.wait()
    with RunLock(tmp_path):  # the kernel dropped the dead process's lock
        pass


def test_two_studies_on_one_directory(tmp_path: Path) -> None:
    cfg = StudyConfig(samplers=("uniform",), seeds=(0,), out=str(tmp_path), train=tiny(
        tmp_path / "unused", 1))
    with RunLock(tmp_path, "study"), pytest.raises(RunLockedError, match="study directory"):
        run_study(cfg, report=lambda _m: None)
    assert not (tmp_path / "uniform").exists()


def test_a_refused_resume_writes_nothing_and_names_the_fields(tmp_path: Path) -> None:
    out = tmp_path / "run"
    train(tiny(out, 2))
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    with pytest.raises(ValueError, match=r"sampler: 'deimos' in config.json, 'uniform' now.*"
                                         r"seed: 0 in config.json, 1 now"):
        train(tiny(out, 4, resume=True, sampler="uniform", seed=1, sampler_kwargs={}))
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    # More steps, progress and threads may change; --override allows the rest.
    train(tiny(out, 3, resume=True, threads=1))
    train(tiny(out, 4, resume=True, ppo=PPOConfig(**{**PPO.__dict__, "entropy_coef": 0.0}),
               override=True))
    assert json.loads((out / "config.json").read_text())["ppo"]["entropy_coef"] == 0.0
    assert iterations(out)[0] == [0, 1, 2, 3]


def test_check_resume_ignores_how_sequences_are_spelt() -> None:
    assert check_resume({"cells": [["easy", 0.5]], "steps": 1}, {"cells": (("easy", 0.5),),
                                                                 "steps": 9}, False) == []


def test_a_fresh_run_over_an_existing_one_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "run"
    train(tiny(out, 1))
    with pytest.raises(ValueError, match="already holds a run: pass --resume"):
        train(tiny(out, 2))
    with pytest.raises(SystemExit, match="already holds a run"):
        main(["train", "--task", "quad", "--num-envs", "8", "--steps", "64", "--out", str(out)])


@pytest.mark.parametrize("name", ["progress.csv", "eval.jsonl"])
def test_a_line_cut_mid_write_is_dropped_on_resume(tmp_path: Path, name: str,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    train(tiny(out, 6))
    with (out / name).open("r+") as f:  # truncate -s -40
        f.truncate(os.path.getsize(out / name) - 40)
    Path(out, "checkpoints", "model_5.pt").unlink()  # the cut came before the last checkpoint
    train(tiny(out, 8, resume=True))
    assert "resume: dropped" in capsys.readouterr().err
    progress, evals = iterations(out)  # every line parses again
    assert progress == list(range(8)) and evals == list(range(8))


def test_iterations_past_the_checkpoint_are_not_repeated(tmp_path: Path) -> None:
    # As if killed after iteration 7 with the newest checkpoint at 5: 6 and 7 are redone once.
    out = tmp_path / "run"
    train(tiny(out, 8))
    Path(out, "checkpoints", "model_7.pt").unlink()
    train(tiny(out, 10, resume=True))
    progress, evals = iterations(out)
    assert progress == list(range(10)) and evals == list(range(10))


def test_a_broken_newest_checkpoint_is_skipped_named_and_kept(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    train(tiny(out, 8))
    newest = out / "checkpoints" / "model_7.pt"
    newest.write_bytes(newest.read_bytes()[:1000])
    train(tiny(out, 10, resume=True))
    err = capsys.readouterr().err
    assert "skipped model_7.pt" in err and "model_7.pt.corrupt" in err
    assert (out / "checkpoints" / "model_7.pt.corrupt").exists()
    assert latest_checkpoint(out) == out / "checkpoints" / "model_9.pt"
    assert checkpoint_iteration(latest_checkpoint(out)) == 9
    with pytest.raises(ValueError, match=r"model_7\.pt\.corrupt is not named as a checkpoint"):
        checkpoint_iteration(out / "checkpoints" / "model_7.pt.corrupt")
    assert iterations(out)[0] == list(range(10))


def test_resume_without_a_checkpoint_says_so(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    train(tiny(tmp_path / "fresh", 1, resume=True))
    assert "no checkpoint" in capsys.readouterr().err


def test_truncate_logs_keeps_whole_records_up_to_the_iteration(tmp_path: Path) -> None:
    (tmp_path / "progress.csv").write_text("iteration,time,x\n0,1,a\n1,2,b\n2,3,c\n3,4")
    (tmp_path / "eval.jsonl").write_text('{"iteration": 0}\n{"iteration": 2}\nnot json\n'
                                         '{"iteration": 1}\n{"iter')
    truncate_logs(tmp_path, 1)
    assert (tmp_path / "progress.csv").read_text() == "iteration,time,x\n0,1,a\n1,2,b\n"
    assert (tmp_path / "eval.jsonl").read_text() == '{"iteration": 0}\n{"iteration": 1}\n'


def test_a_study_with_failed_runs_exits_non_zero_and_names_them(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    import deimos.study.grid.runner as runner_mod

    def broken(cfg: TrainConfig) -> Path:
        raise RuntimeError("simulated failure")
    monkeypatch.setattr(runner_mod, "train", broken)
    with pytest.raises(SystemExit) as exit_info:
        main(["study", "--train.task", "quad", "--samplers", "uniform", "--seeds", "0-1",
              "--train.num-envs", "8", "--train.steps", "64", "--out", str(tmp_path)])
    assert exit_info.value.code == 1
    assert "2 run(s) failed (uniform seed 0, uniform seed 1)" in capsys.readouterr().err


def test_duplicate_samplers_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="named twice"):
        StudyConfig(samplers=("uniform", "uniform"), out=str(tmp_path))


def test_a_run_killed_mid_rollout_resumes_with_every_iteration_once(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = [sys.executable, "-m", "deimos.cli", "train", "--task", "quad", "--sampler", "deimos",
            "--num-envs", "8", "--steps", str(8 * 24 * 40), "--checkpoint-every", "4",
            "--eval-every", "3", "--eval-tail", "0", "--final-eval-factor", "0",
            "--eval.cells", "easy:0.5", "--eval.env-steps", "120", "--eval.num-envs", "4",
            "--ppo.actor-hidden-dims", "16", "--ppo.critic-hidden-dims", "16", "--out", str(out)]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline:
        path = out / "progress.csv"
        if path.exists() and len(path.read_text().splitlines()) > 10:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    killed_at = len((out / "progress.csv").read_text().splitlines()) - 1
    assert killed_at < 40, "the run finished before it could be killed"
    subprocess.run([*args, "--resume"], check=True, capture_output=True)
    progress, evals = iterations(out)
    assert progress == list(range(40))
    assert evals == list(range(2, 40, 3))


def test_a_checkpoint_of_another_task_names_what_does_not_match(tmp_path: Path) -> None:
    from deimos.train import load_policy
    out = tmp_path / "run"
    train(tiny(out, 1))
    config = json.loads((out / "config.json").read_text())
    (out / "config.json").write_text(json.dumps({**config, "task": "quad-arm"}))
    with pytest.raises(ValueError, match=r"does not fit the 'quad-arm' task .*observation values: "
                                         r"\d+ in the checkpoint, \d+ here; actions: 12 in the "
                                         r"checkpoint, 15 here"):
        load_policy(latest_checkpoint(out))


@pytest.mark.parametrize("period,nearest", [(0.03, "0.02 or 0.04"), (0.001, r"nearest: 0\.02\)")])
def test_a_goal_period_that_is_not_whole_control_steps_is_refused(period: float,
                                                                  nearest: str) -> None:
    from deimos.tasks import make_env
    with pytest.raises(ValueError, match=f"goal_period={period}.*{nearest}"):
        make_env("quad", 1, goal_period=period)


def test_bounds_equal_in_float32_are_refused() -> None:
    from deimos import GoalSpace
    with pytest.raises(ValueError, match=r"low < high .*float32"):
        GoalSpace([1.0], [1.0 + 1e-12])


def _fake_study(root: Path, points: dict[tuple[str, int], list[float]]) -> Path:
    for (sampler, seed), crashes in points.items():
        run = root / sampler / f"seed{seed}"
        run.mkdir(parents=True)
        (run / "eval.jsonl").write_text("".join(
            json.dumps({"iteration": i, "terrain": "medium", "goal_period": 2.0, "crashes": c,
                        "goal_reward/base": 0.5}) + "\n" for i, c in enumerate(crashes)))
    return root


def test_a_half_written_record_is_named_and_skipped_by_the_report(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from deimos.study.report import write_report
    study = _fake_study(tmp_path, {("uniform", 0): [1.0] * 14, ("uniform", 1): [3.0] * 14})
    path = study / "uniform" / "seed1" / "eval.jsonl"
    path.write_text(path.read_text() + '{"iteration": 14, "terr')
    text = write_report(study).read_text()
    assert f"{path}:15: skipped" in capsys.readouterr().err
    assert f"{path}:15: skipped" in text
    assert "| uniform | 2 | 20.00 ± 10.00 |" in text  # 10 x 1 and 10 x 3, both whole


def test_short_or_unequal_series_are_warned_about_and_can_be_left_out(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from deimos.study.report import write_report
    study = _fake_study(tmp_path, {("uniform", 0): [2.0] * 14, ("uniform", 1): [4.0]})
    text = write_report(study).read_text()
    assert "shorter than the paper's 14: uniform seed 1 (1)" in text
    assert "uniform seed 1 (1)" in capsys.readouterr().err
    assert "| uniform | 2 | 12.00 ± 8.00 |" in text  # 10 x 2 = 20 and one rolled point, 4
    text = write_report(study, min_points=14).read_text()
    assert "| uniform | 1 | 20.00 |" in text
    main(["report", str(study), "--min-points", "14"])


@pytest.mark.parametrize("name", ["deimos", "rnd", "cl"])
def test_a_sampler_state_of_another_shape_is_refused_and_changes_nothing(name: str) -> None:
    import torch

    from deimos import GoalSpace, make_sampler
    two_groups = GoalSpace.symmetric(6, groups={"base": [0, 1, 2], "arm": [3, 4, 5]})
    one_group = GoalSpace.symmetric(3, groups={"base": [0, 1, 2]})
    other = make_sampler(name, two_groups, 4, seed=1)
    sampler = make_sampler(name, one_group, 4, seed=0)
    before = sampler.state_dict()
    with pytest.raises(ValueError, match=r"does not fit this .* sampler .*in the state"):
        sampler.load_state_dict(other.state_dict())
    after = sampler.state_dict()
    assert torch.equal(after["generator"], before["generator"])
    assert sampler.sample(torch.zeros(2, 4), torch.zeros(2, 3)).shape == (2, 3)


def test_a_director_state_of_another_goal_space_is_refused_before_anything_changes() -> None:
    import torch

    from deimos import Director, GoalSpace, make_sampler
    small = Director(make_sampler("deimos", GoalSpace.symmetric(3), 4), 2, 5)
    big = Director(make_sampler("deimos", GoalSpace.symmetric(6), 4), 2, 5)
    goals = small.goals.clone()
    with pytest.raises(ValueError, match="does not fit"):
        small.load_state_dict(big.state_dict())
    assert torch.equal(small.goals, goals)


def test_eval_refuses_zero_envs_and_a_checkpoint_without_its_config(tmp_path: Path) -> None:
    out = tmp_path / "run"
    train(tiny(out, 1))
    ckpt = str(latest_checkpoint(out))
    with pytest.raises(SystemExit, match=r"num_envs=0 \(an int >= 1\)"):
        main(["eval", "--checkpoint", ckpt, "--num-envs", "0"])
    (out / "config.json").unlink()
    with pytest.raises(SystemExit, match=r"config\.json is missing"):
        main(["eval", "--checkpoint", ckpt])


def test_two_seeded_runs_are_identical(tmp_path: Path) -> None:
    import torch
    for name in ("a", "b"):
        train(tiny(tmp_path / name, 6, eval_tail=2, final_eval_factor=2))

    def without_time(run: Path) -> list[list[str]]:
        rows = [line.split(",") for line in (run / "progress.csv").read_text().splitlines()]
        col = rows[0].index("time")
        return [r[:col] + r[col + 1:] for r in rows]
    a, b = tmp_path / "a", tmp_path / "b"
    assert without_time(a) == without_time(b)
    for name in ("eval.jsonl", "final_eval.jsonl"):
        assert (a / name).read_text() == (b / name).read_text()
    for ckpt in sorted((a / "checkpoints").glob("model_*.pt")):
        x = torch.load(ckpt, weights_only=False)
        y = torch.load(b / "checkpoints" / ckpt.name, weights_only=False)
        for key in ("actor_state_dict", "critic_state_dict"):
            assert all(torch.equal(x[key][k], y[key][k]) for k in x[key])
        assert torch.equal(x["infos"]["director"]["sampler"]["buffer"]["labels"],
                           y["infos"]["director"]["sampler"]["buffer"]["labels"])


def test_a_run_killed_during_a_checkpoint_write_resumes_from_the_one_before(
        tmp_path: Path) -> None:
    # The second checkpoint write is cut halfway (half its bytes on disk, then SIGKILL): the
    # atomic write leaves only model_<i>.pt.tmp, which a resume ignores.
    out = tmp_path / "run"
    script = f"""
import os, signal, torch
import deimos.train.trainer as trainer
from tests.faults.test_run_integrity import tiny
real_save, calls = torch.save, []
def cut_save(obj, path, *a, **kw):
    calls.append(path)
    if len(calls) == 2:
        real_save(obj, path, *a, **kw)
        data = open(path, "rb").read()
        open(path, "wb").write(data[: len(data) // 2])
        os.kill(os.getpid(), signal.SIGKILL)
    return real_save(obj, path, *a, **kw)
torch.save = cut_save
trainer.train(tiny({str(out)!r}, 12))
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          cwd=Path(__file__).resolve().parents[2], check=False)
    assert done.returncode == -signal.SIGKILL, done.stderr
    ckpts = sorted(p.name for p in (out / "checkpoints").iterdir())
    assert ckpts == ["model_0.pt", "model_5.pt.tmp"]
    train(tiny(out, 12, resume=True))
    progress, evals = iterations(out)
    assert progress == list(range(12)) and evals == list(range(12))
    assert latest_checkpoint(out) == out / "checkpoints" / "model_11.pt"


def test_a_derived_field_counts_only_where_both_configs_hold_it() -> None:
    # sampler_settings is recorded by the trainer: an older config.json, or a study's requested
    # settings, lack it, and that alone is no difference; a changed value is one.
    from deimos.rundir import differing_fields

    new = {"steps": 1, "sampler_settings": {"reward_threshold": {"base": 0.7}}}
    assert differing_fields({"steps": 1}, new, ()) == []
    assert differing_fields(new, {"steps": 1}, ()) == []
    old_rule = {"steps": 1, "sampler_settings": {"reward_threshold": {"base": 0.8}}}
    assert differing_fields(old_rule, new, ()) == ["sampler_settings"]
