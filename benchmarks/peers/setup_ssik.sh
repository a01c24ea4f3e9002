#!/usr/bin/env bash
# Create benchmarks/.venv-ssik with ssik 8.2.0 (the peer of bench_ik_ssik.py: full solve, seeded solve).
# Run once from anywhere:  bash benchmarks/peers/setup_ssik.sh
# It installs pinned packages from PyPI; the benchmarks themselves never download anything.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/../.venv-ssik"
python="${PYTHON:-python3}"
"$python" -c 'import sys; assert sys.version_info[:2] == (3, 11), "needs Python 3.11 (pins resolved there)"'
"$python" -m venv "$venv"
"$venv/bin/python" -m pip install --quiet -r "$here/requirements-ssik.txt"
"$venv/bin/python" -c 'import ssik, numpy; print("ssik", ssik.__version__, "numpy", numpy.__version__)'
echo "ok: $venv"
