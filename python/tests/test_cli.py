"""The `baclns-codegen` command installed by the wheel behaves as the Rust binary."""

import pytest

from conftest import ROOT, run

PENDULUM = str(ROOT / "examples" / "pendulum.toml")
BAD = str(ROOT / "tests" / "systems" / "bad" / "syntax_unclosed_paren.toml")

COMMANDS = [
    ["law", PENDULUM],
    ["law", PENDULUM, "--format", "json"],
    ["law", PENDULUM, "--format", "latex"],
    ["check", PENDULUM],
    ["check", PENDULUM, "--sample-period", "0.01"],
    ["check", PENDULUM, "--sample-period", "10"],
    ["--target", "c", PENDULUM],
    ["--target", "rust", "--float", "f32", "--no-std", PENDULUM],
    ["--target", "python", "--float", "f32", PENDULUM],
    ["--target", "ros2", PENDULUM],
    ["law", BAD],
    ["law", "no-such-file.toml"],
    ["law"],
    ["--bogus"],
    [],
    ["--help"],
    ["law", "--help"],
    ["--version"],
]


@pytest.mark.parametrize("args", COMMANDS, ids=lambda a: " ".join(a).replace(str(ROOT) + "/", "") or "(none)")
def test_same_output_and_status(args, installed_cli, rust_cli):
    got = run([installed_cli, *args])
    want = run([rust_cli, *args])
    assert (got.returncode, got.stdout, got.stderr) == (want.returncode, want.stdout, want.stderr)


def test_exit_codes(installed_cli):
    assert run([installed_cli, "law", PENDULUM]).returncode == 0
    assert run([installed_cli, "law", BAD]).returncode == 1
    assert run([installed_cli, "--bogus"]).returncode == 2


def test_writes_files_like_the_binary(installed_cli, rust_cli, tmp_path):
    for tool, out in ((installed_cli, tmp_path / "py"), (rust_cli, tmp_path / "rs")):
        for args in (["--target", "c", "-o", str(out / "c"), PENDULUM],
                     ["simulate", PENDULUM, "-o", str(out / "sim")]):
            r = run([tool, *args])
            assert r.returncode == 0, r.stderr
    files = sorted(p.relative_to(tmp_path / "py") for p in (tmp_path / "py").rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(tmp_path / "rs") for p in (tmp_path / "rs").rglob("*") if p.is_file())
    assert len(files) > 3
    for f in files:
        assert (tmp_path / "py" / f).read_bytes() == (tmp_path / "rs" / f).read_bytes(), f
