#!/usr/bin/env bash
# Installs what bench/accuracy/plot_accuracy.py needs (matplotlib, numpy) for the
# current python3. Not part of CI: only the accuracy plots use it.
set -euo pipefail
PYTHON=${PYTHON:-python3}
if "$PYTHON" -c 'import matplotlib, numpy' 2>/dev/null; then
  echo "install-plot: matplotlib and numpy are already there"
  exit 0
fi
"$PYTHON" -m pip install --quiet 'matplotlib>=3.6' 'numpy>=1.23'
"$PYTHON" -c 'import matplotlib, numpy; print("install-plot: matplotlib", matplotlib.__version__, "numpy", numpy.__version__)'
