//! Plain-data input of the study figures ([`crate::study_figures()`]): numbers the statistics of a
//! sweep produce, in the units named on each field, with no dependency on the crates that make
//! them. Every collection may be empty and every optional value absent: a figure whose data are
//! missing is not drawn, and its builder says why.

/// A mean and a standard deviation over trials.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MeanSd {
    /// Sample mean.
    pub mean: f64,
    /// Sample standard deviation (`NaN` or `0` draws no bar).
    pub sd: f64,
}

impl MeanSd {
    /// `(mean − sd, mean + sd)`, for error bars and bands.
    pub fn interval(&self) -> (f64, f64) {
        (self.mean - self.sd, self.mean + self.sd)
    }
}

/// A value with an interval `lo..=hi` around it (e.g. a bracket or a confidence interval; a
/// non-finite end draws no bar).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Estimate {
    /// Best value.
    pub value: f64,
    /// Lower end of the interval.
    pub lo: f64,
    /// Upper end of the interval.
    pub hi: f64,
}

/// Aggregates over the seeds of one sweep point `(R, φ0, U_b)` of the orifice case.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PointRow {
    /// Orifice-to-particle size ratio R = D_o/d.
    pub r: f64,
    /// Initial solid fraction φ0 of the duct.
    pub phi0: f64,
    /// Bulk (inlet) velocity U_b, m/s.
    pub ub: f64,
    /// Trials (seeds) run.
    pub n_trials: u32,
    /// Trials that jammed.
    pub n_jammed: u32,
    /// Jamming probability n_jammed / n_trials.
    pub p_jam: f64,
    /// Lower end of its 95 % Wilson interval.
    pub p_lo: f64,
    /// Upper end of its 95 % Wilson interval.
    pub p_hi: f64,
    /// Particles discharged before the jam, N_p (unjammed trials count as censored lower
    /// bounds, as the statistics decided).
    pub n_p: Option<MeanSd>,
    /// Mean discharge rate while flowing, dn/dt, 1/s.
    pub rate: Option<MeanSd>,
    /// Dimensionless jamming time T*_jam = T_jam/T_journey over the jammed trials.
    pub t_star: Option<MeanSd>,
}

/// Which quantity a [`ZoneRow`] is grouped by.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ZoneAxis {
    /// The size ratio R (the paper's Fig. 7).
    #[default]
    R,
    /// The bulk velocity U_b, m/s.
    Ub,
}

/// The characteristic concentrations at one R (or U_b): φ_threshold (first φ0 where a jam is
/// possible) and φ_critical (from where every trial jams), each with its interval.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ZoneRow {
    /// What `value` is.
    pub axis: ZoneAxis,
    /// The R (or U_b) of this row.
    pub value: f64,
    /// φ_threshold with its interval (absent: not found in the swept φ0 range).
    pub threshold: Option<Estimate>,
    /// φ_critical with its interval.
    pub critical: Option<Estimate>,
    /// How the estimate was made (e.g. `"bracket"` or `"logistic fit"`); rows of different
    /// sources are drawn as separate series, empty = one unnamed source.
    pub source: String,
}

/// One point of the N_p–R relation at fixed φ0.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NpPoint {
    /// Size ratio R.
    pub r: f64,
    /// Mean N_p (> 0 to appear on the log axis).
    pub mean: f64,
    /// Lower end of its bar (e.g. mean − sd, or a confidence bound).
    pub lo: f64,
    /// Upper end of its bar.
    pub hi: f64,
}

/// The least-squares fit ln N_p = slope · R + intercept at one φ0, with the points fitted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NpFitRow {
    /// Initial solid fraction φ0.
    pub phi0: f64,
    /// Slope of ln N_p against R.
    pub slope: f64,
    /// Intercept of ln N_p at R = 0.
    pub intercept: f64,
    /// Coefficient of determination of the fit.
    pub r2: f64,
    /// The mean N_p per R.
    pub points: Vec<NpPoint>,
}

