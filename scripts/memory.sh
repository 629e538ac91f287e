#!/usr/bin/env bash
# Measure each stage's peak memory, the figures behind src/memory.rs's cost table and the
# README's: per pixel from 1024² and 2048² of the default scene and of a scene whose
# sphere and box fill the view (every pixel hits: the stages' error tallies are at their
# largest), the larger slope; per object from scenes of 10 000 and 100 000 objects at
# 32 × 32 (benches/vs_mitsuba.py's constant-density generator), in f32 and f64.
#
#   scripts/memory.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
python3 - "$dir" <<'PY'
import sys
sys.path.insert(0, "benches")
from vs_mitsuba import constant_density
for n in (10000, 100000):
    open(f"{sys.argv[1]}/d{n}.toml", "w").write(constant_density(n, (32, 32)))
open(f"{sys.argv[1]}/fill.toml", "w").write(
    "[camera]\neye = [0, 0, 5]\nfov_y = 30\nresolution = [64, 64]\n"
    "[[sphere]]\ncenter = [0, 0, 0]\nradius = 3\n"
    "[[box]]\nmin = [-10, -10, -3]\nmax = [10, 10, -2]\n")
PY
peak() { # KB of peak resident memory of one run
    /usr/bin/time -f "%M" -o "$dir/t" target/release/tracer "$@" --out "$dir/out" >/dev/null 2>&1
    cat "$dir/t"
}
printf "%-8s %-5s %12s %12s\n" stage prec "B/pixel" "B/object"
for stage in camera rays sphere slab2d slab3d render; do
    for prec in f32 f64; do
        a=$(peak --stage "$stage" --precision "$prec" --size 1024x1024)
        b=$(peak --stage "$stage" --precision "$prec" --size 2048x2048)
        e=$(peak --stage "$stage" --precision "$prec" --size 1024x1024 --scene "$dir/fill.toml")
        f=$(peak --stage "$stage" --precision "$prec" --size 2048x2048 --scene "$dir/fill.toml")
        c=$(peak --stage "$stage" --precision "$prec" --scene "$dir/d10000.toml")
        d=$(peak --stage "$stage" --precision "$prec" --scene "$dir/d100000.toml")
        awk -v s="$stage" -v p="$prec" -v a="$a" -v b="$b" -v e="$e" -v f="$f" -v c="$c" -v d="$d" 'BEGIN{
            px = 2048*2048-1024*1024; u = (b-a)*1024/px; w = (f-e)*1024/px
            printf "%-8s %-5s %12.1f %12.1f   (default %.1f, filled %.1f; filled at 1024²: %.0f MB)\n", s, p, (u > w ? u : w), (d-c)*1024/90000, u, w, e/1024 }'
    done
done
echo "threads: $(nproc); cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //')"
echo "the B/object of sphere (and render in f64) grow with the thread count: rerun with RAYON_NUM_THREADS=1"
