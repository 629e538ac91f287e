#!/usr/bin/env bash
# Measure how fast a large TOML scene loads, and its peak memory: the README's loader
# figures. Writes a scene of N objects (default a million; spheres and boxes alternating,
# every number with 17 digits and a colour, by benches/vs_mitsuba.py's constant-density
# generator), then runs `tracer --stage rays --size 1x1` on it under /usr/bin/time, so the
# figures are the whole process: loading, checking, and a one-pixel run.
#
#   scripts/load_bench.sh [N]
set -euo pipefail
cd "$(dirname "$0")/.."
n="${1:-1000000}"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
python3 - "$n" "$dir/scene.toml" <<'PY'
import sys
sys.path.insert(0, "benches")
from vs_mitsuba import constant_density
n, path = int(sys.argv[1]), sys.argv[2]
open(path, "w").write(constant_density(n, (1920, 1080)))
PY
cargo build --release --quiet
bytes=$(stat -c %s "$dir/scene.toml")
best=""
for _ in 1 2 3; do
    /usr/bin/time -f "%e %M" -o "$dir/time" target/release/tracer --scene "$dir/scene.toml" \
        --stage rays --size 1x1 --out "$dir/out" >/dev/null 2>&1
    read -r secs kib <"$dir/time"
    if [[ -z "$best" ]] || awk -v a="$secs" -v b="${best%% *}" 'BEGIN{exit !(a<b)}'; then
        best="$secs $kib"
    fi
done
read -r secs kib <<<"$best"
awk -v n="$n" -v b="$bytes" -v s="$secs" -v k="$kib" 'BEGIN{
    printf "%d objects, %.0f MB of scene: best of 3 %.2f s (%.2f us an object), peak %.0f MB (%.0f B an object)\n",
        n, b/1e6, s, s*1e6/n, k*1024/1e6, k*1024/n }'
echo "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //')"
