//! NPMNCF, the normalised particle maximum normal contact force (Cheng & Wang; the task of
//! `../shared/seeds/002_*`): per particle, its largest normal contact force over the mean normal
//! contact force of the snapshot. And the figures that compare a predicted force set on one
//! contact network with the recorded set on another (the networks differ when the predicted one
//! was detected from noisy positions).

/// Per particle (n of them): the largest normal force over its contacts divided by the mean
/// normal force over all contacts; None for a particle without contacts.
pub fn npmncf(n: usize, pairs: &[(usize, usize)], fnorm: &[f64]) -> Vec<Option<f64>> {
    let mut mx = vec![f64::NEG_INFINITY; n];
    for (&(i, j), &f) in pairs.iter().zip(fnorm) {
        mx[i] = mx[i].max(f);
        mx[j] = mx[j].max(f);
    }
    let mean = if fnorm.is_empty() { 0.0 } else { fnorm.iter().sum::<f64>() / fnorm.len() as f64 };
    mx.into_iter().map(|m| (m.is_finite() && mean > 0.0).then(|| m / mean)).collect()
}

/// What a predicted force set gets right of a recorded one.
#[derive(Clone, Copy, Debug, Default)]
pub struct Agreement {
    /// Pearson correlation and R^2 of predicted against recorded NPMNCF over the particles with
    /// recorded contacts (a particle without a predicted contact has NPMNCF 0).
    pub pearson: f64,
    pub r2: f64,
    /// sum |F_pred - F_rec| / sum F_rec over the union of both networks (a contact missing from
    /// one of them has force 0 there).
    pub force_rel_error: f64,
    /// Of the particles with recorded NPMNCF > 1 (the force chains), the fraction predicted > 1.
    pub chain_overlap: f64,
    /// Contacts of each network and of both.
    pub recorded_contacts: usize,
    pub predicted_contacts: usize,
    pub common_contacts: usize,
}

/// Compares predicted forces on `pred_pairs` with recorded ones on `rec_pairs` (rows i < j).
pub fn agreement(n: usize, rec_pairs: &[(usize, usize)], rec_fn: &[f64], pred_pairs: &[(usize, usize)], pred_fn: &[f64]) -> Agreement {
    let t = npmncf(n, rec_pairs, rec_fn);
    let p = npmncf(n, pred_pairs, pred_fn);
    let (mut xt, mut xp) = (vec![], vec![]);
    for a in 0..n {
        if let Some(v) = t[a] {
            xt.push(v);
            xp.push(p[a].unwrap_or(0.0));
        }
    }
    let pearson = crate::eval::metrics::pearson(&xt, &xp);
    let mt = xt.iter().sum::<f64>() / xt.len().max(1) as f64;
    let ss_tot: f64 = xt.iter().map(|v| (v - mt).powi(2)).sum();
    let ss_res: f64 = xt.iter().zip(&xp).map(|(a, b)| (a - b).powi(2)).sum();
    let chains: Vec<usize> = (0..xt.len()).filter(|&k| xt[k] > 1.0).collect();
    let chain_overlap = chains.iter().filter(|&&k| xp[k] > 1.0).count() as f64 / chains.len().max(1) as f64;
    let rec: std::collections::HashMap<(usize, usize), f64> = rec_pairs.iter().copied().zip(rec_fn.iter().copied()).collect();
    let (mut num, mut common) = (0.0, 0);
    let mut seen = std::collections::HashSet::with_capacity(pred_pairs.len());
    for (pp, &f) in pred_pairs.iter().zip(pred_fn) {
        seen.insert(*pp);
        match rec.get(pp) {
            Some(&r) => {
                num += (f - r).abs();
                common += 1;
            }
            None => num += f.abs(),
        }
    }
    for (pp, &r) in rec_pairs.iter().zip(rec_fn) {
        if !seen.contains(pp) {
            num += r.abs();
        }
    }
    let den: f64 = rec_fn.iter().map(|v| v.abs()).sum();
    Agreement {
        pearson,
        r2: 1.0 - ss_res / ss_tot,
        force_rel_error: num / den,
        chain_overlap,
        recorded_contacts: rec_pairs.len(),
        predicted_contacts: pred_pairs.len(),
        common_contacts: common,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_forces_agree_exactly_and_a_missing_contact_counts_as_error() {
        let pairs = [(0, 1), (1, 2), (2, 3), (0, 3)];
        let f = [1.0, 3.0, 0.5, 2.0];
        let a = agreement(5, &pairs, &f, &pairs, &f);
        assert!((a.pearson - 1.0).abs() < 1e-12 && (a.r2 - 1.0).abs() < 1e-12 && a.force_rel_error == 0.0 && a.chain_overlap == 1.0);
        // NPMNCF of particle 1: max(1, 3) / mean(1, 3, 0.5, 2) = 3 / 1.625
        let np = npmncf(5, &pairs, &f);
        assert!((np[1].unwrap() - 3.0 / 1.625).abs() < 1e-12 && np[4].is_none());
        let b = agreement(5, &pairs, &f, &pairs[..3], &f[..3]);
        assert!((b.force_rel_error - 2.0 / 6.5).abs() < 1e-12 && b.common_contacts == 3);
    }
}
