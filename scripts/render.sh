#!/usr/bin/env bash
# Set-up (scripts/setup.sh) + a render. With no arguments: the built-in Cornell box with the irradiance cache in
# 10 s (`--method ic --time 10`: the anytime cache) -> cornell-box.exr/.png.
# Any arguments are passed to `irrcache render` instead (e.g. a scene path, --width, --spp, --method).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
bash "$here/scripts/setup.sh" >&2
export PATH="$HOME/.cargo/bin:$PATH"
# built from the checkout, where .cargo/config.toml (OIDN_DIR) applies; the render runs where it was called from
(cd "$here" && cargo build --bin irrcache -q)
if [ $# -eq 0 ]; then
  set -- --method ic --time 10
fi
exec "$here/target/debug/irrcache" render "$@"
