#!/usr/bin/env bash
# Set-up (scripts/setup.sh) + the whole test suite: what CI runs (.ci/run calls this).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export PATH="$HOME/.cargo/bin:$PATH"
export CARGO_TERM_COLOR=never
# GPU tests fail (not skip) without an adapter: setup.sh installed Mesa's lavapipe, so there must be one
export CI="${CI:-true}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
# the house format first (rustfmt.toml): a diff here fails in seconds, before any build; then clippy, warnings as
# errors (an allowance says why, beside the item it allows)
cargo fmt --all --check
cargo clippy --workspace --all-targets -- -D warnings
# unit + integration tests of every crate, and the criterion benches once each in test mode (no timing)
cargo test --workspace --no-fail-fast --all-targets
# the obvhs-only build (no Embree) must keep working: it is the fallback where Embree 4 is unavailable
cargo test -p irrcache-reference --no-default-features --lib
# the device benchmark rehearsed as it runs there: the pack built (the dev profile reuses this build's artifacts;
# the fixtures stand in for the scenes), then scripts/gpu-bench.sh from the pack with no cargo on PATH, on lavapipe,
# at small sizes; it fails naming any step that failed
PROFILE=dev STANDINS=1 bash scripts/gpu-pack.sh target/gpu-pack
env PATH=/usr/local/bin:/usr/bin:/bin IRRCACHE_REHEARSAL=1 bash scripts/gpu-bench.sh target/gpu-pack target/gpu-rehearsal
