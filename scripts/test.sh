#!/usr/bin/env bash
# The project's one test command: formatting, lints, every Rust test, and every Python
# test against the extension built into a project-local virtual environment (.venv).
# .ci/run calls exactly this script.
set -euo pipefail
cd "$(dirname "$0")/.."

START=$SECONDS
step() { printf '\n==> [%4ds] %s\n' "$((SECONDS - START))" "$*"; }

# A run from scratch (CI) compiles every workspace crate once: incremental compilation
# only adds its bookkeeping there. A developer's warm runs keep it.
if [ "${CI:-}" = true ]; then
  export CARGO_INCREMENTAL=0
fi

step "cargo fmt --check"
cargo fmt --all --check

# The Python environment is mostly downloads: it is set up in the background while the
# Rust steps compile, and waited for before the extension is built into it.
mkdir -p target
venv_log=target/venv-setup.log
(
  if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
  fi
  .venv/bin/python -m pip install --quiet --disable-pip-version-check -r python/requirements-test.txt
) > "$venv_log" 2>&1 &
venv_pid=$!
trap 'kill "$venv_pid" 2>/dev/null || true' EXIT

step "module cycles (none allowed, in the Rust crates and in python/rhi)"
# The team's shared tool when it is there (it is the newer), else the copy in scripts/.
cycles=../shared/tools/cycles.py
[ -f "$cycles" ] || cycles=scripts/cycles.py
python3 "$cycles" .

step "build-machine-only crates compiled unoptimised (Cargo.toml names each)"
python3 scripts/host_crates.py

step "cargo clippy (warnings are errors)"
# Library code, the command and the examples may not unwrap, expect or panic (the workspace
# lints); tests and benches may: a failing test is the report. Clippy's own
# allow-*-in-tests settings reach only #[test] functions, not a test file's helpers, so the
# two kinds of target are checked in two passes (together they are --all-targets).
cargo clippy --workspace --lib --bins --examples --quiet -- -D warnings
cargo clippy --workspace --tests --benches --quiet -- -D warnings \
    -A clippy::unwrap_used -A clippy::expect_used -A clippy::panic

step "cargo test"
cargo test --workspace

step "rhi-py reuses the workspace's dependency builds"
# maturin resolves features for rhi-py alone. If a shared dependency ends up with other
# features than in `cargo test --workspace`, maturin compiles it (and everything above
# it: faer, rapier, ...) a second time, minutes of a cold run. crates/rhi-py/Cargo.toml
# lists the features to add; this step names any that are missing.
tree() { cargo tree --quiet --prefix none -f '{p} [{f}]' "$@" | sort -u; }
missing=$(comm -23 <(tree -p rhi-py -e normal,build) <(tree --workspace -e normal,build,dev))
if [ -n "$missing" ]; then
  printf 'rhi-py would build these with other features than the workspace;\n'
  printf 'add the features to crates/rhi-py/Cargo.toml:\n%s\n' "$missing"
  exit 1
fi

step "Python virtual environment (.venv; set up in the background since the start)"
if ! wait "$venv_pid"; then
  cat "$venv_log"
  printf 'setting up .venv failed (its log: %s)\n' "$venv_log"
  exit 1
fi
cat "$venv_log"

step "build the extension into .venv (maturin develop)"
VIRTUAL_ENV="$PWD/.venv" PATH="$PWD/.venv/bin:$PATH" .venv/bin/maturin develop --quiet

step "stub check (mypy.stubtest)"
.venv/bin/python -m mypy.stubtest rhi._rhi --mypy-config-file pyproject.toml

step "docs: the API reference and the guides (mkdocs build --strict: a warning fails)"
.venv/bin/python -m mkdocs build --strict --quiet

step "pytest"
set +e
# -rs lists every skipped test and its reason; under CI=true a skip fails instead
# (python/tests/conftest.py): a check whose data or package is missing does not pass.
# Two workers (pytest-xdist), one per core: most tests are short and single-threaded.
.venv/bin/python -m pytest -q -rs --durations=12 -n 2 python/tests
status=$?
set -e
printf '\n==> [%4ds] done (pytest exit %d)\n' "$((SECONDS - START))" "$status"
# pytest's exit 5 means "no tests collected": that is a failure of the suite, not a pass.
exit $status
