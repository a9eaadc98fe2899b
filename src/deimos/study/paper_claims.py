"""The paper's quad-arm claims judged on a study, as the README's generated Results block.

``deimos report STUDY --readme README.md`` rewrites the block between :data:`BEGIN` and
:data:`END` from the CSV tables the report has just written, so that the README's numbers are
the report's and no session retypes them. Each claim of the paper's appendix 7.3 is an ordering
between methods; its verdict comes from a two-sided Welch test at :data:`ALPHA` over the runs'
paper aggregates (equality claims: two one-sided tests within :data:`EQUIVALENCE_MARGIN`).
"""

from __future__ import annotations

import csv
import json
import math
import statistics
from collections.abc import Sequence
from pathlib import Path

from scipy import stats

from deimos.atomic import write_text_atomic
from deimos.study.stats import (
    detectable_difference,
    mean_se,
    power_for,
    probability_of_improvement,
)
from deimos.study.tables import pm, readme_path
from deimos.study.threshold_sweep import sweep_line, thresholds
from deimos.study.training_claims import training_lines

ALPHA = 0.05
"""Significance level of every verdict."""
EQUIVALENCE_MARGIN = 0.10
"""Goal rewards count as "nearly the same" within this fraction of Uniform's mean."""
BEGIN = "<!-- results: begin"
"""Prefix of the block's first line; the line names the command that wrote it."""
END = "<!-- results: end -->"

PAPER_MEDIUM: dict[float, dict[str, tuple[float, float]]] = {
    0.5: {"uniform": (218.69, 38.68), "deimos": (244.07, 39.48)},
    2.0: {"uniform": (209.6, 33.72), "deimos": (120.65, 8.75)},
    10.0: {"uniform": (153.15, 15.7), "deimos": (143.82, 9.08)},
}
"""The paper's Table 2 (quad+arm, medium terrain): crashes mean ± SE over 30 seeds."""
PAPER_EASY_T2 = {"uniform": (24.12, 2.53), "deimos": (54.27, 7.08)}
"""The paper's Table 1 (quad+arm, easy terrain) at T = 2 s."""

Cell = tuple[str, float]
Runs = dict[str, dict[int, dict[str, float]]]  # method -> seed -> column -> value


def load_runs(study: Path) -> dict[Cell, Runs]:
    """``table_runs.csv`` as cell -> method -> seed -> its numeric columns."""
    path = study / "table_runs.csv"
    if not path.is_file():
        raise ValueError(f"{path} does not exist: run `deimos report {study}` first")
    out: dict[Cell, Runs] = {}
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        missing = {"terrain", "goal_period", "method", "seed", "crashes"} - set(
            reader.fieldnames or [])
        if missing or not any(k.startswith("reward_") for k in reader.fieldnames or []):
            raise ValueError(f"{path}: columns {sorted(missing) or ['reward_<group>']} are "
                             f"missing; rerun `deimos report {study}`")
        for line, row in enumerate(reader, start=2):
            try:
                cell = (row["terrain"], float(row["goal_period"]))
                values = {k: float(v) for k, v in row.items()
                          if k == "crashes" or k.startswith("reward_")}
                seed = int(row["seed"])
            except (TypeError, ValueError) as exc:
                raise ValueError(f"{path}:{line}: a row is damaged ({exc})") from None
            bad = sorted(k for k, v in values.items() if not math.isfinite(v))
            if bad:
                raise ValueError(f"{path}:{line}: {', '.join(bad)} not finite "
                                 f"({row['method']} seed {seed})")
            seeds = out.setdefault(cell, {}).setdefault(row["method"], {})
            if seed in seeds:
                raise ValueError(f"{path}:{line}: {row['method']} seed {seed} at "
                                 f"{cell[0]}:{cell[1]:g} appears twice")
            seeds[seed] = values
    return out


def welch_p(x: Sequence[float], y: Sequence[float]) -> float:
    """Two-sided Welch p-value of mean(x) = mean(y); nan where a spread is undefined."""
    if len(x) < 2 or len(y) < 2:
        return math.nan
    return float(stats.ttest_ind(x, y, equal_var=False).pvalue)


