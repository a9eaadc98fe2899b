"""Print whether the report's crashes-at-equal-tracking verdict depends on the line's form.

Run:  python bench/equal_tracking_forms.py STUDY [--baseline uniform] [--reps 2000]

The report fits crashes as a straight line of the goal rewards to the baseline's evaluation
points. Policies early in training (standing: few crashes, low reward) may bend the true
relation, so this refits it with each group's square added, then with the squares and every
pair's product (a full quadratic), and prints per cell and method the difference at equal
tracking under each form: mean ± SE over runs and the bootstrap 95 % interval, as
:mod:`deimos.study.analysis.equal_tracking` computes them. If the sign or the interval moves
with the form, the report's line is not to be trusted there.
"""

from __future__ import annotations

import argparse
import itertools
import math
from pathlib import Path

from deimos.study.analysis import equal_tracking
from deimos.study.analysis.load import Observations, goal_groups, load_evals
from deimos.study.report.tables import pm

FORMS = ("linear", "squares", "quadratic")
"""The line's forms: the rewards; plus their squares; plus every pair's product."""


def expand(rows: list[dict], groups: list[str]) -> dict[str, list[str]]:
    """Add square and product columns to ``rows`` (in place); each form's feature names."""
    pairs = list(itertools.combinations(groups, 2))
    for r in rows:
        if all(f"goal_reward/{g}" in r for g in groups):
            for g in groups:
                r[f"goal_reward/{g}^2"] = r[f"goal_reward/{g}"] ** 2
            for a, b in pairs:
                r[f"goal_reward/{a}*{b}"] = r[f"goal_reward/{a}"] * r[f"goal_reward/{b}"]
    squares = [*groups, *(f"{g}^2" for g in groups)]
    return {"linear": groups, "squares": squares,
            "quadratic": [*squares, *(f"{a}*{b}" for a, b in pairs)]}


def differences(rows: Observations, features: list[str], baseline: str, reps: int
                ) -> dict[tuple[str, float, str], dict]:
    """The equal-tracking table's rows for one form, keyed by (terrain, T, method)."""
    found = equal_tracking.difference_table(rows, features, baseline, reps)
    return {} if found is None else {(r["terrain"], float(r["goal_period"]), r["method"]): r
                                     for r in found[0] if r["method"] != baseline}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("study", type=Path)
    parser.add_argument("--baseline", default="uniform")
    parser.add_argument("--reps", type=int, default=equal_tracking.BOOTSTRAP_REPS,
                        help="bootstrap resamples per interval")
    args = parser.parse_args()
    rows = load_evals(args.study)
    if not rows:
        raise SystemExit(f"no evaluation records under {args.study} (<method>/seed<k>/eval.jsonl)")
    groups = goal_groups(rows)
    forms = expand(rows, groups)
    table = Observations.from_records(rows)
    tables = {form: differences(table, forms[form], args.baseline, args.reps) for form in FORMS}
    if not tables["linear"]:
        raise SystemExit(f"{args.study}: no cell has a line to judge by (it needs goal rewards "
                         f"and two '{args.baseline}' runs whose points determine it)")
    print(f"difference at equal tracking against {args.baseline} (crashes per evaluation): "
          "mean ± SE [bootstrap 95 %]; goal groups: " + ", ".join(groups))
    print("| terrain | T | method | runs | " + " | ".join(FORMS) + " |")
    print("|---|---|---|---|" + "---|" * len(FORMS))
    for key in sorted(tables["linear"]):
        cells = []
        for form in FORMS:
            r = tables[form].get(key)
            if r is None:
                cells.append("-")
                continue
            ci = "" if math.isnan(r["difference_ci_low"]) else \
                f" [{r['difference_ci_low']:+.1f}, {r['difference_ci_high']:+.1f}]"
            cells.append(pm(r["difference"], r["difference_se"], 1, sign=True) + ci)
        print(f"| {key[0]} | {key[1]} | {key[2]} | {tables['linear'][key]['runs']} | "
              + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
