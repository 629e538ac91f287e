#!/usr/bin/env bash
# Regenerate every documentation figure under docs/figures/: `tracer figures` makes the
# stage figures by the very commands the pages print (tests/docs.rs keeps the two the
# same), bit for bit; `tracer report` measures this machine, so its figures differ on
# every run and are regenerated only when the report's page is updated with them.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run --release --quiet -- figures
if [[ "${1:-}" == "--report" ]]; then
    cargo run --release --quiet -- report --out docs/figures/report
fi