def fewer_verdict(x: Sequence[float], y: Sequence[float]) -> tuple[str, float]:
    """Verdict on "x has fewer than y", with the Welch p-value.

    It holds where the test rejects equality and x's mean is the lower, does not hold where it
    rejects it and x's is the higher, and is inconclusive otherwise.
    """
    p = welch_p(x, y)
    if p < ALPHA:
        return ("holds" if sum(x) / len(x) < sum(y) / len(y) else "does not hold"), p
    return "inconclusive", p


def equivalence_verdict(x: Sequence[float], y: Sequence[float],
                        margin: float = EQUIVALENCE_MARGIN) -> str:
    """Verdict on "mean(x) is nearly mean(y)".

    With m = ``margin`` · |mean(y)|, it holds where the 90 % Welch interval of the difference
    lies within ± m (two one-sided tests at :data:`ALPHA`), does not hold where it lies wholly
    outside ± m (the difference exceeds the margin, one-sided at :data:`ALPHA`), and is
    inconclusive otherwise: a significant difference smaller than m still counts as near.
    """
    if len(x) < 2 or len(y) < 2:
        return "inconclusive"
    m = margin * abs(statistics.fmean(y))
    if statistics.stdev(x) == statistics.stdev(y) == 0:  # no interval: the means decide
        return "holds" if abs(statistics.fmean(x) - statistics.fmean(y)) <= m else "does not hold"
    low, high = stats.ttest_ind(x, y, equal_var=False).confidence_interval(1 - 2 * ALPHA)
    if -m <= low and high <= m:
        return "holds"
    return "does not hold" if low > m or high < -m else "inconclusive"


def results_block(study: str | Path, readme: str | Path) -> str:
    """The README's Results block for a quad-arm study whose report tables are written."""
    study, readme = Path(study), Path(readme)
    _check_task(study)
    runs = load_runs(study)
    for method in ("uniform", "deimos"):
        if len(runs.get(("medium", 2.0), {}).get(method, {})) < 2:
            raise ValueError(f"{study}: the README block needs >= 2 runs of '{method}' at "
                             "medium:2 (the paper's main cell)")

    def values(cell: Cell, method: str, key: str = "crashes") -> list[float]:
        return [r[key] for _, r in sorted(runs.get(cell, {}).get(method, {}).items())]

    def mse(cell: Cell, method: str, key: str = "crashes", digits: int = 1) -> str:
        return pm(*mean_se(values(cell, method, key)), digits)

    med = ("medium", 2.0)
    counts = {m: len(s) for m, s in runs[med].items()}
    nu, nd = counts["uniform"], counts["deimos"]
    others = sorted(m for m in counts if m not in ("uniform", "deimos"))
    robust = _csv(study / "table_robust.csv")
    command = f"deimos report {readme_path(study, readme)} --readme {readme.name}"
    report = readme_path(study / "report.md", readme)
    lines = [f"{BEGIN} (generated by `{command}` in the README's folder; edit the code, "
             "`src/deimos/study/paper_claims.py`, not this block) -->", "",
             f"So far **{nu} seeds of `uniform` and {nd} of `deimos`** have finished"
             + (", and " + ", ".join(f"{counts[m]} of `{m}`" for m in others) if others else "")
             + f" ([{report}]({report}) "
             "has every number). Medium terrain, crashes as the paper aggregates them, "
             "mean ± SE over seeds, beside the paper's Table 2:", "",
             "| T | uniform here (n) | deimos here (n) | uniform, paper (n = 30) "
             "| deimos, paper (n = 30) |", "|---|---|---|---|---|"]
    for period, paper in PAPER_MEDIUM.items():
        cell = ("medium", period)
        here = [f"{mse(cell, m)} ({len(values(cell, m))})" if values(cell, m) else "-"
                for m in ("uniform", "deimos")]
        lines.append(f"| {period:g} s | {here[0]} | {here[1]} | {pm(*paper['uniform'], 2)} | "
                     f"{pm(*paper['deimos'], 2)} |")
    boxplot = readme_path(study / "crashes_boxplot.png", readme)
    lines += ["", f"![Per cell, the paper aggregate of crashes per seed, one box per method]"
                  f"({boxplot})", ""]

    def iqm(method: str) -> str:
        r = robust.get(("medium", 2.0, method))
        if r is None:
            raise ValueError(f"{study / 'table_robust.csv'} has no row for '{method}' at "
                             f"medium:2; rerun `deimos report {study}`")
        return (f"{float(r['iqm']):.1f} (95 % CI [{float(r['ci_low']):.1f}, "
                f"{float(r['ci_high']):.1f}])")

    def p_fewer(method: str) -> str:
        return f"{probability_of_improvement(values(med, 'deimos'), values(med, method)):.2f}"

    lines.append(f"Medium, T = 2 s: IQM deimos {iqm('deimos')}, uniform {iqm('uniform')}; "
                 f"P(deimos has fewer crashes than uniform) = {p_fewer('uniform')}.")
    # The τ sweep's methods have their own line below, against Uniform.
    taus = thresholds(study, {m: sorted(runs[med][m]) for m in [*others, "deimos"]})
    sweep = sweep_line(taus, lambda m: values(med, m), fewer_verdict, ALPHA)
    listed = [m for m in others if not (sweep and m in taus)]
    if listed:
        lines += ["The other methods there: " + "; ".join(
            f"`{m}` {mse(med, m)} (n = {counts[m]}; runs "
            + ", ".join(f"{v:.1f}" for v in values(med, m))
            + f"; P(deimos fewer) = {p_fewer(m)})" for m in listed) + "."]
    lines += ["", f"The paper's claims (verdicts: two-sided Welch test over runs at α = {ALPHA}; "
                  f"\"nearly the same\": within ± {EQUIVALENCE_MARGIN:.0%} of Uniform's mean by "
                  "two one-sided tests):"]
    lines += _claims(runs, values, mse, nu, nd)
    if sweep:
        lines += ["", sweep]
    lines += ["", _power_line(values(med, "uniform"), values(med, "deimos"), study, readme)]
    lines += _equal_tracking_lines(study)
    lines += training_lines(study, readme)
    lines.append(END)
    return "\n".join(lines)


