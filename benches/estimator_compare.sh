#!/usr/bin/env bash
# One estimator step, Rust (criterion) against its peers (SPEC.md §1): the numpy reference,
# a numba @njit loop of the same step (if $PYTHON has numba) and the fixed-size floor kernel
# of benches/estimator.rs.
#  1. a criterion test pass of bench `estimator` writes the shared data (GP training set,
#     configuration, sensation cycle, one recorded step) to <target>/estimator_bench/, and
#     asserts that the floor kernel's step agrees with rhi's (its errors: floor.json);
#  2. numpy and numba check their steps against the recorded Rust step and are timed;
#  3. criterion measures the Rust step (`estimator_step`) and the floor (`estimator_floor`);
#  4. numpy and numba are timed again (the mean of 2 and 4 brackets 3 on a loaded machine);
#  5. steps/s of all four and the ratios are printed.
# Usage: benches/estimator_compare.sh [criterion args, e.g. a filter 'likelihood/46|gated_fusion/46']
# (CARGO_TARGET_DIR and PYTHON are honoured; numba: e.g. a venv with numpy and numba)
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-$PWD/target}"
python="${PYTHON:-.venv/bin/python}"
out="$target/estimator_bench"
export CARGO_TARGET_DIR="$target"
cargo bench -p rhi --bench estimator -- --test >/dev/null
"$python" benches/estimator_reference.py --target "$target" time --out "$out/peers_before.json"
cargo bench -p rhi --bench estimator -- "$@"
"$python" benches/estimator_reference.py --target "$target" time --out "$out/peers_after.json"
"$python" benches/estimator_reference.py --target "$target" report "$out/peers_before.json" "$out/peers_after.json"
