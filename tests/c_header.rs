//! The C header used by the plugin, `cpp-bridge/lammps_gnn.h`, must be exactly what cbindgen
//! generates from the Rust C ABI today, so the two sides cannot drift apart. It is generated from
//! the files of `src/ffi` alone, so that no constant of the library's internals leaks into it.
//! `UPDATE_HEADER=1 cargo test --test c_header` rewrites it.

use std::path::PathBuf;

#[test]
fn committed_header_matches_rust_abi() {
    let crate_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let bindings = cbindgen::Builder::new()
        .with_src(crate_dir.join("src/ffi/mod.rs"))
        .with_src(crate_dir.join("src/ffi/types.rs"))
        .with_config(config)
        .generate()
        .expect("cbindgen generates the header");
    let mut generated = Vec::new();
    bindings.write(&mut generated);
    let generated = String::from_utf8(generated).unwrap();
    let path = crate_dir.join("cpp-bridge/lammps_gnn.h");
    if std::env::var_os("UPDATE_HEADER").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "cpp-bridge/lammps_gnn.h is out of date with src/ffi; regenerate with UPDATE_HEADER=1 cargo test --test c_header"
    );
    let want = format!("#define GNN_API_VERSION {}", lammps_gnn::ffi::GNN_API_VERSION);
    assert!(generated.contains(&want), "API version constant exported");
    // the named status codes are exported; nothing from outside src/ffi is
    for name in ["GNN_OK", "GNN_ERROR", "GNN_NULL_HANDLE", "GNN_INTERNAL_ERROR", "GNN_OPTION_NUMBER", "GNN_OPTION_LOGICAL"] {
        assert!(generated.contains(&format!("#define {name} ")), "{name} exported");
    }
    let defines: Vec<&str> = generated.lines().filter_map(|l| l.strip_prefix("#define ")).map(|l| l.split_whitespace().next().unwrap()).collect();
    for d in defines {
        assert!(d.starts_with("GNN_") || d == "LAMMPS_GNN_H", "#define {d} is not part of the C ABI");
    }
}