def _claims(runs: dict[Cell, Runs], values, mse, nu: int, nd: int) -> list[str]:
    med, easy = ("medium", 2.0), ("easy", 2.0)
    seeds = f"{nd} seeds of deimos, {nu} of uniform"
    out = []
    verdict, p = fewer_verdict(values(med, "deimos"), values(med, "uniform"))
    (_, sd), (_, su) = mean_se(values(med, "deimos")), mean_se(values(med, "uniform"))
    if verdict == "holds" and sd >= su:
        verdict = "holds for the mean, not for the SE,"
    out.append(
        "- DEIMOS has fewer crashes than Uniform on medium terrain at T = 2 s, with a smaller SE: "
        f"*{_verdict(verdict, seeds)}* (deimos {mse(med, 'deimos')}, uniform "
        f"{mse(med, 'uniform')}, p = {p:.2f}; DEIMOS's SE is the "
        f"{'smaller' if sd < su else 'larger'}; runs: deimos "
        + ", ".join(f"{v:.0f}" for v in values(med, "deimos")) + "; uniform "
        + ", ".join(f"{v:.0f}" for v in values(med, "uniform")) + ").")
    claim = ("- Uniform has fewer crashes than DEIMOS on easy terrain (T = 2 s; paper: uniform "
             f"{pm(*PAPER_EASY_T2['uniform'], 2)}, deimos {pm(*PAPER_EASY_T2['deimos'], 2)}): ")
    if min(len(values(easy, m)) for m in ("uniform", "deimos")) < 2:
        out.append(claim + "*not evaluated* (it needs >= 2 runs of each at easy:2).")
    else:
        verdict, p = fewer_verdict(values(easy, "uniform"), values(easy, "deimos"))
        n = (f"{len(values(easy, 'deimos'))} seeds of deimos, "
             f"{len(values(easy, 'uniform'))} of uniform")
        out.append(claim + f"*{_verdict(verdict, n)}* (uniform {mse(easy, 'uniform')}, deimos "
                   f"{mse(easy, 'deimos')}, p = {p:.2f}).")
    out.append(_canonical_claim(runs))
    groups = sorted(k.removeprefix("reward_") for k in
                    next(iter(runs[med]["uniform"].values())) if k.startswith("reward_"))
    verdicts = [equivalence_verdict(values(med, "deimos", f"reward_{g}"),
                                    values(med, "uniform", f"reward_{g}")) for g in groups]
    verdict = ("does not hold" if "does not hold" in verdicts else
               "holds" if all(v == "holds" for v in verdicts) else "inconclusive")
    out.append(
        "- DEIMOS's goal rewards are nearly the same as Uniform's (medium, T = 2 s, 0 to 10): "
        f"*{_verdict(verdict, seeds)}* (" + "; ".join(
            f"{g}: deimos {mse(med, 'deimos', f'reward_{g}', 2)}, uniform "
            f"{mse(med, 'uniform', f'reward_{g}', 2)}, {v}"
            for g, v in zip(groups, verdicts, strict=True))
        + ").")
    return out


