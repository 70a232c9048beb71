//! Linear solvers on 7-point (or fewer) stencil matrices: DIC-preconditioned CG for the SPD
//! pressure equation and Jacobi-preconditioned BiCGStab for the momentum equations.
//!
//! Both return [`SolveStats`] with the residual history; non-convergence is an error
//! ([`SolveError`]) that carries the history, so a run stops instead of continuing on garbage.
//!
//! Residual norm (as OpenFOAM, so that tolerances compare with the anchor case):
//! `|b − A x|₁ / normFactor`, `normFactor = Σ|A x − A x̄| + Σ|b − A x̄| + 1e-20`, x̄ the mean of x.

/// "No neighbour" marker in [`Stencil::nb`].
pub const NONE: u32 = u32::MAX;

/// Sparse matrix with at most six off-diagonal entries per row.
#[derive(Debug, Clone, Default)]
pub struct Stencil {
    pub diag: Vec<f64>,
    pub nb: Vec<[u32; 6]>,
    pub coef: Vec<[f64; 6]>,
}

impl Stencil {
    pub fn new(n: usize) -> Self {
        Stencil {
            diag: vec![0.0; n],
            nb: vec![[NONE; 6]; n],
            coef: vec![[0.0; 6]; n],
        }
    }
    pub fn len(&self) -> usize {
        self.diag.len()
    }
    pub fn is_empty(&self) -> bool {
        self.diag.is_empty()
    }
    /// Reset row `i` to the identity row.
    pub fn identity_row(&mut self, i: usize) {
        self.diag[i] = 1.0;
        self.nb[i] = [NONE; 6];
        self.coef[i] = [0.0; 6];
    }
    /// Point empty slots at the row itself with a zero coefficient, so that the kernels below run
    /// without branches (every algorithm here treats such a slot as absent).
    pub fn finalize(&mut self) {
        for i in 0..self.diag.len() {
            for q in 0..6 {
                if self.nb[i][q] == NONE {
                    self.nb[i][q] = i as u32;
                    self.coef[i][q] = 0.0;
                }
            }
        }
    }
    /// y = A x (requires [`Stencil::finalize`] or NONE-free rows).
    pub fn apply(&self, x: &[f64], y: &mut [f64]) {
        let n = self.len();
        let rows = self.diag.iter().zip(&self.nb).zip(&self.coef);
        for ((yi, &xi), ((&d, nb), c)) in y[..n].iter_mut().zip(&x[..n]).zip(rows) {
            let mut s = d * xi;
            for q in 0..6 {
                let j = nb[q];
                if j != NONE {
                    s += c[q] * x[j as usize];
                }
            }
            *yi = s;
        }
    }
    /// Whether every slot holds a row index (no NONE), as after [`Stencil::finalize`].
    pub fn is_dense(&self) -> bool {
        self.nb.iter().all(|nb| nb.iter().all(|&j| j != NONE))
    }
    /// y = A x for a matrix without NONE slots ([`Stencil::is_dense`]); bitwise the result of
    /// [`Stencil::apply`]. Returns Σ x_i y_i (summed in row order, as [`dotp`]).
    pub fn apply_dense(&self, x: &[f64], y: &mut [f64]) -> f64 {
        let n = self.len();
        let rows = self.diag.iter().zip(&self.nb).zip(&self.coef);
        let mut dot = -0.0;
        for ((yi, &xi), ((&d, nb), c)) in y[..n].iter_mut().zip(&x[..n]).zip(rows) {
            let mut s = d * xi;
            s += c[0] * x[nb[0] as usize];
            s += c[1] * x[nb[1] as usize];
            s += c[2] * x[nb[2] as usize];
            s += c[3] * x[nb[3] as usize];
            s += c[4] * x[nb[4] as usize];
            s += c[5] * x[nb[5] as usize];
            *yi = s;
            dot += xi * s;
        }
        dot
    }
    /// y = (A − D) x, the off-diagonal product (H of the PISO corrector), for a matrix without
    /// NONE slots ([`Stencil::is_dense`]).
    pub fn apply_offdiag(&self, x: &[f64], y: &mut [f64]) {
        let n = self.len();
        for ((yi, nb), c) in y[..n].iter_mut().zip(&self.nb).zip(&self.coef) {
            let mut s = c[0] * x[nb[0] as usize];
            s += c[1] * x[nb[1] as usize];
            s += c[2] * x[nb[2] as usize];
            s += c[3] * x[nb[3] as usize];
            s += c[4] * x[nb[4] as usize];
            s += c[5] * x[nb[5] as usize];
            *yi = s;
        }
    }
    /// For a matrix without NONE slots: writes A x into `ax` and returns the OpenFOAM
    /// normalisation factor of [`norm_factor`] and Σ|b − A x|, in one pass over the rows
    /// (bitwise the separate row-sum, product, normalisation and residual passes).
    fn residual_and_norm_dense(&self, x: &[f64], b: &[f64], ax: &mut [f64]) -> (f64, f64) {
        let n = self.len();
        let xm = x.iter().sum::<f64>() / x.len().max(1) as f64;
        let (mut nf, mut sa) = (1e-20, -0.0);
        let rows = self.diag.iter().zip(&self.nb).zip(&self.coef);
        let xb = x[..n].iter().zip(&b[..n]);
        for (((&d, nb), c), (yi, (&xi, &bi))) in rows.zip(ax[..n].iter_mut().zip(xb)) {
            let mut s = d * xi;
            let mut rs = -0.0;
            for q in 0..6 {
                s += c[q] * x[nb[q] as usize];
                rs += c[q];
            }
            let axr = (d + rs) * xm;
            nf += (s - axr).abs() + (bi - axr).abs();
            sa += (bi - s).abs();
            *yi = s;
        }
        (nf, sa)
    }
    /// Σ|b − A x| for a matrix without NONE slots (A x in row order, as [`Stencil::apply_dense`]).
    fn residual_sum_dense(&self, x: &[f64], b: &[f64]) -> f64 {
        let n = self.len();
        let mut sa = -0.0;
        let rows = self.diag.iter().zip(&self.nb).zip(&self.coef);
        for (((&d, nb), c), (&xi, &bi)) in rows.zip(x[..n].iter().zip(&b[..n])) {
            let mut s = d * xi;
            for q in 0..6 {
                s += c[q] * x[nb[q] as usize];
            }
            sa += (bi - s).abs();
        }
        sa
    }
    /// Σ_j A_ij (row sums), used by the normalisation.
    fn row_sums(&self) -> Vec<f64> {
        let mut v = Vec::new();
        self.row_sums_into(&mut v);
        v
    }
    fn row_sums_into(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend(
            self.diag
                .iter()
                .zip(&self.nb)
                .zip(&self.coef)
                .map(|((&d, nb), c)| {
                    d + (0..6).filter(|&q| nb[q] != NONE).map(|q| c[q]).sum::<f64>()
                }),
        );
    }
}