/// The discharge capacity dn/dt_max at one `(R, U_b)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RateMaxRow {
    /// Size ratio R.
    pub r: f64,
    /// Bulk velocity U_b, m/s.
    pub ub: f64,
    /// X(R) = R (R − 1)^{5/2} / D_o with D_o in mm, so 1/mm (Lafond et al. 2013's collapse).
    pub x_of_r: f64,
    /// dn/dt_max over the trials, 1/s.
    pub rate: MeanSd,
}

/// The fit through the origin dn/dt_max = slope · X(R).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RateMaxFit {
    /// Slope, (1/s) per (1/mm).
    pub slope: f64,
    /// Coefficient of determination.
    pub r2: f64,
}

/// Arch curvature at one U_b: the A of the parabola x = A y² + B y + C fitted to the arch
/// particles of the mid slab, over the jammed trials.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ArchRow {
    /// Bulk velocity U_b, m/s.
    pub ub: f64,
    /// A over the trials, 1/m (x and y in metres).
    pub a: MeanSd,
    /// Jammed trials with an arch fit.
    pub n: u32,
}

/// The y–z-averaged contact stress profile σ_con(x) of one group (e.g. one U_b), averaged over
/// its jammed trials. The three vectors are read up to the shortest one's length.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StressRow {
    /// Legend text, e.g. `"U_b = 0.1 m/s"`.
    pub label: String,
    /// Plane positions x, mm.
    pub x_mm: Vec<f64>,
    /// Mean σ_con at each x, Pa.
    pub sigma_mean: Vec<f64>,
    /// Its standard deviation over the trials, Pa.
    pub sigma_sd: Vec<f64>,
    /// Jammed trials averaged.
    pub n: u32,
}

/// Silo (paper Appendix B) aggregates at one R.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SiloRow {
    /// Hole-to-bead size ratio R.
    pub r: f64,
    /// Trials run.
    pub n_trials: u32,
    /// Trials that jammed.
    pub n_jammed: u32,
    /// Jamming probability.
    pub p_jam: f64,
    /// Lower end of its 95 % Wilson interval.
    pub p_lo: f64,
    /// Upper end of its 95 % Wilson interval.
    pub p_hi: f64,
    /// Beads discharged before the jam (or the end of the run).
    pub discharged: Option<MeanSd>,
}

/// Everything the study figures are drawn from. Build it from the statistics of the sweeps;
/// leave out what a study did not measure.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StudyFigureData {
    /// Per-point aggregates of all orifice sweeps (both the φ0–R study and the U_b study).
    pub points: Vec<PointRow>,
    /// The U_b of the φ0–R study (paper: 0.1 m/s); `None`: the U_b at which the points span
    /// the most distinct R (ties: more points, then the smaller U_b).
    pub plane_ub: Option<f64>,
    /// The R of the U_b study (paper: 2.4); `None`: the R at which the points span the most
    /// distinct U_b (ties: more points, then the smaller R).
    pub ub_study_r: Option<f64>,
    /// φ_threshold and φ_critical per R (and per U_b).
    pub zones: Vec<ZoneRow>,
    /// ln N_p vs R fits, one per φ0.
    pub np_fits: Vec<NpFitRow>,
    /// dn/dt_max per (R, U_b).
    pub rate_max: Vec<RateMaxRow>,
    /// dn/dt_max = slope · X(R) through the origin (of the rows at the φ0–R study's U_b for
    /// dn/dt_max, paper 0.2 m/s).
    pub rate_max_fit: Option<RateMaxFit>,
    /// Arch curvature per U_b.
    pub arch: Vec<ArchRow>,
    /// σ_con(x) profiles, one per group.
    pub stress: Vec<StressRow>,
    /// Silo P_jam and discharge per R.
    pub silo: Vec<SiloRow>,
    /// This study's silo bracket `(largest R that jammed, smallest R that always flowed)`.
    pub silo_bracket: Option<(f64, f64)>,
}
