"""A run's checkpoints: finding them, loading them, and the policies they hold.

Checkpoints are rsl_rl's (``out/checkpoints/model_<iteration>.pt``) with the env's state added
by :class:`~deimos.train.runner.DeimosRunner`; a policy is read with the run's ``config.json``,
which names the task and the networks.
"""

from __future__ import annotations

import contextlib
import io
import json
import pickle
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import torch

from deimos.rundir import latest_checkpoint, list_checkpoints
from deimos.tasks import GoalTrackingEnv, make_env, run_settings
from deimos.train.ppo import PPOConfig

__all__ = [
    "IncompleteCheckpointError",
    "as_policy",
    "checkpoint_config",
    "initial_policy",
    "latest_checkpoint",
    "list_checkpoints",
    "load_newest",
    "load_policy",
]

T = TypeVar("T")


class IncompleteCheckpointError(ValueError):
    """A checkpoint file that is empty, cut short or corrupt (a resume skips it)."""


def load_policy(checkpoint: str | Path) -> Any:
    """The deterministic actor of a checkpoint, as ``obs (E, D) -> actions (E, A)``."""
    return as_policy(_checkpoint_runner(Path(checkpoint)).get_inference_policy())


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
    runner = _inference_runner(config["task"], ppo, config["seed"], run_settings(config))
    _load(runner, checkpoint)
    return runner


def read_checkpoint(checkpoint: Path, read: Callable[[], T] | None = None) -> T:
    """``read()`` (default: ``torch.load`` of ``checkpoint``), naming a cut-short file.

    Raises:
        IncompleteCheckpointError: For an empty, truncated or corrupt file, naming it.

    """
    if checkpoint.is_file() and checkpoint.stat().st_size == 0:
        raise IncompleteCheckpointError(f"checkpoint {checkpoint} is empty: not a complete "
                                        "checkpoint")
    if read is None:
        def read() -> Any:
            return torch.load(checkpoint, map_location="cpu", weights_only=False)
    try:
        return read()
    except (EOFError, pickle.UnpicklingError, OSError) as exc:  # OSError: a cut zip index
        raise IncompleteCheckpointError(f"checkpoint {checkpoint} is not a complete checkpoint "
                                        f"(cut short or corrupt: {type(exc).__name__})") from exc
    except RuntimeError as exc:
        if "PytorchStreamReader" in str(exc) or "zip archive" in str(exc):
            raise IncompleteCheckpointError(
                f"checkpoint {checkpoint} is not a complete checkpoint (cut short or corrupt: "
                "its zip archive does not read)") from exc
        raise


def _load(runner: Any, checkpoint: Path) -> Any:
    """``runner.load``, with a clear error for a cut-short checkpoint or one that does not fit.

    Raises:
        IncompleteCheckpointError: For an empty, truncated or corrupt file, naming it.
        ValueError: For networks of another task, observation layout or size.

    """
    try:
        return read_checkpoint(checkpoint, lambda: runner.load(str(checkpoint)))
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


def _set_aside(ckpt: Path, exc: BaseException) -> None:
    """Rename a checkpoint that does not load to ``<name>.corrupt``, saying why on stderr."""
    broken = ckpt.with_name(ckpt.name + ".corrupt")
    ckpt.rename(broken)
    print(f"resume: skipped {ckpt.name}, which does not load ({type(exc).__name__}: "
          f"{str(exc).splitlines()[0][:120] if str(exc) else ''}); kept as {broken.name}",
          file=sys.stderr)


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
    return as_policy(runner.get_inference_policy(), stochastic=stochastic)


def _inference_runner(task: str, ppo: PPOConfig, seed: int,
                      settings: dict[str, Any] | None = None) -> Any:
    """An rsl_rl runner on a 1-env task; its ``get_inference_policy()`` is in eval mode.

    ``settings`` are the task's (:func:`~deimos.tasks.run_settings` of a run; default v2's).
    """
    from rsl_rl.runners import OnPolicyRunner

    env = make_env(task, 1, terrain="flat", **(settings or {}))
    with contextlib.redirect_stdout(io.StringIO()):  # rsl_rl prints both networks
        return OnPolicyRunner(env, ppo.runner_config(1, seed), log_dir=None, device="cpu")


def as_policy(actor: Any, stochastic: bool = False) -> Any:
    """``obs (E, D) -> actions``: the actor's mean action (or a sample) on the observation."""
    def policy(obs: torch.Tensor) -> torch.Tensor:
        groups = GoalTrackingEnv.observation_groups(obs)
        return actor(groups, stochastic_output=True) if stochastic else actor(groups)
    return policy


def load_newest(runner: Any, out: Path) -> bool:
    """Load the newest checkpoint that loads; return whether one did.

    A checkpoint that fails to load (truncated, corrupt) is renamed ``<name>.corrupt`` and named,
    and the next older one is tried.
    """
    while (ckpt := latest_checkpoint(out)) is not None:
        try:
            _load(runner, ckpt)
            return True
        except IncompleteCheckpointError as exc:
            _set_aside(ckpt, exc.__cause__ or exc)
        except ValueError:
            # Refused whole (another task or network, no env state, a newer format): an older
            # checkpoint of the same run would be refused alike.
            raise
        except Exception as exc:  # torch.load raises several kinds on a broken file
            _set_aside(ckpt, exc)
    print(f"resume: no checkpoint in {out / 'checkpoints'}; starting a new run from iteration 0",
          file=sys.stderr)
    return False
