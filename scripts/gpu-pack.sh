#!/usr/bin/env bash
# Builds the pack that scripts/gpu-bench.sh runs on a machine with a GPU and nothing else: no Rust toolchain, no
# registry, no network, 64 MiB carried in with the tree. Runs here (after scripts/setup.sh).
#   bash scripts/gpu-pack.sh [PACK]        (default pack/, ignored by git; carry it: `run carry=["pack"]`)
# The pack holds:
#   bin/irrcache   stripped, Embree 4 for the CPU baselines, no OIDN (its 50 MB of weights cannot travel: the
#                  device's audit has no PT + OIDN rows)
#   bin/diff       the GPU ≡ CPU differential tests (tests/diff), run there with IRRCACHE_ROOT=<the tree>
#   lib.tar.xz     the Embree and TBB libraries the binaries load (ldd's list), unpacked there into a temp folder
#   deb/           the Vulkan loader (libvulkan1), unpacked there only where the machine has none
#   scenes/ROLE/   sponza, sibenik, classroom: the notex .glb with its licence (STANDINS=1: fixtures instead)
#   MANIFEST.json  commit, profile, features, sizes
# PROFILE=dev reuses the test build's optimised artifacts (the rehearsal in CI); the default is release.
# SCENES=DIR names the scenes folder (default ../shared/scenes, else shared/scenes). Fails naming what is missing,
# and when the pack is over LIMIT_MIB (default 60).
set -euo pipefail
cd "$(dirname "$0")/.."
PACK="${1:-pack}"
PROFILE="${PROFILE:-release}"
LIMIT_MIB="${LIMIT_MIB:-60}"
export PATH="$HOME/.cargo/bin:$PATH"
die() { echo "gpu-pack: $*" >&2; exit 1; }
command -v cargo >/dev/null || die "no cargo on PATH (run scripts/setup.sh first)"
command -v strip >/dev/null || die "no strip (binutils)"
# STANDINS=1 packs the fixtures in the scenes' places (the CI rehearsal, which must not need ../shared)
STANDINS="${STANDINS:-0}"
SCENES="${SCENES:-}"
if [ "$STANDINS" != 1 ] && [ -z "$SCENES" ]; then
  for d in ../shared/scenes shared/scenes; do [ -d "$d/dabrovic-sponza" ] && SCENES="$d" && break; done
fi
[ "$STANDINS" = 1 ] || { [ -n "$SCENES" ] && [ -d "$SCENES" ]; } || die "no scenes folder (set SCENES=DIR; it holds dabrovic-sponza/, sibenik/, classroom/; or STANDINS=1)"

# Embree for the CPU baselines, no OIDN; the same features for the binary and the differential tests
feat=(--no-default-features --features embree)
prof=(--profile "$PROFILE")
echo "gpu-pack: building irrcache and tests/diff ($PROFILE, ${feat[*]})" >&2
json="$(mktemp)"
trap 'rm -f "$json"' EXIT
cargo build "${prof[@]}" "${feat[@]}" --bin irrcache --message-format=json-render-diagnostics > "$json"
cargo test "${prof[@]}" "${feat[@]}" --test diff --no-run --message-format=json-render-diagnostics >> "$json"
# the executables cargo reports (the test binary's name carries a hash)
exe() { python3 - "$json" "$1" <<'PY'
import json, sys
path, want = sys.argv[1], sys.argv[2]
found = None
for line in open(path):
    try:
        m = json.loads(line)
    except ValueError:
        continue
    if m.get("reason") == "compiler-artifact" and m.get("executable") and m["target"]["name"] == want:
        found = m["executable"]
print(found or "")
PY
}
bin="$(exe irrcache)"; diff="$(exe diff)"
[ -x "$bin" ] || die "cargo reported no irrcache executable"
[ -x "$diff" ] || die "cargo reported no tests/diff executable"

# a fresh pack: nothing of an older one is left to be carried by mistake
rm -rf "$PACK"
mkdir -p "$PACK/bin" "$PACK/deb" "$PACK/scenes"
strip -o "$PACK/bin/irrcache" "$bin"
strip -o "$PACK/bin/diff" "$diff"

