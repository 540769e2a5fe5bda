//! The classic granular laws of LAMMPS's `pair_style gran/hooke`, `gran/hooke/history` and
//! `gran/hertz/history` (pair_gran_hooke.cpp, pair_gran_hooke_history.cpp,
//! pair_gran_hertz_history.cpp; Silbert et al. 2001, Phys. Rev. E 64:051302; Brilliantov et al.
//! 1996), as whole-model fallbacks of pair gnn:
//!
//! ```text
//! pair_coeff I J classic/hooke         kn kt gamma_n gamma_t xmu dampflag [limit_damping]
//! pair_coeff I J classic/hooke/history kn kt gamma_n gamma_t xmu dampflag [limit_damping]
//! pair_coeff I J classic/hertz/history kn kt gamma_n gamma_t xmu dampflag [limit_damping]
//! ```
//!
//! The arguments are those of the pair style: `kt` may be `NULL` (2/7 kn), `gamma_t` may be
//! `NULL` (gamma_n / 2), `dampflag` 0 switches the tangential damping off. A classic law fills
//! the whole model (no damping, tangential, rolling or twisting keywords). Units: kn
//! [force/length] for hooke, [pressure] (force/length^2) for hertz; kt the same; gamma_n and
//! gamma_t [1/time] for hooke, [1/(time length)] for hertz; xmu dimensionless.
//!
//! The laws compute in their own arithmetic order, which differs from pair granular's (the
//! branch vector is not normalised; the normal force is a coefficient `ccel` times the branch
//! vector), so that pair gnn none agrees with the classic pair styles bit for bit:
//!
//! - v_n = (v_r . dx) dx / r^2, v_t = v_r - v_n, w = (R_i omega_i + R_j omega_j) / r,
//!   v_tr = v_t - dx x w (in LAMMPS's component order);
//! - ccel = kn (R_i + R_j - r) / r - m_eff gamma_n (v_r . dx) / r^2 (hooke), times
//!   p = sqrt(delta R_i R_j / (R_i + R_j)) for hertz; with `limit_damping` ccel >= 0;
//! - gran/hooke: F_t = -min(xmu |ccel r|, m_eff gamma_t |v_tr|) v_tr / |v_tr|;
//! - the history laws: the shear displacement xi (3 values, frame of the contact's owner i) is
//!   first integrated, xi += v_tr dt, and then projected onto the tangent plane (its normal
//!   part dropped, no rescaling); F_t = -(kt xi + m_eff gamma_t v_tr) (times p for hertz);
//!   when |F_t| > xmu |ccel r| and xi != 0, F_t is scaled onto the Coulomb limit and
//!   xi = (F_c/|F_t|)(xi + m_eff gamma_t v_tr / kt) - m_eff gamma_t v_tr / kt (for hertz
//!   too: kt, not p kt); xi is not integrated nor projected during the setup force call of a
//!   run, but the Coulomb reset applies there too;
//! - F_i = ccel dx + F_t; torques -R_i (dx x F_t)/r on i and -R_j (dx x F_t)/r on j;
//!   a special-bond weight w scales F_i and (dx x F_t)/r before the radii multiply it (a pair
//!   of weight 0 is skipped, its history untouched).
//!
//! Type pairs: LAMMPS's classic styles have one global set of coefficients; here each
//! `pair_coeff` line sets its own type pairs' law. A type pair without its own line mixes only
//! from two types with the very same classic law (which it then takes); classic laws with
//! different coefficients, or a classic law and a pair granular model, need an explicit
//! `pair_coeff I J` (refused with a message otherwise).
//!
//! gran/hertz/history divides kn and kt by `force->nktv2p`, which is 1 in units lj, si, cgs,
//! micro and nano; pair gnn refuses classic/hertz/history in the other unit styles.
//! The classic pair styles' `single()` reports ccel as the force; pair gnn reports
//! F_n / r = (ccel r) / r, equal to ccel within rounding, and leaves the history untouched as
//! they do.

use super::geometry::{PairState, Separation};
use super::spec::{Coeff, SubModelSpec};
use super::vec3::*;
use super::ContactForces;
use crate::error::{coeff_err, Result};