/// Iterations and residuals of one solve.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SolveStats {
    pub iterations: usize,
    pub initial_residual: f64,
    pub final_residual: f64,
    /// Normalised residual after every iteration (index 0 = initial).
    #[serde(skip)]
    pub history: Vec<f64>,
}

/// A solve that did not reach its tolerance.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{solver} did not converge in {iterations} iterations: residual {final_residual:.3e} > tolerance {tolerance:.3e} (history: {history_short})")]
pub struct SolveError {
    pub solver: &'static str,
    pub iterations: usize,
    pub final_residual: f64,
    pub tolerance: f64,
    pub history: Vec<f64>,
    pub history_short: String,
}

pub(crate) fn fail(solver: &'static str, it: usize, tol: f64, history: Vec<f64>) -> SolveError {
    let n = history.len();
    let pick: Vec<String> = history
        .iter()
        .enumerate()
        .filter(|(i, _)| *i < 3 || *i + 3 >= n || i % (n / 8).max(1) == 0)
        .map(|(i, r)| format!("{i}:{r:.2e}"))
        .collect();
    SolveError {
        solver,
        iterations: it,
        final_residual: *history.last().unwrap_or(&f64::NAN),
        tolerance: tol,
        history_short: pick.join(" "),
        history,
    }
}

/// Tolerances of a solve: converged when the normalised residual ≤ `tol` or ≤ `rel_tol` × initial,
/// and (if set) the plain residual sum Σ|r| ≤ `abs_sum_tol`.
#[derive(Debug, Clone, Copy)]
pub struct Tolerance {
    pub tol: f64,
    pub rel_tol: f64,
    pub max_iter: usize,
    pub abs_sum_tol: Option<f64>,
}

impl Tolerance {
    /// Whether a CG iterate with normalised residual `res` and plain residual sum `sa` (initial
    /// normalised residual `r0`) has converged.
    pub(crate) fn met(&self, res: f64, sa: f64, r0: f64) -> bool {
        (res <= self.tol || res <= self.rel_tol * r0)
            && self.abs_sum_tol.map(|t| sa <= t).unwrap_or(true)
    }
}

/// Scratch vectors of the solvers, kept between solves so that a time step allocates nothing.
#[derive(Debug, Clone, Default)]
pub struct Work {
    v: [Vec<f64>; 6],
}

impl Work {
    pub fn new() -> Self {
        Self::default()
    }
    /// The scratch vectors, resized to `n` (contents unspecified); hand back with [`Work::give`].
    fn take(&mut self, n: usize) -> [Vec<f64>; 6] {
        std::array::from_fn(|k| {
            let mut v = std::mem::take(&mut self.v[k]);
            v.resize(n, 0.0);
            v
        })
    }
    fn give(&mut self, vs: [Vec<f64>; 6]) {
        self.v = vs;
    }
}

fn norm_factor(a: &Stencil, x: &[f64], b: &[f64], ax: &[f64], rs: &[f64]) -> f64 {
    let n = x.len().max(1);
    let xm = x.iter().sum::<f64>() / n as f64;
    let mut s = 1e-20;
    for i in 0..x.len() {
        let axr = rs[i] * xm;
        s += (ax[i] - axr).abs() + (b[i] - axr).abs();
    }
    let _ = a;
    s
}

fn sum_abs(v: &[f64]) -> f64 {
    v.iter().map(|x| x.abs()).sum()
}

