"""``deimos train``: PPO with a Director choosing the training goals, in one run directory.

A :class:`~deimos.train.runner.DeimosRunner` (rsl_rl's OnPolicyRunner, extended) trains the
director once per PPO iteration and writes checkpoints with the env's state
(:mod:`deimos.train.checkpoints`); ``resume`` continues from the newest one that loads. After
each iteration a row goes to ``progress.csv``, and at the iterations of
:attr:`TrainConfig.eval_iterations` the policy runs the evaluation protocol on separate env
instances, one line per cell in ``eval.jsonl``.
"""

from __future__ import annotations

import errno
import json
import shutil
import sys
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import torch

from deimos.atomic import write_text_atomic
from deimos.provenance import code_version
from deimos.rundir import RunLock, check_resume, truncate_logs
from deimos.tasks import EnvConfig, GoalTrackingEnv, make_env, run_settings
from deimos.tasks.config import env_config_problems, goal_period_problem, sampler_settings
from deimos.train.checkpoints import (
    as_policy,
    checkpoint_config,
    initial_policy,
    latest_checkpoint,
    list_checkpoints,
    load_newest,
    load_policy,
)
from deimos.train.config import EvalConfig, TrainConfig
from deimos.train.evaluate import evaluate, evaluation_problem
from deimos.train.export import export_policy
from deimos.train.final_eval import FINAL, PARTIAL, CellCallback, record_lines, run_final_evaluation
from deimos.train.progress import CellReport, ProgressBar, append_progress

__all__ = ["TrainConfig", "checkpoint_config", "export_policy", "initial_policy",
           "latest_checkpoint", "list_checkpoints", "load_policy", "train"]



def train(cfg: TrainConfig) -> Path:
    """Train one run; return its directory. Re-running with ``resume`` continues it.

    The directory is locked while the run works in it. A resume must ask for the run the
    directory holds (else nothing is written and the differing fields are named); it continues
    from the newest checkpoint that loads, and the logs are cut back to that iteration.
    """
    if not cfg.out:
        cfg = replace(cfg, out=f"runs/{cfg.task}-{cfg.sampler}-s{cfg.seed}")
    out = Path(cfg.out)
    _check_settings(cfg)  # before anything is written
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"cannot create the run directory {out}: {exc.strerror}") from None
    with RunLock(out):
        try:
            return _train_locked(cfg, out)
        except (OSError, RuntimeError) as exc:
            if not _out_of_space(exc, out):
                raise
            newest = latest_checkpoint(out)
            last = (f"the last good checkpoint is {newest}; --resume continues from it once "
                    "there is room" if newest else "no checkpoint was written")
            raise NoSpaceError(f"no space left on the device of {out}: {last}") from exc


class NoSpaceError(ValueError):
    """Training stopped because the run directory's disk is full (nothing half-written stays)."""


def _out_of_space(exc: BaseException, out: Path) -> bool:
    """Whether ``exc`` comes from a full disk.

    ENOSPC, or torch's zip writer failing on a device with under 1 MiB free: its "unexpected
    pos" says nothing of space.
    """
    if isinstance(exc, OSError) and exc.errno == errno.ENOSPC:
        return True
    try:
        free = shutil.disk_usage(out).free
    except OSError:
        return False
    return isinstance(exc, RuntimeError) and "unexpected pos" in str(exc) and free < 1 << 20


def _check_settings(cfg: TrainConfig) -> None:
    """Refuse settings that cannot work, naming them, before anything is written.

    The task's settings, the goal period against the episode, and the evaluation's cells: each
    would otherwise be found only mid-run, after the run directory was written.
    """
    env_cfg = _env_config(cfg)  # an unknown task version or setting
    problems = env_config_problems(env_cfg)
    if (problem := goal_period_problem(env_cfg)) is not None:
        problems.append(problem)
    if cfg.eval_iterations or cfg.final_eval_factor:
        problem = evaluation_problem(cfg.eval, control_dt=env_cfg.control_dt)
        if problem:
            problems.append(problem)
    if problems:
        raise ValueError("; ".join(problems))


def _env_config(cfg: TrainConfig) -> EnvConfig:
    """The task instance ``cfg`` trains on: its version's settings, task and goal period."""
    return replace(EnvConfig(), **run_settings(asdict(cfg)), task=cfg.task,
                   goal_period=cfg.goal_period)


