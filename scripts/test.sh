#!/usr/bin/env bash
# The test command (README, .ci/run): set-up (idempotent), then every test: Rust unit and
# property tests, the C header check, and the LAMMPS tests that run the wheel's lmp with the
# plugin against pair granular.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
cd "$root"
cargo test --release --locked "$@"
