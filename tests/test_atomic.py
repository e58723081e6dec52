"""The one atomic writer: a file appears under its name complete, or not at all."""

import json

import pytest

from dltlab import atomic


def test_write_json_and_text_leave_no_temporary(tmp_path):
    atomic.write_json(tmp_path / "a.json", {"x": [1, 2]}, indent=1, sort_keys=True)
    assert json.loads((tmp_path / "a.json").read_text()) == {"x": [1, 2]}
    atomic.write_text(tmp_path / "b.txt", "hello\n")
    assert (tmp_path / "b.txt").read_text() == "hello\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.txt"]


def test_a_failing_writer_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "report.json"
    target.write_text("old\n")

    def broken(tmp):
        tmp.write_text("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        atomic.write_with(target, broken)
    assert target.read_text() == "old\n" and sorted(tmp_path.iterdir()) == [target]


def test_nan_is_refused_before_anything_is_written(tmp_path):
    with pytest.raises(ValueError):
        atomic.write_json(tmp_path / "n.json", {"x": float("nan")})
    assert list(tmp_path.iterdir()) == []


def test_temporary_names_keep_the_suffix_and_are_hidden(tmp_path):
    t = atomic.temporary_name(tmp_path / "000001.png")
    assert t.name == ".000001.part.png" and atomic.is_temporary(t)
    assert not atomic.is_temporary(tmp_path / "000001.png")
