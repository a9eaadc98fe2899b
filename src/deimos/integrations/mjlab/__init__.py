"""DEIMOS for mjlab's velocity tasks: a command term whose goals a Director picks, and its runner.

- :class:`DeimosVelocityCommandCfg` / :class:`DeimosVelocityCommand`: a drop-in replacement of
  mjlab's ``UniformVelocityCommand``; :func:`use_deimos_command` swaps it into a task's config.
- :class:`DeimosOnPolicyRunner` (and :func:`with_director` for any runner class): mjlab's
  runner with the director's ``update()`` once per PPO iteration and its statistics logged.
- :func:`train` and ``python -m deimos.integrations.mjlab train TASK``: mjlab's train script
  with a DEIMOS command.

Needs the ``mjlab`` extra, in a virtualenv of its own (mjlab pins mujoco 3.11, the ``tasks``
extra needs mujoco 4). See ``docs/mjlab.md``.
"""

try:  # a module of mjlab's, not just "mjlab": a directory named mjlab on sys.path (this repo's
    # tests/integrations/mjlab) imports as an empty namespace package
    import mjlab.managers.command_manager  # noqa: F401
except ModuleNotFoundError as exc:  # mjlab missing; other import errors propagate
    if not (exc.name or "").startswith("mjlab"):
        raise
    raise ImportError(
        'deimos.integrations.mjlab needs mjlab: pip install "deimos-rl[mjlab]" in a virtualenv '
        "of its own (mjlab pins mujoco 3.11; the tasks extra needs mujoco 4)") from None

from deimos.integrations.mjlab.command import (
    DeimosVelocityCommand,
    DeimosVelocityCommandCfg,
    deimos_terms,
    use_deimos_command,
)
from deimos.integrations.mjlab.runner import DeimosOnPolicyRunner, with_director
from deimos.integrations.mjlab.train import train, velocity_tasks

__all__ = [
    "DeimosOnPolicyRunner",
    "DeimosVelocityCommand",
    "DeimosVelocityCommandCfg",
    "deimos_terms",
    "train",
    "use_deimos_command",
    "velocity_tasks",
    "with_director",
]
