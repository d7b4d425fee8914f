#!/usr/bin/env bash
# The README's picture: the built-in Cornell box at 512², the irradiance cache and PT + OIDN in the same 10 s, into
# docs/readme/ (PNG, sRGB). Run it on an idle machine: both are time budgets, so a busy one shortchanges whichever
# runs while it is busy.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
export PATH="$HOME/.cargo/bin:$PATH"
(cd "$here" && cargo build --bin irrcache -q)
out="$here/docs/readme"
mkdir -p "$out"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
bin="$here/target/debug/irrcache"
"$bin" render --time "${SECONDS_EACH:-10}" -q -o "$tmp/ic.exr" --png "$out/cornell-box-ic.png" --stats "$out/cornell-box-ic.json"
"$bin" render --method pt --time "${SECONDS_EACH:-10}" --denoise -q -o "$tmp/pt.exr" --png "$out/cornell-box-pt-oidn.png" \
  --stats "$out/cornell-box-pt-oidn.json"
echo "readme-images.sh: wrote $out/cornell-box-ic.png and $out/cornell-box-pt-oidn.png (and their stats)" >&2
