#!/usr/bin/env bash
# The benchmark for a machine with a real GPU (the `device` tool: 15 minutes in all, 10 a command, no Rust
# toolchain, no registry, no network). It runs the pack that scripts/gpu-pack.sh built here, from the tree's root:
#   bash scripts/gpu-bench.sh PACK OUT                          # on the device (carry the pack: carry=["pack"])
#   IRRCACHE_REHEARSAL=1 bash scripts/gpu-bench.sh PACK OUT     # here: the same steps at small sizes on lavapipe
# Steps, each under a timeout cut to what is left of BUDGET_S (default 450 s): a smoke render that must find a
# hardware adapter; the GPU ≡ CPU differential tests; rays/s (primary, diffuse, shadow) and PT samples/s with the
# checked shaders (as render runs them) against Embree on every core, Cornell and Sponza at 1920x1200; the IC build's GPU seconds per
# stage and CPU seconds (insertion) and its final render at 1920x1200 on Sponza and Classroom; an audit of IC against
# PT at 960 px on Sponza and Classroom (reference path traced on the GPU; no PT + OIDN, which does not travel);
# the paper's Table 1 on the GPU. OUT gets at most 8 files (what the device tool brings back): gpu-bench.md (the
# table BENCHMARKS.md records), gpu-bench.json, gpu-tests.txt, audit-report.md, audit-report.json, log.txt. The
# images stay in WORK (a temp folder). Exits 1 naming every step that failed or was skipped.
set -uo pipefail
cd "$(dirname "$0")/.."
usage="usage: [IRRCACHE_REHEARSAL=1] bash scripts/gpu-bench.sh PACK OUT"
PACK="${1:?$usage}"
OUT="${2:?$usage}"
REH="${IRRCACHE_REHEARSAL:-${SMALL:-0}}"
[ -x "$PACK/bin/irrcache" ] || { echo "gpu-bench: $PACK/bin/irrcache missing (build the pack: bash scripts/gpu-pack.sh $PACK)"; exit 1; }
PACK="$(cd "$PACK" && pwd)"
mkdir -p "$OUT" && OUT="$(cd "$OUT" && pwd)"
WORK="${WORK:-$(mktemp -d)}"
mkdir -p "$WORK"
# (a reused WORK must not report an earlier run's figures as this one's)
rm -rf "$WORK"/rays-*.json "$WORK"/ic-*.json "$WORK/lookups.json" "$WORK/audit" "$OUT"/audit-report.*
exec > >(tee "$OUT/log.txt") 2>&1
TEE_PID=$!
# the log's last lines (the failed steps) reach OUT before the script ends
trap 'exec >&- 2>&-; wait "$TEE_PID"' EXIT
T0=$SECONDS
BUDGET_S="${BUDGET_S:-450}"
if [ "$REH" = 1 ]; then
  RW=160 RH=100 PTSPP=2 IW=160 IH=100 ISPP=2 AW=48 REF=64 PTL=4,16 ICL=0.2:4,t1 NL=20000 LW=64
  DIFF_FILTER="${DIFF_FILTER:-rng::}"
else
  RW=1920 RH=1200 PTSPP=16 IW=1920 IH=1200 ISPP=16 AW=960 REF=4096 PTL=16,64,256,1024 ICL=0.1:16,t2,t4,t8 NL=1000000 LW=256
  DIFF_FILTER="${DIFF_FILTER:-}"
fi
FAILED=()
failed() { echo "gpu-bench: $1" >&2; FAILED+=("$1"); }
# step NAME CAP MIN CMD...: runs CMD under the smaller of CAP seconds and the time left; skipped (and named) when
# under MIN seconds are left (a step killed half-way writes nothing); the table is rewritten after every step, so
# an outer kill still leaves it
step() {
  local name="$1" cap="$2" min="$3" left rc
  shift 3
  left=$(( BUDGET_S - (SECONDS - T0) ))
  if [ "$left" -lt "$min" ]; then failed "$name: skipped (${left}s left, needs ${min}s)"; return 1; fi
  [ "$left" -lt "$cap" ] && cap="$left"
  echo "== $name (at most ${cap}s, $((SECONDS - T0))s in)" >&2
  timeout -k 10 "$cap" "$@"
  rc=$?
  if [ $rc -eq 124 ] || [ $rc -eq 137 ]; then failed "$name: timed out after ${cap}s"; elif [ $rc -ne 0 ]; then failed "$name: exit $rc"; fi
  summary > /dev/null 2>&1
  return $rc
}

