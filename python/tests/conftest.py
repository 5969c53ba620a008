"""Shared fixtures: the repository's examples and the Rust command line to compare with.

``BACLNS_CLI`` names the Rust binary (``.ci/run`` sets it to ``target/debug/baclns-codegen``).
Without it the tests that compare with the binary skip, or fail when
``BACLNS_REQUIRE_ALL_TOOLS=1`` (as in CI), as the Rust tests do for missing tools.
"""

import importlib
import importlib.util
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLES = sorted(
    [p for p in (ROOT / "examples").glob("*.toml")]
    + [p for p in (ROOT / "examples" / "baclns_failures").glob("*.toml")]
    + [p for p in (ROOT / "examples" / "adaptive").glob("*.toml")]
    + [ROOT / "examples" / "systems" / "template.toml"]
)

# Beyond the examples, for evaluation: a Taylor-lowered law (the program of a long chain)
# and a law that calls every function of the grammar.
EXTRA = [
    ROOT / "tests" / "systems" / "sin_chain_6.toml",
    pathlib.Path(__file__).resolve().parent / "systems" / "functions.toml",
]


def example_id(path):
    for base in (ROOT / "examples", ROOT):
        if path.is_relative_to(base):
            return str(path.relative_to(base))
    return str(path)


def require(tool):
    """Skip (or fail in CI) when a tool is missing."""
    message = f"{tool} is not available"
    if os.environ.get("BACLNS_REQUIRE_ALL_TOOLS") == "1":
        pytest.fail(message + " (BACLNS_REQUIRE_ALL_TOOLS=1)")
    pytest.skip(message)


def import_or_require(name):
    """The optional package `name` (SymPy, matplotlib), or skip (fail in CI) without it."""
    try:
        return importlib.import_module(name)
    except ImportError:
        require(f"the Python package {name}")


@pytest.fixture(scope="session")
def rust_cli():
    """The path of the Rust binary."""
    path = os.environ.get("BACLNS_CLI")
    if not path or not os.access(path, os.X_OK):
        require("the Rust binary (set BACLNS_CLI)")
    return str(pathlib.Path(path).resolve())


@pytest.fixture(scope="session")
def installed_cli():
    """The `baclns-codegen` command installed by the wheel (next to this interpreter)."""
    here = pathlib.Path(sys.executable).parent / "baclns-codegen"
    path = str(here) if here.exists() else shutil.which("baclns-codegen")
    if path is None:
        pytest.fail("the wheel did not install the baclns-codegen command")
    return path


def run(cmd, cwd=ROOT):
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)


def import_file(path, name):
    """Import the Python file `path` as the module `name`."""
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