fn dotp(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Diagonal-incomplete-Cholesky preconditioner (as OpenFOAM's DIC) for a symmetric stencil.
pub struct Dic {
    rd: Vec<f64>,
}

impl Dic {
    pub fn new(a: &Stencil) -> Self {
        let n = a.len();
        let mut d = a.diag.clone();
        for i in 0..n {
            let di = d[i];
            let inv = if di.abs() > 0.0 { 1.0 / di } else { 1.0 };
            for q in 0..6 {
                let j = a.nb[i][q];
                if j != NONE && (j as usize) > i {
                    let c = a.coef[i][q];
                    d[j as usize] -= c * c * inv;
                }
            }
        }
        let rd = d
            .iter()
            .map(|&v| if v.abs() > 1e-300 { 1.0 / v } else { 1.0 })
            .collect();
        Dic { rd }
    }
    /// z = M⁻¹ r
    pub fn apply(&self, a: &Stencil, r: &[f64], z: &mut [f64]) {
        let n = a.len();
        z.copy_from_slice(r);
        for i in 0..n {
            z[i] *= self.rd[i];
            let zi = z[i];
            for q in 0..6 {
                let j = a.nb[i][q];
                if j != NONE && (j as usize) > i {
                    z[j as usize] -= a.coef[i][q] * zi;
                }
            }
        }
        for i in (0..n).rev() {
            let mut s = 0.0;
            for q in 0..6 {
                let j = a.nb[i][q];
                if j != NONE && (j as usize) > i {
                    s += a.coef[i][q] * z[j as usize];
                }
            }
            z[i] -= self.rd[i] * s;
        }
    }
}

/// Preconditioned conjugate gradient with DIC. `x` holds the initial guess and the result.
pub fn pcg(
    a: &Stencil,
    b: &[f64],
    x: &mut [f64],
    tol: Tolerance,
) -> Result<SolveStats, SolveError> {
    pcg_with_work(a, b, x, tol, Precond::Dic, &mut Work::new())
}

/// Jacobi-preconditioned BiCGStab for a general (non-symmetric) stencil.
pub fn bicgstab(
    a: &Stencil,
    b: &[f64],
    x: &mut [f64],
    tol: Tolerance,
) -> Result<SolveStats, SolveError> {
    let n = a.len();
    let rs = a.row_sums();
    let mut r = vec![0.0; n];
    a.apply(x, &mut r);
    let nf = norm_factor(a, x, b, &r, &rs);
    for i in 0..n {
        r[i] = b[i] - r[i];
    }
    let mut res = sum_abs(&r) / nf;
    let r0n = res;
    let mut history = vec![res];
    if res <= tol.tol || res <= tol.rel_tol * r0n {
        return Ok(SolveStats {
            iterations: 0,
            initial_residual: r0n,
            final_residual: res,
            history,
        });
    }
    let dinv: Vec<f64> = a
        .diag
        .iter()
        .map(|&d| if d != 0.0 { 1.0 / d } else { 1.0 })
        .collect();
    let rhat = r.clone();
    let (mut rho, mut alpha, mut omega) = (1.0, 1.0, 1.0);
    let mut v = vec![0.0; n];
    let mut p = vec![0.0; n];
    let mut y = vec![0.0; n];
    let mut s = vec![0.0; n];
    let mut zz = vec![0.0; n];
    let mut t = vec![0.0; n];
    for it in 1..=tol.max_iter {
        let rho_new = dotp(&rhat, &r);
        if rho_new == 0.0 || !rho_new.is_finite() {
            return Err(fail("BiCGStab", it, tol.tol, history));
        }
        let beta = (rho_new / rho) * (alpha / omega);
        rho = rho_new;
        for i in 0..n {
            p[i] = r[i] + beta * (p[i] - omega * v[i]);
            y[i] = dinv[i] * p[i];
        }
        a.apply(&y, &mut v);
        let rv = dotp(&rhat, &v);
        if rv == 0.0 {
            return Err(fail("BiCGStab", it, tol.tol, history));
        }
        alpha = rho / rv;
        for i in 0..n {
            s[i] = r[i] - alpha * v[i];
        }
        let sres = sum_abs(&s) / nf;
        if sres <= tol.tol || sres <= tol.rel_tol * r0n {
            for i in 0..n {
                x[i] += alpha * y[i];
            }
            history.push(sres);
            return Ok(SolveStats {
                iterations: it,
                initial_residual: r0n,
                final_residual: sres,
                history,
            });
        }
        for i in 0..n {
            zz[i] = dinv[i] * s[i];
        }
        a.apply(&zz, &mut t);
        let tt = dotp(&t, &t);
        omega = if tt > 0.0 { dotp(&t, &s) / tt } else { 0.0 };
        for i in 0..n {
            x[i] += alpha * y[i] + omega * zz[i];
            r[i] = s[i] - omega * t[i];
        }
        res = sum_abs(&r) / nf;
        history.push(res);
        if !res.is_finite() || omega == 0.0 {
            return Err(fail("BiCGStab", it, tol.tol, history));
        }
        if res <= tol.tol || res <= tol.rel_tol * r0n {
            return Ok(SolveStats {
                iterations: it,
                initial_residual: r0n,
                final_residual: res,
                history,
            });
        }
    }
    Err(fail("BiCGStab", tol.max_iter, tol.tol, history))
}

/// The cells next to cell (i, j, k) of an n³ test grid across its six faces, in face order
/// (−x, +x, −y, +y, −z, +z), those outside the grid left out; index i + n (j + n k).
#[cfg(test)]
fn grid_neighbours(n: usize, [i, j, k]: [usize; 3]) -> impl Iterator<Item = usize> {
    const FACES: [[i64; 3]; 6] = [
        [-1, 0, 0],
        [1, 0, 0],
        [0, -1, 0],
        [0, 1, 0],
        [0, 0, -1],
        [0, 0, 1],
    ];
    let n = n as i64;
    FACES.into_iter().filter_map(move |[di, dj, dk]| {
        let (ii, jj, kk) = (i as i64 + di, j as i64 + dj, k as i64 + dk);
        let inside = (0..n).contains(&ii) && (0..n).contains(&jj) && (0..n).contains(&kk);
        inside.then(|| (ii + n * (jj + n * kk)) as usize)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 3-D Poisson matrix (Dirichlet on all sides) on an n³ grid.
    fn poisson(n: usize) -> Stencil {
        let mut a = Stencil::new(n * n * n);
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let id = i + n * (j + n * k);
                    a.diag[id] = 6.0;
                    for (q, nb) in grid_neighbours(n, [i, j, k]).enumerate() {
                        a.nb[id][q] = nb as u32;
                        a.coef[id][q] = -1.0;
                    }
                }
            }
        }
        a
    }

    /// The one-pass residual and normalisation of the SGS solver equal the separate row-sum,
    /// product, normalisation and residual passes bitwise (non-symmetric, varying coefficients).
    #[test]
    fn fused_residual_and_norm_equal_the_separate_passes_bitwise() {
        let mut a = poisson(7);
        for (i, (d, c)) in a.diag.iter_mut().zip(a.coef.iter_mut()).enumerate() {
            *d = 6.0 + (i % 5) as f64 * 0.37;
            for (q, v) in c.iter_mut().enumerate() {
                *v *= 1.0 + 0.1 * ((i * 7 + q * 3) % 11) as f64;
            }
        }
        a.finalize();
        let n = a.len();
        let x: Vec<f64> = (0..n).map(|i| ((i * 37) % 11) as f64 * 0.3 - 1.1).collect();
        let b: Vec<f64> = (0..n).map(|i| ((i * 13) % 7) as f64 - 2.9).collect();
        let (mut rs, mut ax) = (Vec::new(), vec![0.0; n]);
        a.row_sums_into(&mut rs);
        a.apply_dense(&x, &mut ax);
        let nf = norm_factor(&a, &x, &b, &ax, &rs);
        let sa = (0..n).map(|i| (b[i] - ax[i]).abs()).sum::<f64>();
        let mut ax2 = vec![0.0; n];
        let (nf2, sa2) = a.residual_and_norm_dense(&x, &b, &mut ax2);
        assert_eq!(nf.to_bits(), nf2.to_bits());
        assert_eq!(sa.to_bits(), sa2.to_bits());
        assert!(ax.iter().zip(&ax2).all(|(p, q)| p.to_bits() == q.to_bits()));
        assert_eq!(sa.to_bits(), a.residual_sum_dense(&x, &b).to_bits());
    }

    #[test]
    fn pcg_dic_solves_poisson_to_tolerance() {
        let a = poisson(12);
        let xe: Vec<f64> = (0..a.len()).map(|i| ((i * 37) % 11) as f64 - 5.0).collect();
        let mut b = vec![0.0; a.len()];
        a.apply(&xe, &mut b);
        let mut x = vec![0.0; a.len()];
        let st = pcg(
            &a,
            &b,
            &mut x,
            Tolerance {
                tol: 1e-12,
                rel_tol: 0.0,
                max_iter: 500,
                abs_sum_tol: None,
            },
        )
        .unwrap();
        let err = x
            .iter()
            .zip(&xe)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-8, "err {err}");
        assert!(
            st.iterations < 60,
            "DIC should need far fewer than n iterations: {}",
            st.iterations
        );
        assert_eq!(st.history.len(), st.iterations + 1);
    }

    #[test]
    fn bicgstab_solves_nonsymmetric_convection_diffusion() {
        let mut a = poisson(10);
        for i in 0..a.len() {
            a.diag[i] += 1.0;
            for q in 0..6 {
                if a.nb[i][q] != NONE {
                    a.coef[i][q] *= 1.0 + 0.4 * (q as f64 - 2.5) / 2.5;
                }
            }
        }
        let xe: Vec<f64> = (0..a.len()).map(|i| (i as f64 * 0.1).sin()).collect();
        let mut b = vec![0.0; a.len()];
        a.apply(&xe, &mut b);
        let mut x = vec![0.0; a.len()];
        bicgstab(
            &a,
            &b,
            &mut x,
            Tolerance {
                tol: 1e-12,
                rel_tol: 0.0,
                max_iter: 500,
                abs_sum_tol: None,
            },
        )
        .unwrap();
        let err = x
            .iter()
            .zip(&xe)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-8, "err {err}");
    }

    #[test]
    fn non_convergence_returns_error_with_history() {
        let a = poisson(10);
        let b = vec![1.0; a.len()];
        let mut x = vec![0.0; a.len()];
        let e = pcg(
            &a,
            &b,
            &mut x,
            Tolerance {
                tol: 1e-14,
                rel_tol: 0.0,
                max_iter: 3,
                abs_sum_tol: None,
            },
        )
        .unwrap_err();
        assert_eq!(e.history.len(), 4);
        assert!(e.final_residual > 1e-14);
        assert!(e.to_string().contains("did not converge"));
    }
}

