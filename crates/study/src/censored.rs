//! The mean of N_p (particles discharged before the jam) from right-censored trials.
//!
//! A trial that has not jammed by T_obs gives only a lower bound on its N_p (SPEC §4:
//! *"censored at T_obs (N_p is then a lower bound)"*; V25: *"state how they are handled"*).
//!
//! # Model and estimator
//! In the backlogged regime every particle that reaches the orifice has the same probability q
//! of starting a jam, so N_p is **geometric**: P(N_p = n) = (1 − q)ⁿ q, n = 0, 1, … (Lafond
//! et al. 2013, V37 of the validation targets; the discrete analogue of an exponential
//! lifetime). With d jammed trials (events) and S = Σ N_p over **all** trials (a censored trial
//! survived its N_p passages), the log-likelihood is l(q) = d ln q + S ln(1 − q), so
//! q̂ = d/(d + S) and the MLE of the mean ⟨N_p⟩ = (1 − q)/q is
//!
//! ⟨N_p⟩̂ = S / d = Σ_all N_p / n_jammed,
//!
//! the same form as the exponential MLE under right censoring, θ̂ = (total time on test)/(number
//! of failures) (Lawless 2003, *Statistical Models and Methods for Lifetime Data*, 2nd ed., §2.2).
//!
//! # Interval
//! From the observed information of the geometric likelihood, −l''(q̂) = (d + S)³/(d S), the
//! delta method gives var(ln ⟨N_p⟩̂) = 1/d + 1/S (→ 1/d, the exponential value, for large
//! means). The 95 % interval is taken on the log scale, ⟨N_p⟩̂ · exp(± 1.96 sqrt(1/d + 1/S)),
//! so it stays positive and is asymmetric like the sampling distribution (a Wald interval on the
//! log scale; approximate for small d).
//!
//! No estimate when no trial jammed (d = 0: only a lower bound S exists, reported as such);
//! for S = 0 (every trial jammed with N_p = 0) the mean is 0 without interval.
//! The naive mean over the jammed trials only is reported alongside: it is biased low when
//! trials are censored (the long runs are the ones cut off).

use serde::{Deserialize, Serialize};

use crate::stats::{mean_sd, MeanSd, Z95};

/// The censored mean of N_p and the naive jammed-only mean (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CensoredMean {
    /// Trials in all, jammed (events) and censored.
    pub n: usize,
    pub n_jammed: usize,
    pub n_censored: usize,
    /// S = Σ N_p over all trials (censored ones as lower bounds).
    pub total: f64,
    /// S/d; None when no trial jammed.
    pub mean: Option<f64>,
    /// 95 % interval on the log scale; None when no trial jammed or S = 0.
    pub lo: Option<f64>,
    pub hi: Option<f64>,
    /// sqrt(1/d + 1/S), the standard error of ln(mean).
    pub se_log: Option<f64>,
    /// Mean ± sd over the jammed trials only (biased low under censoring).
    pub jammed_only: Option<MeanSd>,
    /// With no jam: the mean of the lower bounds S/n (the true mean is larger).
    pub lower_bound: Option<f64>,
}

/// The censored MLE of ⟨N_p⟩ from (N_p, jammed) pairs (module doc). N_p < 0 (net backward
/// crossings) counts as 0.
pub fn censored_mean(samples: &[(f64, bool)]) -> CensoredMean {
    let n = samples.len();
    let jammed: Vec<f64> = samples
        .iter()
        .filter(|s| s.1)
        .map(|s| s.0.max(0.0))
        .collect();
    let d = jammed.len();
    let total: f64 = samples.iter().map(|s| s.0.max(0.0)).sum();
    let (mean, lo, hi, se_log) = if d == 0 {
        (None, None, None, None)
    } else if total <= 0.0 {
        (Some(0.0), None, None, None)
    } else {
        let m = total / d as f64;
        let se = (1.0 / d as f64 + 1.0 / total).sqrt();
        (
            Some(m),
            Some(m * (-Z95 * se).exp()),
            Some(m * (Z95 * se).exp()),
            Some(se),
        )
    };
    CensoredMean {
        n,
        n_jammed: d,
        n_censored: n - d,
        total,
        mean,
        lo,
        hi,
        se_log,
        jammed_only: mean_sd(&jammed),
        lower_bound: (d == 0 && n > 0).then(|| total / n as f64),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Hand example: jammed N_p = 10, 20, 30; censored at 50 and 40 (lower bounds).
    // d = 3, S = 10 + 20 + 30 + 50 + 40 = 150 → mean = 150/3 = 50 (the jammed-only mean is 20).
    // se(ln mean) = sqrt(1/3 + 1/150) = sqrt(0.34) = 0.58309518948453;
    // interval 50·exp(∓1.959964·0.583095) = 50·exp(∓1.142846) = [15.9455, 156.7839].
    #[test]
    fn censored_mean_hand_example() {
        let c = censored_mean(&[
            (10.0, true),
            (20.0, true),
            (50.0, false),
            (30.0, true),
            (40.0, false),
        ]);
        assert_eq!((c.n, c.n_jammed, c.n_censored), (5, 3, 2));
        assert_eq!(c.total, 150.0);
        assert_eq!(c.mean, Some(50.0));
        assert!((c.se_log.unwrap() - 0.58309518948453).abs() < 1e-12);
        assert!((c.lo.unwrap() - 15.945512385147676).abs() < 1e-9);
        assert!((c.hi.unwrap() - 156.78392387870872).abs() < 1e-9);
        let j = c.jammed_only.unwrap();
        assert_eq!(j.mean, 20.0);
        assert!((j.sd.unwrap() - 10.0).abs() < 1e-12);
        assert!(c.lower_bound.is_none());
    }

    #[test]
    fn censored_mean_without_a_jam_is_only_a_lower_bound() {
        let c = censored_mean(&[(12.0, false), (8.0, false)]);
        assert!(c.mean.is_none() && c.lo.is_none());
        assert_eq!(c.lower_bound, Some(10.0));
        // all jammed without discharge: mean 0, no interval
        let z = censored_mean(&[(0.0, true), (-1.0, true)]);
        assert_eq!(z.mean, Some(0.0));
        assert!(z.lo.is_none());
        // uncensored data: the censored MLE is the plain mean
        let u = censored_mean(&[(3.0, true), (5.0, true)]);
        assert_eq!(u.mean, Some(4.0));
        assert_eq!(u.jammed_only.unwrap().mean, 4.0);
    }
}
