//! Output of `gnn-train predict`: CSV tables and LAMMPS-readable dumps (per-atom and `dump
//! local` style), each written atomically (a `.partial` file renamed).

use super::predict::{ForceUnits, Predicted};
use super::Snapshot;
use crate::atomic_write::write_atomic;
use std::fmt::Write as _;
use std::path::Path;

fn box_header(s: &Snapshot, count_item: &str, n: usize) -> String {
    let pb = |k: usize| if s.periodic[k] { "pp" } else { "ff" };
    let mut h = format!("ITEM: TIMESTEP\n{}\n{count_item}\n{n}\nITEM: BOX BOUNDS {} {} {}\n", s.step, pb(0), pb(1), pb(2));
    for k in 0..3 {
        let _ = writeln!(h, "{:.17e} {:.17e}", s.box_lo[k], s.box_hi[k]);
    }
    h
}

/// Writes contacts.csv, particles.csv, particles.dump and contacts.dump into `dir`; returns the
/// file names.
pub fn write_prediction(dir: &Path, s: &Snapshot, p: &Predicted) -> Result<Vec<String>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot make the folder: {e}", dir.display()))?;
    let unit = match p.units {
        ForceUnits::Absolute => "force units of the dump",
        ForceUnits::RelativeToMean => "multiples of the l-weighted mean normal force (no --pressure given)",
    };
    let mut csv = format!("# normal contact forces ({unit}); f = fn n, n the unit normal from id2 to id1\nid1,id2,fn,fx,fy,fz,distance\n");
    let mut local = box_header(s, "ITEM: NUMBER OF ENTRIES", p.edges.len());
    local += "ITEM: ENTRIES id1 id2 fn fx fy fz\n";
    for (e, &f) in p.edges.iter().zip(&p.fnorm) {
        let l = (e.branch.iter().map(|v| v * v).sum::<f64>()).sqrt();
        let fv = [f * e.branch[0] / l, f * e.branch[1] / l, f * e.branch[2] / l];
        let (a, b) = (s.ids[e.i], s.ids[e.j]);
        let _ = writeln!(csv, "{a},{b},{f:.17e},{:.17e},{:.17e},{:.17e},{l:.17e}", fv[0], fv[1], fv[2]);
        let _ = writeln!(local, "{a} {b} {f:.17e} {:.17e} {:.17e} {:.17e}", fv[0], fv[1], fv[2]);
    }
    let mut pcsv = format!("# per particle: contacts, largest normal contact force ({unit}), NPMNCF (empty without contacts)\nid,type,radius,contacts,fn_max,npmncf\n");
    let mut dump = box_header(s, "ITEM: NUMBER OF ATOMS", s.len());
    dump += "ITEM: ATOMS id type x y z radius contacts fnmax npmncf\n";
    for a in 0..s.len() {
        let np = p.npmncf[a];
        let _ = writeln!(pcsv, "{},{},{:.17e},{},{:.17e},{}", s.ids[a], s.types[a], s.radius[a], p.contacts[a], p.fmax[a], np.map_or(String::new(), |v| format!("{v:.17e}")));
        let x = s.pos[a];
        let _ = writeln!(dump, "{} {} {:.17e} {:.17e} {:.17e} {:.17e} {} {:.17e} {:.17e}", s.ids[a], s.types[a], x[0], x[1], x[2], s.radius[a], p.contacts[a], p.fmax[a], np.unwrap_or(0.0));
    }
    let files = [("contacts.csv", csv), ("particles.csv", pcsv), ("particles.dump", dump), ("contacts.dump", local)];
    for (name, text) in &files {
        let p = dir.join(name);
        write_atomic(&p, text.as_bytes()).map_err(|m| format!("{}: {m}", p.display()))?;
    }
    Ok(files.iter().map(|(n, _)| n.to_string()).collect())
}
