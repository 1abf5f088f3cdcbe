#!/usr/bin/env bash
# Builds the Debian packages into build-package/:
#   dtracer-client_VERSION_ARCH.deb  a render node: dtracer_client (and dtracer_client_avx512,
#                                    which it runs on an AVX-512 CPU), dtracer-client@.service
#   dtracer-server_VERSION_ARCH.deb  the display server
# Depends are computed from the linked libraries (dpkg-shlibdeps).
#   scripts/package.sh          # both (after scripts/install-deps.sh server)
#   scripts/package.sh client   # the client's only (after scripts/install-deps.sh client)
# docs/farm.md says how to install and run them.
set -euo pipefail
cd "$(dirname "$0")/.."
case "${1:-all}" in
  client) options=(-DDTRACER_SERVER=OFF) targets=(dtracer_client dtracer_client_avx512) ;;
  all) options=(-DDTRACER_SERVER=ON) targets=(dtracer_client dtracer_client_avx512 dtracer_server) ;;
  *) echo "usage: $0 [client|all]" >&2; exit 2 ;;
esac
# Only the programs: no tests or benchmarks built for `cpack`.
cmake -S . -B build-package -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=/usr \
    -DDTRACER_TESTS=OFF -DCMAKE_SKIP_INSTALL_ALL_DEPENDENCY=ON "${options[@]}" >/dev/null
cmake --build build-package --target "${targets[@]}" -j "$(nproc)"
rm -f build-package/*.deb
(cd build-package && cpack -G DEB >/dev/null)
for deb in build-package/*.deb; do
  echo "$deb: $(dpkg-deb -f "$deb" Depends)"
done
