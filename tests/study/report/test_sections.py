"""The report's sections rendered from an analysis of hand-made study files."""

from __future__ import annotations

from pathlib import Path

from study_files import write_evals

from deimos.study.analysis.analyse import analyse
from deimos.study.grid.rescore import CSV_NAME, Rescored, write_threshold_csv
from deimos.study.report import sections


def _thresholds_section(root: Path) -> list[str]:
    return sections.thresholds(analyse(root)).lines


def test_the_thresholds_section_averages_each_runs_tail_then_seeds(tmp_path: Path) -> None:
    write_evals(tmp_path, [{"sampler": "deimos", "seed": s, "iteration": 0, "terrain": "medium",
                            "goal_period": 2.0, "crashes": 1.0} for s in (0, 1)])
    assert _thresholds_section(tmp_path) == []
    # Seed 0: only iteration 100 is in the last 25 % (>= 75). Seed 1: 80 and 100 are, so its
    # tail mean at τ = 0.5 is (0.5, 0.3, 0.6) with state share 0.8.
    def write(seed: int, table: dict, method: str = "deimos") -> None:
        (tmp_path / method / f"seed{seed}").mkdir(parents=True, exist_ok=True)
        write_threshold_csv(table, tmp_path / method / f"seed{seed}" / CSV_NAME)

    write(0, {0: Rescored({0.5: (1.0, 0.0, 0.0)}, 0.1),
              100: Rescored({0.5: (0.2, 0.6, 0.3)}, 0.8)})
    write(1, {80: Rescored({0.5: (0.4, 0.2, 0.5)}, 0.9),
              100: Rescored({0.5: (0.6, 0.4, 0.7)}, 0.7)})
    lines = _thresholds_section(tmp_path)
    assert lines[0] == "## The fear at other thresholds"
    assert "`deimos` (2 seeds; state share of the fear's variance 0.80 ± 0.00):" in lines
    # Over seeds: pass (0.2 + 0.5) / 2 = 0.35, fallback (0.6 + 0.3) / 2 = 0.45, mixed
    # (0.3 + 0.6) / 2 = 0.45; each SE = |a - b| / 2 = 0.15.
    assert "| 0.5 | 0.35 ± 0.15 | 0.45 ± 0.15 | 0.45 ± 0.15 |" in lines
    assert not any("deimos-min-threshold" in line for line in lines)
    # A τ sweep's runs, collected as their own method, get their own table.
    write(0, {100: Rescored({0.3: (0.5, 0.25, 0.5)}, 0.6)}, method="deimos-tau0.3")
    lines = _thresholds_section(tmp_path)
    # One seed has no SE: the means alone.
    assert "`deimos-tau0.3` (1 seed; state share of the fear's variance 0.60):" in lines
    assert "| 0.3 | 0.50 | 0.25 | 0.50 |" in lines
