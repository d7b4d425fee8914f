#!/usr/bin/env bash
# Interleaved A/B of two render settings under time budgets: PSNR, ꟻLIP and mean bias against a reference.
#
#   scripts/anytime-ab.sh "A SETTINGS" "B SETTINGS" "4 8 16" SCENE.glb:REFERENCE.exr [SCENE:REF ...]
#
# Each setting is a list of render flags (e.g. "--set anytime.progressive=false"); every scene runs A, B, A, B, …
# at each budget (REPS rounds, default 2) at 256 × 144 (WIDTH, HEIGHT). A reference may be given as PREFIX, in
# which case PREFIX-half0.exr and PREFIX-half1.exr (an audit's cached reference halves) are both read and the
# figures are their mean. Needs the built binary (target/debug/irrcache) and python3.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${IRRCACHE:-target/debug/irrcache}
[ -x "$bin" ] || { echo "anytime-ab: $bin is not built (cargo build --bin irrcache)" >&2; exit 1; }
[ $# -ge 4 ] || { sed -n 2,9p "$0" >&2; exit 1; }
a=$1 b=$2 times=$3
shift 3
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
score() { # image reference-or-prefix
  local refs=("$2") files=() k=0
  [ -f "$2" ] || refs=("$2-half0.exr" "$2-half1.exr")
  for r in "${refs[@]}"; do
    "$bin" compare --json "$1" "$r" > "$out/c$k.json" || { echo "anytime-ab: cannot compare with $r" >&2; exit 1; }
    files+=("$out/c$k.json")
    k=$((k + 1))
  done
  python3 - "${files[@]}" <<'PY'
import json, sys
runs = [json.load(open(f)) for f in sys.argv[1:]]
lum = lambda m: 0.2126 * m[0] + 0.7152 * m[1] + 0.0722 * m[2]
mi = lum(runs[0]["mean_a"]); mr = sum(lum(r["mean_b"]) for r in runs) / len(runs)
p = sum(r["psnr_linear"] for r in runs) / len(runs); f = sum(r["flip"] for r in runs) / len(runs)
print(f"PSNR {p:6.2f} dB  FLIP {f:.4f}  bias {100 * (mi / mr - 1):+.2f} %")
PY
}
printf '%-28s %5s %-2s %4s  %s\n' scene time AB rep figures
for rep in $(seq "${REPS:-2}"); do
  for t in $times; do
    for pair in "$@"; do
      scene=${pair%%:*} ref=${pair#*:}
      for which in A B; do
        flags=$a; [ $which = B ] && flags=$b
        # shellcheck disable=SC2086
        "$bin" render "$scene" --width "${WIDTH:-256}" --height "${HEIGHT:-144}" --time "$t" $flags -q -o "$out/i.exr"
        res=$(score "$out/i.exr" "$ref") || exit 1
        printf '%-28s %5s %-2s %4s  %s\n' "$(basename "$scene")" "$t" $which "$rep" "$res"
      done
    done
  done
done
