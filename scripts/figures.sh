#!/usr/bin/env bash
# Regenerate every documentation figure under docs/figures/ by the very command its docs
# page gives (each page states it; this script runs what the pages say, so the two cannot
# drift apart).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
grep -ho 'cargo run --release -- [^`]*--out docs/figures/[^` ]*' docs/*.md | sort -u |
    while read -r cmd; do
        echo "+ $cmd" >&2
        eval "${cmd/cargo run --release --/cargo run --release --quiet --}" >/dev/null
    done
