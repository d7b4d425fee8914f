#!/usr/bin/env bash
# irrcache's CPU path tracer against Mitsuba 3 (llvm_ad_rgb), side by side.
#
#   scripts/bench-vs-mitsuba.sh [OUT] [--quick] [--width W] [--spp N] [--rounds K]
#                               [--scenes cornell,sponza,sibenik] [--irrcache PATH] [more: --help]
#
# Sets itself up (once): Debian's libllvm19 when no libLLVM >= 16 is found (apt-get; Dr.Jit's LLVM
# backend needs it), a venv in .deps/mitsuba-venv with pinned mitsuba + numpy from PyPI; exports
# DRJIT_LIBLLVM_PATH.  Then scripts/bench_vs_mitsuba.py renders every scene with both renderers,
# interleaved (Mitsuba, irrcache, Mitsuba, irrcache, ...), at equal resolution, spp, depth (irrcache
# --set pt.max_diffuse_bounces=2 = Mitsuba path max_depth 4), Russian roulette (irrcache rr_start 3 = Mitsuba
# rr_depth 3), box filter, independent sampler and thread count (2), prints a markdown table (seconds,
# samples/s, ratio irrcache/Mitsuba, image agreement) and writes OUT/bench-vs-mitsuba.json and the EXRs.
# OUT defaults to target/bench-vs-mitsuba.  Defaults: Cornell box 256x256 at 1024 spp (the issue's
# setting), Sponza and Sibenik 480x270 at 512 spp (about a minute per render on 2 quiet cores); --quick: a smoke run of a few minutes.
# Needs target/release/irrcache (cargo build --release) or --irrcache PATH.  Exit 3: an image mismatch.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
MITSUBA_VERSION=${MITSUBA_VERSION:-3.9.1}
NUMPY_VERSION=${NUMPY_VERSION:-2.4.6}
VENV=${MITSUBA_VENV:-$ROOT/.deps/mitsuba-venv}

OUT=target/bench-vs-mitsuba
if [[ $# -gt 0 && $1 != -* ]]; then OUT=$1; shift; fi

find_llvm() {
  local f
  for f in "${DRJIT_LIBLLVM_PATH:-}" /usr/lib/x86_64-linux-gnu/libLLVM.so.{21,20,19,18,17,16}* \
           /usr/lib/llvm-{21,20,19,18,17,16}/lib/libLLVM*.so* /usr/lib/x86_64-linux-gnu/libLLVM-{21,20,19,18,17,16}.so; do
    [[ -n $f && -e $f ]] && { echo "$f"; return 0; }
  done
  return 1
}
if ! LLVM=$(find_llvm); then
  echo "bench-vs-mitsuba: no libLLVM >= 16; installing Debian's libllvm19" >&2
  SUDO=; [[ $(id -u) -ne 0 ]] && SUDO=sudo
  $SUDO apt-get install -y libllvm19 >/dev/null || { $SUDO apt-get update >/dev/null && $SUDO apt-get install -y libllvm19 >/dev/null; }
  LLVM=$(find_llvm) || { echo "bench-vs-mitsuba: libLLVM still not found; set DRJIT_LIBLLVM_PATH" >&2; exit 1; }
fi
export DRJIT_LIBLLVM_PATH=$LLVM

if ! "$VENV/bin/python" -c "import mitsuba, numpy, sys; sys.exit(mitsuba.__version__ != '$MITSUBA_VERSION')" 2>/dev/null; then
  echo "bench-vs-mitsuba: setting up $VENV (mitsuba==$MITSUBA_VERSION numpy==$NUMPY_VERSION)" >&2
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install -q "mitsuba==$MITSUBA_VERSION" "numpy==$NUMPY_VERSION"
fi
echo "# libLLVM: $DRJIT_LIBLLVM_PATH; load average: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
exec "$VENV/bin/python" scripts/bench_vs_mitsuba.py "$OUT" "$@"
