#!/usr/bin/env bash
# The test command (README, .ci/run): set-up (idempotent), then every test: Rust unit and
# property tests, the C header check, the LAMMPS tests that run the wheel's lmp with the plugin
# against pair granular, data-set generation, and training with tch (feature train).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
GNN_SETUP_TRAINER=0 bash "$root/scripts/setup.sh"
source "$root/scripts/env.sh"
cd "$root"
# Profile ci (Cargo.toml): release optimisation without the plugin's fat LTO, so that the test
# binaries link in minutes; the LAMMPS tests load the plugin that setup.sh built (profile release).
cargo test --profile ci --locked --features train "$@"