# the table (and its JSON) from whatever the steps left
summary() {
python3 - "$WORK" "$OUT" "$PACK" "$REH" "${FAILED[@]}" <<'PY'
import glob, json, os, sys
work, out, pack, reh = sys.argv[1:5]
failed = sys.argv[5:]
def load(p):
    try:
        return json.load(open(p))
    except Exception:
        return None
res = {"rehearsal": reh == "1", "failed": failed, "pack": load(os.path.join(pack, "MANIFEST.json")), "rays": [], "ic": [], "lookups": None}
smi = os.path.join(work, "nvidia-smi.txt")
res["nvidia_smi"] = open(smi).read().strip() if os.path.exists(smi) else None
md = []
for f in sorted(glob.glob(os.path.join(work, "rays-*.json"))):
    d = load(f)
    if not d:
        continue
    g = d.get("gpu") or {}
    e = {r["caster"]: r for r in d.get("rates", [])}.get("embree", {})
    # a ratio only against a measured Embree rate (no division by a missing one)
    ratio = lambda k: "%.1fx" % (g.get(k, 0) / e[k]) if e.get(k) else "-"
    res["rays"].append({"scene": d["scene"], "triangles": d["triangles"], "gpu": g, "embree": e, "machine": d.get("machine")})
    md.append("| %s | %d | %s%s | %.1f | %.1f | %.1f | %.2f | %s | %s |" % (d["scene"], d["triangles"], g.get("device", "?"),
              " (unchecked shaders)" if g.get("trusted_shaders") else "",
              g.get("primary_mrays_per_s", 0), g.get("diffuse_mrays_per_s", 0), g.get("shadow_mrays_per_s", 0),
              g.get("pt_samples_per_s", 0) / 1e6, ratio("primary_mrays_per_s"), ratio("diffuse_mrays_per_s")))
lines = ["# gpu-bench" + (" (rehearsal: small sizes, software adapter; speeds mean nothing)" if reh == "1" else ""), ""]
if res["nvidia_smi"]:
    lines += ["GPU: " + res["nvidia_smi"], ""]
if res["pack"]:
    lines += ["pack: commit %s (%s), %s" % (res["pack"].get("commit"), res["pack"].get("profile"), res["pack"].get("cargo_features")), ""]
lines += ["| scene | triangles | device | primary Mrays/s | diffuse Mrays/s | shadow Mrays/s | PT Msamples/s | GPU/Embree primary | GPU/Embree diffuse |",
          "|---|---|---|---|---|---|---|---|---|"] + md
ic_md = []
for f in sorted(glob.glob(os.path.join(work, "ic-*.json"))):
    d = load(f)
    if not d or not d.get("ic"):
        continue
    ic, g = d["ic"], d.get("gpu") or {}
    st = g.get("stage_seconds") or {}
    res["ic"].append({"scene": d.get("scene"), "ic": ic, "stage_seconds": st, "width": d.get("frame_width"), "height": d.get("frame_height")})
    top = ", ".join("%s %.2f" % kv for kv in sorted(st.items(), key=lambda kv: -kv[1])[:6])
    b = ic.get("build") or {}
    ins = b.get("seconds_insert", 0)
    share = "%.0f %%" % (100 * ins / b["seconds_total"]) if b.get("seconds_total") else "-"
    ic_md.append("| %s | %sx%s | %s | %.2f | %.2f (%s) | %.2f | %.2f | %s |" % (d.get("scene"), d.get("frame_width"), d.get("frame_height"),
                 ic.get("records", "?"), ic.get("seconds_build", 0), ins, share, ic.get("seconds_render", 0), ic.get("seconds_total", 0), top))
if ic_md:
    lines += ["", "| scene | size | records | build s | CPU insertion s (share) | final render s | total s | GPU s by stage (largest) |",
              "|---|---|---|---|---|---|---|---|"] + ic_md
lk = load(os.path.join(work, "lookups.json"))
if lk:
    lk = lk.get("bench", lk)
    res["lookups"] = lk
    lines += ["", "| scene | records | clamping | CPU ns/lookup | GPU ns/lookup | GPU-CPU max rel diff |", "|---|---|---|---|---|---|"]
    for r in lk.get("runs", []):
        lines.append("| %s | %d | %s | %.0f | %s | %s |" % (lk.get("scene"), r["records"], "on" if r["validity_clamping"] else "off", r["ns_per_lookup"],
                     "%.1f" % r["gpu_ns_per_lookup"] if r.get("gpu_ns_per_lookup") else "-",
                     "%.1e" % r["gpu_max_rel_diff"] if r.get("gpu_max_rel_diff") is not None else "-"))
rep = os.path.join(out, "audit-report.md")
if os.path.exists(rep):
    text = open(rep).read().splitlines()
    keep = [i for i, l in enumerate(text) if l.startswith("## Table 2") or "equal PSNR" in l or "equal FLIP" in l]
    if keep:
        lines += [""] + text[keep[0]:keep[0] + 8]
tests = os.path.join(out, "gpu-tests.txt")
if os.path.exists(tests):
    lines += [""] + [l for l in open(tests).read().splitlines() if l.startswith("test result")]
if failed:
    lines += ["", "**Failed or skipped:** " + "; ".join(failed)]
open(os.path.join(out, "gpu-bench.md"), "w").write("\n".join(lines) + "\n")
json.dump(res, open(os.path.join(out, "gpu-bench.json"), "w"), indent=1)
print("\n".join(lines))
PY
}

