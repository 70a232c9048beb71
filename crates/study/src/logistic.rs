//! Logistic fit of a proportion against one covariate (P_jam against φ0, or against R for the
//! silo), with Firth's bias-reduced penalised likelihood.
//!
//! # Model
//! Binomial data k_i successes in n_i trials at x_i; P(x) = 1/(1 + exp(−(β0 + β1 x))).
//!
//! # Method
//! * **Maximum likelihood** by Newton–Raphson (= IRLS for the canonical logit link): score
//!   U = Σ (k_i − n_i π_i)(1, x_i), Fisher information I = X'WX with W = diag(n_i π_i (1 − π_i)).
//! * **Firth (1993)**, "Bias reduction of maximum likelihood estimates", Biometrika 80, 27–38:
//!   maximise l*(β) = l(β) + ½ ln det I(β) (the Jeffreys-prior penalty). For the logit link the
//!   modified score is U*_r = Σ (k_i − n_i π_i + h_i(½ − π_i)) x_ir, where h_i are the diagonal
//!   elements of the hat matrix H = W^½ X (X'WX)⁻¹ X' W^½ (Heinze & Schemper 2002, Stat. Med. 21,
//!   2409). The estimate is finite even for perfectly separated data (all 0 below some x, all 1
//!   above), which is common with 6–10 seeds per point, where the ML estimate does not exist.
//!   Newton steps β ← β + I⁻¹U* with step halving until l* does not decrease.
//! * Converged when the largest step component is < 1e-10·(1 + |β|) and the largest score
//!   component is < 1e-8·(1 + Σn_i); at most 200 iterations (else `converged = false`, estimates
//!   of the last iterate).
//! * Standard errors: square roots of the diagonal of I(β̂)⁻¹ (the inverse Fisher information at
//!   the estimate; for Firth the same, as in `logistf`). Wald intervals on these are approximate;
//!   for separated data they are wide and symmetric where the true uncertainty is one-sided.
//!
//! # x at a given probability
//! x_p = (logit p − β0)/β1 (so x_0.05 is where the fitted P_jam = 5 % and x_0.95 where it is
//! 95 %; these are the fit's φ_threshold and φ_critical). Its standard error by the delta method:
//! g = ∂x_p/∂(β0, β1) = (−1/β1, −x_p/β1), se² = gᵀ Σ g with Σ = I(β̂)⁻¹; the 95 % interval is
//! x_p ± 1.96 se. Undefined when β1 = 0.

use serde::{Deserialize, Serialize};

use crate::error::StudyError;
use crate::stats::Z95;

/// Which likelihood was maximised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LogisticMethod {
    MaximumLikelihood,
    Firth,
}

/// A fitted logistic curve P(x) = 1/(1 + exp(−(β0 + β1 x))).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LogisticFit {
    pub method: LogisticMethod,
    pub beta0: f64,
    pub beta1: f64,
    /// Standard errors sqrt(diag I⁻¹) and the covariance of (β0, β1).
    pub se_beta0: f64,
    pub se_beta1: f64,
    pub cov_beta01: f64,
    pub converged: bool,
    pub iterations: usize,
    /// The (unpenalised) binomial log-likelihood at the estimate, without the constant
    /// Σ ln C(n_i, k_i).
    pub log_likelihood: f64,
    /// Number of points (x values) and of trials Σn_i.
    pub n_points: usize,
    pub n_trials: u64,
}

/// x at which the fitted probability equals p, with its delta-method uncertainty.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct XAtP {
    pub p: f64,
    pub x: f64,
    /// Delta-method standard error.
    pub se: f64,
    /// x ± 1.96 se.
    pub lo: f64,
    pub hi: f64,
}

impl LogisticFit {
    /// Fitted probability at x.
    pub fn probability(&self, x: f64) -> f64 {
        sigmoid(self.beta0 + self.beta1 * x)
    }

