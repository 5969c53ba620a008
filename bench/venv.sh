# Sourced by bench/baclns.sh and bench/baclns_sim.sh from the crate root: makes the virtual
# environment target/bench-venv with BaCLNS and what it needs from PyPI (once), and sets
# `venv` to it.
venv=target/bench-venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check "BaCLNS==0.1.1" sympy numpy
fi
