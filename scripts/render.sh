#!/usr/bin/env bash
# Set-up (scripts/setup.sh) + a render. With no arguments: the built-in Cornell box -> cornell-box.exr/.png.
# Any arguments are passed to `irrcache render` (e.g. a scene path, --width, --spp, --method).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
bash "$here/scripts/setup.sh" >&2
export PATH="$HOME/.cargo/bin:$PATH"
cargo build --manifest-path "$here/Cargo.toml" --bin irrcache -q
exec "$here/target/debug/irrcache" render "$@"
