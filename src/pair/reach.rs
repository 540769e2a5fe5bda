//! How far a type pair's interaction range reaches across a periodic box, and the refusal of a
//! range that reaches many box widths.
//!
//! LAMMPS copies every atom within the ghost cutoff (the pair cutoff plus the neighbour skin) of
//! a periodic boundary as a ghost atom, once per periodic image the cutoff reaches: about
//! `(1 + 2 c / w)` copies per periodic dimension of width `w`, their product in all. A cutoff of
//! many box widths (`pair_style gnn MODEL cutoff 0.5` in a box of 4 mm) thus makes millions of
//! ghosts of each atom, and LAMMPS (which accepts it, for pair granular too) runs out of memory
//! or time while it builds them, with no message.
//!
//! A granular contact needs overlap (or, for a cohesive model, the pull-off distance past
//! touching): a contact at a distance of more than one box width joins a sphere and a periodic
//! image of another, and needs spheres larger than the box. So a range of more than
//! [`MAX_REACH`] box widths serves no contact DEM models, and is refused at init with the widths,
//! the range, where it comes from, and the ghost count it would take.

use crate::error::{coeff_err, Result};

/// The largest interaction range (cutoff plus skin) accepted, in widths of a periodic box
/// dimension. At the limit LAMMPS makes (1 + 2 x 3)^3 = 343 ghost copies of each atom of a 3D
/// periodic box.
pub const MAX_REACH: f64 = 3.0;

/// Where a type pair's interaction range comes from, for the message.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RangeSource {
    /// The global `cutoff` of `pair_style gnn`.
    Global,
    /// The `cutoff` of the type pair's `pair_coeff`.
    Pair(i32, i32),
    /// The largest contact distance of the type pair's particles (their radii, and a pull-off
    /// distance), the default.
    Radii(i32, i32),
}

/// The refusal of an interaction range `cutoff` [length] (from `source`) plus the neighbour
/// `skin` [length] in a box whose periodic dimensions (`periodic`, the first `dimension` of the
/// three) have the widths `width` [length] (for a triclinic box, the distances between opposite
/// faces), when it reaches more than [`MAX_REACH`] widths of one of them.
pub fn check_periodic_reach(source: RangeSource, cutoff: f64, skin: f64, width: [f64; 3], periodic: [bool; 3], dimension: usize) -> Result<()> {
    let reach = cutoff + skin;
    let what = match source {
        RangeSource::Global => format!("the cutoff: the interaction range {cutoff}"),
        RangeSource::Pair(i, j) => format!("types {i} {j}: the interaction range {cutoff}"),
        RangeSource::Radii(i, j) => format!("types {i} {j}: the largest contact distance of their particles, {cutoff},"),
    };
    if !reach.is_finite() {
        return coeff_err(format!("{what} plus the skin {skin} is not finite"));
    }
    let axes = ["x", "y", "z"];
    let mut copies = 1.0f64;
    let mut worst: Option<(usize, f64)> = None;
    for d in 0..dimension.min(3) {
        if !periodic[d] || !(width[d] > 0.0) {
            continue;
        }
        let widths = reach / width[d];
        copies *= 1.0 + 2.0 * widths;
        if widths > MAX_REACH && worst.is_none_or(|(_, w)| widths > w) {
            worst = Some((d, widths));
        }
    }
    let Some((d, widths)) = worst else { return Ok(()) };
    let remedy = match source {
        _ if skin >= cutoff => "most of it is the neighbour skin: set a smaller one (neighbor command)",
        RangeSource::Radii(..) => "spheres larger than the box have no DEM contact: check the diameters (set, create_atoms, read_data) against the box",
        _ => "a contact that far joins spheres larger than the box: set a smaller cutoff, or none (pair gnn then takes the largest contact distance of the particles)",
    };
    coeff_err(format!(
        "{what} plus the skin {skin} is {} widths of the periodic box in {} (width {}): LAMMPS would make about {copies:.1e} ghost copies of each atom; \
         the range may reach at most {MAX_REACH} widths, and {remedy}",
        sig3(widths),
        axes[d],
        width[d],
    ))
}

