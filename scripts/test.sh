#!/usr/bin/env bash
# The test command (README, .ci/run): set-up (idempotent), then every test: Rust unit and
# property tests, the C header check, the LAMMPS tests that run the wheel's lmp with the plugin
# against pair granular, data-set generation, and training with tch (feature train).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
source "$root/scripts/env.sh"
cd "$root"
cargo test --release --locked --features train "$@"