/// Which classic pair style a law reproduces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClassicKind {
    /// `gran/hooke`: linear spring, viscous friction capped at Coulomb, no history.
    Hooke,
    /// `gran/hooke/history`: linear spring, tangential spring with shear history.
    HookeHistory,
    /// `gran/hertz/history`: as hooke/history, every force scaled by sqrt(delta R_eff).
    HertzHistory,
}

impl ClassicKind {
    /// All kinds, in the order of messages.
    pub const ALL: [ClassicKind; 3] = [ClassicKind::Hooke, ClassicKind::HookeHistory, ClassicKind::HertzHistory];

    /// The pair_coeff keyword of pair gnn.
    pub fn keyword(self) -> &'static str {
        match self {
            ClassicKind::Hooke => "classic/hooke",
            ClassicKind::HookeHistory => "classic/hooke/history",
            ClassicKind::HertzHistory => "classic/hertz/history",
        }
    }

    /// The LAMMPS pair style it reproduces.
    pub fn lammps_style(self) -> &'static str {
        match self {
            ClassicKind::Hooke => "gran/hooke",
            ClassicKind::HookeHistory => "gran/hooke/history",
            ClassicKind::HertzHistory => "gran/hertz/history",
        }
    }

    /// The kind of a pair_coeff keyword.
    pub fn from_keyword(word: &str) -> Option<ClassicKind> {
        Self::ALL.into_iter().find(|k| k.keyword() == word)
    }

    /// History values per contact (the shear displacement of the history laws).
    pub fn history_len(self) -> usize {
        match self {
            ClassicKind::Hooke => 0,
            ClassicKind::HookeHistory | ClassicKind::HertzHistory => 3,
        }
    }
}

/// The keywords of the classic laws, comma separated (for messages).
pub fn keywords() -> String {
    ClassicKind::ALL.map(|k| k.keyword()).join(", ")
}

/// A classic law as given on its pair_coeff line (before the NULL defaults are applied).
#[derive(Clone, Debug, PartialEq)]
pub struct ClassicSpec {
    pub kind: ClassicKind,
    pub kn: f64,
    pub kt: Coeff,
    pub gamman: f64,
    pub gammat: Coeff,
    pub xmu: f64,
    pub dampflag: i32,
    pub limit_damping: bool,
}

/// A resolved classic law of one type pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClassicLaw {
    pub kind: ClassicKind,
    /// Normal stiffness [force/length] (hooke) or [force/length^2] (hertz).
    pub kn: f64,
    /// Tangential stiffness, same units as kn.
    pub kt: f64,
    /// Normal and tangential damping [1/time] (hooke) or [1/(time length)] (hertz).
    pub gamman: f64,
    pub gammat: f64,
    /// Friction coefficient.
    pub xmu: f64,
    pub limit_damping: bool,
}

const ARGS: &str = "kn kt gamma_n gamma_t xmu dampflag [limit_damping]";

