from pathlib import Path

import pytest

from deimos.atomic import write_atomic, write_text_atomic


def test_write_text_atomic_replaces_the_file_and_leaves_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "done.json"
    assert write_text_atomic(target, "old") == target
    write_text_atomic(target, "new")
    assert target.read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["done.json"]


def test_a_failing_writer_keeps_the_old_file(tmp_path: Path) -> None:
    target = tmp_path / "model_3.pt"
    target.write_text("complete checkpoint")

    def crash_half_way(p: Path) -> None:
        p.write_text("trunc")
        raise OSError("disk full")
    with pytest.raises(OSError, match="disk full"):
        write_atomic(target, crash_half_way)
    assert target.read_text() == "complete checkpoint"
    assert [p.name for p in tmp_path.iterdir()] == ["model_3.pt"]
