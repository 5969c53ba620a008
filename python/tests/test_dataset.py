"""dataset(): the same Parquet parts and manifest as the `dataset` command, and its errors."""

import pytest

import baclns_codegen as b
from conftest import ROOT, run

FAMILY = ROOT / "examples" / "dataset" / "family.toml"


def small_family(tmp_path):
    """The example family without trajectories and with n = 2 only (fast rows)."""
    text = []
    for line in FAMILY.read_text().splitlines():
        if line.startswith("[simulation]"):
            break
        text.append("n = [2, 2]" if line.startswith("n = ") else line)
    path = tmp_path / "family.toml"
    path.write_text("\n".join(text) + "\n")
    return path


def files(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_same_files_as_the_command(tmp_path, rust_cli):
    family = small_family(tmp_path)
    out = run([rust_cli, "dataset", "--family", str(family), "--count", "24", "--seed", "5",
               "--shards", "2", "-o", str(tmp_path / "cli")])
    assert out.returncode == 0, out.stderr
    report = b.dataset(family, 24, 5, tmp_path / "py", shards=2)
    assert isinstance(report, b.DatasetReport)
    assert files(tmp_path / "py") == files(tmp_path / "cli")
    assert str(report) == out.stdout.replace(str(tmp_path / "cli"), str(tmp_path / "py"))
    assert report.manifest == str(tmp_path / "py" / "manifest.json")
    assert report.missing == []
    assert [p["ids"] for p in report.parts] == [(0, 12), (12, 24)]
    assert report.rows == sum(p["rows"] for p in report.parts)
    assert report.rows + sum(report.rejected.values()) == 24
    assert set(report.rejected) == {"refused", "uncertified", "too_large", "simulation"}


def test_shards_one_at_a_time(tmp_path):
    family = small_family(tmp_path)
    whole = b.dataset(family, 10, 2, tmp_path / "whole", shards=2)
    second = b.dataset(family, 10, 2, tmp_path / "parts", shard=(1, 2))
    assert second.manifest is None
    assert second.missing == [0]
    assert "manifest.json not written yet" in str(second)
    first = b.dataset(family, 10, 2, tmp_path / "parts", shard=(0, 2))
    assert first.manifest is not None
    assert files(tmp_path / "parts") == files(tmp_path / "whole")
    assert first.rows + second.rows == whole.rows
    assert "DatasetReport" in repr(first)


def test_bad_family_file(tmp_path, rust_cli):
    family = small_family(tmp_path)
    family.write_text(family.read_text().replace("max_degree =", "max_degre ="))
    with pytest.raises(b.SystemFileError) as info:
        b.dataset(family, 4, 1, tmp_path / "out")
    e = info.value
    out = run([rust_cli, "dataset", "--family", str(family), "--count", "4", "--seed", "1",
               "-o", str(tmp_path / "cli")])
    assert out.returncode == 1
    assert out.stderr.splitlines()[0] == "error: " + str(e).splitlines()[0]
    assert e.file == str(family)
    assert e.key == "drift.max_degre"
    assert family.read_text().splitlines()[e.line - 1].startswith("max_degre =")


@pytest.mark.parametrize(
    "count,kwargs,message",
    [
        (0, {}, "at least one row"),
        (4, {"shard": (2, 2)}, "must be below K"),
        (4, {"shards": 0}, "must be within"),
        (4, {"shard": (0, 2), "shards": 2}, "give one of them"),
    ],
    ids=["count_0", "shard_index", "shards_0", "shard_and_shards"],
)
def test_bad_arguments(tmp_path, count, kwargs, message):
    with pytest.raises(ValueError, match=message):
        b.dataset(small_family(tmp_path), count, 1, tmp_path / "out", **kwargs)


def test_missing_family_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        b.dataset(tmp_path / "nope.toml", 4, 1, tmp_path / "out")