def _power_line(uniform: list[float], deimos: list[float], study: Path, readme: Path) -> str:
    """How large a difference at medium, T = 2 s the runs' spreads let 5 and 10 seeds find."""
    sd_u, sd_d = statistics.stdev(uniform), statistics.stdev(deimos)
    mean_u = statistics.fmean(uniform)
    paper = 1 - PAPER_MEDIUM[2.0]["deimos"][0] / PAPER_MEDIUM[2.0]["uniform"][0]
    found = {n: detectable_difference(sd_u, sd_d, n, ALPHA) for n in (5, 10)}
    power = {n: power_for(paper * mean_u, sd_u, sd_d, n, ALPHA) for n in (5, 10)}
    pct = {n: 100 * found[n] / mean_u for n in found}
    return (f"Power at medium, T = 2 s (normal approximation, two-sided α = {ALPHA}, with the "
            f"spreads so far: SD {sd_u:.0f} for uniform over {len(uniform)} runs, {sd_d:.0f} "
            f"for deimos over {len(deimos)}): 5 seeds each find a difference of "
            f"{found[5]:.0f} crashes ({pct[5]:.0f} % of uniform's {mean_u:.0f}) with 80 % "
            f"power, 10 seeds each {found[10]:.0f} ({pct[10]:.0f} %); the paper's relative "
            f"difference (−{100 * paper:.0f} %, {paper * mean_u:.0f} crashes here) is found "
            f"with {100 * power[5]:.0f} % power at 5 seeds and {100 * power[10]:.0f} % at 10 "
            f"(`python bench/study_power.py {readme_path(study, readme)}` for other counts).")


def _canonical_claim(runs: dict[Cell, Runs]) -> str:
    """"DEIMOS-canonical crashes more than every other method, in every cell"."""
    name = "deimos-canonical"
    if not any(name in r for r in runs.values()):
        return f"- `{name}` crashes more than every other method: *not run yet*."
    pairs = []
    for cell_runs in runs.values():
        mine = [r["crashes"] for r in cell_runs.get(name, {}).values()]
        for method, seeds in cell_runs.items():
            theirs = [r["crashes"] for r in seeds.values()]
            if method != name and len(theirs) >= 2 and len(mine) >= 2:
                pairs.append(fewer_verdict(theirs, mine))
    total = len(pairs)
    # "More than every method": every comparison must be significant (no correction needed).
    # Its refutation needs one, so that side is Bonferroni-corrected over the comparisons.
    higher = sum(v == "holds" for v, _ in pairs)
    lower = sum(v == "does not hold" and p < ALPHA / total for v, p in pairs)
    verdict = ("does not hold" if lower else "holds" if total and higher == total
               else "inconclusive")
    n = min(len(r[name]) for r in runs.values() if name in r)
    worst = max(r["crashes"] for c in runs.values() for r in c.get(name, {}).values())
    return (f"- `{name}` crashes more than every other method in every cell (paper: ≈ 10 k "
            f"crashes everywhere): *{_verdict(verdict, f'{n} seeds')}* (significantly more in "
            f"{higher} of {total} method-and-cell comparisons, significantly fewer in {lower} "
            f"(Bonferroni over the {total}); "
            f"its highest run anywhere: {worst:.1f}).")


