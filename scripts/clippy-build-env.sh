# Sourced by scripts/test.sh and scripts/flake-hunt.sh: cargo builds whose workspace crates
# are compiled by clippy-driver, so one test build is also the lint (-D warnings) and every
# script that builds the tests shares it (the wrapper is part of cargo's fingerprint: a
# build without it would compile the workspace again).
#
# Clippy lints the workspace inside that one build: cargo clippy is clippy-driver as the
# rustc of the workspace's own crates (RUSTC_WORKSPACE_WRAPPER, its lint flags in
# CLIPPY_ARGS), and a build with it lints every target it compiles, as
# `cargo clippy --workspace --all-targets -- -D warnings` does, while the dependencies are
# compiled once, by rustc, for the tests (a separate `cargo clippy` builds every dependency a
# second time, in check mode, for nothing the tests can use).
DRIVER="$(command -v clippy-driver)" || { echo "clippy-driver is missing" >&2; exit 1; }
export RUSTC_WORKSPACE_WRAPPER="$DRIVER"
export CLIPPY_ARGS="-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__"
