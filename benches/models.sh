#!/usr/bin/env bash
# Times the model comparison on Table I (`rhi models`, every rival, predictive checks) and
# its recovery study (`rhi models --recovery 50`: 50 data sets of Table I's design per
# rival, every rival refitted to each): release build, compilation excluded, one run each
# (the targets: the table within 2 minutes, the recovery within 15 minutes on 2 cores).
# Prints wall and CPU time and the verdict line. Honours CARGO_TARGET_DIR.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet --bin rhi
bin="${CARGO_TARGET_DIR:-target}/release/rhi"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "cores: $(nproc)"
for args in "models" "models --checks 0 --recovery 50"; do
  # shellcheck disable=SC2086
  /usr/bin/time -f "rhi $args: %e s wall, %U s user, %S s system" \
    "$bin" $args --out "$out/run" > "$out/log" 2> "$out/time"
  grep -h -E "^Verdict|^fusion vs selection" "$out/log" || true
  tail -n 1 "$out/time"
done
