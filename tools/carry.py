"""Carry a study's unfinished runs from one machine to the next, through the repository.

Run:  python tools/carry.py save RUNS CARRY      # before a session ends
      python tools/carry.py restore CARRY RUNS   # on the next machine, before the study

A session's machine may not be kept, and a run that is not finished then starts again from
its first iteration, losing up to a session's work. ``save`` writes what a resume needs of
each unfinished run in RUNS (the study's ``--out``): ``config.json``, ``progress.csv``,
``eval.jsonl``, a final evaluation's kept cells and the newest checkpoint (which holds the
policy, its optimiser, the director, the terrain levels and the RNGs), about 5 MB a run, into
CARRY (``<method>/seed<k>/``), replacing what CARRY held, so that it can be committed.
``restore`` copies them back into RUNS where RUNS has no such run, and the study's same
command then resumes each from its checkpoint (the logs past it are cut back by the
trainer). A run that has finished (``done.json``) or has no checkpoint yet is not carried.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from deimos.atomic import write_text_atomic
from deimos.rundir import checkpoint_iteration, latest_checkpoint

LOGS = ("config.json", "progress.csv", "eval.jsonl", "final_eval.partial.jsonl")
"""The files of a run directory that a resume reads, besides its newest checkpoint."""


def unfinished_runs(runs: Path) -> list[Path]:
    """The run directories (``<method>/seed<k>``) in ``runs`` without ``done.json``."""
    return sorted(d for d in runs.glob("*/seed*") if d.is_dir()
                  and (d / "config.json").is_file() and not (d / "done.json").exists())


def save(runs: Path, carry: Path) -> list[str]:
    """Replace ``carry`` with what a resume of each unfinished run in ``runs`` needs.

    Returns one line per run carried, naming its checkpoint. The new tree is written beside
    ``carry`` and then moved over it, so an interrupted save leaves the old one whole.
    """
    fresh = carry.with_name(f".{carry.name}.new")
    shutil.rmtree(fresh, ignore_errors=True)
    fresh.mkdir(parents=True)
    said = []
    for run in unfinished_runs(runs):
        ckpt = latest_checkpoint(run)
        if ckpt is None:
            continue
        dest = fresh / run.relative_to(runs)
        (dest / "checkpoints").mkdir(parents=True)
        for name in LOGS:
            if (run / name).is_file():
                shutil.copyfile(run / name, dest / name)
        shutil.copyfile(ckpt, dest / "checkpoints" / ckpt.name)
        said.append(f"{run.relative_to(runs)}: checkpoint {checkpoint_iteration(ckpt)} "
                    f"({ckpt.stat().st_size / 1e6:.1f} MB)")
    write_text_atomic(fresh / "README.md", _readme(said))
    old = carry.with_name(f".{carry.name}.old")
    shutil.rmtree(old, ignore_errors=True)
    if carry.exists():
        carry.rename(old)
    fresh.rename(carry)
    shutil.rmtree(old, ignore_errors=True)
    return said


def restore(carry: Path, runs: Path) -> list[str]:
    """Copy each run ``carry`` holds into ``runs`` where ``runs`` has no such directory.

    Returns one line per run, saying whether it was restored or left (already in ``runs``).
    Each is copied beside its place and then moved there, so no half-copied run is left.
    """
    said = []
    for run in sorted(carry.glob("*/seed*")):
        if not run.is_dir():
            continue
        name = run.relative_to(carry)
        dest = runs / name
        if dest.exists():
            said.append(f"{name}: left, {dest} exists")
            continue
        ckpt = latest_checkpoint(run)
        if ckpt is None or not (run / "config.json").is_file():
            raise ValueError(f"{run} holds no config.json and checkpoint to resume from")
        part = dest.with_name(f".{dest.name}.part")
        shutil.rmtree(part, ignore_errors=True)
        shutil.copytree(run, part)
        part.rename(dest)
        said.append(f"{name}: restored, resumes from checkpoint {checkpoint_iteration(ckpt)}")
    return said


def _readme(said: list[str]) -> str:
    """What the carry folder is, for a reader of the repository."""
    runs = "".join(f"- {line}\n" for line in said) or "- none: no run was unfinished\n"
    return ("# Unfinished runs, carried to the next machine\n\nWritten by `python tools/carry.py"
            " save`; `python tools/carry.py restore` puts them back into the study's `--out`, "
            "where the study's command resumes them. Not results: nothing here is reported.\n\n"
            + runs)


def main(argv: list[str] | None = None) -> int:
    """The command line: ``save RUNS CARRY`` or ``restore CARRY RUNS``."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("action", choices=("save", "restore"))
    parser.add_argument("source", type=Path)
    parser.add_argument("dest", type=Path)
    args = parser.parse_args(argv)
    if not args.source.is_dir():
        print(f"error: {args.source} is not a folder", file=sys.stderr)
        return 1
    try:
        if args.action == "save":
            said = save(args.source, args.dest)
        else:
            args.dest.mkdir(parents=True, exist_ok=True)
            said = restore(args.source, args.dest)
    except (OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print("\n".join(said) if said else f"{args.action}: no unfinished run with a checkpoint")
    return 0


if __name__ == "__main__":
    sys.exit(main())
