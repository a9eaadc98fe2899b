"""``deimos report``: a study's evaluation series aggregated as in the paper, plus robust stats.

Paper (appendix 7.2.3): per run and cell (terrain, T), the evaluation series of crashes (and of
goal reward) gets a rolling average of window 5, and the last 10 values of that are summed;
then mean ± standard error over seeds (SE = sample std / sqrt(n)).

Beyond the paper, with rliable's definitions (Agarwal et al., 2021) computed with numpy (rliable
itself pins old numpy/arch versions): the interquartile mean (IQM, the mean of the middle 50 %
after trimming 25 % per side) over seeds with a 95 % percentile-bootstrap confidence interval
(resampling seeds with replacement, per cell: the stratified bootstrap with one stratum), and
the probability of improvement P(X < Y) + ½ P(X = Y) that a DEIMOS run has fewer crashes than a
baseline run.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from deimos.atomic import write_atomic, write_text_atomic

__all__ = [
    "bootstrap_ci",
    "iqm",
    "load_evals",
    "mean_se",
    "paper_aggregate",
    "probability_of_improvement",
    "write_report",
]


def paper_aggregate(series: Sequence[float], window: int = 5, last: int = 10) -> float:
    """Rolling mean of ``window`` (shorter at the start), then the sum of the last ``last``."""
    x = np.asarray(series, dtype=float)
    if x.size == 0:
        raise ValueError("paper_aggregate: empty evaluation series")
    csum = np.concatenate([[0.0], np.cumsum(x)])
    idx = np.arange(1, x.size + 1)
    start = np.maximum(0, idx - window)
    rolling = (csum[idx] - csum[start]) / (idx - start)
    return float(rolling[-last:].sum())


def mean_se(values: Sequence[float]) -> tuple[float, float]:
    """Mean and standard error (sample std / sqrt(n); 0 for a single value)."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        raise ValueError("mean_se: no values")
    se = float(x.std(ddof=1) / math.sqrt(x.size)) if x.size > 1 else 0.0
    return float(x.mean()), se


def iqm(values: Sequence[float]) -> float:
    """Interquartile mean: drop ``int(0.25 n)`` values from each end, average the rest."""
    x = np.sort(np.asarray(values, dtype=float))
    k = int(0.25 * x.size)
    return float(x[k:x.size - k].mean())


def bootstrap_ci(values: Sequence[float], stat: object = iqm, reps: int = 2000,
                 alpha: float = 0.05, seed: int = 0) -> tuple[float, float]:
    """Percentile-bootstrap ``1 - alpha`` interval of ``stat`` over resampled values."""
    x = np.asarray(values, dtype=float)
    rng = np.random.default_rng(seed)
    samples = x[rng.integers(0, x.size, size=(reps, x.size))]
    stats = np.array([stat(s) for s in samples])  # type: ignore[operator]
    return float(np.quantile(stats, alpha / 2)), float(np.quantile(stats, 1 - alpha / 2))


def probability_of_improvement(x: Sequence[float], y: Sequence[float]) -> float:
    """P(X < Y) + ½ P(X = Y) over all pairs (lower is better, e.g. crashes)."""
    a = np.asarray(x, dtype=float)[:, None]
    b = np.asarray(y, dtype=float)[None, :]
    return float(((a < b) + 0.5 * (a == b)).mean())


def load_evals(study: str | Path) -> list[dict]:
    """Every evaluation record of every run under ``study`` (``<sampler>/seed<k>/eval.jsonl``)."""
    rows = []
    for path in sorted(Path(study).glob("*/seed*/eval.jsonl")):
        sampler, seed = path.parent.parent.name, int(path.parent.name[4:])
        for line in path.read_text().splitlines():
            if line.strip():
                rows.append({"sampler": sampler, "seed": seed, **json.loads(line)})
    return rows


def _per_run(rows: Iterable[dict], metric: str) -> dict[tuple, dict[tuple, float]]:
    """Cell -> (sampler, seed) -> paper aggregate of ``metric``."""
    # iteration -> value: a run killed between an evaluation and its next checkpoint repeats
    # that evaluation after --resume; the later record replaces the earlier one.
    series: dict[tuple, dict[tuple, dict[int, float]]] = defaultdict(lambda: defaultdict(dict))
    for r in rows:
        if metric in r:
            series[(r["terrain"], r["goal_period"])][(r["sampler"], r["seed"])][
                int(r["iteration"])] = r[metric]
    return {cell: {run: paper_aggregate([points[i] for i in sorted(points)])
                   for run, points in runs.items()} for cell, runs in series.items()}


