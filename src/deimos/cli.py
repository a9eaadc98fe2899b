"""The ``deimos`` command line."""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Annotated, Any, Union

import tyro
from rich.console import Console
from rich.table import Table

from deimos.cli_types import Cells, Seeds
from deimos.demo import SelectorDemoArgs
from deimos.extras import missing_task_modules
from deimos.goals.samplers.registry import SAMPLERS, hyperparameters
from deimos.rundir import RunLockedError
from deimos.signals import handling
from deimos.study.grid.config import StudyConfig
from deimos.train.config import TrainConfig
from deimos.train.export import ExportArgs
from deimos.viz.config import FearMapArgs, PlayConfig

__all__ = ["DemoArgs", "main"]


def selector_demo(args: SelectorDemoArgs, console: Console | None = None) -> None:
    """Run the selector demo and print its table."""
    from deimos.demo import print_selector_demo, sampler_names

    try:
        names = sampler_names(args.samplers)
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    print_selector_demo(args, names, console or Console())


@dataclass(frozen=True)
class DemoArgs:
    """The first thing to run: a small study and its report (11-22 minutes on 2 cores).

    uniform vs deimos, 2 seeds, quad-arm.
    """

    out: str = "runs/demo"
    """Where the study and its report go."""
    steps: float = 5e5
    """Env-steps per run (the paper trains 8 M per run; this shows the pipeline, not the
    final result)."""
    num_envs: int = 512
    seeds: Seeds = (0, 1)
    """Seeds: a range 0-29, a list 0,3,7 or both."""


def demo(args: DemoArgs) -> None:
    """Run the demo study, write its report, and say where it is."""
    from deimos.study import run_study
    from deimos.study.report import write_report
    from deimos.train import EvalConfig

    console = Console()
    run = TrainConfig(task="quad-arm", steps=int(args.steps), num_envs=args.num_envs,
                      checkpoint_every=10, eval_every=5, eval_tail=14, progress=False,
                      eval=EvalConfig(goal_periods=(2.0, 10.0), terrains=("medium",),
                                      env_steps=8 * 600, num_envs=8))
    cfg = StudyConfig(samplers=("uniform", "deimos"), seeds=args.seeds, out=args.out, train=run)
    seeds = ", ".join(map(str, args.seeds))
    console.print("[bold]deimos demo[/]: PPO on quad-arm, goals chosen by uniform and by DEIMOS, "
                  f"seeds {seeds}, {int(args.steps):,} env-steps each, evaluated every 5 "
                  "iterations and at 14 points before the end, on medium terrain at T = 2 and "
                  f"10 s. Output: {args.out}")
    run_study(cfg, report=console.print)
    path = write_report(args.out)
    console.print(f"[bold green]done[/]: report at [bold]{path}[/] (tables, IQM, figures); "
                  f"TensorBoard: tensorboard --logdir {args.out}")


def _check_reward_scales(cfg: TrainConfig) -> None:
    """Refuse unknown reward terms and non-finite scales before a run directory exists."""
    from deimos.tasks.rewards import reward_scale_problems

    problems = reward_scale_problems(cfg.reward_scales)
    if problems:
        raise SystemExit(f"error: {'; '.join(problems)}")


def run_train(cfg: TrainConfig) -> None:
    """Train and say where the run lives."""
    from deimos.train import train

    _check_reward_scales(cfg)
    try:
        path = train(cfg)
    except (ValueError, RunLockedError) as exc:
        raise SystemExit(f"error: {exc}") from None
    written = [name for name in ("checkpoints/", "tb/", "progress.csv", "eval.jsonl",
                                 "final_eval.jsonl") if (path / name.rstrip("/")).exists()]
    Console().print(f"run written to [bold]{path}[/] ({', '.join(written)})")


@dataclass(frozen=True)
class EvalArgs:
    """Evaluate a saved policy with the paper's protocol and print the table."""

    checkpoint: str
    """A model_<it>.pt inside a run's checkpoints/ folder."""
    cells: Cells = ()
    """Cells as terrain:T pairs, e.g. "medium:2,hard:0.5"; default easy/medium/hard x
    0.5/2/10 s."""
    env_steps: int = 64_000
    """Env-steps per cell (spread over num_envs envs; each must run longer than T)."""
    num_envs: int = 64


def run_eval(args: EvalArgs, console: Console | None = None) -> list[dict]:
    """Load the checkpoint's policy, run the protocol, print a table."""
    from pathlib import Path

    from deimos.tasks import run_settings
    from deimos.train.checkpoints import checkpoint_config, load_policy
    from deimos.train.evaluate import EvalConfig, evaluate, evaluation_table

    console = console or Console()
    ckpt = Path(args.checkpoint)
    cells = list(args.cells) or None
    try:
        eval_cfg = EvalConfig(env_steps=args.env_steps, num_envs=args.num_envs)
        config = checkpoint_config(ckpt)
        records = evaluate(load_policy(ckpt), config["task"], eval_cfg, cells,
                           env_settings=run_settings(config))
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    console.print(evaluation_table(
        records, f"{config['task']} {config['sampler']} seed {config['seed']}: {ckpt.name}"))
    return records


