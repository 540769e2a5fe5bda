//! LAMMPS text dumps (`dump atom/custom`, `dump local`; LIGGGHTS writes the same format): the
//! per-atom snapshot and, optionally, a per-contact list. Every refusal names the file, and the
//! frame, line or column at fault.
//!
//! Per-atom columns read: `id`, `type` (optional, default 1), the position as `x y z`, `xu yu zu`
//! (unwrapped) or `xs ys zs` (scaled by the box), and `radius` or `diameter`. A dump without a z
//! column, or whose z values are all equal, is 2D. Triclinic boxes are refused.

use super::Snapshot;
use std::path::Path;

/// One frame of a dump file, not yet parsed: its timestep and line range.
struct Frame<'a> {
    step: i64,
    lines: Vec<&'a str>,
    first_line: usize,
}

fn frames<'a>(path: &Path, text: &'a str) -> Result<Vec<Frame<'a>>, String> {
    let mut out: Vec<Frame> = vec![];
    let lines: Vec<&str> = text.lines().collect();
    let mut k = 0;
    while k < lines.len() {
        if lines[k].trim().is_empty() {
            k += 1;
            continue;
        }
        if lines[k].trim() != "ITEM: TIMESTEP" {
            return Err(format!("{}: line {}: expected 'ITEM: TIMESTEP', found '{}': not a LAMMPS text dump", path.display(), k + 1, lines[k].trim()));
        }
        let step = lines.get(k + 1).and_then(|s| s.trim().parse::<i64>().ok()).ok_or_else(|| format!("{}: line {}: no timestep number after 'ITEM: TIMESTEP'", path.display(), k + 2))?;
        let start = k;
        k += 2;
        while k < lines.len() && lines[k].trim() != "ITEM: TIMESTEP" {
            k += 1;
        }
        out.push(Frame { step, lines: lines[start..k].to_vec(), first_line: start + 1 });
    }
    if out.is_empty() {
        return Err(format!("{}: the file is empty: not a LAMMPS text dump", path.display()));
    }
    Ok(out)
}

fn read_text(path: &Path) -> Result<String, String> {
    std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))
}

/// The frame at timestep `step` (None: the last one).
fn pick<'a, 'b>(path: &Path, fr: &'b [Frame<'a>], step: Option<i64>) -> Result<&'b Frame<'a>, String> {
    match step {
        None => Ok(fr.last().expect("non-empty")),
        Some(s) => fr.iter().find(|f| f.step == s).ok_or_else(|| {
            let have: Vec<String> = fr.iter().map(|f| f.step.to_string()).collect();
            format!("{}: no frame at timestep {s} (the file holds timesteps {})", path.display(), have.join(" "))
        }),
    }
}

/// Header of one frame: (count, box bounds lines, column names, first data line index).
struct Header {
    count: usize,
    bounds: Option<(Vec<(f64, f64)>, [bool; 3])>,
    columns: Vec<String>,
    data: usize,
}

fn header(path: &Path, f: &Frame, count_item: &str, data_item: &str) -> Result<Header, String> {
    let at = |k: usize| format!("{}: frame at timestep {} (line {})", path.display(), f.step, f.first_line + k);
    let (mut count, mut bounds, mut k) = (None, None, 2);
    while k < f.lines.len() {
        let l = f.lines[k].trim();
        if l == count_item {
            count = Some(f.lines.get(k + 1).and_then(|s| s.trim().parse::<usize>().ok()).ok_or_else(|| format!("{}: no count after '{count_item}'", at(k + 1)))?);
            k += 2;
        } else if let Some(rest) = l.strip_prefix("ITEM: BOX BOUNDS") {
            let words: Vec<&str> = rest.split_whitespace().collect();
            if words.iter().any(|w| ["xy", "xz", "yz"].contains(w)) {
                return Err(format!("{}: a triclinic box ('{l}'): only orthogonal boxes are supported", at(k)));
            }
            let mut periodic = [false; 3];
            for (d, w) in words.iter().take(3).enumerate() {
                periodic[d] = *w == "pp";
            }
            let mut b = vec![];
            for d in 0..3 {
                let line = f.lines.get(k + 1 + d).map(|s| s.trim()).unwrap_or("");
                let v: Vec<f64> = line.split_whitespace().filter_map(|w| w.parse().ok()).collect();
                if v.len() < 2 || !v[0].is_finite() || !v[1].is_finite() || v[1] < v[0] {
                    return Err(format!("{}: box bounds '{line}' are not two finite numbers lo <= hi", at(k + 1 + d)));
                }
                if periodic[d] && !(v[1] > v[0]) {
                    return Err(format!("{}: box bounds '{line}': a periodic axis of zero length", at(k + 1 + d)));
                }
                b.push((v[0], v[1]));
            }
            bounds = Some((b, periodic));
            k += 4;
        } else if let Some(rest) = l.strip_prefix(data_item) {
            let columns: Vec<String> = rest.split_whitespace().map(String::from).collect();
            let count = count.ok_or_else(|| format!("{}: '{data_item}' before '{count_item}'", at(k)))?;
            if count > f.lines.len() - k - 1 {
                return Err(format!("{}: the header announces {count} rows but the frame has {}: the file is truncated", at(k), f.lines.len() - k - 1));
            }
            return Ok(Header { count, bounds, columns, data: k + 1 });
        } else {
            k += 1;
        }
    }
    Err(format!("{}: no '{data_item}' line: not a {} dump", at(2), if data_item.contains("ATOMS") { "per-atom" } else { "per-contact (dump local)" }))
}