# the pack's libraries (Embree, TBB) ahead of anything the binary's runpath names
mkdir -p "$WORK/lib"
tar -C "$WORK/lib" -xJf "$PACK/lib.tar.xz" || { echo "gpu-bench: cannot unpack $PACK/lib.tar.xz"; exit 1; }
export LD_LIBRARY_PATH="$WORK/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
# the Vulkan loader where the machine has none (unpacked into WORK, never into /)
LDCONFIG="$(command -v ldconfig || echo /sbin/ldconfig)"
# (grep reads all of ldconfig's list: with pipefail, an early grep -q exit would fail the pipeline by SIGPIPE)
if ! grep -q 'libvulkan.so.1' < <("$LDCONFIG" -p 2>/dev/null); then
  for d in "$PACK"/deb/*.deb; do [ -f "$d" ] && dpkg -x "$d" "$WORK/vk"; done
  [ -d "$WORK/vk" ] && export LD_LIBRARY_PATH="$WORK/vk/usr/lib/x86_64-linux-gnu:$LD_LIBRARY_PATH"
  echo "gpu-bench: no system Vulkan loader; using the pack's ($(ls "$PACK"/deb 2>/dev/null | tr '\n' ' '))"
fi
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
# the NVIDIA ICD where the machine has one (VK_ICD_FILENAMES for loaders older than 1.3.207); its manifest names
# the driver library without a folder, so the driver's lib64 joins the search path
for icd in /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json /usr/share/vulkan/icd.d/nvidia_icd.json /etc/vulkan/icd.d/nvidia_icd.json; do
  [ -f "$icd" ] && export VK_DRIVER_FILES="$icd" VK_ICD_FILENAMES="$icd" && break
done
[ -d /usr/local/nvidia/lib64 ] && export LD_LIBRARY_PATH="$LD_LIBRARY_PATH:/usr/local/nvidia/lib64"
BIN="$PACK/bin/irrcache"
# the pack must carry what it loads: Embree from WORK/lib, nothing unresolved
ldd "$BIN" | grep -q "not found" && { ldd "$BIN" | grep "not found"; echo "gpu-bench: the pack's binary cannot load"; exit 1; }
ldd "$BIN" | grep -i embree | grep -q "$WORK/lib" || failed "the binary's Embree is not the pack's ($(ldd "$BIN" | grep -i embree))"
# a software adapter is used only when named: the rehearsal names lavapipe (ADAPTER=NAME overrides)
ADAPTER="${ADAPTER:-$([ "$REH" = 1 ] && echo llvmpipe)}"
GPU=(--backend gpu ${ADAPTER:+--adapter "$ADAPTER"})
command -v nvidia-smi >/dev/null && timeout 20 nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$WORK/nvidia-smi.txt"
# one scene file per role folder (a rehearsal pack holds fixtures there)
scene() { find "$PACK/scenes/$1" -maxdepth 1 \( -name '*.glb' -o -name '*.gltf' \) | sort | head -1; }
SPONZA="$(scene sponza)" CLASSROOM="$(scene classroom)"
[ -f "$SPONZA" ] && [ -f "$CLASSROOM" ] || { echo "gpu-bench: $PACK/scenes lacks sponza/ or classroom/"; exit 1; }

# 1. smoke: the GPU backend starts, on a hardware adapter unless rehearsing
if ! step "smoke render" 120 20 "$BIN" render --method pt "${GPU[@]}" --width 64 --spp 16 -o "$WORK/smoke.exr" --stats "$WORK/smoke.json" 2> "$WORK/smoke.log"; then
  # what the loader saw, so that one failed run says why
  cat "$WORK/smoke.log"; echo "ICD ${VK_DRIVER_FILES:-none}:"; cat "${VK_DRIVER_FILES:-/dev/null}"
  echo "LD_LIBRARY_PATH=$LD_LIBRARY_PATH"
  VK_LOADER_DEBUG=error,warn,driver timeout -k 5 60 "$BIN" render --method pt "${GPU[@]}" --width 8 --spp 1 -o "$WORK/d.exr" -q 2>&1 | tail -60
  echo "gpu-bench: the GPU backend does not start"; exit 1
fi
grep "^device:" "$WORK/smoke.log"
if [ "$REH" != 1 ] && grep -q "a software adapter" "$WORK/smoke.log"; then
  echo "gpu-bench: only a software adapter was found (no NVIDIA ICD?): nothing worth measuring"; exit 1
fi

# 2. rays/s and PT samples/s, GPU (checked shaders) against Embree on every core
for s in cornell "$SPONZA"; do
  arg=(); [ "$s" != cornell ] && arg=("$s")
  name=$(basename "$s"); name="${name%.*}"
  step "bench rays $name" 150 20 "$BIN" bench rays "${arg[@]}" "${GPU[@]}" --width $RW --height $RH --pt-spp $PTSPP --json > "$WORK/rays-$name.json"
done

# 3. the GPU ≡ CPU differential tests on this GPU (their fixtures from the tree: IRRCACHE_ROOT)
envs=(IRRCACHE_ROOT="$PWD" CI=true)
[ -n "$ADAPTER" ] && envs+=(IRRCACHE_ADAPTER="$ADAPTER")
step "the GPU differential tests" 200 20 env "${envs[@]}" "$PACK/bin/diff" ${DIFF_FILTER:+"$DIFF_FILTER"} > "$OUT/gpu-tests.txt" 2>&1
grep -E "^test result|panicked|FAILED" "$OUT/gpu-tests.txt" | head -20

# 4. the IC at full size: every stage's GPU seconds, the CPU's insertion, the final render
for s in "$SPONZA" "$CLASSROOM"; do
  name=$(basename "$s"); name="${name%.*}"
  step "IC $name ${IW}x$IH" 150 20 "$BIN" render "$s" --method ic "${GPU[@]}" --width $IW --height $IH --spp $ISPP \
    -o "$WORK/ic-$name.exr" --stats "$WORK/ic-$name.json" -q
done

# 5. the paper's Table 1 on the GPU: lookups with validity-radius clamping off and on
step "bench lookups" 90 20 "$BIN" bench lookups "$SPONZA" "${GPU[@]}" --width $LW --lookups $NL --json > "$WORK/lookups.json"

# 6. IC against PT to equal PSNR and FLIP (the reference path traced on the GPU: the CPU's estimator, sample for
# sample); it writes its report at the end, so it starts only with time to finish
if step "the audit at $AW px" 240 $([ "$REH" = 1 ] && echo 20 || echo 150) "$BIN" audit "$SPONZA" "$CLASSROOM" "${GPU[@]}" \
  --ref-backend gpu --out "$WORK/audit" --width $AW --ref-spp $REF --pt-spp $PTL --ic $ICL --lookups 0 -q; then
  for f in report.md report.json; do [ -f "$WORK/audit/$f" ] && cp "$WORK/audit/$f" "$OUT/audit-$f"; done
fi


summary
[ -s "$OUT/gpu-bench.md" ] || failed "writing the table"
echo "gpu-bench: $((SECONDS - T0)) s"
if [ ${#FAILED[@]} -gt 0 ]; then
  echo "gpu-bench: ${#FAILED[@]} step(s) failed:"
  printf '  - %s\n' "${FAILED[@]}"
  exit 1
fi
