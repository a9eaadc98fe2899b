"""Train an mjlab velocity task with a DEIMOS command: mjlab's ``scripts/train.py``, single device.

The same steps as mjlab's ``run_train``: the task's registered env and PPO configs, the seed in
both, ``ManagerBasedRlEnv`` on the device, ``RslRlVecEnvWrapper``, the task's runner class,
``params/env.yaml`` and ``params/agent.yaml`` in the run directory, ``learn(max_iterations,
init_at_random_ep_len=True)``. The differences: the velocity command is a
:class:`DeimosVelocityCommand` (its ``commands_vel`` curriculum removed), the runner is the
task's runner with :class:`DirectorRunnerMixin`, the default logger is TensorBoard (mjlab's is
W&B), and there is no multi-GPU launch, video or W&B checkpoint download.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import torch

from deimos.goals.samplers.base import require
from deimos.integrations.mjlab.command import DeimosVelocityCommandCfg, use_deimos_command
from deimos.integrations.velocity_goals import goal_period_steps

__all__ = ["TrainPlan", "check_task", "prepare_training", "run_training", "train",
           "velocity_tasks"]


def _registry() -> Any:
    import mjlab.tasks  # noqa: F401  (importing it registers the tasks)
    from mjlab.tasks import registry

    return registry


def velocity_tasks(command_name: str = "twist") -> list[str]:
    """Registered mjlab tasks whose ``command_name`` command is a ``UniformVelocityCommand``."""
    from mjlab.tasks.velocity.mdp.velocity_command import UniformVelocityCommandCfg

    registry = _registry()
    return [t for t in registry.list_tasks()
            if isinstance(registry.load_env_cfg(t).commands.get(command_name),
                          UniformVelocityCommandCfg)]


def check_task(task_id: str, command_name: str = "twist") -> None:
    """Raise ``ValueError`` unless ``task_id`` is a registered task with a velocity command."""
    registry = _registry()
    known = velocity_tasks(command_name)
    if task_id in known:
        return
    why = ("has no velocity command " + repr(command_name) if task_id in registry.list_tasks()
           else "is not a registered mjlab task")
    raise ValueError(f"task {task_id!r} {why}; tasks with a velocity command: "
                     f"{', '.join(known)}")


@dataclass
class TrainPlan:
    """What :func:`prepare_training` checked and :func:`run_training` runs."""

    task_id: str
    env_cfg: Any
    agent_cfg: Any
    device: str
    log_dir: Path
    sampler: str
    resume: str | None = None


def prepare_training(task_id: str, *, sampler: str = "deimos",
                     sampler_args: Mapping[str, Any] | None = None, goal_period: float = 10.0,
                     ranges: Mapping[str, tuple[float, float]] | None = None,
                     num_envs: int | None = None, max_iterations: int | None = None,
                     num_steps_per_env: int | None = None, seed: int | None = None,
                     device: str | None = None, log_root: str | Path = "logs/rsl_rl",
                     run_name: str | None = None, logger: str = "tensorboard",
                     state_group: str = "actor", command_name: str = "twist",
                     resume: str | Path | None = None) -> TrainPlan:
    """Check the arguments of :func:`train` and build the configs; nothing is written yet.

    Raises:
        ValueError: For an unknown task, sampler or hyper-parameter, or a bad value.

    """
    require(logger in ("tensorboard", "wandb"),
            f"logger={logger!r} must be 'tensorboard' or 'wandb'")
    for name, value in (("num_envs", num_envs), ("max_iterations", max_iterations),
                        ("num_steps_per_env", num_steps_per_env)):
        require(value is None or (isinstance(value, int) and not isinstance(value, bool)
                                  and value >= 1), f"{name}={value!r} must be an int >= 1")
    require(resume is None or Path(resume).is_file(), f"resume={str(resume)!r} is not a file")
    # The command config checks the sampler, its hyper-parameters and the ranges at once,
    # before the (slow) task import.
    command_kwargs: dict[str, Any] = {
        "sampler": sampler, "sampler_args": dict(sampler_args or {}), "goal_period": goal_period,
        "state_group": state_group}
    if ranges is not None:
        try:
            command_kwargs["ranges"] = DeimosVelocityCommandCfg.Ranges(
                **{k: tuple(v) for k, v in ranges.items()})
        except TypeError:
            raise ValueError(f"ranges={dict(ranges)} may only name lin_vel_x, lin_vel_y, "
                             "ang_vel_z") from None
    DeimosVelocityCommandCfg(**command_kwargs)
    check_task(task_id, command_name)

    registry = _registry()
    env_cfg = registry.load_env_cfg(task_id)
    agent_cfg = registry.load_rl_cfg(task_id)
    if seed is not None:
        agent_cfg.seed = seed
    env_cfg.seed = agent_cfg.seed
    goal_period_steps(goal_period, env_cfg.sim.mujoco.timestep * env_cfg.decimation)
    if num_envs is not None:
        env_cfg.scene.num_envs = num_envs
    if max_iterations is not None:
        agent_cfg.max_iterations = max_iterations
    if num_steps_per_env is not None:
        agent_cfg.num_steps_per_env = num_steps_per_env
    agent_cfg.logger = logger
    agent_cfg.run_name = run_name or f"{sampler}-seed{agent_cfg.seed}"
    use_deimos_command(env_cfg, command_name, seed=agent_cfg.seed, **command_kwargs)
    device = device or ("cuda:0" if torch.cuda.is_available() else "cpu")
    log_dir = (Path(log_root) / agent_cfg.experiment_name).resolve() / (
        datetime.now().strftime("%Y-%m-%d_%H-%M-%S") + f"_{agent_cfg.run_name}")
    return TrainPlan(task_id, env_cfg, agent_cfg, device, log_dir, sampler,
                     None if resume is None else str(resume))


def run_training(plan: TrainPlan) -> Any:
    """Build the env and runner of ``plan`` and train; returns the runner after ``learn``."""
    from mjlab.envs import ManagerBasedRlEnv
    from mjlab.rl import MjlabOnPolicyRunner, RslRlVecEnvWrapper
    from mjlab.utils.os import dump_yaml
    from mjlab.utils.torch import configure_torch_backends

    from deimos.integrations.mjlab.runner import with_director

    env_cfg, agent_cfg, device = plan.env_cfg, plan.agent_cfg, plan.device
    configure_torch_backends()
    print(f"[deimos] training {plan.task_id} with sampler={plan.sampler} on {device}, "
          f"{env_cfg.scene.num_envs} envs, logs in {plan.log_dir}")
    env = ManagerBasedRlEnv(cfg=env_cfg, device=device)
    wrapped = RslRlVecEnvWrapper(env, clip_actions=agent_cfg.clip_actions)
    agent_dict = asdict(agent_cfg)
    dump_yaml(plan.log_dir / "params" / "env.yaml", asdict(env_cfg))
    dump_yaml(plan.log_dir / "params" / "agent.yaml", agent_dict)
    runner_cls = with_director(_registry().load_runner_cls(plan.task_id) or MjlabOnPolicyRunner)
    runner = runner_cls(wrapped, agent_dict, str(plan.log_dir), device)
    runner.add_git_repo_to_log(__file__)
    if plan.resume is not None:
        print(f"[deimos] resuming from {plan.resume}")
        runner.load(plan.resume)
    try:
        runner.learn(num_learning_iterations=agent_cfg.max_iterations,
                     init_at_random_ep_len=True)
    finally:
        wrapped.close()
    return runner


def train(task_id: str, **kwargs: Any) -> Any:
    """Train ``task_id`` with DEIMOS goals; returns the runner after ``learn``.

    Args:
        task_id: A registered mjlab task with a velocity command, e.g.
            ``Mjlab-Velocity-Rough-Unitree-Go1`` (see :func:`velocity_tasks`).
        **kwargs: ``sampler`` (``deimos``, ``uniform``, ...), ``sampler_args`` (its
            hyper-parameters), ``goal_period`` (``T`` in seconds, default 10), ``ranges``
            (physical range per goal dimension ``lin_vel_x``, ``lin_vel_y``, ``ang_vel_z``;
            default ±1 m/s, ±1 rad/s), ``num_envs`` (default: the task's, 1 in mjlab's
            registry; its train script's users pass e.g. 4096), ``max_iterations``,
            ``num_steps_per_env`` (default: the task's), ``seed`` (env, PPO and sampler;
            default: the task's PPO seed), ``device`` (default ``cuda:0`` if torch sees a GPU,
            else ``cpu``: MuJoCo Warp then runs its CPU kernels), ``log_root`` (runs go to
            ``log_root/<experiment>/<time>_<run_name>``), ``run_name`` (default
            ``<sampler>-seed<seed>``), ``logger`` (``tensorboard`` or ``wandb``),
            ``state_group`` (the observation group that is ``s_t``), ``command_name`` (the
            velocity command to replace, ``twist``), ``resume`` (a ``model_<it>.pt`` to
            continue from, the director's state included): see :func:`prepare_training`.

    Raises:
        ValueError: For an unknown task, sampler or hyper-parameter, or a bad value, before
            anything is built.

    """
    return run_training(prepare_training(task_id, **kwargs))