/// Aggregation multigrid preconditioner for a symmetric stencil on a structured grid:
/// 2 × 2 × 2 cell blocks are aggregated (piecewise-constant prolongation P), coarse matrices are
/// the Galerkin products Pᵀ A P (again ≤ 7-point), smoothing is [`MG_SWEEPS`] forward
/// Gauss–Seidel sweeps before and as many backward sweeps after the coarse correction (so the
/// V-cycle is symmetric and usable inside CG); the coarse correction is scaled by `over` =
/// [`MG_OVER_CORRECTION`] (over-correction of unsmoothed aggregation). The coarsest level
/// (≤ 64 rows) is solved exactly with a dense Cholesky factorisation (10 symmetric Gauss–Seidel sweep pairs if it is not numerically SPD): with only
/// an outlet anchoring the pressure, sweeps there leave the smoothest mode largely unresolved and
/// CG then needs several extra iterations per solve.
pub struct Multigrid {
    levels: Vec<(Stencil, Vec<u32>)>,
    /// Per level but the coarsest, per row and slot: where the entry goes in the Galerkin product
    /// (the slot of the coarse row, [`GAL_DIAG`] for the coarse diagonal, [`GAL_SKIP`] if absent).
    gal: Vec<Vec<[u8; 6]>>,
    inv: Vec<Vec<f64>>,
    /// Dense Cholesky factor of the coarsest matrix (not `ok`: it is not numerically SPD, the
    /// coarsest level then gets symmetric Gauss–Seidel sweeps).
    coarse: DenseCholesky,
    over: f64,
    /// Per level but the coarsest: coarse right-hand side and coarse correction.
    scratch: std::cell::RefCell<Vec<[Vec<f64>; 2]>>,
}