def _train_locked(cfg: TrainConfig, out: Path) -> Path:
    from deimos.train.runner import DeimosRunner  # imported here: the CLI's help stays fast

    config = {**asdict(cfg),
              "sampler_settings": sampler_settings(_env_config(cfg), cfg.sampler,
                                                   cfg.sampler_kwargs),
              "code": code_version()}
    _check_directory(cfg, out, config)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    env = make_env(cfg.task, cfg.num_envs, sampler=cfg.sampler, sampler_kwargs=cfg.sampler_kwargs,
                   terrain="curriculum", goal_period=cfg.goal_period, seed=cfg.seed,
                   nthread=cfg.threads, **run_settings(asdict(cfg)))
    runner = DeimosRunner(env, cfg.ppo.runner_config(cfg.checkpoint_every, cfg.seed),
                          out / "tb", checkpoint_dir=out / "checkpoints")
    start = 0
    if cfg.resume:
        if load_newest(runner, out):  # the runner restores the env's state from it
            start = runner.current_learning_iteration + 1
            runner.current_learning_iteration = start
        truncate_logs(out, start - 1)
    (out / "checkpoints").mkdir(exist_ok=True)
    write_text_atomic(out / "config.json", json.dumps(config, indent=2, default=str))
    remaining = cfg.iterations - start
    if remaining > 0:
        if cfg.resume:
            _drop_final_evaluation(out, cfg.iterations)
        _learn(runner, env, cfg, out, start, remaining)
    if (out / FINAL).exists():  # a stop between writing it and removing the partial file
        (out / PARTIAL).unlink(missing_ok=True)
    elif cfg.final_eval_factor:
        final = replace(cfg.eval, env_steps=cfg.eval.env_steps * cfg.final_eval_factor)
        report = CellReport(len(final.grid), final.env_steps) if cfg.progress else None
        identity = {"iteration": cfg.iterations - 1, "eval": asdict(final), "task": cfg.task,
                    "settings": run_settings(asdict(cfg)), "threads": cfg.threads,
                    "code": config["code"]}
        run_final_evaluation(out, identity, final,
                             lambda cells, on_cell: _records(runner, cfg, final, cells, on_cell),
                             report)
    return out


def _drop_final_evaluation(out: Path, iterations: int) -> None:
    """Remove the final evaluation (whole or partial) of a policy that this resume trains on.

    A resume that extends a run (a larger ``--steps``) finds the last budget's final
    evaluation, whole or cut off; the new last iteration gets its own.
    """
    for name in (FINAL, PARTIAL):
        if (out / name).exists():
            print(f"resume: {out / name} evaluated an earlier last iteration; the final "
                  f"evaluation runs again after iteration {iterations - 1}", file=sys.stderr)
            (out / name).unlink()


def _learn(runner: Any, env: GoalTrackingEnv, cfg: TrainConfig, out: Path, start: int,
           remaining: int) -> None:
    """Run rsl_rl's loop with the progress log, the evaluations and the progress bar."""
    bar = ProgressBar(cfg, start) if cfg.progress else None
    evaluations = set(cfg.eval_iterations)
    columns = env.statistic_names()

    def after_iteration(it: int, losses: dict[str, float], stats: dict[str, float]) -> None:
        append_progress(out / "progress.csv", it, losses, stats, columns)
        if it in evaluations:
            lines = _evaluate(runner, cfg, it, cfg.eval)
            with (out / "eval.jsonl").open("a") as f:
                f.write(lines)
        if bar is not None:
            bar.advance(it + 1)

    runner.on_iteration.append(after_iteration)
    try:
        # Episodes start at random lengths (legged_gym's train script does the same): time-outs,
        # the director's censored windows and curriculum steps then spread over iterations
        # instead of arriving together. A resume respawns every env, so it needs this too.
        runner.learn(num_learning_iterations=remaining, init_at_random_ep_len=True)
    finally:
        if bar is not None:
            bar.close()


def _has_progress(out: Path) -> bool:
    """Whether ``out/progress.csv`` holds an iteration (more than its header line)."""
    path = out / "progress.csv"
    if not path.exists():
        return False
    with path.open() as f:
        return sum(1 for line, _ in zip(f, range(2), strict=False) if line.strip()) > 1


def _check_directory(cfg: TrainConfig, out: Path, config: dict[str, Any]) -> None:
    """Refuse a fresh run over an existing one, or a resume of another run, writing nothing.

    "Another run" is one whose settings differ from ``config.json`` (see ``check_resume``).
    """
    saved_path = out / "config.json"
    if not cfg.resume:
        if _has_progress(out) or latest_checkpoint(out) is not None:
            raise ValueError(f"{out} already holds a run: pass --resume to continue it, or "
                             "choose another --out")
        # what a run that failed before its first iteration left
        for stale in ("progress.csv", "eval.jsonl", "config.json", PARTIAL):
            (out / stale).unlink(missing_ok=True)
        return
    if saved_path.exists():
        try:
            saved = json.loads(saved_path.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{saved_path} is not valid JSON ({exc}); it cannot be resumed "
                             "safely") from None
        differing = check_resume(saved, config, cfg.override)
        if differing:
            print(f"resume: --override keeps going with changed {', '.join(differing)}",
                  file=sys.stderr)


def _evaluate(runner: Any, cfg: TrainConfig, it: int, eval_cfg: EvalConfig) -> str:
    """Run the protocol on the current policy; return one JSON line per cell."""
    return record_lines(it, _records(runner, cfg, eval_cfg))


def _records(runner: Any, cfg: TrainConfig, eval_cfg: EvalConfig,
             cells: Sequence[tuple[str, float]] | None = None,
             on_cell: CellCallback | None = None) -> list[dict[str, Any]]:
    """The protocol's records on the current policy, for ``cells`` (default: every one)."""
    records = evaluate(as_policy(runner.get_inference_policy()), cfg.task, eval_cfg,
                       cells=cells, nthread=cfg.threads, env_settings=run_settings(asdict(cfg)),
                       on_cell=on_cell)
    # get_inference_policy put PPO's networks in eval mode, and rsl_rl's learn() sets train
    # mode only once, before its loop: switch back so training goes on in train mode.
    runner.alg.train_mode()
    return records


