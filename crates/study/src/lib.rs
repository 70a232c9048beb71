//! jamflow-study: the trial-analysis layer of the jamming case (SPEC §4, "Measured per trial" and
//! "Aggregates over seeds").
//!
//! Everything here is a pure function or a small state machine on plain data (positions, speeds,
//! contact lists, plane-averaged profiles), so it is testable without running a simulation and
//! does not depend on any solver crate. SI units throughout (m, s, Pa, N); every result type is
//! serde-serialisable.
//!
//! | module | SPEC §4 measurement |
//! |---|---|
//! | [`crossings`] | discharged count through the outlet plane over time, dn/dt |
//! | [`jam`] | jam criterion **\[D\]**, T_jam, T*_jam, censoring at T_obs, jam type |
//! | [`column`](mod@column) | packed column **\[D\]**: L, ΔP_jamming, mean φ_f, Ergun / closure comparison (V22–V24) |
//! | [`arch`] | arch in the mid slab z ∈ (3.55, 3.65) mm and its fit x = Ay² + By + C (V34) |
//! | [`stress`] | contact stress σ_con(x) **\[D\]**, axial contact force across a plane, reactions (V35) |
//! | [`stats`] | Wilson interval, mean ± sd, least-squares line fits (aggregates over seeds) |
//! | [`logistic`] | logistic fit of P_jam(x), ML and Firth's penalised likelihood; x at a given P (delta method) |
//! | [`zones`] | φ_threshold / φ_critical read from the data with brackets; the silo's critical-ratio bracket |
//! | [`censored`] | the right-censored (geometric) MLE of ⟨N_p⟩ and its interval |
//! | [`trial`] | one trial's summary (N_p, dn/dt, T*_jam, …) from a counter and a detector |

pub mod arch;
pub mod censored;
pub mod column;
pub mod crossings;
pub mod error;
pub mod jam;
pub mod logistic;
pub mod stats;
pub mod stress;
pub mod trial;
pub mod zones;

pub use arch::{find_arch, fit_parabola, Arch, ArchConfig, ParabolaFit};
pub use censored::{censored_mean, CensoredMean};
pub use column::{
    compare_column, ergun_gradient, find_packed_column, ColumnComparison, ColumnConfig,
    FluidProperties, PackedColumn, PlaneProfile,
};
pub use crossings::{Crossing, FlowRate, OutletCounter};
pub use error::StudyError;
pub use jam::{
    JamCriterion, JamDetector, JamOutcome, JamSample, JamType, MovingParticle, StopPolicy,
    TrialState,
};
pub use logistic::{fit_logistic, LogisticFit, LogisticMethod, XAtP};
pub use stats::{
    line_fit, line_fit_through_origin, mean_sd, spearman, wilson_interval, LineFit, MeanSd,
    Proportion,
};
pub use stress::{
    axial_force_profile, contact_stress_profile, reactions, Contact, ContactKind, PlaneForce,
    Reactions, StressConfig, StressSample,
};
pub use trial::TrialSummary;
pub use zones::{jam_bracket_decreasing, zone_boundaries, BinomialPoint, Boundary, Zones};

/// SPEC §4 geometry constants of the jamming case (m).
pub mod geometry {
    /// Duct length l_x = 50 mm: the orifice plane (start of the pipe) is at x = L_DUCT.
    pub const X_ORIFICE: f64 = 0.050;
    /// Domain length and periodic period L_x = 72 mm; the outlet plane is x = L_X.
    pub const L_X: f64 = 0.072;
    /// Duct width (y and z), 7.2 mm.
    pub const W_DUCT: f64 = 0.0072;
    /// Duct cross-section A_duct = 7.2 mm × 7.2 mm.
    pub const A_DUCT: f64 = W_DUCT * W_DUCT;
    /// Pipe diameter D_o = 2.4 mm.
    pub const D_ORIFICE: f64 = 0.0024;
    /// Pipe axis y = z = 3.6 mm.
    pub const AXIS_YZ: f64 = 0.0036;
    /// Mid slab of the arch measurement: z ∈ (3.55, 3.65) mm.
    pub const ARCH_SLAB_Z: (f64, f64) = (0.00355, 0.00365);

    /// T_journey = l_x / U_b (SPEC §4 "Observation").
    pub fn t_journey(u_b: f64) -> f64 {
        X_ORIFICE / u_b
    }
    /// T_obs = 4 T_journey.
    pub fn t_obs(u_b: f64) -> f64 {
        4.0 * t_journey(u_b)
    }
}