# the libraries outside the system's folders that the binaries load (Embree, TBB from .deps/), under the names
# the binaries ask for; OIDN must not be among them
libs="$(mktemp -d)"
for b in "$PACK/bin/irrcache" "$PACK/bin/diff"; do
  ldd "$b" | awk '$2 == "=>" && $3 ~ /^\// { print $1, $3 }' | while read -r name path; do
    case "$path" in
      /lib/* | /usr/lib/* | /lib64/* | /usr/lib64/*) ;;
      *) cp -L "$path" "$libs/$name" ;;
    esac
  done
  if ldd "$b" | grep -q "not found"; then die "$b: $(ldd "$b" | grep 'not found' | head -1)"; fi
done
ls "$libs" | grep -qi oidn && die "the pack's binaries link OpenImageDenoise (built with the denoise feature?)"
ls "$libs" | grep -qi embree || die "the pack's binary does not link Embree (its CPU baselines would be obvhs)"
tar -C "$libs" -cJf "$PACK/lib.tar.xz" .
rm -rf "$libs"

# the Vulkan loader for a machine that has the NVIDIA driver but no libvulkan.so.1 (amd64, whatever this machine is)
if command -v apt-get >/dev/null; then
  lists="$(mktemp -d)"
  o=(-oAPT::Architecture=amd64 -oAPT::Architectures=amd64 "-oDir::State::Lists=$lists")
  mkdir -p "$lists/partial"
  if apt-get "${o[@]}" update -qq >/dev/null 2>&1 && (cd "$PACK/deb" && apt-get "${o[@]}" download -qq libvulkan1 >/dev/null 2>&1); then
    :
  else
    echo "gpu-pack: warning: could not download libvulkan1; the device must have its own Vulkan loader" >&2
  fi
  rm -rf "$lists"
fi

# the scenes the bench measures, one folder per role (gpu-bench.sh renders the one scene file in each), with
# their licences
if [ "$STANDINS" = 1 ]; then
  cp -r fixtures/teapot "$PACK/scenes/sponza"
  cp -r fixtures/cornell-box "$PACK/scenes/classroom"
  cp -r fixtures/cornell-box "$PACK/scenes/sibenik"
else
  for role in sponza=dabrovic-sponza/sponza-notex.glb sibenik=sibenik/sibenik-notex.glb classroom=classroom/classroom-notex.glb; do
    s="${role#*=}" d="$PACK/scenes/${role%%=*}"
    [ -f "$SCENES/$s" ] || die "missing scene $SCENES/$s"
    mkdir -p "$d"
    cp "$SCENES/$s" "$d/"
    for l in README.md LICENSE.txt copyright.txt; do [ -f "$SCENES/$(dirname "$s")/$l" ] && cp "$SCENES/$(dirname "$s")/$l" "$d/"; done
  done
fi

# what the pack is, for the bench's table and for whoever reads OUT
commit="$(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
dirty="$(git status --porcelain --untracked-files=no 2>/dev/null | grep -q . && echo true || echo false)"
python3 - "$PACK" "$commit" "$dirty" "$PROFILE" "${feat[*]}" "$STANDINS" <<'PY'
import json, os, sys, time
pack, commit, dirty, profile, features, standins = sys.argv[1:7]
files = {}
for root, _, names in os.walk(pack):
    for n in names:
        p = os.path.join(root, n)
        files[os.path.relpath(p, pack)] = os.path.getsize(p)
m = {"commit": commit, "dirty": dirty == "true", "scene_standins": standins == "1", "profile": profile, "cargo_features": features,
     "built": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "bytes": sum(files.values()), "files": files}
json.dump(m, open(os.path.join(pack, "MANIFEST.json"), "w"), indent=1, sort_keys=True)
PY
size=$(du -sb "$PACK" | cut -f1)
mib=$(( (size + 1048575) / 1048576 ))
echo "gpu-pack: $PACK: $mib MiB (limit $LIMIT_MIB)" >&2
du -sh "$PACK"/bin/* "$PACK"/lib.tar.xz "$PACK"/scenes "$PACK"/deb >&2
[ "$mib" -le "$LIMIT_MIB" ] || die "$PACK is $mib MiB, over the limit of $LIMIT_MIB MiB"
