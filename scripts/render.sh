#!/usr/bin/env bash
# Set-up (scripts/setup.sh) + a render. With no arguments: the built-in Cornell box with the irradiance cache in
# 10 s (`render --time 10`: the default method, the anytime cache) -> cornell-box.exr/.png, then PT + OIDN in the
# same 10 s (`--method pt --time 10 --denoise`) -> cornell-box-pt-oidn.exr/.png beside it.
# Any arguments are passed to `irrcache render` instead (e.g. a scene path, --width, --spp, --method).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
bash "$here/scripts/setup.sh" >&2
export PATH="$HOME/.cargo/bin:$PATH"
# built from the checkout, where .cargo/config.toml (OIDN_DIR) applies; the render runs where it was called from
(cd "$here" && cargo build --bin irrcache -q)
if [ $# -eq 0 ]; then
  # the cache's image, then where the strongest baseline (PT + OIDN) gets in the same 10 s, to look at side by side
  "$here/target/debug/irrcache" render --time 10
  "$here/target/debug/irrcache" render --method pt --time 10 --denoise -o cornell-box-pt-oidn.exr
  echo "render.sh: cornell-box.png is the irradiance cache's 10 s; cornell-box-pt-oidn.png is PT + OIDN's (a 10 s render, then the denoise)" >&2
  exit 0
fi
exec "$here/target/debug/irrcache" render "$@"
