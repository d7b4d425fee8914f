#!/usr/bin/env bash
# One prepared run for a machine with a real GPU (the `device` tool's 15-minute budget): build (or reuse a carried
# release binary), run the GPU differential tests, then print the table BENCHMARKS.md records — device, Mrays/s
# primary/diffuse/shadow on Cornell and Sponza at 1920x1200, PT samples/s, GPU vs CPU ratios. Target: < 8 min.
#   bash scripts/gpu-bench.sh [OUT_DIR]
# SMALL=1 shrinks every size (a dry run of the whole script on lavapipe, minutes on 2 cores; with
# BIN=target/debug/irrcache and no cargo on PATH it needs no build). SPONZA=PATH names the
# Sponza .glb (else shared/scenes/… or ../shared/scenes/… is looked for). Exits 1 naming every step that failed.
set -uo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-${OUT:-target/gpu-bench}}"
mkdir -p "$OUT"
if [ "${SMALL:-0}" = 1 ]; then
  RW=160 RH=100 PTSPP=2 AW=48 REF=256 PTL=4,16,64 ICL=0.2:4,0.1:16 NL=20000 LW=64
else
  RW=1920 RH=1200 PTSPP=16 AW=480 REF=2048 PTL=64,256,1024 ICL=0.1:64,0.1:256,0.2:128:2048::2 NL=1000000 LW=256
fi
FAILED=()
# a software adapter is used only when named: the rehearsal names lavapipe (ADAPTER=NAME overrides)
ADAPTER="${ADAPTER:-$([ "${SMALL:-0}" = 1 ] && echo llvmpipe)}"
GPU=(--backend gpu ${ADAPTER:+--adapter "$ADAPTER"})
failed() { echo "gpu-bench: $1 failed"; FAILED+=("$1"); }
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
# the NVIDIA ICD where the machine has one (see docs: carry the loader, pin the ICD)
for icd in /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json /usr/share/vulkan/icd.d/nvidia_icd.json /etc/vulkan/icd.d/nvidia_icd.json; do
  [ -f "$icd" ] && export VK_DRIVER_FILES="$icd" && break
done
# BIN=PATH runs a binary built elsewhere (a carried one, or target/debug/irrcache for a rehearsal here)
BIN="${BIN:-target/release/irrcache}"
# (re)build where cargo is here (a no-op when the carried binary is fresh); else use the carried binary as it is
if [ "$BIN" = target/release/irrcache ] && command -v cargo >/dev/null 2>&1; then
  cargo build --release --offline --bin irrcache 2>&1 | tail -3 || cargo build --release --bin irrcache 2>&1 | tail -3
fi
[ -x "$BIN" ] || { echo "gpu-bench: no irrcache binary"; exit 1; }
"$BIN" render "${GPU[@]}" --width 64 --spp 16 -o "$OUT/smoke.exr" --stats "$OUT/smoke.json" 2> "$OUT/smoke.log" || { cat "$OUT/smoke.log"; echo "gpu-bench: the GPU backend does not start"; exit 1; }
grep "^device:" "$OUT/smoke.log"
# the real run measures a hardware GPU: a software adapter there means the driver or its ICD is missing
if [ "${SMALL:-0}" != 1 ] && grep -q "a software adapter" "$OUT/smoke.log"; then
  echo "gpu-bench: only a software adapter was found (no NVIDIA ICD?): nothing worth measuring"; exit 1
fi
if command -v cargo >/dev/null 2>&1 && [ -d "$HOME/.cargo/registry" ]; then
  timeout 240 cargo test --release --offline --test diff --test gpu_layout 2>&1 | grep -E "test result|panicked|FAILED" | tee "$OUT/gpu-tests.txt"
  grep -q "FAILED\|panicked" "$OUT/gpu-tests.txt" && failed "the GPU differential tests"
