#!/bin/sh
# Regenerate docs/figures/example_*.png, the paper's six examples in safe mode:
#
#     docs/make_figures.sh            (from anywhere; PYTHON=... to pick the interpreter)
#
# It runs `python -m lbcs_ros.viz.figures`; lbcs_ros must be importable (pip install -e .).
set -eu
cd "$(dirname "$0")/.."
exec "${PYTHON:-python3}" -m lbcs_ros.viz.figures --out docs/figures "$@"