/// Parses `classic/<style> kn kt gamma_n gamma_t xmu dampflag [limit_damping]` (the
/// arguments of the pair style, `args[0]` the keyword) and checks them as the pair style does.
pub fn parse_classic(kind: ClassicKind, args: &[&str]) -> Result<ClassicSpec> {
    let name = kind.keyword();
    let given = args.len() - 1;
    if let Some(kw) = args.iter().skip(1).find(|w| matches!(**w, "damping" | "tangential" | "rolling" | "twisting" | "cutoff")) {
        return coeff_err(format!("{name} is a whole contact model: '{kw}' cannot follow it (it takes {ARGS} only)"));
    }
    if !(given == 6 || given == 7) {
        return coeff_err(format!("{name} needs 6 or 7 arguments ({ARGS}), got {given}"));
    }
    let number = |what: &str, s: &str| -> Result<f64> {
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => coeff_err(format!("{name}: {what} = '{s}' is not a finite number")),
            Err(_) => coeff_err(format!("{name}: {what} = '{s}' is not a number")),
        }
    };
    let nullable = |what: &str, s: &str| -> Result<Coeff> {
        if s == "NULL" {
            Ok(Coeff::Null)
        } else {
            number(what, s).map(Coeff::Value)
        }
    };
    let kn = number("kn", args[1])?;
    let kt = nullable("kt", args[2])?;
    let gamman = number("gamma_n", args[3])?;
    let gammat = nullable("gamma_t", args[4])?;
    let xmu = number("xmu", args[5])?;
    let dampflag = match args[6].parse::<i32>() {
        Ok(d @ (0 | 1)) => d,
        _ => return coeff_err(format!("{name}: dampflag = '{}' must be 0 or 1", args[6])),
    };
    let limit_damping = match args.get(7) {
        None => false,
        Some(&"limit_damping") => true,
        Some(other) => return coeff_err(format!("{name}: unknown keyword '{other}' after dampflag (valid: limit_damping)")),
    };
    let spec = ClassicSpec { kind, kn, kt, gamman, gammat, xmu, dampflag, limit_damping };
    let law = spec.resolve();
    for (what, v) in [("kn", law.kn), ("kt", law.kt), ("gamma_n", law.gamman), ("gamma_t", law.gammat)] {
        // every value is finite (parsed so)
        if v < 0.0 {
            return coeff_err(format!("{name}: {what} = {v} must be >= 0"));
        }
    }
    if !(0.0..=10000.0).contains(&law.xmu) {
        return coeff_err(format!("{name}: xmu = {} must be in [0, 10000]", law.xmu));
    }
    Ok(spec)
}

impl ClassicSpec {
    /// The law with the pair style's defaults: kt = NULL gives 2/7 kn, gamma_t = NULL gives
    /// gamma_n / 2, dampflag 0 gives gamma_t = 0.
    pub fn resolve(&self) -> ClassicLaw {
        let kt = match self.kt {
            Coeff::Value(v) => v,
            Coeff::Null => self.kn * 2.0 / 7.0,
        };
        let mut gammat = match self.gammat {
            Coeff::Value(v) => v,
            Coeff::Null => 0.5 * self.gamman,
        };
        if self.dampflag == 0 {
            gammat = 0.0;
        }
        ClassicLaw { kind: self.kind, kn: self.kn, kt, gamman: self.gamman, gammat, xmu: self.xmu, limit_damping: self.limit_damping }
    }

    /// The line's arguments as given (for logs).
    pub fn to_args(&self) -> String {
        let c = |c: Coeff| match c {
            Coeff::Value(v) => format!("{v}"),
            Coeff::Null => "NULL".into(),
        };
        let mut s = format!("{} {} {} {} {} {} {}", self.kind.keyword(), self.kn, c(self.kt), self.gamman, c(self.gammat), self.xmu, self.dampflag);
        if self.limit_damping {
            s.push_str(" limit_damping");
        }
        s
    }

    /// The nearest pair granular model, slot by slot (normal, damping, tangential): what the
    /// parts of pair gnn that read a model's slots see (stable timestep, force scale, friction
    /// coefficient, history length). The forces come from [`ClassicLaw::contact`].
    /// gran/hooke is hooke + mass_velocity + linear_nohistory, gran/hooke/history the same with
    /// linear_history, gran/hertz/history hertz + viscoelastic + mindlin; x_gamma_t =
    /// gamma_t/gamma_n (0 when gamma_n = 0).
    pub fn slot_equivalents(&self) -> [SubModelSpec; 3] {
        let law = self.resolve();
        let xt = if law.gamman > 0.0 { law.gammat / law.gamman } else { 0.0 };
        let s = |name: &str, c: &[f64]| SubModelSpec { name: name.into(), coeffs: c.iter().map(|&v| Coeff::Value(v)).collect() };
        match self.kind {
            ClassicKind::Hooke => [s("hooke", &[law.kn, law.gamman]), s("mass_velocity", &[]), s("linear_nohistory", &[xt, law.xmu])],
            ClassicKind::HookeHistory => [s("hooke", &[law.kn, law.gamman]), s("mass_velocity", &[]), s("linear_history", &[law.kt, xt, law.xmu])],
            ClassicKind::HertzHistory => [s("hertz", &[law.kn, law.gamman]), s("viscoelastic", &[]), s("mindlin", &[law.kt, xt, law.xmu])],
        }
    }
}