/// `x` to three significant digits, as a plain number.
fn sig3(x: f64) -> String {
    let digits = (2 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    const CUBE: [f64; 3] = [0.004; 3];

    #[test]
    fn a_range_within_the_limit_passes_and_one_beyond_it_is_refused_naming_the_axis() {
        // 1 mm spheres in a 4 mm periodic cube: the contact distance and the default skin pass
        assert!(check_periodic_reach(RangeSource::Radii(1, 1), 0.001, 0.001, CUBE, [true; 3], 3).is_ok());
        // up to MAX_REACH widths passes, beyond it is refused
        assert!(check_periodic_reach(RangeSource::Pair(1, 2), 0.011, 0.001, CUBE, [true; 3], 3).is_ok());
        let e = check_periodic_reach(RangeSource::Pair(1, 2), 0.013, 0.001, CUBE, [true; 3], 3).unwrap_err().to_string();
        assert!(e.starts_with("types 1 2: the interaction range 0.013 plus the skin 0.001 is 3.50 widths of the periodic box in x (width 0.004)"), "{e}");
        // (1 + 7)^3 copies
        assert!(e.contains("about 5.1e2 ghost copies of each atom"), "{e}");
        let e = check_periodic_reach(RangeSource::Global, 0.5, 0.001, CUBE, [true; 3], 3).unwrap_err().to_string();
        assert!(e.starts_with("the cutoff: the interaction range 0.5 plus the skin 0.001 is 125 widths"), "{e}");
        assert!(e.ends_with("set a smaller cutoff, or none (pair gnn then takes the largest contact distance of the particles)"), "{e}");
        let e = check_periodic_reach(RangeSource::Radii(2, 1), 0.02, 0.001, CUBE, [true; 3], 3).unwrap_err().to_string();
        assert!(e.starts_with("types 2 1: the largest contact distance of their particles, 0.02, plus the skin 0.001 is 5.25 widths"), "{e}");
        assert!(e.ends_with("spheres larger than the box have no DEM contact: check the diameters (set, create_atoms, read_data) against the box"), "{e}");
    }

    #[test]
    fn a_range_that_is_mostly_skin_says_so() {
        let e = check_periodic_reach(RangeSource::Radii(1, 1), 0.001, 0.5, CUBE, [true; 3], 3).unwrap_err().to_string();
        assert!(e.ends_with("most of it is the neighbour skin: set a smaller one (neighbor command)"), "{e}");
    }

    #[test]
    fn only_periodic_dimensions_of_the_run_count() {
        // a shrink-wrapped or fixed dimension has no images
        assert!(check_periodic_reach(RangeSource::Global, 0.5, 0.0, CUBE, [false; 3], 3).is_ok());
        let e = check_periodic_reach(RangeSource::Global, 0.5, 0.0, [1.0, 1.0, 0.004], [false, false, true], 3).unwrap_err().to_string();
        assert!(e.contains("periodic box in z (width 0.004)"), "{e}");
        // z of a 2D run does not count
        assert!(check_periodic_reach(RangeSource::Global, 0.5, 0.0, [1.0, 1.0, 0.004], [true; 3], 2).is_ok());
        // the widest reach is named
        let e = check_periodic_reach(RangeSource::Global, 0.5, 0.0, [0.1, 0.004, 1.0], [true; 3], 3).unwrap_err().to_string();
        assert!(e.contains("in y (width 0.004)"), "{e}");
    }

    #[test]
    fn a_range_that_is_not_finite_is_refused() {
        let e = check_periodic_reach(RangeSource::Radii(2, 2), f64::INFINITY, 0.001, CUBE, [true; 3], 3).unwrap_err().to_string();
        assert_eq!(e, "types 2 2: the largest contact distance of their particles, inf, plus the skin 0.001 is not finite");
        assert!(check_periodic_reach(RangeSource::Global, 0.001, f64::NAN, CUBE, [true; 3], 3).is_err());
    }
}
