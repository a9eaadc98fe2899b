"""``deimos train``: PPO with a Director choosing the training goals, in one run directory.

A :class:`~deimos.train.runner.DeimosRunner` (rsl_rl's OnPolicyRunner, extended) trains the
director once per PPO iteration and writes checkpoints with the env's state; ``resume``
continues from the newest one that loads. After each iteration a row goes to
``progress.csv``, and at the iterations of :attr:`TrainConfig.eval_iterations` the policy runs
the evaluation protocol on separate env instances, one line per cell in ``eval.jsonl``.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import torch

from deimos.atomic import write_text_atomic
from deimos.provenance import code_version
from deimos.rundir import RunLock, check_resume, truncate_logs
from deimos.tasks import GoalTrackingEnv, make_env
from deimos.tasks.config import CPU_REWARD_SCALES
from deimos.train.config import EvalConfig, TrainConfig
from deimos.train.evaluate import evaluate
from deimos.train.export import export_policy
from deimos.train.ppo import PPOConfig

__all__ = ["TrainConfig", "checkpoint_config", "export_policy", "initial_policy",
           "latest_checkpoint",
           "list_checkpoints", "load_policy", "train"]

_CKPT = re.compile(r"model_(\d+)\.pt$")


def list_checkpoints(out: str | Path) -> list[Path]:
    """Every ``out/checkpoints/model_<i>.pt``, by iteration."""
    folder = Path(out) / "checkpoints"
    found = [(int(m.group(1)), p) for p in folder.glob("model_*.pt")
             if (m := _CKPT.search(p.name))]
    return [p for _, p in sorted(found)]


def latest_checkpoint(out: str | Path) -> Path | None:
    """The checkpoint with the highest iteration in ``out/checkpoints``, if any."""
    found = list_checkpoints(out)
    return found[-1] if found else None


def load_policy(checkpoint: str | Path) -> Any:
    """The deterministic actor of a checkpoint, as ``obs (E, D) -> actions (E, A)``."""
    return _as_policy(_checkpoint_runner(Path(checkpoint)).get_inference_policy())


def checkpoint_config(checkpoint: str | Path) -> dict[str, Any]:
    """The ``config.json`` of the run a checkpoint belongs to (``<run>/checkpoints/model_i.pt``).

    Raises:
        ValueError: Naming the missing checkpoint or config.json.

    """
    checkpoint = Path(checkpoint)
    if not checkpoint.is_file():
        raise ValueError(f"checkpoint {checkpoint} does not exist")
    path = checkpoint.parent.parent / "config.json"
    if not path.is_file():
        raise ValueError(f"{path} is missing: a checkpoint is read with its run's config.json")
    return json.loads(path.read_text())


def _checkpoint_runner(checkpoint: Path) -> Any:
    """An inference runner holding a checkpoint (its run's config.json gives task and PPO)."""
    config = checkpoint_config(checkpoint)
    ppo = PPOConfig(**{k: tuple(v) if isinstance(v, list) else v
                       for k, v in config["ppo"].items()})
    runner = _inference_runner(config["task"], ppo, config["seed"])
    _load(runner, checkpoint)
    return runner


def _load(runner: Any, checkpoint: Path) -> Any:
    """``runner.load``, with a clear error for a checkpoint whose networks do not fit the task."""
    try:
        return runner.load(str(checkpoint))
    except RuntimeError as exc:
        if "size mismatch" not in str(exc):
            raise
        saved = _actor_shape(torch.load(checkpoint, map_location="cpu", weights_only=False))
        here = _actor_shape({"actor_state_dict": runner.alg.get_policy().state_dict()})
        names = ("observation values", "actions", "hidden layers")
        differ = "; ".join(f"{n}: {a} in the checkpoint, {b} here"
                           for n, a, b in zip(names, saved, here, strict=True) if a != b)
        raise ValueError(
            f"checkpoint {checkpoint} does not fit the {runner.env.cfg.task!r} task and "
            f"network it is loaded into ({differ}): it comes from another task, observation "
            "layout or network size") from exc


def _actor_shape(checkpoint: dict) -> tuple[int, int, tuple[int, ...]]:
    """(observation size, action count, hidden widths) of a checkpoint's actor MLP."""
    weights = [t for k, t in checkpoint["actor_state_dict"].items()
               if k.startswith("mlp.") and k.endswith(".weight")]
    return (int(weights[0].shape[1]), int(weights[-1].shape[0]),
            tuple(int(w.shape[0]) for w in weights[:-1]))


def initial_policy(task: str, seed: int = 0, ppo: PPOConfig | None = None, *,
                   stochastic: bool = False) -> Any:
    """A freshly initialised actor (``ppo``'s networks, seeded by ``seed``).

    The "untrained policy" that learning checks compare a trained one against. Its mean action
    (``stochastic=False``) is small, so the robot mostly stands; ``stochastic=True`` samples
    from the initial action distribution (std ``ppo.init_noise_std``), i.e. how PPO's first
    rollouts behave.
    """
    torch.manual_seed(seed)
    runner = _inference_runner(task, ppo or PPOConfig(), seed)
    return _as_policy(runner.get_inference_policy(), stochastic=stochastic)


def _inference_runner(task: str, ppo: PPOConfig, seed: int) -> Any:
    """An rsl_rl runner on a 1-env task; its ``get_inference_policy()`` is in eval mode."""
    from rsl_rl.runners import OnPolicyRunner

    env = make_env(task, 1, terrain="flat")
    with contextlib.redirect_stdout(io.StringIO()):  # rsl_rl prints both networks
        return OnPolicyRunner(env, ppo.runner_config(1, seed), log_dir=None, device="cpu")


def _as_policy(actor: Any, stochastic: bool = False) -> Any:
    """``obs (E, D) -> actions``: the actor's mean action (or a sample) on the observation."""
    def policy(obs: torch.Tensor) -> torch.Tensor:
        groups = GoalTrackingEnv.observation_groups(obs)
        return actor(groups, stochastic_output=True) if stochastic else actor(groups)
    return policy


def train(cfg: TrainConfig) -> Path:
    """Train one run; return its directory. Re-running with ``resume`` continues it.

    The directory is locked while the run works in it. A resume must ask for the run the
    directory holds (else nothing is written and the differing fields are named); it continues
    from the newest checkpoint that loads, and the logs are cut back to that iteration.
    """
    if not cfg.out:
        cfg = replace(cfg, out=f"runs/{cfg.task}-{cfg.sampler}-s{cfg.seed}")
    out = Path(cfg.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"cannot create the run directory {out}: {exc.strerror}") from None
    with RunLock(out):
        return _train_locked(cfg, out)


def _train_locked(cfg: TrainConfig, out: Path) -> Path:
    from deimos.train.runner import DeimosRunner  # imported here: the CLI's help stays fast

    config = {**asdict(cfg), "code": code_version()}
    _check_directory(cfg, out, config)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    env = make_env(cfg.task, cfg.num_envs, sampler=cfg.sampler, sampler_kwargs=cfg.sampler_kwargs,
                   terrain="curriculum", goal_period=cfg.goal_period, seed=cfg.seed,
                   reward_scales={**CPU_REWARD_SCALES, **cfg.reward_scales},
                   nthread=cfg.threads)
    runner = DeimosRunner(env, cfg.ppo.runner_config(cfg.checkpoint_every, cfg.seed),
                          out / "tb", checkpoint_dir=out / "checkpoints")
    start = 0
    if cfg.resume:
        if _load_newest(runner, out):  # the runner restores the env's state from it
            start = runner.current_learning_iteration + 1
            runner.current_learning_iteration = start
        truncate_logs(out, start - 1)
    (out / "checkpoints").mkdir(exist_ok=True)
    write_text_atomic(out / "config.json", json.dumps(config, indent=2, default=str))
    remaining = cfg.iterations - start
    if remaining > 0:
        _learn(runner, env, cfg, out, start, remaining)
    if cfg.final_eval_factor and not (out / "final_eval.jsonl").exists():
        final = replace(cfg.eval, env_steps=cfg.eval.env_steps * cfg.final_eval_factor)
        write_text_atomic(out / "final_eval.jsonl",
                          _evaluate(runner, cfg, cfg.iterations - 1, final))
    return out


def _learn(runner: Any, env: GoalTrackingEnv, cfg: TrainConfig, out: Path, start: int,
           remaining: int) -> None:
    """Run rsl_rl's loop with the progress log, the evaluations and the progress bar."""
    bar = _Progress(cfg, start) if cfg.progress else None
    evaluations = set(cfg.eval_iterations)
    columns = env.statistic_names()

    def after_iteration(it: int, losses: dict[str, float], stats: dict[str, float]) -> None:
        _append_progress(out / "progress.csv", it, losses, stats, columns)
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


def _check_directory(cfg: TrainConfig, out: Path, config: dict[str, Any]) -> None:
    """Refuse a fresh run over an existing one, or a resume of another run, writing nothing.

    "Another run" is one whose settings differ from ``config.json`` (see ``check_resume``).
    """
    saved_path = out / "config.json"
    if not cfg.resume:
        if (out / "progress.csv").exists() or latest_checkpoint(out) is not None:
            raise ValueError(f"{out} already holds a run: pass --resume to continue it, or "
                             "choose another --out")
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


def _load_newest(runner: Any, out: Path) -> bool:
    """Load the newest checkpoint that loads; return whether one did.

    A checkpoint that fails to load (truncated, corrupt) is renamed ``<name>.corrupt`` and named,
    and the next older one is tried.
    """
    while (ckpt := latest_checkpoint(out)) is not None:
        try:
            _load(runner, ckpt)
            return True
        except ValueError:
            raise  # a whole checkpoint that does not fit this task: no older one will
        except Exception as exc:  # torch.load raises several kinds on a broken file
            broken = ckpt.with_name(ckpt.name + ".corrupt")
            ckpt.rename(broken)
            print(f"resume: skipped {ckpt.name}, which does not load ({type(exc).__name__}: "
                  f"{str(exc).splitlines()[0][:120]}); kept as {broken.name}", file=sys.stderr)
    print(f"resume: no checkpoint in {out / 'checkpoints'}; starting a new run from iteration 0",
          file=sys.stderr)
    return False


def _append_progress(path: Path, it: int, losses: dict, stats: dict,
                     columns: tuple[str, ...]) -> None:
    """One CSV row per iteration with a fixed header (empty where a value is absent).

    The header is PPO's losses and ``columns``, every statistic the env's director can report.
    """
    values = {"iteration": it, "time": time.time(), **losses, **stats}
    if path.exists():
        with path.open() as f:
            header = f.readline().strip().split(",")
    else:
        header = ["iteration", "time", *sorted(losses), *columns]
        path.write_text(",".join(header) + "\n")
    with path.open("a") as f:
        f.write(",".join("" if values.get(k) is None else f"{values[k]}" for k in header) + "\n")


def _evaluate(runner: Any, cfg: TrainConfig, it: int, eval_cfg: EvalConfig) -> str:
    """Run the protocol on the current policy; return one JSON line per cell."""
    records = evaluate(_as_policy(runner.get_inference_policy()), cfg.task, eval_cfg,
                       nthread=cfg.threads)
    # get_inference_policy put PPO's networks in eval mode, and rsl_rl's learn() sets train
    # mode only once, before its loop: switch back so training goes on in train mode.
    runner.alg.train_mode()
    return "".join(json.dumps({"iteration": it, **rec}) + "\n" for rec in records)


class _Progress:
    def __init__(self, cfg: TrainConfig, start: int) -> None:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )
        self.per_it = cfg.num_envs * cfg.ppo.num_steps_per_env
        self.t0, self.start = time.time(), start
        from rich.console import Console

        # On standard error: rsl_rl's console output (standard output) is dropped meanwhile.
        self.bar = Progress(TextColumn(f"{cfg.task} {cfg.sampler} seed {cfg.seed}"), BarColumn(),
                            MofNCompleteColumn(), TextColumn("{task.fields[rate]}"),
                            TimeElapsedColumn(), TimeRemainingColumn(),
                            console=Console(stderr=True))
        self.task = self.bar.add_task("train", total=cfg.iterations, completed=start, rate="")
        self.bar.start()

    def advance(self, done: int) -> None:
        rate = (done - self.start) * self.per_it / max(time.time() - self.t0, 1e-9)
        self.bar.update(self.task, completed=done, rate=f"{rate:,.0f} steps/s")

    def close(self) -> None:
        self.bar.stop()