fn column(path: &Path, cols: &[String], names: &[&str], what: &str) -> Result<usize, String> {
    names.iter().find_map(|n| cols.iter().position(|c| c == n)).ok_or_else(|| {
        format!("{}: no column {} ({what}); the dump has columns: {}", path.display(), names.iter().map(|n| format!("'{n}'")).collect::<Vec<_>>().join(" or "), cols.join(" "))
    })
}

/// Parses the rows of a frame: the values of the selected columns of every row.
fn rows(path: &Path, f: &Frame, h: &Header, wanted: &[(usize, &str)]) -> Result<Vec<Vec<f64>>, String> {
    let mut out = Vec::with_capacity(h.count);
    for r in 0..h.count {
        let line = f.lines[h.data + r];
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.len() != h.columns.len() {
            return Err(format!("{}: line {}: {} values for {} columns", path.display(), f.first_line + h.data + r, words.len(), h.columns.len()));
        }
        let mut v = Vec::with_capacity(wanted.len());
        for &(c, name) in wanted {
            match words[c].parse::<f64>() {
                Ok(x) if x.is_finite() => v.push(x),
                _ => return Err(format!("{}: line {}: column '{name}' holds '{}', not a finite number", path.display(), f.first_line + h.data + r, words[c])),
            }
        }
        out.push(v);
    }
    Ok(out)
}

/// The timesteps of the frames of a dump file.
pub fn timesteps(path: &Path) -> Result<Vec<i64>, String> {
    let text = read_text(path)?;
    Ok(frames(path, &text)?.iter().map(|f| f.step).collect())
}

