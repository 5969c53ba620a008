"""SystemFileError: the command line's message and where, on bad files."""

import pytest

import baclns_codegen as b
from conftest import ROOT, run

BAD = ROOT / "tests" / "systems" / "bad"

# (file, key, line, column): five kinds of mistakes. The lines are those of the key in
# the file (checked by hand).
CASES = [
    # An expression that does not parse: the column inside the string.
    ("syntax_unclosed_paren.toml", "dynamics.x2", 11, 1),
    # A TOML syntax error: no key; line and column in the file.
    ("toml_syntax_missing_equals.toml", None, 14, 9),
    # An unknown key (in a table).
    ("unknown_key_controller.toml", "controller.gain", 14, None),
    # A value of the wrong size.
    ("gains_too_few.toml", "controller.gains", 14, None),
    # A key of a dotted table ([simulation.parameters]).
    ("simulation_parameter_inf.toml", "simulation.parameters.a", 14, None),
    # A design error found after parsing (by derive()).
    ("nonaffine_input_sin.toml", "dynamics.x2", 11, 12),
]


def test_is_a_value_error():
    assert issubclass(b.SystemFileError, ValueError)
    assert b.SystemFileError.__module__ == "baclns_codegen"


@pytest.mark.parametrize("name,key,line,column", CASES, ids=[c[0] for c in CASES])
def test_bad_file(name, key, line, column, rust_cli):
    path = BAD / name
    with pytest.raises(b.SystemFileError) as info:
        b.load(path).derive()
    e = info.value
    out = run([rust_cli, "law", str(path)])
    assert out.returncode == 1
    assert out.stderr == f"error: {e}\n"
    assert (e.file, e.key, e.line, e.column) == (str(path), key, line, column)


def test_loads_names_string():
    with pytest.raises(b.SystemFileError) as info:
        b.loads('name = "s"\nstates = ["x"]\ninput = "u"\n[dynamics]\nx = "u +"\n')
    e = info.value
    assert str(e).startswith("<string>: dynamics.x, column ")
    assert (e.file, e.key, e.line) == ("<string>", "dynamics.x", 5)


def test_syntax_error_line():
    with pytest.raises(b.SystemFileError) as info:
        b.loads('name = "s"\nstates = ["x"\ninput = "u"\n')
    assert info.value.key is None
    assert info.value.line is not None


def test_missing_file():
    with pytest.raises(FileNotFoundError, match="no-such.toml: cannot read the file"):
        b.load("no-such.toml")