fi
SPONZA="${SPONZA:-}"
if [ -z "$SPONZA" ]; then
  for p in shared/scenes/dabrovic-sponza/sponza-notex.glb ../shared/scenes/dabrovic-sponza/sponza-notex.glb; do [ -f "$p" ] && SPONZA="$p" && break; done
fi
# (said, not silently dropped: the table is then the Cornell box's alone)
[ -n "$SPONZA" ] && [ -f "$SPONZA" ] || { SPONZA=""; failed "finding Sponza (set SPONZA=PATH or carry shared/scenes)"; }
for s in cornell $SPONZA; do
  arg=""; [ "$s" != cornell ] && arg="$s"
  name=$(basename "$s" .glb)
  timeout 200 "$BIN" bench rays $arg "${GPU[@]}" --width $RW --height $RH --pt-spp $PTSPP --json > "$OUT/rays-$name.json" || failed "bench rays $name"
done
# IC vs PT (and PT + OIDN) time to equal PSNR on the GPU, Cornell and Sponza: every IC stage but insertion on the
# GPU; the report's breakdown lists the GPU seconds per stage (§3.9) and the CPU's insertion share
timeout 300 "$BIN" audit fixtures/cornell-box/cornell-box.gltf $SPONZA "${GPU[@]}" --out "$OUT/audit" --width $AW --ref-spp $REF --pt-spp $PTL --ic $ICL --lookups 0 -q || failed "the audit (or it timed out)"
if [ -f "$OUT/audit/report.md" ]; then
  grep -A5 "^## Table 2" "$OUT/audit/report.md"
  grep -E "^- accuracy|GPU time by stage" "$OUT/audit/report.md"
fi
# Table 1 on the GPU: 1M lookups with validity-radius clamping off vs on
timeout 120 "$BIN" bench lookups $SPONZA "${GPU[@]}" --width $LW --lookups $NL --json > "$OUT/lookups.json" || failed "bench lookups"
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
    # a ratio only against a measured Embree rate (a build without Embree has none: "-", not a division by 1e-9)
    ratio = lambda k: "%.1fx" % (g.get(k, 0) / e[k]) if e.get(k) else "-"
    rows.append((d["scene"], d["triangles"], g.get("device", "?"), g.get("primary_mrays_per_s", 0), g.get("diffuse_mrays_per_s", 0),
                 g.get("shadow_mrays_per_s", 0), g.get("pt_samples_per_s", 0) / 1e6, ratio("primary_mrays_per_s"), ratio("diffuse_mrays_per_s")))
print("| scene | triangles | device | primary Mrays/s | diffuse Mrays/s | shadow Mrays/s | PT Msamples/s | GPU/Embree primary | GPU/Embree diffuse |")
print("|---|---|---|---|---|---|---|---|---|")
for r in rows:
    print("| %s | %d | %s | %.1f | %.1f | %.1f | %.2f | %s | %s |" % r)
lk = os.path.join(out, "lookups.json")
if os.path.exists(lk):
    try:
        d = json.load(open(lk))
        d = d.get("bench", d)
        print()
        print("| scene | records | clamping | CPU ns/lookup | GPU ns/lookup | GPU-CPU max rel diff |")
        print("|---|---|---|---|---|---|")
        for r in d["runs"]:
            print("| %s | %d | %s | %.0f | %s | %s |" % (d["scene"], r["records"], "on" if r["validity_clamping"] else "off", r["ns_per_lookup"],
                  "%.1f" % r["gpu_ns_per_lookup"] if r.get("gpu_ns_per_lookup") else "-", "%.1e" % r["gpu_max_rel_diff"] if r.get("gpu_max_rel_diff") is not None else "-"))
    except Exception as e:
        print("unreadable", lk, e)
PY
if [ ${#FAILED[@]} -gt 0 ]; then
  echo "gpu-bench: ${#FAILED[@]} step(s) failed: ${FAILED[*]}"
  exit 1
fi