/// Reads the per-atom frame at `step` (None: the last) of a LAMMPS or LIGGGHTS text dump.
pub fn read_atoms(path: &Path, step: Option<i64>) -> Result<Snapshot, String> {
    let text = read_text(path)?;
    let fr = frames(path, &text)?;
    let f = pick(path, &fr, step)?;
    let h = header(path, f, "ITEM: NUMBER OF ATOMS", "ITEM: ATOMS")?;
    let (bounds, periodic) = h.bounds.clone().ok_or_else(|| format!("{}: frame at timestep {}: no 'ITEM: BOX BOUNDS'", path.display(), f.step))?;
    let cols = &h.columns;
    let id = column(path, cols, &["id"], "the atom id")?;
    let ty = cols.iter().position(|c| c == "type");
    let rad = column(path, cols, &["radius", "diameter"], "the particle size")?;
    let diameter = cols[rad] == "diameter";
    let has = |n: &str| cols.iter().any(|c| c == n);
    let (names, scaled): ([&str; 3], bool) = if has("x") {
        (["x", "y", "z"], false)
    } else if has("xu") {
        (["xu", "yu", "zu"], false)
    } else if has("xs") {
        (["xs", "ys", "zs"], true)
    } else {
        return Err(format!("{}: no position column ('x', 'xu' or 'xs'); the dump has columns: {}", path.display(), cols.join(" ")));
    };
    let px = column(path, cols, &[names[0]], "the x position")?;
    let py = column(path, cols, &[names[1]], "the y position")?;
    let pz = cols.iter().position(|c| c == names[2]);
    let mut wanted = vec![(id, "id"), (rad, cols[rad].as_str()), (px, names[0]), (py, names[1])];
    if let Some(c) = pz {
        wanted.push((c, names[2]));
    }
    if let Some(c) = ty {
        wanted.push((c, "type"));
    }
    let data = rows(path, f, &h, &wanted)?;
    let lo = [bounds[0].0, bounds[1].0, bounds[2].0];
    let hi = [bounds[0].1, bounds[1].1, bounds[2].1];
    let n = data.len();
    let mut s = Snapshot { source: format!("{} (timestep {})", path.display(), f.step), step: f.step, ids: Vec::with_capacity(n), types: Vec::with_capacity(n), radius: Vec::with_capacity(n), pos: Vec::with_capacity(n), dim: 3, box_lo: lo, box_hi: hi, periodic };
    let mut seen = std::collections::HashSet::with_capacity(n);
    for (r, v) in data.iter().enumerate() {
        let line = f.first_line + h.data + r;
        if v[0].fract() != 0.0 || !seen.insert(v[0] as i64) {
            return Err(format!("{}: line {line}: column 'id' holds {}, not a whole number unique in the frame", path.display(), v[0]));
        }
        let radius = if diameter { 0.5 * v[1] } else { v[1] };
        if radius <= 0.0 {
            return Err(format!("{}: line {line}: column '{}' holds {}: a particle size must be > 0", path.display(), cols[rad], v[1]));
        }
        let mut x = [v[2], v[3], if pz.is_some() { v[4] } else { 0.0 }];
        if scaled {
            for d in 0..3 {
                x[d] = lo[d] + x[d] * (hi[d] - lo[d]);
            }
        }
        s.ids.push(v[0] as i64);
        s.types.push(if ty.is_some() { *v.last().expect("type column") as i32 } else { 1 });
        s.radius.push(radius);
        s.pos.push(x);
    }
    let z0 = s.pos.first().map_or(0.0, |x| x[2]);
    if pz.is_none() || s.pos.iter().all(|x| x[2] == z0) {
        s.dim = 2;
    }
    Ok(s)
}

/// A per-contact list of a `dump local` file: pairs of atom ids. The id columns are `id1 id2`,
/// `patom1 patom2` (compute property/local), or else the first two columns.
pub fn read_contacts(path: &Path, step: Option<i64>, atoms: &Snapshot) -> Result<Vec<(usize, usize)>, String> {
    let text = read_text(path)?;
    let fr = frames(path, &text)?;
    let f = pick(path, &fr, step.or(Some(atoms.step)))?;
    let h = header(path, f, "ITEM: NUMBER OF ENTRIES", "ITEM: ENTRIES")?;
    let cols = &h.columns;
    let pos = |n: &str| cols.iter().position(|c| c == n);
    let (a, b) = match (pos("id1"), pos("id2"), pos("patom1"), pos("patom2")) {
        (Some(a), Some(b), _, _) | (_, _, Some(a), Some(b)) => (a, b),
        _ if cols.len() >= 2 => (0, 1),
        _ => return Err(format!("{}: fewer than two columns: no atom ids of the contacts", path.display())),
    };
    let data = rows(path, f, &h, &[(a, cols[a].as_str()), (b, cols[b].as_str())])?;
    let map: std::collections::HashMap<i64, usize> = atoms.ids.iter().enumerate().map(|(r, &id)| (id, r)).collect();
    let mut out = Vec::with_capacity(data.len());
    for (r, v) in data.iter().enumerate() {
        let line = f.first_line + h.data + r;
        let mut ij = [0usize; 2];
        for (k, &x) in v.iter().enumerate() {
            let name = &cols[if k == 0 { a } else { b }];
            if x.fract() != 0.0 {
                return Err(format!("{}: line {line}: column '{name}' holds {x}, not an atom id", path.display()));
            }
            ij[k] = *map.get(&(x as i64)).ok_or_else(|| format!("{}: line {line}: column '{name}' names atom {x}, which {} does not hold", path.display(), atoms.source))?;
        }
        if ij[0] != ij[1] {
            out.push((ij[0].min(ij[1]), ij[0].max(ij[1])));
        }
    }
    out.sort_unstable();
    out.dedup();
    Ok(out)
}
