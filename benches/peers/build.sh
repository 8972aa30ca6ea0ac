#!/usr/bin/env bash
# Builds the peer benchmarks (pin_kernels, qp_wbc) with g++ against the PyPI `pin` wheel's
# Pinocchio headers/libraries and the cmeel Eigen, urdfdom-headers and ProxSuite headers of a venv.
# Usage: benches/peers/build.sh [--force]   (Python: $PYTHON, else $VIRTUAL_ENV/bin/python,
# else .venv/bin/python at the repository root). Binaries: out/bench/peers-bin/. Idempotent: a
# target is rebuilt only when a source or the flags changed.
# No -march=native: the wheel's libraries are built without AVX, and Eigen's alignment (16 bytes
# for SSE2) must match theirs (ABI of the Eigen members of pinocchio::Model/Data).
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
FORCE=0
[ "${1:-}" = "--force" ] && FORCE=1

if [ -n "${PYTHON:-}" ]; then PY="$PYTHON"
elif [ -n "${VIRTUAL_ENV:-}" ]; then PY="$VIRTUAL_ENV/bin/python"
else PY="$ROOT/.venv/bin/python"; fi
[ -x "$PY" ] || { echo "build.sh: no Python at $PY (set PYTHON or VIRTUAL_ENV)" >&2; exit 2; }
command -v "${CXX:-g++}" >/dev/null || { echo "build.sh: no C++ compiler (${CXX:-g++})" >&2; exit 2; }
CXX="${CXX:-g++}"

PREFIX="$("$PY" -c 'import pathlib, sysconfig; print(pathlib.Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix")')"
need() { [ -e "$PREFIX/$1" ] || { echo "build.sh: missing $PREFIX/$1 ($2; pip install -r harness/requirements.txt)" >&2; exit 2; }; }
need include/pinocchio/config.hpp "pin wheel"
need include/eigen3/Eigen/Core "cmeel-eigen"
need include/urdfdom_headers/urdf_model/model.h "cmeel-urdfdom-headers"
need include/proxsuite/proxqp/dense/dense.hpp "proxsuite wheel"
need lib/libpinocchio_default.so "pin wheel"

OUT="$ROOT/out/bench/peers-bin"
mkdir -p "$OUT"
CXXFLAGS=(-std=c++17 -O3 -DNDEBUG -Wall -Wno-deprecated-declarations
  -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12
  -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION -DPINOCCHIO_WITH_URDFDOM
  -DPINOCCHIO_URDFDOM_HEADERS_MAJOR_VERSION=3 -DPINOCCHIO_URDFDOM_HEADERS_MINOR_VERSION=0
  -DPINOCCHIO_URDFDOM_HEADERS_PATCH_VERSION=0
  -isystem "$PREFIX/include" -isystem "$PREFIX/include/eigen3"
  -isystem "$PREFIX/include/urdfdom_headers" -isystem "$PREFIX/include/urdfdom")
LDFLAGS=(-L"$PREFIX/lib" -Wl,-rpath,"$PREFIX/lib"
  -lpinocchio_parsers -lpinocchio_default -lurdfdom_model -lboost_filesystem -lboost_serialization)

STAMP="$OUT/flags.txt"
FLAGS_NOW="$CXX ${CXXFLAGS[*]} ${LDFLAGS[*]}"
if [ "$(cat "$STAMP" 2>/dev/null)" != "$FLAGS_NOW" ]; then FORCE=1; fi

# stale TARGET DEPS...: true when TARGET is missing or older than a dependency.
stale() {
  local t="$1"; shift
  [ "$FORCE" = 1 ] && return 0
  [ -e "$t" ] || return 0
  local d
  for d in "$@"; do [ "$d" -nt "$t" ] && return 0; done
  return 1
}

if stale "$OUT/common.o" "$HERE/common.cpp" "$HERE/common.hpp"; then
  echo "== g++ common.o"
  "$CXX" "${CXXFLAGS[@]}" -c "$HERE/common.cpp" -o "$OUT/common.o"
fi
for prog in pin_kernels pin_robots qp_wbc; do
  if stale "$OUT/$prog" "$HERE/$prog.cpp" "$HERE/common.hpp" "$OUT/common.o"; then
    echo "== g++ $prog (about a minute)"
    "$CXX" "${CXXFLAGS[@]}" "$HERE/$prog.cpp" "$OUT/common.o" -o "$OUT/$prog" "${LDFLAGS[@]}"
  fi
done
echo "$FLAGS_NOW" > "$STAMP"
echo "built: $OUT/pin_kernels $OUT/pin_robots $OUT/qp_wbc"
