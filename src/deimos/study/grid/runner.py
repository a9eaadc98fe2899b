"""``deimos study``: a grid of methods x seeds, one run directory each, resumable.

Every run's configuration is the study's one :class:`~deimos.train.TrainConfig` with the run's
sampler, seed, directory and sampler hyper-parameters replaced. Layout:
``<out>/<method>/seed<k>/`` (a method is a sampler, or a labelled variant of one) holds a run
(config.json, progress.csv, eval.jsonl, checkpoints/, tb/) and, once it finished,
``done.json``. Re-running the same study skips runs with ``done.json`` and resumes the others
from their newest checkpoint; a finished run trained with other settings than the study asks
for is refused rather than skipped, since skipping it would mix two studies' runs. A failing
run is reported, retried once, and then recorded in ``<out>/failures.jsonl``; it never stops
the study.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import signal
import threading
import time
import traceback
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from deimos.atomic import write_text_atomic
from deimos.cli_types import parse_seeds
from deimos.rundir import RESUMABLE_FIELDS, RunLock, differing_fields
from deimos.signals import handling
from deimos.study.grid.config import StudyConfig
from deimos.train.config import TrainConfig
from deimos.train.trainer import train

__all__ = ["RunSpec", "StudyConfig", "parse_seeds", "run_study", "study_runs"]


@dataclass(frozen=True)
class RunSpec:
    """One cell of the grid: a method (its directory's name) and a seed."""

    method: str
    seed: int
    train: TrainConfig

    @property
    def sampler(self) -> str:
        """The registered sampler the run trains with (the method's, without its label)."""
        return self.train.sampler

    @property
    def out(self) -> Path:
        """The run directory."""
        return Path(self.train.out)


def _threads(cfg: StudyConfig) -> int:
    if cfg.train.threads or cfg.backend != "local" or cfg.workers == 1:
        return cfg.train.threads
    return max(1, (os.cpu_count() or 1) // cfg.workers)


def study_runs(cfg: StudyConfig) -> list[RunSpec]:
    """The grid's runs, seed by seed (so that an unfinished study holds whole seeds)."""
    threads = _threads(cfg)
    runs = []
    for k in cfg.seeds:
        for method, sampler in cfg.methods:
            out = Path(cfg.out) / method / f"seed{k}"
            runs.append(RunSpec(method, k, replace(
                cfg.train, sampler=sampler, seed=k, out=str(out), progress=False,
                threads=threads, resume=(out / "config.json").exists(),  # continue a started run
                sampler_kwargs=dict(cfg.sampler_args.get(method, {})))))
    return runs


def _run_once(spec: RunSpec) -> None:
    train(spec.train)
    write_text_atomic(spec.out / "done.json", json.dumps(
        {"finished": time.time(), "iterations": spec.train.iterations}))


def _attempt(spec: RunSpec, report: Callable[[str], None]) -> str | None:
    """Run with one retry; return None on success, else the last error's traceback."""
    error = None
    for attempt in (1, 2):
        try:
            _run_once(spec)
            return None
        except Exception:  # a failing run must not take the study down
            error = traceback.format_exc()
            report(f"{spec.method} seed {spec.seed}: attempt {attempt} failed: "
                   f"{error.strip().splitlines()[-1]}")
    return error


def _init_worker(parent: int, every_s: float = 2.0) -> None:
    """A worker's initializer: leave Ctrl-C to the study process, and end with it.

    A terminal's Ctrl-C reaches the workers too; the study process ends them itself (see
    :func:`_stop_workers`), so they ignore it rather than each print a traceback. A study
    process killed outright never shuts its pool down, so its workers would train on unseen,
    holding their runs' locks, and the study run again would find those runs locked: each
    worker ends once its parent is gone, and its run resumes from its newest checkpoint.
    """
    with contextlib.suppress(ValueError):  # not the worker's main thread: nothing to ignore
        signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(every_s)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _pool(workers: int, every_s: float = 2.0) -> ProcessPoolExecutor:
    """``workers`` fresh processes that end within ``every_s`` of this process's end."""
    context = multiprocessing.get_context("spawn")  # no forked torch or MuJoCo thread pools
    return ProcessPoolExecutor(max_workers=workers, mp_context=context,
                               initializer=_init_worker, initargs=(os.getpid(), every_s))


def _run_in_processes(specs: list[RunSpec], workers: int,
                      report: Callable[[str], None]) -> list[str | None]:
    """Run the specs in ``workers`` fresh processes at once; return their errors in order."""
    errors: list[str | None] = [None] * len(specs)
    with _pool(workers) as pool:
        try:
            # The workers start here; ignoring Ctrl-C meanwhile, they inherit that, so that a
            # Ctrl-C while they import torch does not print a traceback from each.
            with handling((signal.SIGINT,), signal.SIG_IGN):
                futures = {pool.submit(_attempt, spec, print): i for i, spec in enumerate(specs)}
            report(f"{len(specs)} runs on {workers} worker processes, "
                   f"{specs[0].train.threads} thread(s) each")
            for n, future in enumerate(as_completed(futures), 1):
                i = futures[future]
                try:
                    errors[i] = future.result()
                except Exception as exc:  # the worker process itself died
                    errors[i] = f"worker process failed: {exc!r}"
                report(f"[{n}/{len(specs)}] {specs[i].method} seed {specs[i].seed}: "
                       f"{'done' if errors[i] is None else 'FAILED'}")
        except BaseException:  # Ctrl-C or SIGTERM: leaving the pool would wait for every run
            # A second one must not cut this short.
            with handling((signal.SIGINT, signal.SIGTERM), signal.SIG_IGN):
                _stop_workers(pool)
            raise
    return errors


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """End the pool's workers now and drop its queued runs; each run resumes later."""
    stop = getattr(pool, "terminate_workers", None)  # Python 3.14 and later
    if stop is not None:
        stop()
        return
    # Before 3.14 only the pool's private table names its processes; shutdown() clears it.
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(10)


def run_study(cfg: StudyConfig, report: Callable[[str], None] = print) -> dict[str, list]:
    """Run every unfinished run of the grid; return ``{"done", "skipped", "failed"}`` lists."""
    out = Path(cfg.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"cannot create the study directory {out}: {exc.strerror}") from None
    with RunLock(out, "study"):
        return _run_study_locked(cfg, out, report)


_FINISHED_MAY_DIFFER = RESUMABLE_FIELDS - {"steps"}
"""Settings a finished run may have been trained with otherwise and still count in the study:
how it ran (threads, progress, resumes, the directory's spelling), not its budget."""


def _check_finished(specs: list[RunSpec], override: bool,
                    report: Callable[[str], None]) -> None:
    """Refuse to skip finished runs whose ``config.json`` differs from what the study asks for.

    Raises:
        ValueError: Naming each such run and its differing fields, unless ``override``.

    """
    mismatched = []
    for spec in specs:
        path = spec.out / "config.json"
        try:
            saved = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"{path} cannot be read ({exc}), so the finished run "
                             f"{spec.method} seed {spec.seed} cannot be checked against the "
                             "study; restore the file, or remove the run to train it again"
                             ) from None
        requested = json.loads(json.dumps(asdict(spec.train), default=str))
        fields = differing_fields(saved, requested, _FINISHED_MAY_DIFFER)
        if fields:
            mismatched.append(f"{spec.method} seed {spec.seed} ("
                              + "; ".join(f"{k}: {saved.get(k)!r} in config.json, "
                                          f"{requested.get(k)!r} now" for k in fields) + ")")
    if not mismatched:
        return
    if override:
        report(f"override: skipping {len(mismatched)} finished run(s) trained with other "
               f"settings: {', '.join(mismatched)}")
        return
    raise ValueError(f"{len(mismatched)} finished run(s) were trained with other settings than "
                     f"this study asks for, so skipping them would mix two studies: "
                     f"{', '.join(mismatched)}. Ask for the same settings, use another --out, "
                     "or pass --train.override to skip them anyway")


def _run_study_locked(cfg: StudyConfig, out: Path,
                      report: Callable[[str], None]) -> dict[str, list]:
    specs = study_runs(cfg)
    todo = [s for s in specs if not (s.out / "done.json").exists()]
    _check_finished([s for s in specs if s not in todo], cfg.train.override, report)
    result: dict[str, list] = {"done": [], "skipped": [(s.method, s.seed) for s in specs
                                                        if s not in todo], "failed": []}
    report(f"study {out}: {len(specs)} runs, {len(result['skipped'])} finished before, "
           f"{len(todo)} to run on the {cfg.backend} backend")
    if cfg.backend == "ray":
        from deimos.study.grid.ray_backend import run_on_ray

        errors = run_on_ray(todo, cfg.workers, cfg.address, _attempt, report)
    elif cfg.workers == 1:
        errors = []
        for i, spec in enumerate(todo, 1):
            report(f"[{i}/{len(todo)}] {spec.method} seed {spec.seed} -> {spec.out}")
            errors.append(_attempt(spec, report))
    else:
        errors = _run_in_processes(todo, cfg.workers, report)
    for spec, err in zip(todo, errors, strict=True):
        if err is None:
            result["done"].append((spec.method, spec.seed))
        else:
            result["failed"].append((spec.method, spec.seed))
            with (out / "failures.jsonl").open("a") as f:
                f.write(json.dumps({"method": spec.method, "sampler": spec.sampler,
                                    "seed": spec.seed, "time": time.time(),
                                    "error": err}) + "\n")
    report(f"study {out}: {len(result['done'])} done, {len(result['skipped'])} skipped, "
           f"{len(result['failed'])} failed")
    return result
