#!/usr/bin/env bash
# Times the design search (`rhi design`, the defaults: 120 candidate designs × 200
# simulated studies each, 100 from the best fusion and 100 from the best selection rival,
# both refitted to each; then the self-check of the recommended design, 200 studies per
# rival): release build, compilation excluded, one run (the target: the search within 10
# minutes on 2 cores). Prints wall and CPU time, the recommendation and the self-check.
# Honours CARGO_TARGET_DIR; DESIGN_OUT=DIR keeps the result folder (DIR/run) and the log.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet --bin rhi
bin="${CARGO_TARGET_DIR:-target}/release/rhi"
if [ -n "${DESIGN_OUT:-}" ]; then
  out=$DESIGN_OUT
  mkdir -p "$out"
else
  out=$(mktemp -d)
  trap 'rm -rf "$out"' EXIT
fi
echo "cores: $(nproc), load average: $(cut -d' ' -f1-3 /proc/loadavg)"
/usr/bin/time -f "rhi design: %e s wall, %U s user, %S s system" \
  "$bin" design --out "$out/run" "$@" > "$out/log" 2> "$out/time"
grep -h -E "^Design study|^The cheapest|^No candidate|^Self-check|designs ×" "$out/log" || true
tail -n 1 "$out/time"
