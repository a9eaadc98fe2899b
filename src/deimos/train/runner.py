"""rsl_rl's OnPolicyRunner extended for a director: it learns once per PPO iteration.

rsl_rl's learning loop has no per-iteration callback, but it builds its algorithm from a class
name, so :class:`DirectedPPO` (PPO with a hook after ``update``) is the extension point:
:class:`DeimosRunner` names it, trains the env's director in the hook, writes its statistics
to rsl_rl's log writer under their own names, and hands ``(iteration, losses, statistics)`` to
its ``on_iteration`` callbacks. Checkpoints carry the env's state (director, curriculum, RNG)
and torch's RNG beside rsl_rl's own, and are written atomically into ``checkpoint_dir``.
"""

from __future__ import annotations

import contextlib
import copy
import io
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
from rsl_rl.algorithms import PPO
from rsl_rl.runners import OnPolicyRunner

from deimos.atomic import write_atomic

__all__ = ["CHECKPOINT_FORMAT", "DeimosRunner", "DirectedPPO", "resume_state_problem"]

CHECKPOINT_FORMAT = 1
"""Format of the state a training checkpoint carries beside rsl_rl's (``infos``). Checkpoints
without the key, written before it existed, are format 1: the same keys."""

RESUME_KEYS = ("director", "terrain_levels", "env_rng", "torch_rng")
"""What a checkpoint's ``infos`` must hold for a run to continue from it."""


def resume_state_problem(infos: dict[str, Any]) -> str | None:
    """Why a checkpoint's ``infos`` cannot continue a run, or ``None`` if it can."""
    fmt = infos.get("checkpoint_format", 1)
    if type(fmt) is not int or fmt < 1:
        return f"its checkpoint_format is {fmt!r}, not a format number (1, 2, ...)"
    if fmt > CHECKPOINT_FORMAT:
        return (f"its checkpoint_format is {fmt!r}, newer than this deimos-rl reads "
                f"(format {CHECKPOINT_FORMAT}); upgrade deimos-rl to resume it")
    missing = [k for k in RESUME_KEYS if k not in infos]
    if missing:
        return (f"it has no {', '.join(missing)} (it is not a deimos-rl training checkpoint, "
                "or was written by something else); `deimos play` and `load_policy` can still "
                "read its policy")
    return None

IterationCallback = Callable[[int, dict[str, float], dict[str, float]], None]


class DirectedPPO(PPO):
    """rsl_rl's PPO, calling ``after_update(losses)`` after each update (once per iteration)."""

    after_update: Callable[[dict[str, float]], None] | None = None

    def update(self) -> dict[str, float]:
        """PPO's update, then the hook; returns PPO's losses."""
        losses = super().update()
        if self.after_update is not None:
            self.after_update(losses)
        return losses


class DeimosRunner(OnPolicyRunner):
    """An OnPolicyRunner for a :class:`~deimos.tasks.env.GoalTrackingEnv`.

    Args:
        env: The env; its ``update_director()`` runs after every PPO update.
        train_cfg: rsl_rl's runner configuration (``PPOConfig.runner_config``); its algorithm
            must be PPO, which this runner replaces by :class:`DirectedPPO`.
        log_dir: rsl_rl's TensorBoard directory (None: no logging and no checkpoints).
        checkpoint_dir: Where checkpoints go (default: ``log_dir``).
        device: Torch device of the networks.
        quiet: Drop rsl_rl's per-iteration console block (the TensorBoard logs stay).

    Attributes:
        on_iteration: Called with ``(iteration, losses, statistics)`` after each update.

    """

    def __init__(self, env: Any, train_cfg: dict, log_dir: str | Path | None = None, *,
                 checkpoint_dir: str | Path | None = None, device: str = "cpu",
                 quiet: bool = True) -> None:
        cfg = copy.deepcopy(train_cfg)
        name = cfg["algorithm"].get("class_name")
        if name not in ("PPO", PPO):
            raise ValueError(f"DeimosRunner trains with PPO; the config names {name!r}")
        cfg["algorithm"]["class_name"] = DirectedPPO
        self.quiet = quiet
        with self._console():  # rsl_rl prints both networks
            super().__init__(env, cfg, None if log_dir is None else str(log_dir), device)
        self.checkpoint_dir = Path(checkpoint_dir if checkpoint_dir is not None
                                   else log_dir or ".")
        self.on_iteration: list[IterationCallback] = []
        self._next_iteration = 0
        self.alg.after_update = self._after_update

    def _console(self) -> contextlib.AbstractContextManager:
        return contextlib.redirect_stdout(io.StringIO()) if self.quiet else contextlib.nullcontext()

    def learn(self, num_learning_iterations: int, init_at_random_ep_len: bool = False) -> None:
        """rsl_rl's loop for ``num_learning_iterations`` more iterations."""
        self._next_iteration = self.current_learning_iteration
        with self._console():
            super().learn(num_learning_iterations, init_at_random_ep_len)

    def _after_update(self, losses: dict[str, float]) -> None:
        stats = self.env.update_director()
        it = self._next_iteration
        self._next_iteration += 1
        writer = self.logger.writer
        if writer is not None:
            for key, value in stats.items():
                writer.add_scalar(key, value, it)
        for callback in self.on_iteration:
            callback(it, losses, stats)

    def save(self, path: str, infos: dict | None = None) -> None:
        """rsl_rl's checkpoint plus the env's and torch's state, atomically in checkpoint_dir."""
        state = {"checkpoint_format": CHECKPOINT_FORMAT, **self.env.state_dict(),
                 "torch_rng": torch.get_rng_state(), **(infos or {})}
        target = self.checkpoint_dir / Path(path).name
        target.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(target, lambda p: super(DeimosRunner, self).save(str(p), infos=state))

    def load(self, path: str, load_cfg: dict | None = None, strict: bool = True,
             map_location: str | None = None) -> dict | None:
        """rsl_rl's load, then the env's state and torch's RNG (the envs respawn).

        Raises:
            ValueError: For a checkpoint that is no training checkpoint of this package (no env
                state to continue from) or is of a newer format than this code knows, naming
                what is missing or the format.

        """
        infos = super().load(path, load_cfg, strict, map_location)
        problem = resume_state_problem(infos or {})
        if problem:
            raise ValueError(f"checkpoint {path} cannot be resumed: {problem}")
        torch.set_rng_state(infos["torch_rng"])
        self.env.load_state_dict(infos)
        return infos