/// Gauss–Seidel sweeps before (forward) and after (backward) the coarse correction of the
/// multigrid V-cycle, and the over-correction factor of the coarse correction. Two sweeps and
/// 1.8 instead of one and 1.6: `jamflow bench cfd --grid orifice` needs 7.33 instead of 12.32
/// pressure CG iterations per step (both correctors) with a moving solid fraction, 2.34 instead
/// of 3.75 in single phase (docs/performance.md, 2026-12-17). The cycle stays symmetric (the
/// post-smoother is the adjoint of the pre-smoother), as CG requires.
pub(crate) const MG_SWEEPS: usize = 2;
pub(crate) const MG_OVER_CORRECTION: f64 = 1.8;

const GAL_DIAG: u8 = 6;
const GAL_SKIP: u8 = 7;

/// One Gauss–Seidel sweep. `inv` = 1/diag. The six products are summed in two independent chains
/// that end with slot 0 (forward) or slot 1 (backward) — the low/high x neighbour just updated — so
/// that the loop-carried dependency is one FMA, one subtraction and one multiplication long.
fn gs_sweep(a: &Stencil, inv: &[f64], b: &[f64], x: &mut [f64], forward: bool) {
    let n = a.len();
    if forward {
        for i in 0..n {
            let nb = &a.nb[i];
            let c = &a.coef[i];
            let o = c[5] * x[nb[5] as usize] + c[3] * x[nb[3] as usize] + c[1] * x[nb[1] as usize];
            let e = c[4] * x[nb[4] as usize] + c[2] * x[nb[2] as usize];
            let r = b[i] - o - e;
            x[i] = (r - c[0] * x[nb[0] as usize]) * inv[i];
        }
    } else {
        for i in (0..n).rev() {
            let nb = &a.nb[i];
            let c = &a.coef[i];
            let e = c[4] * x[nb[4] as usize] + c[2] * x[nb[2] as usize] + c[0] * x[nb[0] as usize];
            let o = c[5] * x[nb[5] as usize] + c[3] * x[nb[3] as usize];
            let r = b[i] - e - o;
            x[i] = (r - c[1] * x[nb[1] as usize]) * inv[i];
        }
    }
}

fn inverse_diag(a: &Stencil) -> Vec<f64> {
    let mut v = Vec::new();
    inverse_diag_into(a, &mut v);
    v
}

fn inverse_diag_into(a: &Stencil, out: &mut Vec<f64>) {
    out.clear();
    out.extend(a.diag.iter().map(|&d| if d != 0.0 { 1.0 / d } else { 0.0 }));
}

impl Multigrid {
    /// `coords[i]` = structured (i, j, k) of row i; `dims` = grid dimensions.
    pub fn new(a: &Stencil, coords: &[[u32; 3]], dims: [usize; 3]) -> Self {
        let mut levels: Vec<(Stencil, Vec<u32>)> = Vec::new();
        let mut gal: Vec<Vec<[u8; 6]>> = Vec::new();
        let mut cur = a.clone();
        cur.finalize();
        let mut cc: Vec<[u32; 3]> = coords.to_vec();
        let mut d = dims;
        while cur.len() > 64 && levels.len() < 12 {
            let dc = [d[0].div_ceil(2), d[1].div_ceil(2), d[2].div_ceil(2)];
            let mut map = vec![NONE; dc[0] * dc[1] * dc[2]];
            let mut agg = vec![0u32; cur.len()];
            let mut ncoords = Vec::new();
            for (i, c) in cc.iter().enumerate() {
                let b = [c[0] / 2, c[1] / 2, c[2] / 2];
                let key = b[0] as usize + dc[0] * (b[1] as usize + dc[1] * b[2] as usize);
                if map[key] == NONE {
                    map[key] = ncoords.len() as u32;
                    ncoords.push(b);
                }
                agg[i] = map[key];
            }
            let nc = ncoords.len();
            if nc * 2 > cur.len() {
                break; // coarsening stalls
            }
            let mut coarse = Stencil::new(nc);
            let mut codes = vec![[GAL_SKIP; 6]; cur.len()];
            for i in 0..cur.len() {
                let ic = agg[i] as usize;
                for q in 0..6 {
                    let j = cur.nb[i][q];
                    if j == NONE {
                        continue;
                    }
                    let jc = agg[j as usize];
                    if jc as usize == ic {
                        codes[i][q] = GAL_DIAG;
                    } else {
                        let slot = (0..6)
                            .find(|&s| coarse.nb[ic][s] == jc || coarse.nb[ic][s] == NONE)
                            .unwrap_or(5);
                        coarse.nb[ic][slot] = jc;
                        codes[i][q] = slot as u8;
                    }
                }
            }
            coarse.finalize();
            galerkin(&cur, &agg, &codes, &mut coarse);
            levels.push((std::mem::replace(&mut cur, coarse), agg));
            gal.push(codes);
            cc = ncoords;
            d = dc;
        }
        levels.push((cur, Vec::new()));
        let inv = levels.iter().map(|(a, _)| inverse_diag(a)).collect();
        let scratch = (0..levels.len() - 1)
            .map(|l| {
                let nc = levels[l + 1].0.len();
                [vec![0.0; nc], vec![0.0; nc]]
            })
            .collect();
        let mut coarse = DenseCholesky::default();
        coarse.factor(&levels[levels.len() - 1].0);
        Multigrid {
            levels,
            gal,
            inv,
            coarse,
            over: MG_OVER_CORRECTION,
            scratch: std::cell::RefCell::new(scratch),
        }
    }

