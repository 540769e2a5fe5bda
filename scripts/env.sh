# Source this file (after scripts/setup.sh): puts the wheel's lmp on PATH and lets LAMMPS
# auto-load the gnn plugin from LAMMPS_PLUGIN_PATH.
_gnn_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)"
export GNN_ROOT="$_gnn_root"
export PATH="$_gnn_root/.venv/bin:$PATH"
export LAMMPS_PLUGIN_PATH="$_gnn_root/build/plugin${LAMMPS_PLUGIN_PATH:+:$LAMMPS_PLUGIN_PATH}"
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
# tch (feature train) builds against the torch wheel's libtorch and loads it at run time
export LIBTORCH_USE_PYTORCH=1
_torch_lib="$(echo "$_gnn_root"/.venv/lib/python3*/site-packages/torch/lib)"
if [ -d "$_torch_lib" ]; then
  export LD_LIBRARY_PATH="$_torch_lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
fi
unset _torch_lib
unset _gnn_root
