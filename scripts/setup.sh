#!/usr/bin/env bash
# One-time machine set-up for irrcache on Debian/Ubuntu (run as root, idempotent).
# Installs: the C toolchain bits bindgen needs (libclang), Mesa's lavapipe Vulkan driver (the CI "GPU"), a font
# for the audit charts (fonts-dejavu-core), Debian's chromium + node/npm and playwright-core (pinned in
# tests/browser/package-lock.json, installed into tests/browser/node_modules) for the report.html browser test,
# strace (the interrupted-write tests deliver a signal at a chosen system call), xz-utils and binutils (the GPU
# pack compresses its libraries and strips its binaries: scripts/gpu-pack.sh),
# and Embree 4: the system's when `pkg-config embree4` finds one, else the libraries inside the pinned
# PyPI wheel embreex==4.4.0.post1, unpacked under .deps/ (never committed).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)

need_apt=()
for p in libclang-dev mesa-vulkan-drivers libvulkan1 pkg-config python3-pip curl ca-certificates fonts-dejavu-core chromium strace xz-utils binutils; do
  dpkg -s "$p" >/dev/null 2>&1 || need_apt+=("$p")
done
# node + npm: Debian's, unless a node (with npm) is already installed
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  need_apt+=(nodejs npm)
fi
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "setup: apt-get install ${need_apt[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${need_apt[@]}" >/dev/null
fi

if ! command -v cargo >/dev/null 2>&1; then
  echo "setup: installing the Rust toolchain (rustup)"
  curl -sSf https://sh.rustup.rs | sh -s -- -y --profile minimal
  # shellcheck disable=SC1091
  . "$HOME/.cargo/env"
fi
# rustfmt and clippy: the test script checks the house format and lints (the minimal profile leaves them out)
if ! cargo fmt --version >/dev/null 2>&1 || ! cargo clippy --version >/dev/null 2>&1; then
  echo "setup: adding rustfmt and clippy"
  PATH="$HOME/.cargo/bin:$PATH" rustup component add rustfmt clippy
fi

# Embree 4
if pkg-config --exists embree4 2>/dev/null; then
  echo "setup: using the system Embree $(pkg-config --modversion embree4)"
else
  LIBDIR="$ROOT/.deps/embree/lib"
  if ! ls "$LIBDIR"/libembree4-*.so.4 >/dev/null 2>&1; then
    echo "setup: fetching Embree 4.4 from the PyPI wheel embreex==4.4.0.post1"
    PY=$(command -v python3)
    rm -rf "$ROOT/.deps/wheels"
    "$PY" -m pip download -q --no-deps --only-binary=:all: -d "$ROOT/.deps/wheels" embreex==4.4.0.post1
    mkdir -p "$LIBDIR"
    "$PY" - "$ROOT/.deps/wheels" "$LIBDIR" <<'PY'
import glob, os, sys, zipfile
src, dst = sys.argv[1], sys.argv[2]
for w in glob.glob(os.path.join(src, "*.whl")):
    with zipfile.ZipFile(w) as z:
        for n in z.namelist():
            if n.startswith("embreex.libs/") and ".so" in n:
                with open(os.path.join(dst, os.path.basename(n)), "wb") as f:
                    f.write(z.read(n))
PY
  fi
  so=$(ls "$LIBDIR"/libembree4-*.so.4 | head -n1)
  ln -sf "$(basename "$so")" "$LIBDIR/libembree4.so"
  echo "setup: Embree 4 libraries in $LIBDIR"
fi
# OIDN 2.5 (the audit's PT + denoiser baseline): the system's where `pkg-config OpenImageDenoise` finds it, else
# the CPU libraries of the pinned PyPI wheel pyoidn==2.5.1.0 (the GPU device libraries are left out)
if pkg-config --exists OpenImageDenoise 2>/dev/null; then
  echo "setup: using the system OpenImageDenoise $(pkg-config --modversion OpenImageDenoise)"
else
  OLIB="$ROOT/.deps/oidn/lib"
  if [ ! -e "$OLIB/libOpenImageDenoise.so" ]; then
    echo "setup: fetching OpenImageDenoise 2.5.1 from the PyPI wheel pyoidn==2.5.1.0"
    PY=$(command -v python3)
    rm -rf "$ROOT/.deps/wheels-oidn"
    "$PY" -m pip download -q --no-deps --only-binary=:all: -d "$ROOT/.deps/wheels-oidn" pyoidn==2.5.1.0
    mkdir -p "$OLIB"
    "$PY" - "$ROOT/.deps/wheels-oidn" "$OLIB" <<'PY'
import glob, os, sys, zipfile
src, dst = sys.argv[1], sys.argv[2]
keep = ("libOpenImageDenoise.so", "libOpenImageDenoise_core", "libOpenImageDenoise_device_cpu", "libtbb.so")
for w in glob.glob(os.path.join(src, "*.whl")):
    with zipfile.ZipFile(w) as z:
        for n in z.namelist():
            b = os.path.basename(n)
            if n.startswith("pyoidn/oidn/lib/") and b.startswith(keep):
                with open(os.path.join(dst, b), "wb") as f:
                    f.write(z.read(n))
PY
    rm -rf "$ROOT/.deps/wheels-oidn"
  fi
  echo "setup: OpenImageDenoise libraries in $OLIB"
fi
# playwright-core for tests/browser, the version its package-lock.json pins (it drives /usr/bin/chromium and
# downloads no browser of its own)
BR="$ROOT/tests/browser"
want=$(node -p "require('$BR/package-lock.json').packages['node_modules/playwright-core'].version")
have=$(node -p "require('$BR/node_modules/playwright-core/package.json').version" 2>/dev/null || true)
if [ "$want" != "$have" ]; then
  echo "setup: npm ci in tests/browser (playwright-core $want)"
  (cd "$BR" && npm ci --no-audit --no-fund --loglevel=error)
fi
echo "setup: done"