    /// x where the fitted probability is p (module doc); None for p ∉ (0, 1) or β1 = 0.
    pub fn x_at(&self, p: f64) -> Option<XAtP> {
        if !(p > 0.0 && p < 1.0) || self.beta1 == 0.0 || !self.beta1.is_finite() {
            return None;
        }
        let l = (p / (1.0 - p)).ln();
        let x = (l - self.beta0) / self.beta1;
        let g0 = -1.0 / self.beta1;
        let g1 = -x / self.beta1;
        let var = g0 * g0 * self.se_beta0 * self.se_beta0
            + 2.0 * g0 * g1 * self.cov_beta01
            + g1 * g1 * self.se_beta1 * self.se_beta1;
        let se = var.max(0.0).sqrt();
        Some(XAtP {
            p,
            x,
            se,
            lo: x - Z95 * se,
            hi: x + Z95 * se,
        })
    }
}

fn sigmoid(e: f64) -> f64 {
    if e >= 0.0 {
        1.0 / (1.0 + (-e).exp())
    } else {
        let t = e.exp();
        t / (1.0 + t)
    }
}

/// ln σ(e) and ln(1 − σ(e)) without overflow.
fn log_sigmoids(e: f64) -> (f64, f64) {
    // ln σ(e) = −ln(1 + e^{−e}); ln(1 − σ(e)) = −ln(1 + e^{e})
    let softplus = |t: f64| {
        if t > 0.0 {
            t + (-t).exp().ln_1p()
        } else {
            t.exp().ln_1p()
        }
    };
    (-softplus(-e), -softplus(e))
}

struct Eval {
    /// log-likelihood and penalised log-likelihood.
    ll: f64,
    pll: f64,
    /// Score (modified for Firth).
    u: [f64; 2],
    /// Inverse information.
    inv: [[f64; 2]; 2],
}

fn evaluate(b: [f64; 2], xs: &[f64], ks: &[u64], ns: &[u64], firth: bool) -> Option<Eval> {
    let mut ll = 0.0;
    let (mut i00, mut i01, mut i11) = (0.0, 0.0, 0.0);
    let mut pis = Vec::with_capacity(xs.len());
    for ((&x, &k), &n) in xs.iter().zip(ks).zip(ns) {
        let e = b[0] + b[1] * x;
        let (lp, lq) = log_sigmoids(e);
        ll += k as f64 * lp + (n - k) as f64 * lq;
        let p = sigmoid(e);
        let w = n as f64 * p * (1.0 - p);
        i00 += w;
        i01 += w * x;
        i11 += w * x * x;
        pis.push((p, w));
    }
    let det = i00 * i11 - i01 * i01;
    if det <= 0.0 || !det.is_finite() {
        return None;
    }
    let inv = [[i11 / det, -i01 / det], [-i01 / det, i00 / det]];
    let mut u = [0.0; 2];
    for (((&x, &k), &n), &(p, w)) in xs.iter().zip(ks).zip(ns).zip(&pis) {
        let h = if firth {
            w * (inv[0][0] + 2.0 * inv[0][1] * x + inv[1][1] * x * x)
        } else {
            0.0
        };
        let r = k as f64 - n as f64 * p + h * (0.5 - p);
        u[0] += r;
        u[1] += r * x;
    }
    let pll = if firth { ll + 0.5 * det.ln() } else { ll };
    Some(Eval { ll, pll, u, inv })
}

