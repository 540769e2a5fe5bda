#!/usr/bin/env bash
# One-time (idempotent) set-up of a fresh machine: Python venv with the pinned LAMMPS wheel and
# torch (for training), Debian's LIGGGHTS, release builds of the Rust library, the LAMMPS plugin
# and the trainer.
# A second run only checks and rebuilds what changed (seconds).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
req="$root/scripts/requirements.txt"
stamp="$venv/.requirements.sha256"

log() { printf 'setup: %s\n' "$*"; }

# 1. Python environment with the pip LAMMPS wheel
if [ ! -x "$venv/bin/python" ]; then
  log "creating $venv"
  python3 -m venv "$venv"
fi
want="$(sha256sum "$req" | cut -d' ' -f1)"
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ] || [ ! -x "$venv/bin/lmp" ]; then
  log "installing Python packages ($req)"
  "$venv/bin/pip" install --quiet --disable-pip-version-check -r "$req"
  echo "$want" > "$stamp"
else
  log "Python packages up to date"
fi

# 1b. Training: the torch==2.13.0 wheel, whose libtorch tch 0.26 builds against
req_train="$root/scripts/requirements-train.txt"
stamp_train="$venv/.requirements-train.sha256"
want_train="$(sha256sum "$req_train" | cut -d' ' -f1)"
if [ "$(cat "$stamp_train" 2>/dev/null)" != "$want_train" ]; then
  log "installing training packages ($req_train, about 4.7 GB)"
  "$venv/bin/pip" install --quiet --disable-pip-version-check -r "$req_train"
  echo "$want_train" > "$stamp_train"
else
  log "training packages up to date"
fi

# 2. LIGGGHTS 3.8 from Debian (cross-checks)
if ! command -v liggghts >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ]; then
    log "installing Debian liggghts"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq liggghts >/dev/null
  else
    log "WARNING: liggghts missing and not root; install it with: sudo apt-get install liggghts"
  fi
else
  log "liggghts present"
fi

# 3. Rust library + C++ plugin against the wheel's headers
"$root/scripts/build_plugin.sh"
# 4. the trainer (gnn-train), linked against the wheel's libtorch. The test command skips it
# (GNN_SETUP_TRAINER=0, scripts/test.sh): its tests build their own gnn-train (cargo profile ci).
source "$root/scripts/env.sh"
if [ "${GNN_SETUP_TRAINER:-1}" != 0 ]; then
  (cd "$root" && cargo build --release --locked --features train --bin gnn-train 2>&1 | tail -1)
fi
log "done; now: source scripts/env.sh"