def _equal_tracking_lines(study: Path) -> list[str]:
    path = study / "table_equal_tracking.csv"
    if not path.is_file():
        return []
    rows = [r for r in _csv(path).values() if r["method"] == "deimos"]
    if not rows:
        return []

    def ci(r: dict) -> str:
        low, high = float(r["difference_ci_low"]), float(r["difference_ci_high"])
        if math.isnan(low) or math.isnan(high):  # too few runs to resample (report's section)
            return "(no bootstrap interval)"
        return f"[{low:+.1f}, {high:+.1f}]"

    med = next((r for r in rows if (r["terrain"], float(r["goal_period"])) == ("medium", 2.0)),
               None)
    excluding = [r for r in rows if float(r["difference_ci_low"]) > 0
                 or float(r["difference_ci_high"]) < 0]
    line = ("", "At equal tracking (report, \"Crashes at equal tracking\"; crashes per evaluation "
                "against Uniform's line at the same goal rewards, bootstrap 95 % over runs):")
    text = []
    if med is not None:
        def diff(key: str) -> str:
            return pm(float(med[key]), float(med[f"{key}_se"]), 1, sign=True)

        text.append(f"medium, T = 2 s {diff('difference')} {ci(med)}, against a raw "
                    f"{diff('raw_difference')}")
    rest = [float(r["difference"]) for r in rows if r is not med]
    if rest:
        text.append(f"the other cells {min(rest):+.1f} to {max(rest):+.1f}")
    text.append("intervals that exclude 0: " + (", ".join(
        f"{r['terrain']}, T = {float(r['goal_period']):g} s {ci(r)}" for r in excluding)
        if excluding else "none"))
    return [*line, "; ".join(text) + ".", ""]


def update_readme(study: str | Path, readme: str | Path) -> Path:
    """Replace the README's Results block (between :data:`BEGIN` and :data:`END`)."""
    readme = Path(readme)
    if not readme.is_file():
        raise ValueError(f"--readme {readme} does not exist")
    with readme.open(encoding="utf-8", newline="") as f:
        lines = f.read().splitlines(keepends=True)
    begins, ends, fenced = [], [], False
    for i, line in enumerate(lines):
        if line.lstrip().startswith("```"):
            fenced = not fenced
        elif not fenced and line.startswith(BEGIN):
            begins.append(i)
        elif not fenced and line.rstrip("\r\n") == END:
            ends.append(i)
    if len(begins) != 1 or len(ends) != 1 or ends[0] < begins[0]:
        raise ValueError(f"{readme} must hold, outside code fences, one line starting "
                         f"'{BEGIN}' and after it one line '{END}'; the block is written "
                         f"between them (found {len(begins)} and {len(ends)})")
    (b,), (e,) = begins, ends
    newline = "\r\n" if lines[b].endswith("\r\n") else "\n"
    block = results_block(study, readme).replace("\n", newline)
    tail = lines[e][len(END):]  # the end line's own line ending, if any
    write_text_atomic(readme, "".join(lines[:b]) + block + tail + "".join(lines[e + 1:]))
    return readme


def _verdict(verdict: str, seeds: str) -> str:
    return f"{verdict} at {seeds}"


def _csv(path: Path) -> dict[tuple, dict[str, str]]:
    if not path.is_file():
        raise ValueError(f"{path} does not exist: run `deimos report {path.parent}` first")
    with path.open(newline="") as f:
        return {(r["terrain"], float(r["goal_period"]), r["method"]): r
                for r in csv.DictReader(f)}


def _check_task(study: Path) -> None:
    configs = sorted(study.glob("*/seed*/config.json"))
    if not configs:
        raise ValueError(f"{study} holds no run's config.json (<method>/seed<k>/config.json)")
    for config in configs:
        try:
            task = json.loads(config.read_text())["task"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"{config}: cannot read the run's task ({exc})") from None
        if task != "quad-arm":
            raise ValueError(f"the README block compares with the paper's quad-arm tables; "
                             f"{config} ran task '{task}'")
