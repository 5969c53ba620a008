"""The type stubs (`baclns_codegen/_native.pyi`) against the native module."""

import subprocess
import sys

from conftest import import_or_require


def test_stubs_match_the_module(tmp_path):
    import_or_require("mypy")
    # mypy's stubtest: every name, signature and class of the module is in the stubs and
    # agrees with them (run outside the source tree, on the installed package).
    out = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "baclns_codegen._native"],
        cwd=tmp_path, capture_output=True, text=True,
    )
    assert out.returncode == 0, out.stdout + out.stderr