    /// Recompute the hierarchy for new coefficients of a matrix with the same sparsity as the one
    /// given to [`Multigrid::new`] (same rows, same neighbour slots): the result is bitwise the
    /// hierarchy `new` builds from `a`, without repeating the aggregation and slot searches.
    pub fn refresh(&mut self, a: &Stencil) {
        let fine = &mut self.levels[0].0;
        assert_eq!(
            fine.len(),
            a.len(),
            "Multigrid::refresh: matrix size changed"
        );
        fine.diag.copy_from_slice(&a.diag);
        for ((fc, ac), (fnb, anb)) in fine
            .coef
            .iter_mut()
            .zip(&a.coef)
            .zip(fine.nb.iter().zip(&a.nb))
        {
            for q in 0..6 {
                debug_assert!(anb[q] == fnb[q] || anb[q] == NONE);
                fc[q] = if anb[q] == NONE { 0.0 } else { ac[q] };
            }
        }
        for l in 0..self.levels.len() - 1 {
            let (lo, hi) = self.levels.split_at_mut(l + 1);
            let (cur, agg) = &lo[l];
            galerkin(cur, agg, &self.gal[l], &mut hi[0].0);
        }
        for ((a, _), inv) in self.levels.iter().zip(self.inv.iter_mut()) {
            inverse_diag_into(a, inv);
        }
        self.coarse.factor(&self.levels[self.levels.len() - 1].0);
    }

    pub fn n_levels(&self) -> usize {
        self.levels.len()
    }

    fn vcycle(&self, l: usize, b: &[f64], x: &mut [f64], scratch: &mut [[Vec<f64>; 2]]) {
        let (a, agg) = &self.levels[l];
        let inv = &self.inv[l];
        x.iter_mut().for_each(|v| *v = 0.0);
        if l + 1 == self.levels.len() {
            if self.coarse.ok {
                self.coarse.solve(b, x);
                return;
            }
            for _ in 0..10 {
                gs_sweep(a, inv, b, x, true);
                gs_sweep(a, inv, b, x, false);
            }
            return;
        }
        for _ in 0..MG_SWEEPS {
            gs_sweep(a, inv, b, x, true);
        }
        let ([bc, xc], rest) = scratch
            .split_first_mut()
            .expect("multigrid scratch per level");
        // residual b − A x restricted (summed) onto the aggregates
        bc.iter_mut().for_each(|v| *v = 0.0);
        let rows = a.diag.iter().zip(&a.nb).zip(&a.coef);
        for (((&ag, &bi), &xi), ((&d, nb), c)) in agg.iter().zip(b).zip(x.iter()).zip(rows) {
            let mut s = d * xi;
            s += c[0] * x[nb[0] as usize];
            s += c[1] * x[nb[1] as usize];
            s += c[2] * x[nb[2] as usize];
            s += c[3] * x[nb[3] as usize];
            s += c[4] * x[nb[4] as usize];
            s += c[5] * x[nb[5] as usize];
            bc[ag as usize] += bi - s;
        }
        self.vcycle(l + 1, bc, xc, rest);
        for (xi, &ag) in x.iter_mut().zip(agg) {
            *xi += self.over * xc[ag as usize];
        }
        for _ in 0..MG_SWEEPS {
            gs_sweep(a, inv, b, x, false);
        }
    }

    /// z = M⁻¹ r (one V-cycle).
    pub fn apply(&self, r: &[f64], z: &mut [f64]) {
        let mut scratch = self.scratch.borrow_mut();
        self.vcycle(0, r, z, &mut scratch);
    }
}

/// Values of the Galerkin product Pᵀ A P (piecewise-constant P, aggregate map `agg`) into the
/// coarse stencil `coarse`, whose sparsity is already set; `codes` from [`Multigrid::new`].
fn galerkin(cur: &Stencil, agg: &[u32], codes: &[[u8; 6]], coarse: &mut Stencil) {
    coarse.diag.iter_mut().for_each(|v| *v = 0.0);
    coarse.coef.iter_mut().for_each(|v| *v = [0.0; 6]);
    for (((&ag, &d), c), code) in agg.iter().zip(&cur.diag).zip(&cur.coef).zip(codes) {
        let ic = ag as usize;
        coarse.diag[ic] += d;
        for q in 0..6 {
            match code[q] {
                GAL_SKIP => {}
                GAL_DIAG => coarse.diag[ic] += c[q],
                s => coarse.coef[ic][s as usize] += c[q],
            }
        }
    }
}

/// Dense Cholesky factorisation A = L Lᵀ of a small SPD stencil matrix (the coarsest level).
#[derive(Debug, Clone, Default)]
pub(crate) struct DenseCholesky {
    n: usize,
    /// L row-major, full n × n (upper part unused).
    l: Vec<f64>,
    /// Whether the last [`DenseCholesky::factor`] succeeded.
    pub(crate) ok: bool,
}