/// The parts of a classic contact that its three laws share: branch vector, distance, relative
/// velocities, effective mass.
struct Kinematics {
    dx: Vec3,
    rsqinv: f64,
    r: f64,
    rinv: f64,
    /// (v_i - v_j) . dx [length^2/time] (not normalised).
    vnnr: f64,
    /// Relative tangential velocity at the contact v_t - dx x w [length/time].
    vtr: Vec3,
    meff: f64,
}

/// The classic styles' kinematics of a touching pair.
#[inline(always)]
fn kinematics(s: &PairState, sep: &Separation) -> Kinematics {
    let dx = sep.dx;
    let r = sep.rsq.sqrt();
    let rinv = 1.0 / r;
    let rsqinv = 1.0 / sep.rsq;
    let vr = sub3(&s.vi, &s.vj);
    let vnnr = dot3(&vr, &dx);
    let vn = [dx[0] * vnnr * rsqinv, dx[1] * vnnr * rsqinv, dx[2] * vnnr * rsqinv];
    let vt = sub3(&vr, &vn);
    let w = [
        (s.radi * s.omegai[0] + s.radj * s.omegaj[0]) * rinv,
        (s.radi * s.omegai[1] + s.radj * s.omegaj[1]) * rinv,
        (s.radi * s.omegai[2] + s.radj * s.omegaj[2]) * rinv,
    ];
    let vtr = [
        vt[0] - (dx[2] * w[1] - dx[1] * w[2]),
        vt[1] - (dx[0] * w[2] - dx[2] * w[0]),
        vt[2] - (dx[1] * w[0] - dx[0] * w[1]),
    ];
    Kinematics { dx, rsqinv, r, rinv, vnnr, vtr, meff: s.meff }
}

