//! The C header used by the plugin, `cpp-bridge/lammps_gnn.h`, must be exactly what cbindgen
//! generates from the Rust C ABI today, so the two sides cannot drift apart.
//! `UPDATE_HEADER=1 cargo test --test c_header` rewrites it.

use std::path::PathBuf;

#[test]
fn committed_header_matches_rust_abi() {
    let crate_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let bindings = cbindgen::Builder::new()
        .with_crate(&crate_dir)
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
}