def write_report(study: str | Path, reference: str = "deimos") -> Path:
    """Write ``report.md``, CSV tables and PNG figures into the study directory."""
    study = Path(study)
    rows = load_evals(study)
    if not rows:
        raise ValueError(f"no evaluation records under {study} (<sampler>/seed<k>/eval.jsonl)")
    groups = sorted({k[len("goal_reward/"):] for r in rows for k in r
                     if k.startswith("goal_reward/")})
    crashes = _per_run(rows, "crashes")
    rewards = {g: _per_run(rows, f"goal_reward/{g}") for g in groups}
    samplers = sorted({r["sampler"] for r in rows})
    lines = [f"# Study report: {study}", "",
             "Per run and cell, the evaluation series got a rolling average (window 5) and the "
             "last 10 values were summed (paper, app. 7.2.3); mean ± SE over seeds.", ""]
    table_rows = []
    for cell in sorted(crashes):
        lines += [f"## terrain {cell[0]}, T = {cell[1]} s", "",
                  "| method | seeds | crashes ± SE | " + " | ".join(
                      f"{g} reward ± SE" for g in groups) + " |",
                  "|---|---|---|" + "---|" * len(groups)]
        for s in samplers:
            vals = [v for (name, _), v in crashes[cell].items() if name == s]
            if not vals:
                continue
            m, se = mean_se(vals)
            cells = [f"{m:.2f} ± {se:.2f}"]
            row = {"terrain": cell[0], "goal_period": cell[1], "method": s, "seeds": len(vals),
                   "crashes_mean": m, "crashes_se": se}
            for g in groups:
                rv = [v for (name, _), v in rewards[g].get(cell, {}).items() if name == s]
                rm, rse = mean_se(rv) if rv else (float("nan"), float("nan"))
                cells.append(f"{rm:.3f} ± {rse:.3f}")
                row[f"reward_{g}_mean"], row[f"reward_{g}_se"] = rm, rse
            lines.append(f"| {s} | {len(vals)} | " + " | ".join(cells) + " |")
            table_rows.append(row)
        lines.append("")
    _write_csv(study / "table_paper.csv", table_rows)

    robust = []
    lines += ["## Robust statistics (crashes)", "",
              "IQM over seeds with a 95 % bootstrap CI; P(improvement) = P(reference has fewer "
              f"crashes than the method) with reference `{reference}`.", "",
              "| terrain | T | method | IQM | 95 % CI | P(improvement) |",
              "|---|---|---|---|---|---|"]
    for cell in sorted(crashes):
        ref = [v for (name, _), v in crashes[cell].items() if name == reference]
        for s in samplers:
            vals = [v for (name, _), v in crashes[cell].items() if name == s]
            if not vals:
                continue
            lo, hi = bootstrap_ci(vals)
            poi = probability_of_improvement(ref, vals) if ref and s != reference else None
            robust.append({"terrain": cell[0], "goal_period": cell[1], "method": s,
                           "iqm": iqm(vals), "ci_low": lo, "ci_high": hi,
                           "p_improvement": poi})
            lines.append(f"| {cell[0]} | {cell[1]} | {s} | {iqm(vals):.2f} | [{lo:.2f}, "
                         f"{hi:.2f}] | {'-' if poi is None else f'{poi:.2f}'} |")
    _write_csv(study / "table_robust.csv", robust)
    lines += ["", "## Figures", ""]
    for name in _figures(study, crashes, samplers):
        lines.append(f"![{name}]({name})")
    write_text_atomic(study / "report.md", "\n".join(lines) + "\n")
    return study / "report.md"


def _write_csv(path: Path, rows: list[dict]) -> None:
    if not rows:
        return
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    write_atomic(path, lambda p: p.write_text(buf.getvalue(), newline=""))


def _figures(study: Path, crashes: dict, samplers: list[str]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    cells = sorted(crashes)
    fig, axes = plt.subplots(1, len(cells), figsize=(3.2 * len(cells), 3.2), squeeze=False)
    for ax, cell in zip(axes[0], cells, strict=True):
        data = [[v for (n, _), v in crashes[cell].items() if n == s] for s in samplers]
        ax.boxplot(data)
        ax.set_xticks(range(1, len(samplers) + 1), samplers, rotation=45, ha="right")
        ax.set_title(f"{cell[0]}, T={cell[1]} s", fontsize=9)
        ax.set_ylabel("total evaluation crashes")
    fig.tight_layout()
    write_atomic(study / "crashes_boxplot.png", lambda p: fig.savefig(p, dpi=120, format="png"))
    plt.close(fig)
    names.append("crashes_boxplot.png")

    curves = _training_curves(study)
    if curves:
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
        for ax, key, label in ((axes[0], "director/crash_fraction", "training crash fraction"),
                               (axes[1], "director/goal_reward/base", "training goal reward")):
            for s, per_seed in sorted(curves.items()):
                series = [c[key] for c in per_seed if key in c]
                if not series:
                    continue
                n = min(len(x) for x in series)
                arr = np.array([x[:n] for x in series])
                mean, se = _nan_mean_se(arr)
                ax.plot(mean, label=s)
                ax.fill_between(range(n), mean - se, mean + se, alpha=0.25)
            ax.set_xlabel("iteration")
            ax.set_ylabel(label)
        axes[0].legend(fontsize=8)
        fig.tight_layout()
        write_atomic(study / "training_curves.png",
                     lambda p: fig.savefig(p, dpi=120, format="png"))
        plt.close(fig)
        names.append("training_curves.png")
    return names


def _nan_mean_se(arr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard error over axis 0, ignoring NaN (NaN where no run has a value)."""
    count = np.sum(~np.isnan(arr), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.nansum(arr, axis=0) / np.where(count > 0, count, np.nan)
        dev = np.nansum((arr - mean) ** 2, axis=0)
        se = np.where(count > 1, np.sqrt(dev / np.maximum(count - 1, 1)) / np.sqrt(count), 0.0)
    return mean, se


def _training_curves(study: Path) -> dict[str, list[dict[str, np.ndarray]]]:
    """Sampler -> one ``{column: values by iteration}`` per run (NaN where a row is empty).

    Rows repeated by a resume (same iteration) keep the last one.
    """
    out: dict[str, list[dict[str, np.ndarray]]] = defaultdict(list)
    for path in sorted(study.glob("*/seed*/progress.csv")):
        with path.open() as f:
            by_it = {int(float(r["iteration"])): r for r in csv.DictReader(f)
                     if r.get("iteration")}
        if not by_it:
            continue
        n = max(by_it) + 1
        cols: dict[str, np.ndarray] = {}
        for it, r in by_it.items():
            for k, v in r.items():
                if k in ("iteration", "time") or v in (None, ""):
                    continue
                cols.setdefault(k, np.full(n, np.nan))[it] = float(v)
        out[path.parent.parent.name].append(cols)
    return out