impl DenseCholesky {
    /// Factor `a`; not `ok` if a pivot is not clearly positive (semi-definite, e.g. a fluid
    /// pocket without an outlet).
    pub(crate) fn factor(&mut self, a: &Stencil) {
        let n = a.len();
        self.n = n;
        self.ok = false;
        let l = &mut self.l;
        l.clear();
        l.resize(n * n, 0.0);
        for i in 0..n {
            l[i * n + i] = a.diag[i];
            for q in 0..6 {
                let j = a.nb[i][q];
                if j != NONE && j as usize != i {
                    l[i * n + j as usize] += a.coef[i][q];
                }
            }
        }
        for j in 0..n {
            let mut d = l[j * n + j];
            for k in 0..j {
                d -= l[j * n + k] * l[j * n + k];
            }
            let positive = d > 1e-12 * a.diag[j].abs() && d.is_finite();
            if !positive {
                return;
            }
            let d = d.sqrt();
            l[j * n + j] = d;
            for i in j + 1..n {
                let mut s = l[i * n + j];
                for k in 0..j {
                    s -= l[i * n + k] * l[j * n + k];
                }
                l[i * n + j] = s / d;
            }
        }
        self.ok = true;
    }
    pub(crate) fn solve(&self, b: &[f64], x: &mut [f64]) {
        let n = self.n;
        for i in 0..n {
            let mut s = b[i];
            for k in 0..i {
                s -= self.l[i * n + k] * x[k];
            }
            x[i] = s / self.l[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = x[i];
            for k in i + 1..n {
                s -= self.l[k * n + i] * x[k];
            }
            x[i] = s / self.l[i * n + i];
        }
    }
}

/// Preconditioner choice for [`pcg_with`].
pub enum Precond<'a> {
    Dic,
    Multigrid(&'a Multigrid),
}

/// Preconditioned CG with the chosen preconditioner.
pub fn pcg_with(
    a: &Stencil,
    b: &[f64],
    x: &mut [f64],
    tol: Tolerance,
    pre: Precond,
) -> Result<SolveStats, SolveError> {
    pcg_with_work(a, b, x, tol, pre, &mut Work::new())
}

/// [`pcg_with`] with caller-kept scratch vectors.
pub fn pcg_with_work(
    a: &Stencil,
    b: &[f64],
    x: &mut [f64],
    tol: Tolerance,
    pre: Precond,
    work: &mut Work,
) -> Result<SolveStats, SolveError> {
    let mut vs = work.take(a.len());
    let res = match pre {
        Precond::Dic => {
            let pre = Dic::new(a);
            pcg_generic("PCG-DIC", a, b, x, tol, |r, z| pre.apply(a, r, z), &mut vs)
        }
        Precond::Multigrid(mg) => {
            pcg_generic("PCG-MG", a, b, x, tol, |r, z| mg.apply(r, z), &mut vs)
        }
    };
    work.give(vs);
    res
}

fn pcg_generic<F: FnMut(&[f64], &mut [f64])>(
    name: &'static str,
    a: &Stencil,
    b: &[f64],
    x: &mut [f64],
    tol: Tolerance,
    mut pre: F,
    vs: &mut [Vec<f64>; 6],
) -> Result<SolveStats, SolveError> {
    let n = a.len();
    let [rs, r, z, p, q, _] = vs;
    let dense = a.is_dense();
    let apply = |x: &[f64], y: &mut [f64]| -> f64 {
        if dense {
            a.apply_dense(x, y)
        } else {
            a.apply(x, y);
            dotp(x, y)
        }
    };
    a.row_sums_into(rs);
    apply(x, r);
    let nf = norm_factor(a, x, b, r, rs);
    for i in 0..n {
        r[i] = b[i] - r[i];
    }
    let mut sa = sum_abs(r);
    let mut res = sa / nf;
    let mut history = vec![res];
    let r0 = res;
    let done = |res: f64, sa: f64| tol.met(res, sa, r0);
    if done(res, sa) {
        return Ok(SolveStats {
            iterations: 0,
            initial_residual: r0,
            final_residual: res,
            history,
        });
    }
    let mut rho_old = 1.0;
    for it in 1..=tol.max_iter {
        pre(r, z);
        let rho = dotp(r, z);
        if it == 1 {
            p.copy_from_slice(z);
        } else {
            let beta = rho / rho_old;
            for i in 0..n {
                p[i] = z[i] + beta * p[i];
            }
        }
        let pq = apply(p, q);
        if pq == 0.0 || !pq.is_finite() {
            return Err(fail(name, it, tol.tol, history));
        }
        let alpha = rho / pq;
        sa = -0.0;
        for (((xi, ri), &pi), &qi) in x[..n]
            .iter_mut()
            .zip(r.iter_mut())
            .zip(p.iter())
            .zip(q.iter())
        {
            *xi += alpha * pi;
            *ri -= alpha * qi;
            sa += ri.abs();
        }
        rho_old = rho;
        res = sa / nf;
        history.push(res);
        if !res.is_finite() {
            return Err(fail(name, it, tol.tol, history));
        }
        if done(res, sa) {
            return Ok(SolveStats {
                iterations: it,
                initial_residual: r0,
                final_residual: res,
                history,
            });
        }
    }
    Err(fail(name, tol.max_iter, tol.tol, history))
}

#[cfg(test)]
mod mg_tests {
    use super::*;

