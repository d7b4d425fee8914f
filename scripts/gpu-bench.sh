#!/usr/bin/env bash
# One prepared run for a machine with a real GPU (the `device` tool's 15-minute budget): build (or reuse a carried
# release binary), run the GPU differential tests, then print the table BENCHMARKS.md records — device, Mrays/s
# primary/diffuse/shadow on Cornell and Sponza at 1920x1200, PT samples/s, GPU vs CPU ratios. Target: < 8 min.
#   bash scripts/gpu-bench.sh [OUT_DIR]
set -uo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-${OUT:-target/gpu-bench}}"
mkdir -p "$OUT"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
# the NVIDIA ICD where the machine has one (see docs: carry the loader, pin the ICD)
for icd in /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json /usr/share/vulkan/icd.d/nvidia_icd.json /etc/vulkan/icd.d/nvidia_icd.json; do
  [ -f "$icd" ] && export VK_DRIVER_FILES="$icd" && break
done
BIN=target/release/irrcache
if [ ! -x "$BIN" ]; then
  cargo build --release --offline --bin irrcache 2>&1 | tail -3 || cargo build --release --bin irrcache 2>&1 | tail -3
fi
[ -x "$BIN" ] || { echo "gpu-bench: no irrcache binary"; exit 1; }
"$BIN" render --backend gpu --width 64 --spp 16 -q -o "$OUT/smoke.exr" --stats "$OUT/smoke.json" || { echo "gpu-bench: the GPU backend does not start"; exit 1; }
if command -v cargo >/dev/null 2>&1 && [ -d "$HOME/.cargo/registry" ]; then
  timeout 240 cargo test --release --offline --test gpu_diff --test gpu_layout 2>&1 | grep -E "test result|panicked|FAILED" | tee "$OUT/gpu-tests.txt"
fi
SPONZA=""
for p in shared/scenes/dabrovic-sponza/sponza-notex.glb ../shared/scenes/dabrovic-sponza/sponza-notex.glb; do [ -f "$p" ] && SPONZA="$p" && break; done
for s in cornell $SPONZA; do
  arg=""; [ "$s" != cornell ] && arg="$s"
  name=$(basename "$s" .glb)
  timeout 200 "$BIN" bench rays $arg --backend gpu --width 1920 --height 1200 --pt-spp 16 --json > "$OUT/rays-$name.json" || echo "gpu-bench: bench rays $name failed"
done

python3 - "$OUT" <<'PY'
import glob, json, os, sys
out = sys.argv[1]
rows = []
for f in sorted(glob.glob(os.path.join(out, "rays-*.json"))):
    try:
        d = json.load(open(f))
    except Exception as e:
        print("unreadable", f, e); continue
    g = d.get("gpu") or {}
    cpu = {r["caster"]: r for r in d.get("rates", [])}
    e = cpu.get("embree", {})
    rows.append((d["scene"], d["triangles"], g.get("device", "?"), g.get("primary_mrays_per_s", 0), g.get("diffuse_mrays_per_s", 0),
                 g.get("shadow_mrays_per_s", 0), g.get("pt_samples_per_s", 0) / 1e6,
                 g.get("primary_mrays_per_s", 0) / max(e.get("primary_mrays_per_s", 1e-9), 1e-9),
                 g.get("diffuse_mrays_per_s", 0) / max(e.get("diffuse_mrays_per_s", 1e-9), 1e-9)))
print("| scene | triangles | device | primary Mrays/s | diffuse Mrays/s | shadow Mrays/s | PT Msamples/s | GPU/Embree primary | GPU/Embree diffuse |")
print("|---|---|---|---|---|---|---|---|---|")
for r in rows:
    print("| %s | %d | %s | %.1f | %.1f | %.1f | %.2f | %.1fx | %.1fx |" % r)
lk = os.path.join(out, "lookups.json")
if os.path.exists(lk):
    try:
        d = json.load(open(lk))
        print()
        print("| scene | records | clamping | CPU ns/lookup | GPU ns/lookup | GPU-CPU max rel diff |")
        print("|---|---|---|---|---|---|")
        for r in d["runs"]:
            print("| %s | %d | %s | %.0f | %s | %s |" % (d["scene"], r["records"], "on" if r["validity_clamping"] else "off", r["ns_per_lookup"],
                  "%.1f" % r["gpu_ns_per_lookup"] if r.get("gpu_ns_per_lookup") else "-", "%.1e" % r["gpu_max_rel_diff"] if r.get("gpu_max_rel_diff") is not None else "-"))
    except Exception as e:
        print("unreadable", lk, e)
PY
