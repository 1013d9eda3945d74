#!/usr/bin/env bash
# Run the whole test suite (sets up .venv first if needed). Extra arguments go to pytest.
# Two pytest-xdist workers: the graph tests one at a time in two groups (the colcon install and
# the node graphs, test/conftest.py), the pure tests beside them; -n 0 runs it in one process.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/bootstrap.sh" --launch-testing
cd "$root"
exec "$root/.venv/bin/python" -m pytest -n 2 --dist loadgroup "$@"