    /// Poisson-like matrix on an n³ grid with every face coefficient scaled by `w(i, j)`.
    fn weighted(n: usize, w: impl Fn(usize, usize) -> f64) -> (Stencil, Vec<[u32; 3]>) {
        let mut a = Stencil::new(n * n * n);
        let mut coords = Vec::new();
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let id = i + n * (j + n * k);
                    coords.push([i as u32, j as u32, k as u32]);
                    a.diag[id] = if i == 0 { 1.0 } else { 0.0 };
                    for (q, nb) in grid_neighbours(n, [i, j, k]).enumerate() {
                        let c = w(id.min(nb), id.max(nb));
                        a.nb[id][q] = nb as u32;
                        a.coef[id][q] = -c;
                        a.diag[id] += c;
                    }
                }
            }
        }
        a.finalize();
        (a, coords)
    }

    #[test]
    fn multigrid_refresh_is_bitwise_a_rebuild() {
        let n = 11;
        let (a1, coords) = weighted(n, |_, _| 1.0);
        let (a2, _) = weighted(n, |i, j| 0.5 + ((i * 31 + j * 17) % 13) as f64 / 7.0);
        let mut mg = Multigrid::new(&a1, &coords, [n, n, n]);
        mg.refresh(&a2);
        let fresh = Multigrid::new(&a2, &coords, [n, n, n]);
        assert_eq!(mg.n_levels(), fresh.n_levels());
        let r: Vec<f64> = (0..a2.len())
            .map(|i| ((i * 7919) % 101) as f64 - 50.0)
            .collect();
        let (mut z1, mut z2) = (vec![0.0; r.len()], vec![0.0; r.len()]);
        mg.apply(&r, &mut z1);
        fresh.apply(&r, &mut z2);
        assert!(z1.iter().zip(&z2).all(|(x, y)| x.to_bits() == y.to_bits()));
    }

    #[test]
    fn multigrid_pcg_converges_in_few_iterations_independent_of_size() {
        let mut its = Vec::new();
        for n in [16usize, 32] {
            let (a, coords) = weighted(n, |_, _| 1.0);
            let xe: Vec<f64> = (0..a.len())
                .map(|i| ((i * 7919) % 101) as f64 / 50.0 - 1.0)
                .collect();
            let mut b = vec![0.0; a.len()];
            a.apply(&xe, &mut b);
            let mut x = vec![0.0; a.len()];
            let coords_ref = &coords;
            let mg = Multigrid::new(&a, coords_ref, [n, n, n]);
            let st = pcg_with(
                &a,
                &b,
                &mut x,
                Tolerance {
                    tol: 1e-10,
                    rel_tol: 0.0,
                    max_iter: 500,
                    abs_sum_tol: None,
                },
                Precond::Multigrid(&mg),
            )
            .unwrap();
            let err = x
                .iter()
                .zip(&xe)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-6, "n {n}: err {err}");
            let mut x2 = vec![0.0; a.len()];
            let st2 = pcg(
                &a,
                &b,
                &mut x2,
                Tolerance {
                    tol: 1e-10,
                    rel_tol: 0.0,
                    max_iter: 2000,
                    abs_sum_tol: None,
                },
            )
            .unwrap();
            assert!(
                st.iterations < st2.iterations,
                "MG {} vs DIC {}",
                st.iterations,
                st2.iterations
            );
            its.push(st.iterations);
        }
        assert!(
            its[1] <= 2 * its[0],
            "iterations grow too fast with size: {its:?}"
        );
    }
}

/// Symmetric Gauss–Seidel iterations (as OpenFOAM's `smoothSolver symGaussSeidel`) until the
/// normalised residual reaches the tolerance; falls back to BiCGStab after `max_sweeps` sweeps
/// (for weakly diagonally dominant systems such as steady-state steps with a very large Δt).
pub fn sgs_or_bicgstab(
    a: &Stencil,
    b: &[f64],
    x: &mut [f64],
    tol: Tolerance,
    max_sweeps: usize,
) -> Result<SolveStats, SolveError> {
    sgs_or_bicgstab_work(a, b, x, tol, max_sweeps, &mut Work::new())
}

/// [`sgs_or_bicgstab`] with caller-kept scratch vectors.
pub fn sgs_or_bicgstab_work(
    a: &Stencil,
    b: &[f64],
    x: &mut [f64],
    tol: Tolerance,
    max_sweeps: usize,
    work: &mut Work,
) -> Result<SolveStats, SolveError> {
    let mut vs = work.take(a.len());
    let res = sgs_inner(a, b, x, tol, max_sweeps, &mut vs);
    work.give(vs);
    res
}

fn sgs_inner(
    a: &Stencil,
    b: &[f64],
    x: &mut [f64],
    tol: Tolerance,
    max_sweeps: usize,
    vs: &mut [Vec<f64>; 6],
) -> Result<SolveStats, SolveError> {
    let n = a.len();
    let [rs, r, inv, ..] = vs;
    let dense = a.is_dense();
    let apply = |x: &[f64], y: &mut [f64]| {
        if dense {
            a.apply_dense(x, y);
        } else {
            a.apply(x, y);
        }
    };
    let (nf, sa0) = if dense {
        // one pass: A x, the row sums, the normalisation factor and Σ|b − A x|
        a.residual_and_norm_dense(x, b, r)
    } else {
        a.row_sums_into(rs);
        apply(x, r);
        let nf = norm_factor(a, x, b, r, rs);
        (nf, (0..n).map(|i| (b[i] - r[i]).abs()).sum::<f64>())
    };
    let res0 = sa0 / nf;
    let mut history = vec![res0];
    if res0 <= tol.tol {
        return Ok(SolveStats {
            iterations: 0,
            initial_residual: res0,
            final_residual: res0,
            history,
        });
    }
    inverse_diag_into(a, inv);
    for it in 1..=max_sweeps {
        gs_sweep(a, inv, b, x, true);
        gs_sweep(a, inv, b, x, false);
        let sa = if dense {
            a.residual_sum_dense(x, b)
        } else {
            apply(x, r);
            (0..n).map(|i| (b[i] - r[i]).abs()).sum::<f64>()
        };
        let res = sa / nf;
        history.push(res);
        if !res.is_finite() {
            break;
        }
        if res <= tol.tol {
            return Ok(SolveStats {
                iterations: it,
                initial_residual: res0,
                final_residual: res,
                history,
            });
        }
        if it >= 3 && res > 0.5 * history[it - 1] {
            break; // slow convergence: switch to the Krylov solver
        }
    }
    let mut st = bicgstab(a, b, x, tol)?;
    st.iterations += history.len() - 1;
    st.initial_residual = res0;
    Ok(st)
}
