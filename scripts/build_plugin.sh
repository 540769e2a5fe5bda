#!/usr/bin/env bash
# Builds the Rust library (release) and the C++ LAMMPS plugin against the pip wheel's headers.
# Output: build/plugin/gnnplugin.so next to liblammps_gnn.so, found through DT_RPATH $ORIGIN,
# which the loader searches before LD_LIBRARY_PATH (DT_RUNPATH comes after it): so the plugin
# loads its own library even when another liblammps_gnn.so is on LD_LIBRARY_PATH (cargo test
# puts its target folders there, a user may have an older build there).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
py="$venv/bin/python"
[ -x "$py" ] || { echo "build_plugin: $venv missing; run scripts/setup.sh" >&2; exit 1; }

cargo build --release --manifest-path "$root/Cargo.toml" --lib

site="$("$py" -c 'import lammps, os; print(os.path.dirname(lammps.__file__))')"
inc="$site/include/lammps"
mpi_inc="$venv/include"
[ -f "$inc/pair.h" ] || { echo "build_plugin: LAMMPS headers not found in $inc" >&2; exit 1; }
[ -f "$mpi_inc/mpi.h" ] || { echo "build_plugin: the wheel's MPICH mpi.h not found in $mpi_inc" >&2; exit 1; }
# The version string LAMMPS compares at 'plugin load': that of the wheel we build against.
version="$("$venv/bin/lmp" -h 2>/dev/null | sed -n 's/.*Massively Parallel Simulator - \(.*\) - Update.*/\1/p; s/.*Massively Parallel Simulator - \([0-9][0-9]* [A-Za-z]* [0-9]*\)$/\1/p' | head -n1)"
[ -n "$version" ] || { echo "build_plugin: could not read the LAMMPS version from lmp -h" >&2; exit 1; }

out="$root/build/plugin"
mkdir -p "$out"
cp -f "$root/target/release/liblammps_gnn.so" "$out/liblammps_gnn.so.tmp"
mv -f "$out/liblammps_gnn.so.tmp" "$out/liblammps_gnn.so"
${CXX:-g++} -std=c++17 -O2 -fPIC -shared -DLAMMPS_SMALLBIG "-DGNN_LAMMPS_VERSION=\"$version\"" \
  -I"$root/cpp-bridge" -I"$inc" -I"$mpi_inc" \
  "$root/cpp-bridge/pair_gnn.cpp" "$root/cpp-bridge/fix_gnn_history.cpp" "$root/cpp-bridge/gnn_plugin.cpp" \
  -L"$out" -llammps_gnn -Wl,--disable-new-dtags,-rpath,'$ORIGIN' -o "$out/gnnplugin.so.tmp"
mv -f "$out/gnnplugin.so.tmp" "$out/gnnplugin.so"
echo "build_plugin: $out/gnnplugin.so (LAMMPS $version headers)"
