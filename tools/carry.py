"""Carry a study's unfinished runs from one machine to the next, through the repository.

Run:  python tools/carry.py save RUNS CARRY      # before a session ends
      python tools/carry.py restore CARRY RUNS   # on the next machine, before the study

A session's machine may not be kept, and a run that is not finished then starts again from
its first iteration, losing up to a session's work. ``save`` writes what a resume needs of
each unfinished run in RUNS (the study's ``--out``): its result files, a final evaluation's
kept cells and the newest checkpoint (which holds the policy, its optimiser, the director,
the terrain levels and the RNGs), a few MB a run, into CARRY (``<method>/seed<k>/``), so
that it can be committed. A run CARRY already held stays unless RUNS holds it finished or at a
newer checkpoint. ``restore`` copies them back into RUNS where RUNS has no such run, and the
study's same command then resumes each from its checkpoint (the logs past it are cut back by
the trainer). A final evaluation's kept cells are used only on a machine with the same CPU
and thread count (see ``deimos.train.final_eval``); elsewhere it runs again.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from deimos.atomic import write_text_atomic
from deimos.rundir import checkpoint_iteration, latest_checkpoint
from deimos.study.grid.collect import RESULT_FILES
from deimos.train.final_eval import PARTIAL

LOGS = (*RESULT_FILES, PARTIAL)
"""The files of a run directory that a resume reads, besides its newest checkpoint."""
README = "README.md"
TITLE = "# Unfinished runs, carried to the next machine"
"""The first line of a carry folder's README, which marks the folder as one ``save`` wrote."""


def unfinished_runs(runs: Path) -> list[Path]:
    """The run directories (``<method>/seed<k>``) in ``runs`` with a checkpoint, unfinished."""
    return sorted(d for d in runs.glob("*/seed*") if d.is_dir()
                  and (d / "config.json").is_file() and not (d / "done.json").exists()
                  and latest_checkpoint(d) is not None)


def save(runs: Path, carry: Path) -> list[str]:
    """Write into ``carry`` what a resume of each unfinished run in ``runs`` needs.

    A run ``carry`` held stays where ``runs`` has it neither finished nor at a newer
    checkpoint. Returns one line per run carried. The new folder is written beside ``carry``
    and then moved over it, so an interrupted save leaves the old one whole (or, between the
    two moves, as ``.<name>.old``, which the next save puts back first).
    """
    _check_folders(runs, carry)
    fresh, old = carry.with_name(f".{carry.name}.new"), carry.with_name(f".{carry.name}.old")
    if old.exists() and not carry.exists():
        old.rename(carry)
    shutil.rmtree(fresh, ignore_errors=True)
    fresh.mkdir(parents=True)
    said = []
    for run in unfinished_runs(runs):
        name = run.relative_to(runs)
        ckpt = latest_checkpoint(run)
        before = latest_checkpoint(carry / name)
        if before is not None and checkpoint_iteration(before) > checkpoint_iteration(ckpt):
            continue  # the carried one is further on: kept below
        _copy_run(run, ckpt, fresh / name)
        said.append(f"{name}: checkpoint {checkpoint_iteration(ckpt)} "
                    f"({ckpt.stat().st_size / 1e6:.1f} MB)")
    for run in carried_runs(carry) if carry.exists() else []:
        name = run.relative_to(carry)
        if not (fresh / name).exists() and not (runs / name / "done.json").exists():
            ckpt = latest_checkpoint(run)
            if ckpt is None:
                raise ValueError(f"{run}, carried before, holds no checkpoint: remove it, or "
                                 "restore it from the repository's history")
            shutil.copytree(run, fresh / name)
            said.append(f"{name}: checkpoint {checkpoint_iteration(ckpt)}, "
                        f"kept from before ({runs / name} is not further on)")
    said.sort()
    write_text_atomic(fresh / README, _readme(said))
    shutil.rmtree(old, ignore_errors=True)
    if carry.exists():
        carry.rename(old)
    fresh.rename(carry)
    shutil.rmtree(old, ignore_errors=True)
    return said


def restore(carry: Path, runs: Path) -> list[str]:
    """Copy each run ``carry`` holds into ``runs`` where ``runs`` has no such directory.

    Every carried run is checked before any is copied. Returns one line per run, saying
    whether it was restored or left (already in ``runs``). Each is copied beside its place
    and then moved there, so no half-copied run is left.
    """
    found = [(run, latest_checkpoint(run)) for run in carried_runs(carry)]
    for run, ckpt in found:
        missing = [what for what, there in (("config.json", (run / "config.json").is_file()),
                                            ("checkpoint", ckpt is not None)) if not there]
        if missing:
            raise ValueError(f"{run} holds no {' and no '.join(missing)} to resume from")
    said = []
    for run, ckpt in found:
        name = run.relative_to(carry)
        dest = runs / name
        if dest.exists():
            said.append(f"{name}: left, {dest} exists")
            continue
        part = dest.with_name(f".{dest.name}.part")
        shutil.rmtree(part, ignore_errors=True)
        shutil.copytree(run, part)
        part.rename(dest)
        said.append(f"{name}: restored, resumes from checkpoint {checkpoint_iteration(ckpt)}")
    return said


def carried_runs(carry: Path) -> list[Path]:
    """The run directories a carry folder holds."""
    return sorted(d for d in carry.glob("*/seed*") if d.is_dir())


def _copy_run(run: Path, ckpt: Path, dest: Path) -> None:
    """Copy ``run``'s logs and its checkpoint ``ckpt`` into ``dest``."""
    (dest / "checkpoints").mkdir(parents=True)
    for name in LOGS:
        if (run / name).is_file():
            shutil.copyfile(run / name, dest / name)
    shutil.copyfile(ckpt, dest / "checkpoints" / ckpt.name)


def _check_folders(runs: Path, carry: Path) -> None:
    """Refuse a CARRY that ``save`` did not write (it replaces it) or that overlaps RUNS."""
    a, b = runs.resolve(), carry.resolve()
    if a == b or a in b.parents or b in a.parents:
        raise ValueError(f"{carry} and {runs} overlap: give the carry folder apart from RUNS")
    if carry.exists() and any(carry.iterdir()):
        readme = carry / README
        if not readme.is_file() or not readme.read_text().startswith(TITLE):
            raise ValueError(f"{carry} is not a carry folder (no {README} that `save` wrote), "
                             "and `save` replaces it: is it RUNS? The order is save RUNS CARRY")


def _readme(said: list[str]) -> str:
    """What the carry folder is, for a reader of the repository."""
    runs = "".join(f"- {line}\n" for line in said) or "- none: no run was unfinished\n"
    return (f"{TITLE}\n\nWritten by `python tools/carry.py save`; `python tools/carry.py "
            "restore` puts them back into the study's `--out`, where the study's command "
            "resumes them. Not results: nothing here is reported.\n\n" + runs)


def main(argv: list[str] | None = None) -> int:
    """The command line: ``save RUNS CARRY`` or ``restore CARRY RUNS``."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("action", choices=("save", "restore"))
    parser.add_argument("source", type=Path, help="RUNS for save, CARRY for restore")
    parser.add_argument("dest", type=Path, help="CARRY for save, RUNS for restore")
    args = parser.parse_args(argv)
    if not args.source.is_dir():
        print(f"error: {args.source} is not a folder", file=sys.stderr)
        return 1
    try:
        said = (save if args.action == "save" else restore)(args.source, args.dest)
    except (OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print("\n".join(said) if said else f"{args.action}: no unfinished run with a checkpoint")
    return 0


if __name__ == "__main__":
    sys.exit(main())