def run_study_cli(cfg: StudyConfig) -> None:
    """Run the study and print where it is."""
    from deimos.study import run_study

    _check_reward_scales(cfg.train)
    try:
        result = run_study(cfg)
    except (ValueError, RunLockedError) as exc:
        raise SystemExit(f"error: {exc}") from None
    if result["failed"]:
        names = ", ".join(f"{s} seed {k}" for s, k in result["failed"])
        Console(stderr=True).print(f"[red]{len(result['failed'])} run(s) failed[/] ({names}): "
                                   f"see {cfg.out}/failures.jsonl")
        raise SystemExit(1)


@dataclass(frozen=True)
class ReportArgs:
    """Aggregate a study as in the paper and write report.md, CSV tables and PNG figures."""

    study_dir: tyro.conf.Positional[str]
    """The study's directory (as given to `deimos study --out`)."""
    reference: str = "deimos"
    """The method whose probability of improvement over each other method is reported."""
    min_points: int = 0
    """Leave a run out of a cell where its evaluation series has fewer points (the paper's
    aggregation reads 14)."""
    readme: str | None = None
    """Also rewrite this file's Results block, the lines from `<!-- results: begin` to
    `<!-- results: end -->`, with the paper's quad-arm claims judged on the new tables."""
    beside: str | None = None
    """With --readme: an earlier version of the study (e.g. results/v1/quad-arm), whose main
    cell the README block shows beside this study's."""


def run_report(args: ReportArgs) -> None:
    """Write the report and say where it is."""
    from deimos.study.report import write_report

    console = Console()
    try:
        path = write_report(args.study_dir, reference=args.reference,
                            min_points=args.min_points, readme=args.readme,
                            beside=args.beside)
        console.print(f"report written to [bold]{path}[/]")
        if args.readme is not None:
            console.print(f"Results block rewritten in [bold]{args.readme}[/]")
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None


def run_export(args: ExportArgs) -> None:
    """Export and say what the files take and give."""
    from pathlib import Path

    from deimos.train.export import FORMATS, export_bundle

    ckpt, out = Path(args.checkpoint), Path(args.out)
    if args.format not in FORMATS:
        raise SystemExit(f"error: unknown --format {args.format!r} (known: {', '.join(FORMATS)})")
    if out.suffix in (".pt", ".onnx", ".json"):
        raise SystemExit(f"error: --out {out} is a folder: {FORMATS[args.format]} and "
                         "policy.json are written into it")
    try:
        policy, info = export_bundle(ckpt, out, args.format)
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    Console().print(f"policy written to [bold]{policy}[/] ({policy.stat().st_size / 1e6:.2f} MB; "
                    "it maps the policy observation (E, D) to the mean action) and what it "
                    f"expects to [bold]{info}[/]")


def run_play(args: PlayConfig) -> None:
    """Render the video and say what it shows."""
    if args.sampler not in SAMPLERS:
        raise SystemExit(f"error: unknown --sampler {args.sampler!r} (known: "
                         f"{', '.join(SAMPLERS)})")
    try:
        from deimos.viz.play import render_video

        result = render_video(args)
    except (ModuleNotFoundError, ValueError) as exc:
        raise SystemExit(f"error: {exc}") from None
    console = Console()
    for note in result.notes:
        console.print(f"note: {note}")
    console.print(f"video written to [bold]{result.path}[/]: {result.frames} frames at "
                  f"{args.width}x{args.height}, {result.crashes} crash(es) of the followed robot "
                  f"({result.crashes_all} of all {args.num_envs}), {result.goal_changes} goal "
                  f"change(s); rendering ran at {result.render_fps:.1f} frames/s")


def run_fear_map(args: FearMapArgs) -> None:
    """Write the fear-map figure and say where it is."""
    from deimos.viz.fearmap import FearMapConfig, write_fear_maps

    dims = tuple(d.strip() for d in args.dims.split(","))
    if len(dims) != 2:
        raise SystemExit(f"error: --dims {args.dims!r}: name two goal dims, e.g. vx,vy")
    try:
        path = write_fear_maps(FearMapConfig(
            checkpoint=args.checkpoint, out=args.out, dims=dims,  # type: ignore[arg-type]
            resolution=args.resolution, max_checkpoints=args.max_checkpoints,
            terrain=args.terrain, rollout_seconds=args.rollout_seconds, seed=args.seed))
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    Console().print(f"fear map written to [bold]{path}[/]")


@dataclass(frozen=True)
class CollectArgs:
    """Copy a study's finished runs (small files, TorchScript policy) into a folder to commit.

    `deimos report` reads that folder as it reads the study.
    """

    study_dir: tyro.conf.Positional[str]
    """The study's directory (as given to `deimos study --out`)."""
    out: str = "results/quad-arm"
    """Where the runs go, as <out>/<method>/seed<k>/."""


