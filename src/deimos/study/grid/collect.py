"""``deimos collect``: copy a study's finished runs into a folder small enough to commit.

Per finished run (one with ``done.json``): ``config.json``, ``progress.csv``, ``eval.jsonl``,
``final_eval.jsonl``, the final policy as TorchScript (``policy.pt``, kept only under
:data:`MAX_POLICY_BYTES`) and, for a run with a threshold rule, its fear networks rescored at
other thresholds (``fear_thresholds.csv``, see :mod:`deimos.study.grid.rescore`); never
checkpoints or TensorBoard logs. ``deimos report`` reads the
result as it reads the study. Each file is written atomically and ``done.json`` last, so a run
that was cut midway is collected again in full next time; collected runs are skipped.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

from deimos.atomic import write_atomic

__all__ = ["MAX_POLICY_BYTES", "RESULT_FILES", "collect_results"]

RESULT_FILES = ("config.json", "progress.csv", "eval.jsonl", "final_eval.jsonl")
"""The small files of a run that a result folder keeps (``done.json`` comes last)."""
MAX_POLICY_BYTES = 2_000_000
"""Larger exported policies are left out (a repository should not carry them)."""


def collect_results(study: str | Path, dest: str | Path,
                    report: Callable[[str], None] = print) -> list[Path]:
    """Copy every finished, not yet collected run of ``study`` into ``dest``; return them."""
    from deimos.goals.samplers.registry import THRESHOLD_SAMPLERS
    from deimos.study.grid.rescore import CSV_NAME, rescore, write_threshold_csv
    from deimos.train.checkpoints import latest_checkpoint
    from deimos.train.export import export_policy

    study, dest = Path(study), Path(dest)
    if not study.is_dir():
        raise ValueError(f"study directory {study} does not exist")
    collected = []
    for run in sorted(p.parent for p in study.glob("*/seed*/done.json")):
        target = dest / run.relative_to(study)
        if (target / "done.json").exists():
            continue
        target.mkdir(parents=True, exist_ok=True)
        for name in RESULT_FILES:
            if (run / name).exists():
                write_atomic(target / name, lambda p, src=run / name: shutil.copyfile(src, p))
        ckpt = latest_checkpoint(run)
        note = "no checkpoint, no policy"
        if ckpt is not None:
            policy = export_policy(ckpt, target / "policy.pt")
            size = policy.stat().st_size
            note = f"policy.pt from {ckpt.name} ({size / 1e6:.2f} MB)"
            if size > MAX_POLICY_BYTES:
                policy.unlink()
                note = f"policy from {ckpt.name} left out ({size / 1e6:.1f} MB > 2 MB)"
            if json.loads((run / "config.json").read_text()).get("sampler") in THRESHOLD_SAMPLERS:
                table = rescore(run)
                if table:
                    write_threshold_csv(table, target / CSV_NAME)
                    note += f"; {CSV_NAME} from {len(table)} checkpoints"
        write_atomic(target / "done.json",
                     lambda p, src=run / "done.json": shutil.copyfile(src, p))
        report(f"collected {run.relative_to(study)}: {note}")
        collected.append(target)
    return collected
