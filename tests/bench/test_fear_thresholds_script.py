"""bench/fear_thresholds.py prints a run's rescored fear per checkpoint."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest


def test_prints_a_row_per_warm_checkpoint_and_refuses_other_samplers(
        tmp_path: Path, run_bench: Callable[..., list[str]],
        tiny_fear_run: Callable[..., Path]) -> None:
    out = tiny_fear_run(tmp_path / "run")
    args = (out, "--thresholds", "0.2", "0.5", "--quick")
    lines = run_bench("fear_thresholds", *args)
    rows = [line.split() for line in lines[2:-1]]
    assert rows and len(rows) <= 3                       # --quick: at most 3 checkpoints
    saved = {int(p.stem.split("_")[1]) for p in (out / "checkpoints").glob("model_*.pt")}
    for row in rows:
        assert int(row[0]) in saved and len(row[1].split("/")) == 3
    assert lines[-1].lstrip().startswith("last 25%")
    progress = out / "progress.csv"
    rows = progress.read_text().splitlines()
    column = rows[0].split(",").index("sampler/pass_fraction")
    fields = rows[-1].split(",")
    fields[column] = "n/a"  # a corrupt field: named, not a traceback
    progress.write_text("\n".join([*rows[:-1], ",".join(fields)]) + "\n")
    with pytest.raises(SystemExit, match=r"column 'sampler/pass_fraction': 'n/a' is not a number"):
        run_bench("fear_thresholds", *args)
    (out / "config.json").write_text((out / "config.json").read_text().replace(
        '"sampler": "deimos"', '"sampler": "uniform"'))
    with pytest.raises(SystemExit, match="ran 'uniform'"):
        run_bench("fear_thresholds", *args)
