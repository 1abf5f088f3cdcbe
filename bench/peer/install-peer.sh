#!/usr/bin/env bash
# Installs the peer renderer used by bench/peer/peer_compare.py (Mitsuba 3, LLVM
# variant) and the Python packages the comparison needs. Idempotent; not part
# of CI: the test suite never needs Mitsuba.
set -euo pipefail

if ! ls /usr/lib/x86_64-linux-gnu/libLLVM-19.so* >/dev/null 2>&1 &&
   ! ls /usr/lib/*/libLLVM.so.19* >/dev/null 2>&1; then
  apt-get update
  apt-get install -y libllvm19
fi

python3 - <<'PY' 2>/dev/null || python3 -m pip install "mitsuba==3.9.1" "drjit==1.5.0"
import mitsuba, drjit
PY
python3 -c "import numpy, matplotlib" 2>/dev/null || python3 -m pip install numpy matplotlib
python3 -c "import OpenEXR" 2>/dev/null || true   # not needed: EXRs are read with mitsuba's Bitmap

# Print the library path that DRJIT_LIBLLVM_PATH should name (bench scripts find it themselves).
ls /usr/lib/x86_64-linux-gnu/libLLVM*.so* /usr/lib/llvm-19/lib/libLLVM*.so* 2>/dev/null || true