impl ClassicLaw {
    /// The force and torques of a touching pair (state `s`, separation `sep`), advancing the
    /// shear displacement `history` (3 values for the history laws) when `history_update`.
    /// `factor_lj` is the special-bond weight, applied to the force and torques as the classic
    /// styles apply it (the torque as R (w tor), not w (R tor)): pass 1 to get the unweighted
    /// contact ([`ContactForces`]'s convention), or the pair's weight and accumulate with 1.
    /// `fn_total` and `ft` are unweighted.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn contact(&self, s: &PairState, sep: &Separation, factor_lj: f64, history: &mut [f64], history_update: bool, dt: f64) -> ContactForces {
        let k = kinematics(s, sep);
        let radsum = sep.radsum;
        let damp = self.gamman_damping(&k);
        let mut ccel = self.kn * (radsum - k.r) * k.rinv - damp;
        let polyhertz = match self.kind {
            ClassicKind::HertzHistory => {
                let p = ((radsum - k.r) * s.radi * s.radj / radsum).sqrt();
                ccel *= p;
                p
            }
            _ => 1.0,
        };
        if self.limit_damping && ccel < 0.0 {
            ccel = 0.0;
        }
        let fn_coulomb = self.xmu * (ccel * k.r).abs();
        let fs = match self.kind {
            ClassicKind::Hooke => self.viscous_friction(&k, fn_coulomb),
            ClassicKind::HookeHistory => self.shear_friction(&k, fn_coulomb, None, history, history_update, dt),
            ClassicKind::HertzHistory => self.shear_friction(&k, fn_coulomb, Some(polyhertz), history, history_update, dt),
        };
        let dx = &k.dx;
        let force = [(dx[0] * ccel + fs[0]) * factor_lj, (dx[1] * ccel + fs[1]) * factor_lj, (dx[2] * ccel + fs[2]) * factor_lj];
        let tor = [k.rinv * (dx[1] * fs[2] - dx[2] * fs[1]), k.rinv * (dx[2] * fs[0] - dx[0] * fs[2]), k.rinv * (dx[0] * fs[1] - dx[1] * fs[0])];
        let tor = [tor[0] * factor_lj, tor[1] * factor_lj, tor[2] * factor_lj];
        // LAMMPS subtracts R tor from the torques; the accumulation adds these
        let torque_i = [-(s.radi * tor[0]), -(s.radi * tor[1]), -(s.radi * tor[2])];
        let torque_j = [-(s.radj * tor[0]), -(s.radj * tor[1]), -(s.radj * tor[2])];
        ContactForces { force, torque_i, torque_j, fn_total: ccel * k.r, ft: fs, fr: [0.0; 3], twist: 0.0 }
    }

    /// The normal damping term of ccel, m_eff gamma_n (v_r . dx) / r^2 [force/length] (ccel
    /// times the branch vector is a force).
    #[inline(always)]
    fn gamman_damping(&self, k: &Kinematics) -> f64 {
        k.meff * self.gamman * k.vnnr * k.rsqinv
    }

    /// gran/hooke's friction: -min(F_c, m_eff gamma_t |v_tr|) v_tr/|v_tr| [force], F_c the
    /// Coulomb limit xmu |ccel r|.
    #[inline(always)]
    fn viscous_friction(&self, k: &Kinematics, fn_coulomb: f64) -> Vec3 {
        let vrel = lensq3(&k.vtr).sqrt();
        let fs = k.meff * self.gammat * vrel;
        // MIN(fn, fs) of the C macro: fn unless fs is smaller
        let ft = if vrel != 0.0 { (if fn_coulomb < fs { fn_coulomb } else { fs }) / vrel } else { 0.0 };
        [-ft * k.vtr[0], -ft * k.vtr[1], -ft * k.vtr[2]]
    }

    /// The history laws' friction [force]: the shear spring kt xi and dashpot m_eff gamma_t
    /// v_tr (both scaled by `polyhertz` for hertz), capped at the Coulomb limit `fn_coulomb`,
    /// advancing the shear displacement xi in `history` (module docs).
    #[inline(always)]
    fn shear_friction(&self, k: &Kinematics, fn_coulomb: f64, polyhertz: Option<f64>, history: &mut [f64], history_update: bool, dt: f64) -> Vec3 {
        let mut xi: Vec3 = [history[0], history[1], history[2]];
        if history_update {
            xi = [xi[0] + k.vtr[0] * dt, xi[1] + k.vtr[1] * dt, xi[2] + k.vtr[2] * dt];
        }
        let shrmag = lensq3(&xi).sqrt();
        let rsht = dot3(&xi, &k.dx) * k.rsqinv;
        if history_update {
            xi = [xi[0] - rsht * k.dx[0], xi[1] - rsht * k.dx[1], xi[2] - rsht * k.dx[2]];
        }
        let mg = k.meff * self.gammat;
        let spring_dashpot = |c: usize| self.kt * xi[c] + mg * k.vtr[c];
        let mut fs = match polyhertz {
            None => [-spring_dashpot(0), -spring_dashpot(1), -spring_dashpot(2)],
            Some(p) => [-p * spring_dashpot(0), -p * spring_dashpot(1), -p * spring_dashpot(2)],
        };
        let fsmag = lensq3(&fs).sqrt();
        if fsmag > fn_coulomb {
            if shrmag != 0.0 {
                let ratio = fn_coulomb / fsmag;
                for c in 0..3 {
                    let viscous = mg * k.vtr[c] / self.kt;
                    xi[c] = ratio * (xi[c] + viscous) - viscous;
                    fs[c] *= ratio;
                }
            } else {
                fs = [0.0; 3];
            }
        }
        history[..3].copy_from_slice(&xi);
        fs
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(line: &str) -> Result<ClassicSpec> {
        let args: Vec<&str> = line.split_whitespace().collect();
        parse_classic(ClassicKind::from_keyword(args[0]).unwrap(), &args)
    }

    #[test]
    fn null_defaults_and_dampflag_follow_the_pair_style() {
        let law = parse("classic/hooke/history 700 NULL 50 NULL 0.5 1").unwrap().resolve();
        assert_eq!((law.kt, law.gammat), (700.0 * 2.0 / 7.0, 25.0));
        let law = parse("classic/hertz/history 700 100 50 NULL 0.5 0 limit_damping").unwrap().resolve();
        assert_eq!((law.kt, law.gammat, law.limit_damping), (100.0, 0.0, true));
    }

    #[test]
    fn bad_arguments_are_named() {
        let e = |l: &str| parse(l).unwrap_err().to_string();
        assert_eq!(e("classic/hooke 700 NULL 50 NULL 0.5"), "classic/hooke needs 6 or 7 arguments (kn kt gamma_n gamma_t xmu dampflag [limit_damping]), got 5");
        assert_eq!(e("classic/hooke 700 NULL 50 NULL 0.5 2"), "classic/hooke: dampflag = '2' must be 0 or 1");
        assert_eq!(e("classic/hooke 700 NULL 50 NULL 0.5 1.0"), "classic/hooke: dampflag = '1.0' must be 0 or 1");
        assert_eq!(e("classic/hooke/history -1 NULL 50 NULL 0.5 1"), "classic/hooke/history: kn = -1 must be >= 0");
        assert_eq!(e("classic/hooke 700 NULL -50 NULL 0.5 1"), "classic/hooke: gamma_n = -50 must be >= 0");
        assert_eq!(e("classic/hertz/history 700 NULL 50 NULL 2e4 1"), "classic/hertz/history: xmu = 20000 must be in [0, 10000]");
        assert_eq!(e("classic/hooke 700 NULL 50 NULL 0.5 1 sticky"), "classic/hooke: unknown keyword 'sticky' after dampflag (valid: limit_damping)");
        assert_eq!(e("classic/hooke 700 x 50 NULL 0.5 1"), "classic/hooke: kt = 'x' is not a number");
        assert_eq!(
            e("classic/hooke 700 NULL 50 NULL 0.5 1 tangential linear_history 1 1 1"),
            "classic/hooke is a whole contact model: 'tangential' cannot follow it (it takes kn kt gamma_n gamma_t xmu dampflag [limit_damping] only)"
        );
    }

    #[test]
    fn a_classic_fallback_is_named_as_a_whole_against_a_learned_models_training_law() {
        use crate::contact::parse::parse_pair_coeff;
        use crate::pair::TypePairTable;
        let spec = |l: &str| parse_pair_coeff(&l.split_whitespace().collect::<Vec<_>>()).unwrap();
        let training = spec("hooke 300 1e4 damping mass_velocity tangential linear_history 85 0.5 0.5");
        let mut table = TypePairTable::new(2);
        table.set(1, 1, 1, 2, &spec("classic/hooke/history 300 85 1e4 NULL 0.5 1")).unwrap();
        table.set(2, 2, 2, 2, &training).unwrap();
        table.init(false).unwrap();
        // the slots of classic/hooke/history are those of the training law, yet the law is not
        assert_eq!(
            table.sub_models_differing_from(&training),
            ["types 1 1: the classic law classic/hooke/history (of gran/hooke/history)", "types 1 2: the classic law classic/hooke/history (of gran/hooke/history)"]
        );
        assert_eq!(table.history_len(), 3);
    }

    #[test]
    fn only_the_same_law_mixes() {
        use crate::contact::mixing::mix_specs;
        use crate::contact::parse::parse_pair_coeff;
        let spec = |l: &str| parse_pair_coeff(&l.split_whitespace().collect::<Vec<_>>()).unwrap();
        let a = spec("classic/hooke/history 700 NULL 50 NULL 0.5 1");
        // the same law, NULL or its value: mixes into itself
        let m = mix_specs(1, 2, &a, &spec("classic/hooke/history 700 200 50 25 0.5 1")).unwrap();
        assert!(m.mixed && m.classic == a.classic);
        for other in ["classic/hooke/history 700 NULL 50 NULL 0.6 1", "classic/hooke 700 NULL 50 NULL 0.5 1", "hooke 700 50 damping mass_velocity tangential linear_history 200 0.5 0.5"] {
            let e = mix_specs(1, 2, &a, &spec(other)).unwrap_err().to_string();
            assert!(e.contains("set pair_coeff 1 2 explicitly"), "{other}: {e}");
        }
    }
}