/// Fits the logistic model to (x_i, k_i/n_i) (module doc). Points with n_i = 0 are ignored.
/// Errors: lengths differ, k_i > n_i, a non-finite x, fewer than 2 distinct x among the points
/// with trials, or a singular information matrix at the start.
pub fn fit_logistic(
    xs: &[f64],
    ks: &[u64],
    ns: &[u64],
    method: LogisticMethod,
) -> Result<LogisticFit, StudyError> {
    if xs.len() != ks.len() || xs.len() != ns.len() {
        return Err(StudyError::LengthMismatch {
            what: format!("x {}, k {}, n {}", xs.len(), ks.len(), ns.len()),
        });
    }
    let mut x = Vec::new();
    let mut k = Vec::new();
    let mut n = Vec::new();
    for i in 0..xs.len() {
        if ks[i] > ns[i] {
            return Err(StudyError::Invalid(format!(
                "k = {} > n = {} at x = {}",
                ks[i], ns[i], xs[i]
            )));
        }
        if !xs[i].is_finite() {
            return Err(StudyError::Invalid(format!("x = {} is not finite", xs[i])));
        }
        if ns[i] > 0 {
            x.push(xs[i]);
            k.push(ks[i]);
            n.push(ns[i]);
        }
    }
    let distinct = {
        let mut v = x.clone();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v.len()
    };
    if distinct < 2 {
        return Err(StudyError::Invalid(format!(
            "a logistic fit needs at least 2 distinct x with trials, got {distinct}"
        )));
    }
    let firth = method == LogisticMethod::Firth;
    let n_trials: u64 = n.iter().sum();
    let mut b = [0.0f64; 2];
    let mut ev = evaluate(b, &x, &k, &n, firth)
        .ok_or_else(|| StudyError::Invalid("singular information matrix".into()))?;
    let mut converged = false;
    let mut iterations = 0;
    for it in 1..=200 {
        iterations = it;
        let d = [
            ev.inv[0][0] * ev.u[0] + ev.inv[0][1] * ev.u[1],
            ev.inv[1][0] * ev.u[0] + ev.inv[1][1] * ev.u[1],
        ];
        let mut t = 1.0;
        let mut next = None;
        while t > 1e-8 {
            let cand = [b[0] + t * d[0], b[1] + t * d[1]];
            if let Some(e) = evaluate(cand, &x, &k, &n, firth) {
                if e.pll >= ev.pll - 1e-12 * (1.0 + ev.pll.abs()) {
                    next = Some((cand, e));
                    break;
                }
            }
            t *= 0.5;
        }
        let Some((nb, ne)) = next else {
            break; // no step improves l*: stop at the current iterate
        };
        let step = (t * d[0]).abs().max((t * d[1]).abs());
        b = nb;
        ev = ne;
        let scale = 1.0 + b[0].abs().max(b[1].abs());
        let score = ev.u[0].abs().max(ev.u[1].abs());
        if step < 1e-10 * scale && score < 1e-8 * (1.0 + n_trials as f64) {
            converged = true;
            break;
        }
        // ML on separated data: β runs away; stop once the fitted probabilities are 0/1 to
        // machine precision (no finite maximum).
        if !b[0].is_finite() || !b[1].is_finite() || scale > 1e8 {
            break;
        }
    }
    Ok(LogisticFit {
        method,
        beta0: b[0],
        beta1: b[1],
        se_beta0: ev.inv[0][0].max(0.0).sqrt(),
        se_beta1: ev.inv[1][1].max(0.0).sqrt(),
        cov_beta01: ev.inv[0][1],
        converged,
        iterations,
        log_likelihood: ev.ll,
        n_points: x.len(),
        n_trials,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs().max(1e-300)
    }

    // Reference values: plain Newton iterations in python3 (no numpy), written out in
    // /tmp/ref/logit.py while developing — the same formulas as the module doc, iterated to a
    // step < 1e-14: x = [0.1, 0.2, 0.3, 0.4, 0.5], k = [0, 1, 3, 6, 9], n = 10 each.
    //   ML:    β0 = −5.502137466166982, β1 = 15.160546011702232,
    //          se = (1.4866042678866882, 4.069199762032114), cov = −5.8246117826076516,
    //          x_0.5 = 0.3629247562666907 (se 0.026645034313298465),
    //          x_0.05 = 0.16870754424189516 (se 0.055812603542365044).
    //   Firth: β0 = −5.006096557189626, β1 = 13.791852852122041,
    //          se = (1.3565562799088977, 3.7286267739099017),
    //          x_0.95 = 0.5764660935410706 (se 0.06765948786724672).
    // Cross-check by hand of the ML symmetry point: x_0.5 = −β0/β1 = 5.50214/15.16055 = 0.36292.
    #[test]
    fn logistic_ml_matches_independent_newton_on_non_separated_data() {
        let xs = [0.1, 0.2, 0.3, 0.4, 0.5];
        let ks = [0, 1, 3, 6, 9];
        let ns = [10; 5];
        let f = fit_logistic(&xs, &ks, &ns, LogisticMethod::MaximumLikelihood).unwrap();
        assert!(f.converged, "{f:?}");
        assert!(close(f.beta0, -5.502137466166982, 1e-9), "{f:?}");
        assert!(close(f.beta1, 15.160546011702232, 1e-9), "{f:?}");
        assert!(close(f.se_beta0, 1.4866042678866882, 1e-8));
        assert!(close(f.se_beta1, 4.069199762032114, 1e-8));
        assert!(close(f.cov_beta01, -5.8246117826076516, 1e-8));
        let h = f.x_at(0.5).unwrap();
        assert!(close(h.x, 0.3629247562666907, 1e-9) && close(h.se, 0.026645034313298465, 1e-7));
        let t = f.x_at(0.05).unwrap();
        assert!(close(t.x, 0.16870754424189516, 1e-9) && close(t.se, 0.055812603542365044, 1e-7));
        assert!(close(t.hi - t.x, Z95 * t.se, 1e-12));
        assert!(close(f.probability(h.x), 0.5, 1e-12));
    }

    #[test]
    fn firth_matches_independent_newton_on_non_separated_data() {
        let f = fit_logistic(
            &[0.1, 0.2, 0.3, 0.4, 0.5],
            &[0, 1, 3, 6, 9],
            &[10; 5],
            LogisticMethod::Firth,
        )
        .unwrap();
        assert!(f.converged);
        assert!(close(f.beta0, -5.006096557189626, 1e-9), "{f:?}");
        assert!(close(f.beta1, 13.791852852122041, 1e-9), "{f:?}");
        assert!(close(f.se_beta0, 1.3565562799088977, 1e-8));
        assert!(close(f.se_beta1, 3.7286267739099017, 1e-8));
        let c = f.x_at(0.95).unwrap();
        assert!(close(c.x, 0.5764660935410706, 1e-9) && close(c.se, 0.06765948786724672, 1e-7));
        // Firth shrinks the slope towards 0 relative to ML.
        assert!(f.beta1 < 15.160546011702232);
    }

    // Separated: x = [0.1, 0.2, 0.3, 0.4], k = [0, 0, 10, 10], n = 10. ML has no finite maximum
    // (β1 → ∞); Firth (python3, Newton with step halving on l*, 13 iterations, score < 2e-15):
    // β0 = −15.120324868914887, β1 = 60.48129947565955, so x_0.5 = 0.25 exactly by symmetry.
    #[test]
    fn firth_gives_finite_estimates_on_separated_data_where_ml_diverges() {
        let xs = [0.1, 0.2, 0.3, 0.4];
        let ks = [0, 0, 10, 10];
        let ns = [10; 4];
        let f = fit_logistic(&xs, &ks, &ns, LogisticMethod::Firth).unwrap();
        assert!(f.converged, "{f:?}");
        assert!(close(f.beta0, -15.120324868914887, 1e-8), "{f:?}");
        assert!(close(f.beta1, 60.48129947565955, 1e-8), "{f:?}");
        assert!(f.se_beta1.is_finite() && f.se_beta1 > 0.0);
        assert!(close(f.x_at(0.5).unwrap().x, 0.25, 1e-9));
        let ml = fit_logistic(&xs, &ks, &ns, LogisticMethod::MaximumLikelihood).unwrap();
        assert!(
            !ml.converged || ml.beta1 > 1e3,
            "ML should run away: {ml:?}"
        );
    }

    #[test]
    fn logistic_rejects_one_distinct_x_and_bad_counts() {
        assert!(fit_logistic(&[0.2, 0.2], &[1, 2], &[3, 3], LogisticMethod::Firth).is_err());
        assert!(fit_logistic(&[0.1, 0.2], &[4, 2], &[3, 3], LogisticMethod::Firth).is_err());
        assert!(fit_logistic(&[0.1], &[1, 2], &[3, 3], LogisticMethod::Firth).is_err());
    }
}
