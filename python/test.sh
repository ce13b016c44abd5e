#!/usr/bin/env bash
# Tests of the Python package (docs/python.md): a virtualenv under the git-ignored target/,
# the package with its test extras, the binary and the Voronoi example the tests run, pytest.
# Extra arguments go to pytest. pytest's exit code is the script's (5, no test ran, fails).
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/python-venv
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -e "python[test]"
cargo build --bin pairdrag --example voronoi_cells
"$venv/bin/python" -m pytest python/tests "$@"