def run_collect(args: CollectArgs) -> None:
    """Collect the finished runs and say how many."""
    from deimos.study.grid.collect import collect_results

    try:
        runs = collect_results(args.study_dir, args.out, report=Console().print)
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    Console().print(f"{len(runs)} run(s) collected into [bold]{args.out}[/]")


@dataclass(frozen=True)
class StatusArgs:
    """Show where each run of a study stands: finished, running or stopped, and time left."""

    study_dir: tyro.conf.Positional[str]
    """The study's directory (as given to `deimos study --out`)."""
    recent: int = 10
    """Logged iterations the pace (and so the time left) is measured over."""


def run_status_cli(args: StatusArgs, console: Console | None = None) -> None:
    """Print the study's runs as a table, then a count per state."""
    from deimos.study.grid.status import status_footer, status_table, study_status

    if args.recent < 2:
        raise SystemExit(f"error: --recent {args.recent}: the pace needs 2 iterations or more")
    try:
        runs = study_status(args.study_dir, args.recent)
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    if console is None:
        console = Console()
        if not console.is_terminal:  # a log file or a pipe: no need to squeeze into 80 columns
            console = Console(width=110)
    if not runs:
        console.print(f"no runs under {args.study_dir} (<method>/seed<k>/config.json)")
        return
    console.print(status_table(runs, args.study_dir, args.recent))
    for line in status_footer(runs):
        console.print(line)


@dataclass(frozen=True)
class SamplersArgs:
    """List the registered samplers and their hyper-parameters with defaults."""


def list_samplers(args: SamplersArgs, console: Console | None = None) -> None:
    """Print every sampler with its hyper-parameters."""
    console = console or Console()
    table = Table(title="Registered samplers (deimos.make_sampler(name, space, state_dim, ...))")
    table.add_column("name")
    table.add_column("class")
    table.add_column("hyper-parameters (default)")
    for name, cls in SAMPLERS.items():
        hp = ", ".join(f"{k}={p.default!r}" for k, p in hyperparameters(name).items())
        table.add_row(name, cls.__name__, hp or "-")
    console.print(table)


VERBS: dict[str, tuple[type, Callable[[Any], object], bool]] = {
    "demo": (DemoArgs, demo, True),
    "selector-demo": (SelectorDemoArgs, selector_demo, False),
    "train": (TrainConfig, run_train, True),
    "eval": (EvalArgs, run_eval, True),
    "study": (StudyConfig, run_study_cli, True),
    "report": (ReportArgs, run_report, True),
    "collect": (CollectArgs, run_collect, True),
    "status": (StatusArgs, run_status_cli, False),
    "export": (ExportArgs, run_export, True),
    "play": (PlayConfig, run_play, True),
    "fear-map": (FearMapArgs, run_fear_map, True),
    "samplers": (SamplersArgs, list_samplers, False),
}
"""Verb -> its arguments, the function that runs it, and whether it needs the ``tasks`` extra."""


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of the ``deimos`` command."""
    choices = tuple(Annotated[cls, tyro.conf.subcommand(name)]
                    for name, (cls, _, _) in VERBS.items())
    try:
        command = tyro.cli(Union[choices], args=argv, prog="deimos",  # noqa: UP007
                           description="DEIMOS: fear-driven training-goal selection for "
                                       "goal-conditioned RL.")
    except ValueError as exc:  # a config's own validation (e.g. --ppo.gamma 1.5)
        raise SystemExit(f"error: {exc}") from None
    name = next(n for n, (cls, _, _) in VERBS.items() if cls is type(command))
    _, run, needs_tasks = VERBS[name]
    missing = missing_task_modules() if needs_tasks else []
    if missing:
        raise SystemExit(f"error: `deimos {name}` needs {', '.join(missing)}, which the core "
                         "install leaves out: pip install 'deimos-rl[tasks]'")
    global _sigterm_seen
    _sigterm_seen = False
    with handling((signal.SIGTERM,), _terminated):
        try:
            run(command)
        except KeyboardInterrupt:
            # Ray's wait turns any exception a signal handler raises into a KeyboardInterrupt:
            # the flag, set by SIGTERM's handler, not the type, tells that SIGTERM stopped the verb.
            term = _sigterm_seen
            how = "SIGTERM" if term else "interrupted"
            print(f"\n{how}: `deimos {name}` stopped{RESUMES.get(name, '')}", file=sys.stderr)
            raise SystemExit(143 if term else 130) from None


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised as Ctrl-C is, so that a stopped command cleans up and says so."""


_sigterm_seen = False
"""Set by SIGTERM's handler while a verb runs (a flag: a handler must take no lock)."""


RESUMES = {"train": "; --resume continues the run from its newest checkpoint (a final "
                    "evaluation from its first missing cell)",
           "study": "; the same command again resumes its unfinished runs from their newest "
                    "checkpoints"}
"""What a stopped verb's user runs to continue, where it can be continued."""


def _terminated(signum: int, frame: object) -> None:
    """SIGTERM's handler while a verb runs."""
    global _sigterm_seen
    _sigterm_seen = True
    raise Terminated

if __name__ == "__main__":
    main()
