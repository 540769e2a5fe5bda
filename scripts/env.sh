# Source this file (after scripts/setup.sh): puts the wheel's lmp on PATH and lets LAMMPS
# auto-load the gnn plugin from LAMMPS_PLUGIN_PATH.
_gnn_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)"
export GNN_ROOT="$_gnn_root"
export PATH="$_gnn_root/.venv/bin:$PATH"
export LAMMPS_PLUGIN_PATH="$_gnn_root/build/plugin${LAMMPS_PLUGIN_PATH:+:$LAMMPS_PLUGIN_PATH}"
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
unset _gnn_root
