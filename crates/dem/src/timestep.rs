//! The DEM time-step rule of SPEC §1: Δt ≤ t_0/N_c and γ_n Δt ≤ 0.5.
//!
//! t_0 = π √(m_eff/k_n) is the undamped half-period of the stiffest, lightest contact type present
//! (moving–moving: m_eff = m_a m_b/(m_a + m_b) of the two lightest moving particles; moving–fixed and
//! moving–wall: m_eff = m of the lightest moving particle), defined for any damping. For Hertz
//! contacts t_0 is the Hertz contact duration at the largest expected impact speed.

/// What the rule is computed from.
#[derive(Debug, Clone, Copy)]
pub struct StepRuleInput {
    /// Smallest and second-smallest moving masses (kg); `m2 = None` if only one moving particle.
    pub m1: f64,
    pub m2: Option<f64>,
    /// Whether moving–immobile or moving–wall contacts can occur.
    pub has_immobile_or_walls: bool,
}

/// Smallest effective mass of any contact type present.
pub fn min_meff(inp: &StepRuleInput) -> f64 {
    let mut m = f64::INFINITY;
    if let Some(m2) = inp.m2 {
        m = m.min(inp.m1 * m2 / (inp.m1 + m2));
    }
    if inp.has_immobile_or_walls || inp.m2.is_none() {
        m = m.min(inp.m1);
    }
    m
}

/// Hooke t_0 = π √(m_eff,min / k_n).
pub fn hooke_t0(kn: f64, inp: &StepRuleInput) -> f64 {
    std::f64::consts::PI * (min_meff(inp) / kn).sqrt()
}

/// Why a time step is refused.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum StepRuleError {
    #[error("time step {dt:.4e} s exceeds t_0/N_c = {t0:.4e} s / {nc} = {max:.4e} s (collision time rule, SPEC §1)")]
    Collision { dt: f64, t0: f64, nc: u32, max: f64 },
    #[error("time step {dt:.4e} s breaks the damping rule γ_n Δt ≤ 0.5 (γ_n = {gamma_n:.4e} 1/s, γ_n Δt = {prod:.4})")]
    Damping { dt: f64, gamma_n: f64, prod: f64 },
}

/// Largest step allowed by both rules.
pub fn max_dt(t0: f64, nc: u32, gamma_n_max: f64) -> f64 {
    let a = t0 / nc as f64;
    if gamma_n_max > 0.0 {
        a.min(0.5 / gamma_n_max)
    } else {
        a
    }
}

/// Check a step against both rules.
pub fn check_dt(dt: f64, t0: f64, nc: u32, gamma_n_max: f64) -> Result<(), StepRuleError> {
    let max = t0 / nc as f64;
    if dt > max * (1.0 + 1e-12) {
        return Err(StepRuleError::Collision { dt, t0, nc, max });
    }
    if gamma_n_max * dt > 0.5 {
        return Err(StepRuleError::Damping {
            dt,
            gamma_n: gamma_n_max,
            prod: gamma_n_max * dt,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_mm_pair_t0_is_37_microseconds_and_default_step_1_85() {
        let m = crate::Particles::sphere_mass(0.5e-3, 2650.0);
        let inp = StepRuleInput {
            m1: m,
            m2: Some(m),
            has_immobile_or_walls: true,
        };
        let t0 = hooke_t0(5000.0, &inp);
        assert!((t0 - 37.0e-6).abs() < 0.05e-6, "t0 = {t0}");
        assert!((max_dt(t0, 20, 99200.0) - 1.85e-6).abs() < 0.01e-6);
        assert!(check_dt(2.0e-6, t0, 18, 99200.0).is_ok());
        assert!(check_dt(2.0e-6, t0, 20, 99200.0).is_err());
        assert!(matches!(
            check_dt(1e-6, 1.0, 10, 1e6),
            Err(StepRuleError::Damping { .. })
        ));
    }
}
