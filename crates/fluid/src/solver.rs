//! The VANS solver on a staggered (MAC) grid: PISO with implicit viscous terms and linearised
//! (Picard) convection; φ_f, the solid flux φ_s U_s, the drag source and body forces all enter
//! the face fluxes of the pressure equation. See `docs/fluid.md` for the equations.

use std::sync::Arc;

use jamflow_geom::{CutCells, CutGrid, Solid};

use crate::boxmg::BoxPcg;
use crate::config::{Bc, Convection, FluidConfig, InletConfig, InletProfile};
use crate::grid::Grid;
use crate::linsolve::{
    pcg_with_work, sgs_or_bicgstab_work, Multigrid, Precond, Stencil, Tolerance, Work, NONE,
};
use crate::profile;
use crate::FluidError;

const WALL: u32 = u32::MAX - 1;
const NEUMANN: u32 = u32::MAX - 2;
/// Value source "zero" (a no-slip wall) in [`MomRow::val`] / [`MomRow::far`].
const ZERO: u32 = u32::MAX - 3;
/// [`MomRow::kind`]: the neighbour term is dropped (wall: its value is 0).
const K_WALL: u32 = u32::MAX - 1;
/// [`MomRow::kind`]: the neighbour term adds to the diagonal (zero gradient, or the face itself).
const K_DIAG: u32 = u32::MAX - 2;
/// [`MomRow::kind`]: the neighbour is a fixed face; its term goes to the right-hand side.
const K_FIXED: u32 = u32::MAX - 3;

/// Fields the coupling fills before each [`FluidSolver::step`] (cell-centred, index [`Grid::cell`]).
#[derive(Debug, Clone)]
pub struct CouplingInputs {
    /// Fluid volume fraction φ_f (0 < φ_f ≤ 1; the caller applies the φ_s cap). Default 1.
    pub phi_f: Vec<f64>,
    /// Solid velocity U_s (m/s). Default 0.
    pub u_s: [Vec<f64>; 3],
    /// Explicit force density on the fluid S_drag (N/m³), i.e. −(1/V_c) Σ F_drag,i after smoothing. Default 0.
    pub force: [Vec<f64>; 3],
}

/// Running totals over all steps (for logs and `summary.json`).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct RunTotals {
    pub steps: usize,
    pub time: f64,
    pub p_iterations: usize,
    pub u_iterations: usize,
    pub max_courant: f64,
    pub max_mass_imbalance: f64,
    pub max_divergence: f64,
    pub max_p_residual: f64,
}

/// What one step did.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct StepStats {
    pub step: usize,
    pub time: f64,
    pub courant: f64,
    pub u_iterations: [usize; 3],
    pub p_iterations: Vec<usize>,
    pub p_residuals: Vec<f64>,
    /// |in − out| / inflow of the volume flux φ_f U_f through the domain boundary.
    pub mass_imbalance: f64,
    /// Volume inflow (m³/s).
    pub inflow: f64,
    /// max over cells of |∇·(φ_s U_s + φ_f U_f)| V_c divided by the reference flux.
    pub max_divergence: f64,
}

struct FaceSet {
    fixed: Vec<bool>,
    open: Vec<f64>,
    nb: Vec<[u32; 6]>,
    dist: Vec<[f64; 6]>,
    lo: Vec<u32>,
    hi: Vec<u32>,
    /// The cells of a face average: lo and hi, or the one cell twice on the domain boundary
    /// (½ (x + x) = x exactly), so that the averages run without branches.
    avg: Vec<[u32; 2]>,
    /// Outlet pressure at this boundary face (NaN if none).
    pb: Vec<f64>,
    /// Compact row of each unknown face (NONE if fixed) and the face of each row.
    row: Vec<u32>,
    rows: Vec<u32>,
    /// Per row and axis: 2/(hm(hm+hp)), 2/(hp(hm+hp)), 1/(hm+hp), 1/hm, 1/hp.
    geo: Vec<[[f64; 5]; 3]>,
    /// Faces on the domain boundary (one adjacent cell).
    bnd: Vec<u32>,
}

/// Geometry-only data of one momentum row (an unknown face), built once in [`FluidSolver::new`]
/// so that the per-step assembly does no classification.
#[derive(Debug, Clone, Copy)]
struct MomRow {
    f: u32,
    /// The cells of the face average of the force density ([`FaceSet::avg`]).
    avg: [u32; 2],
    /// Both cells are in the domain (then `avg` = [lo, hi]).
    interior: bool,
    /// For d ≠ a: the faces (normal to d) whose mean is the advecting velocity on the −d side
    /// ([0], [1]; [1] = NONE: a single face) and on the +d side ([2], [3]).
    adv: [[u32; 4]; 3],
    /// Per slot 2d + s: the neighbour value source (a face index into u[a], or ZERO).
    val: [u32; 6],
    /// Per slot: the value one further out across the neighbour (face index, ZERO, or NONE).
    far: [u32; 6],
    /// Per slot: K_WALL, K_DIAG, K_FIXED (value u[a][val]) or the matrix row of the free neighbour.
    kind: [u32; 6],
    /// ν-free diffusion coefficients 2/(hm(hm+hp)), 2/(hp(hm+hp)) per axis.
    geo: [[f64; 2]; 3],
    /// All six neighbours are free faces (matrix rows, in slot order): the interior case, which
    /// the assembly runs without the per-slot classification.
    free: bool,
}

/// See [`FluidSolver::grows`].
#[derive(Debug, Clone, Default)]
struct GradRows {
    avg: Vec<[u32; 2]>,
    bnd: Vec<u32>,
}

/// One face term of a pressure row: axis, momentum row of the face, and what it does.
#[derive(Debug, Clone, Copy)]
struct PTerm {
    axis: u8,
    /// 0: outlet face (diagonal only), 1: interior face (diagonal and a neighbour slot).
    kind: u8,
    mrow: u32,
}

/// Geometry-only data of one pressure row (an active cell).
#[derive(Debug, Clone, Copy)]
struct PRow {
    /// Low/high face per axis.
    faces: [[u32; 2]; 3],
    /// Per axis and side: the momentum row of an open outlet face (its pressure enters the
    /// right-hand side), else NONE.
    outlet: [[u32; 2]; 3],
    /// Any of `outlet` set.
    has_outlet: bool,
    nterms: u8,
    terms: [PTerm; 6],
}

/// Per-step scratch, kept so that a step allocates (almost) nothing.
#[derive(Debug, Clone, Default)]
struct StepWork {
    x: [Vec<f64>; 3],
    au: [Vec<f64>; 3],
    ut: [Vec<f64>; 3],
    flux: [Vec<f64>; 3],
    /// The solid part open A φ_s U_s of each face flux (fixed within a step; −0 on boundary
    /// faces, so that adding it leaves the fluid part bitwise as it is).
    qs: [Vec<f64>; 3],
    /// k_f = open A φ_f / (ρ a_P) per momentum row.
    kf: [Vec<f64>; 3],
    /// 1/a_P per momentum row (one division per row and step; the correctors multiply).
    id: [Vec<f64>; 3],
    b: Vec<f64>,
    pc: Vec<f64>,
    mp: Vec<f64>,
    solver: Work,
}

struct Inlet {
    axis: usize,
    sign: f64,
    cfg: InletConfig,
    faces: Vec<(usize, f64)>,
}

/// The fluid solver. Build with [`FluidSolver::new`], fill [`FluidSolver::inputs_mut`], call
/// [`FluidSolver::step`].
pub struct FluidSolver {
    cfg: FluidConfig,
    grid: Grid,
    faces: [FaceSet; 3],
    inlets: Vec<Inlet>,
    volume_fraction: Vec<f64>,
    active: Vec<bool>,
    has_outlet: bool,
    ref_cell: Option<usize>,
    prow: Vec<u32>,
    pcells: Vec<u32>,
    pcoords: Vec<[u32; 3]>,
    /// Low/high face of every cell per axis.
    cfl: [Vec<u32>; 3],
    cfh: [Vec<u32>; 3],
    /// Face velocities (normal component of U_f), per axis.
    u: [Vec<f64>; 3],
    p: Vec<f64>,
    inputs: CouplingInputs,
    time: f64,
    step: usize,
    mom: [Stencil; 3],
    rhs: [Vec<f64>; 3],
    phif: [Vec<f64>; 3],
    pmat: Stencil,
    prhs: Vec<f64>,
    last: StepStats,
    totals: RunTotals,
    mrows: [Vec<MomRow>; 3],
    /// Per axis: the pressure-gradient cells of every momentum row ([`MomRow::avg`]) and the
    /// rows whose face is on the domain boundary: the velocity correction's compact copy of
    /// the rows (8 bytes a row instead of the 184 of a [`MomRow`]).
    grows: [GradRows; 3],
    /// open fraction × face area per face.
    oa: [Vec<f64>; 3],
    /// Fixed faces on the domain boundary: (axis, face, +1 if the domain lies on the high side
    /// (an inflow is a positive flux), −1 if on the low side).
    fixed_bnd: Vec<(u32, u32, f64)>,
    prows: Vec<PRow>,
    /// [`PRow::faces`] of every pressure row, and the rows with an open outlet face: the
    /// right-hand side's compact copy (24 bytes a row instead of a [`PRow`]'s 100).
    pfaces: Vec<[[u32; 2]; 3]>,
    poutlets: Vec<u32>,
    /// The multigrid of the pressure CG, built at the first step that uses it.
    pmg: Option<PressureMg>,
    work: StepWork,
    /// Threads lent by the caller (the coupled DEM's pool, idle while the fluid steps); the
    /// momentum rows are assembled in two halves on it. Each row is computed alone, so the result
    /// does not depend on whether or how the rows are split.
    pool: Option<Arc<rayon::ThreadPool>>,
}

/// The pressure CG's multigrid: on box storage when the pressure matrix couples only face
/// neighbours (no periodic axis), else on the compact active-cell stencil.
enum PressureMg {
    Structured(Box<BoxPcg>),
    Compact(Multigrid),
}

/// Normal pressure gradient at the face of momentum row `mr` (see [`grad_p`]): interior faces
/// without the boundary cases.
#[inline(always)]
fn row_grad_p(fs: &FaceSet, mr: &MomRow, p: &[f64], ih: f64) -> f64 {
    if mr.interior {
        let [l, r] = mr.avg;
        (p[r as usize] - p[l as usize]) * ih
    } else {
        grad_p(fs, p, ih, mr.f as usize)
    }
}

/// Normal pressure gradient at face `f` of `fs`; `ih` = 1/h, h the cell spacing along the face
/// normal (multiplied, not divided: a division costs as much as a dozen multiplications).
fn grad_p(fs: &FaceSet, p: &[f64], ih: f64, f: usize) -> f64 {
    match (fs.lo[f], fs.hi[f]) {
        (l, r) if l != NONE && r != NONE => (p[r as usize] - p[l as usize]) * ih,
        (l, _) if l != NONE => (fs.pb[f] - p[l as usize]) * (2.0 * ih),
        (_, r) if r != NONE => (p[r as usize] - fs.pb[f]) * (2.0 * ih),
        _ => 0.0,
    }
}

/// Whether every value is finite (no early exit, so the loop vectorises).
fn all_finite(v: &[f64]) -> bool {
    v.iter().fold(true, |ok, x| ok & x.is_finite())
}

/// max |v| (NaN ignored, as `f64::max`; 0 for an empty slice), in four lanes so that the loop
/// vectorises; the maximum does not depend on the order.
fn max_abs(v: &[f64]) -> f64 {
    let mut m = [0.0f64; 4];
    let c = v.chunks_exact(4);
    for (l, x) in c.remainder().iter().enumerate() {
        m[l] = m[l].max(x.abs());
    }
    for x in c {
        for l in 0..4 {
            m[l] = m[l].max(x[l].abs());
        }
    }
    m[0].max(m[1]).max(m[2].max(m[3]))
}

/// u[a] at value source `i`: a face, or ZERO (a no-slip wall); `FREE`: `i` is known to be a
/// face. Branch-free (a select): the data-dependent branches of the upwind and limiter logic
/// mispredict often, and the wall/zero tests differ from row to row.
#[inline(always)]
fn face_value<const FREE: bool>(ua: &[f64], i: u32) -> f64 {
    if FREE {
        return ua[i as usize];
    }
    let v = ua[if i == ZERO { 0 } else { i as usize }];
    if i == ZERO {
        0.0
    } else {
        v
    }
}

/// The per-step inputs of the momentum rows of one axis.
struct RowInputs<'a> {
    phif: &'a [f64],
    force: &'a [f64],
    u: &'a [Vec<f64>; 3],
    a: usize,
    /// 1/Δt.
    idt: f64,
    nu: f64,
    ih: [f64; 3],
    /// g_a − (∇p_imposed)_a / ρ.
    accel0: f64,
    rho: f64,
}

impl<'a> RowInputs<'a> {
    /// The inputs of axis `a` from the solver's face φ_f, force density and velocities.
    fn new(
        (phif, force, u): (&'a [f64], &'a [f64], &'a [Vec<f64>; 3]),
        a: usize,
        grid: &Grid,
        dt: f64,
        ph: &crate::Physics,
    ) -> Self {
        RowInputs {
            phif,
            force,
            u,
            a,
            idt: 1.0 / dt,
            nu: ph.nu,
            ih: std::array::from_fn(|d| 1.0 / grid.h[d]),
            accel0: ph.gravity[a] - ph.pressure_gradient[a] / ph.rho,
            rho: ph.rho,
        }
    }
}

/// Convection schemes as const parameters of [`assemble_rows`] (one compiled loop per scheme).
const CENTRAL: u8 = 0;
const UPWIND: u8 = 1;
const LIMITED: u8 = 2;

/// The outputs of [`assemble_rows`]: diagonal, off-diagonals and right-hand side per row.
type RowOut<'a> = (&'a mut [f64], &'a mut [[f64; 6]], &'a mut [f64]);

/// The first and the second half of an axis's momentum rows with their outputs.
fn halves<'a>(q: &'a [MomRow], (d, c, b): RowOut<'a>) -> [(&'a [MomRow], RowOut<'a>); 2] {
    let m = q.len() / 2;
    let (q0, q1) = q.split_at(m);
    let (d0, d1) = d.split_at_mut(m);
    let (c0, c1) = c.split_at_mut(m);
    let (b0, b1) = b.split_at_mut(m);
    [(q0, (d0, c0, b0)), (q1, (d1, c1, b1))]
}

/// Momentum rows of one axis: diagonal, the off-diagonals in slot order of the free neighbours,
/// and the right-hand side. Interior rows (all neighbours free) run a copy of the row kernel
/// without the per-slot classification; both copies do the same arithmetic in the same order.
// not inlined: one compact loop per scheme (measured: fewer instructions per step than inlined)
#[inline(never)]
fn assemble_rows<const CONV: u8>(mrows: &[MomRow], inp: &RowInputs, (diag, coef, rhs): RowOut) {
    for (((mr, md), mc), rb) in mrows
        .iter()
        .zip(diag.iter_mut())
        .zip(coef.iter_mut())
        .zip(rhs.iter_mut())
    {
        let (d, b) = if mr.free {
            mom_row::<CONV, true>(mr, inp, mc)
        } else {
            mom_row::<CONV, false>(mr, inp, mc)
        };
        *md = d;
        *rb = b;
    }
}

/// One momentum row (see [`assemble_rows`]): diagonal and right-hand side, the off-diagonals
/// written into `coefs` (straight into the matrix: a local array returned by value went through
/// the stack, and its 16-byte reloads of 8-byte stores stalled); `FREE`: all six neighbours are
/// free faces.
#[inline(always)]
fn mom_row<const CONV: u8, const FREE: bool>(
    mr: &MomRow,
    inp: &RowInputs,
    coefs: &mut [f64; 6],
) -> (f64, f64) {
    let a = inp.a;
    let ua = &inp.u[a][..];
    // a free neighbour is always a face (never ZERO); a value beyond it may be ZERO
    let value = |i: u32| face_value::<FREE>(ua, i);
    let value_far = |i: u32| face_value::<false>(ua, i);
    let f = mr.f as usize;
    let [l, r] = mr.avg;
    let sf = 0.5 * (inp.force[l as usize] + inp.force[r as usize]);
    let pf = inp.phif[f];
    let accel = inp.accel0 + sf / (inp.rho * pf);
    let uo = ua[f];
    let mut diag = inp.idt;
    let mut b = uo * inp.idt + accel;
    if !FREE {
        *coefs = [0.0; 6];
    }
    let mut ns = 0;
    for d in 0..3 {
        // Advecting velocities on the -d and +d faces of the momentum control volume
        // (old step, from face velocities so that they are discretely divergence-free):
        // flux form with the continuity correction, Σ F (u_nb − u_P) (OpenFOAM
        // div(phi,U) − Sp(div(phi),U)); central is then skew-symmetric.
        let (sm, sp) = (2 * d, 2 * d + 1);
        let (um_adv, up_adv) = if d == a {
            (
                0.5 * (uo + value(mr.val[sm])),
                0.5 * (uo + value(mr.val[sp])),
            )
        } else {
            let ud = &inp.u[d];
            let m = &mr.adv[d];
            let side = |x: u32, y: u32| {
                if y == NONE {
                    ud[x as usize]
                } else {
                    0.5 * (ud[x as usize] + ud[y as usize])
                }
            };
            (side(m[0], m[1]), side(m[2], m[3]))
        };
        let cm = inp.nu * mr.geo[d][0];
        let cp = inp.nu * mr.geo[d][1];
        diag += cm + cp;
        let (mut om, mut op) = (-cm, -cp);
        let ih = inp.ih[d];
        if CONV == CENTRAL {
            op += 0.5 * up_adv * ih;
            diag -= 0.5 * up_adv * ih;
            om -= 0.5 * um_adv * ih;
            diag += 0.5 * um_adv * ih;
        } else {
            // upwind: only an inflowing side enters the diagonal (adding ±0 otherwise)
            let up_in = if up_adv < 0.0 { up_adv } else { 0.0 };
            let um_in = if um_adv > 0.0 { um_adv } else { 0.0 };
            op += up_in * ih;
            diag -= up_in * ih;
            om -= um_in * ih;
            diag += um_in * ih;
            if CONV == LIMITED {
                // deferred correction: face value u_U + ψ(r)/2 (u_D − u_U), ψ = max(0, min(2r, 1)),
                // with the old-step velocities on the right-hand side
                for side in 0..2 {
                    let slot = 2 * d + side;
                    let f_out = if side == 1 { up_adv } else { -um_adv };
                    let vn = value(mr.val[slot]);
                    let far = mr.far[slot];
                    let out = f_out > 0.0;
                    let uu_ = if out { uo } else { vn };
                    let ud = if out { vn } else { uo };
                    let uuu = if out {
                        value(mr.val[2 * d + 1 - side])
                    } else {
                        value_far(if far == NONE { ZERO } else { far })
                    };
                    let den = ud - uu_;
                    // ψ(r)·(u_D − u_U) with r = (u_U − u_UU)/(u_D − u_U) and ψ = clamp(2r, 0, 1),
                    // without the division: 2 (u_U − u_UU) clamped between 0 and u_D − u_U (a
                    // flat profile, u_D = u_U, gives 0)
                    let num = 2.0 * (uu_ - uuu);
                    let psi_den = num.max(den.min(0.0)).min(den.max(0.0));
                    // no upwind-upwind value (the neighbour is a wall or fixed): no correction
                    let ok = out || far != NONE;
                    let psi_den = if ok { psi_den } else { 0.0 };
                    b -= f_out * 0.5 * psi_den * ih;
                }
            }
        }
        if FREE {
            coefs[sm] = om;
            coefs[sp] = op;
        } else {
            for (slot, off) in [(sm, om), (sp, op)] {
                match mr.kind[slot] {
                    K_WALL => {}
                    K_DIAG => diag += off,
                    K_FIXED => b -= off * ua[mr.val[slot] as usize],
                    _ => {
                        coefs[ns] = off;
                        ns += 1;
                    }
                }
            }
        }
    }
    (diag, b)
}

impl FluidSolver {
    /// Validate the configuration and build grid, cut cells and boundary data.
    pub fn new(cfg: FluidConfig) -> Result<Self, FluidError> {
        cfg.validate()?;
        let g = &cfg.grid;
        let periodic: [bool; 3] =
            std::array::from_fn(|a| matches!(cfg.boundaries.get(a, 0), Bc::Periodic));
        let grid = Grid {
            n: g.cells,
            origin: g.origin,
            h: std::array::from_fn(|a| g.size[a] / g.cells[a] as f64),
            periodic,
        };
        let solid: Option<Solid> = cfg.solid.as_ref().map(|s| s.expanded());
        let cut = solid.as_ref().map(|s| {
            CutCells::compute(
                s,
                CutGrid {
                    origin: grid.origin,
                    h: grid.h,
                    n: grid.n,
                },
                cfg.numerics.cut_cell_samples,
                cfg.numerics.cut_face_samples,
            )
        });
        let volume_fraction = cut
            .as_ref()
            .map(|c| c.volume.clone())
            .unwrap_or_else(|| vec![1.0; grid.ncells()]);
        let theta_min = cfg.numerics.min_wall_fraction;
        let sdf = |p: [f64; 3]| solid.as_ref().map(|s| s.distance(p)).unwrap_or(1.0);

        let mut faces: Vec<FaceSet> = Vec::with_capacity(3);
        let mut has_outlet = false;
        for a in 0..3 {
            let nfa = grid.nfaces(a);
            let dims = grid.nf(a);
            let mut fs = FaceSet {
                fixed: vec![false; nfa],
                open: vec![1.0; nfa],
                nb: vec![[NONE; 6]; nfa],
                dist: vec![[0.0; 6]; nfa],
                lo: vec![NONE; nfa],
                hi: vec![NONE; nfa],
                avg: Vec::new(),
                pb: vec![f64::NAN; nfa],
                row: vec![NONE; nfa],
                rows: Vec::new(),
                geo: Vec::new(),
                bnd: Vec::new(),
            };
            let cdims = CutGrid {
                origin: grid.origin,
                h: grid.h,
                n: grid.n,
            }
            .face_dims(a);
            for f in 0..nfa {
                let idx = grid.face_ijk(a, f);
                let (lo, hi) = grid.face_cells(a, idx);
                fs.lo[f] = lo.map(|c| c as u32).unwrap_or(NONE);
                fs.hi[f] = hi.map(|c| c as u32).unwrap_or(NONE);
                if let Some(c) = &cut {
                    fs.open[f] = c.face[a][idx[0] + cdims[0] * (idx[1] + cdims[1] * idx[2])];
                    if sdf(grid.face_center(a, f)) <= 0.0 {
                        fs.open[f] = 0.0;
                    }
                }
                if fs.open[f] == 0.0 {
                    fs.fixed[f] = true;
                }
                if lo.is_none() || hi.is_none() {
                    let side = if lo.is_none() { 0 } else { 1 };
                    match cfg.boundaries.get(a, side) {
                        Bc::Outlet { pressure } => {
                            if !fs.fixed[f] {
                                fs.pb[f] = *pressure;
                                has_outlet = true;
                            }
                        }
                        _ => fs.fixed[f] = true,
                    }
                }
            }
            fs.avg = fs
                .lo
                .iter()
                .zip(&fs.hi)
                .map(|(&l, &r)| match (l != NONE, r != NONE) {
                    (true, true) => [l, r],
                    (true, false) => [l, l],
                    (false, true) => [r, r],
                    (false, false) => unreachable!("a face without cells"),
                })
                .collect();
            fs.bnd = (0..nfa)
                .filter(|&f| fs.lo[f] == NONE || fs.hi[f] == NONE)
                .map(|f| f as u32)
                .collect();
            for f in 0..nfa {
                if !fs.fixed[f] {
                    fs.row[f] = fs.rows.len() as u32;
                    fs.rows.push(f as u32);
                }
            }
            // neighbours of unknown nodes
            for f in 0..nfa {
                if fs.fixed[f] {
                    continue;
                }
                let idx = grid.face_ijk(a, f);
                let pc = grid.face_center(a, f);
                for d in 0..3 {
                    for s in 0..2 {
                        let slot = 2 * d + s;
                        let mut j = idx;
                        let in_range = if s == 0 {
                            if idx[d] > 0 {
                                j[d] -= 1;
                                true
                            } else if grid.periodic[d] {
                                j[d] = dims[d] - 1;
                                true
                            } else {
                                false
                            }
                        } else if idx[d] + 1 < dims[d] {
                            j[d] += 1;
                            true
                        } else if grid.periodic[d] {
                            j[d] = 0;
                            true
                        } else {
                            false
                        };
                        let h = grid.h[d];
                        if !in_range {
                            let (code, dd) = match cfg.boundaries.get(d, s) {
                                Bc::Wall | Bc::Inlet(_) if d != a => (WALL, 0.5 * h),
                                _ => (NEUMANN, h),
                            };
                            fs.nb[f][slot] = code;
                            fs.dist[f][slot] = dd;
                            continue;
                        }
                        let m = grid.face(a, j);
                        let pm = grid.face_center(a, m);
                        let is_solid_node = solid.is_some() && sdf(pm) <= 0.0;
                        if is_solid_node {
                            // Embedded wall between P and m: bisection on the signed distance.
                            let (mut t0, mut t1) = (0.0f64, 1.0f64);
                            let mut dir = [0.0; 3];
                            dir[d] = if s == 0 { -h } else { h };
                            for _ in 0..40 {
                                let tm = 0.5 * (t0 + t1);
                                let q = [
                                    pc[0] + tm * dir[0],
                                    pc[1] + tm * dir[1],
                                    pc[2] + tm * dir[2],
                                ];
                                if sdf(q) > 0.0 {
                                    t0 = tm;
                                } else {
                                    t1 = tm;
                                }
                            }
                            fs.nb[f][slot] = WALL;
                            fs.dist[f][slot] = (0.5 * (t0 + t1)).max(theta_min) * h;
                        } else {
                            fs.nb[f][slot] = m as u32;
                            fs.dist[f][slot] = h;
                        }
                    }
                }
            }
            fs.geo = fs
                .rows
                .iter()
                .map(|&f| {
                    let f = f as usize;
                    std::array::from_fn(|d| {
                        let (hm, hp) = (fs.dist[f][2 * d], fs.dist[f][2 * d + 1]);
                        [
                            2.0 / (hm * (hm + hp)),
                            2.0 / (hp * (hm + hp)),
                            1.0 / (hm + hp),
                            1.0 / hm,
                            1.0 / hp,
                        ]
                    })
                })
                .collect();
            faces.push(fs);
        }
        let faces: [FaceSet; 3] = faces
            .try_into()
            .map_err(|_| FluidError::Config("internal".into()))?;

        // Inlets
        let mut inlets = Vec::new();
        for a in 0..3 {
            for s in 0..2 {
                if let Bc::Inlet(ic) = cfg.boundaries.get(a, s) {
                    let (t1, t2) = ((a + 1) % 3, (a + 2) % 3);
                    let (la, lb) = (g.size[t1], g.size[t2]);
                    let (ha, hb) = (0.5 * la, 0.5 * lb);
                    let mean_c = profile::duct_mean_coeff(ha, hb);
                    let mut list = Vec::new();
                    let dims = grid.nf(a);
                    for k2 in 0..grid.n[t2] {
                        for k1 in 0..grid.n[t1] {
                            let mut idx = [0usize; 3];
                            idx[a] = if s == 0 { 0 } else { dims[a] - 1 };
                            idx[t1] = k1;
                            idx[t2] = k2;
                            let f = grid.face(a, idx);
                            let y1 = -ha + k1 as f64 * grid.h[t1];
                            let y2 = y1 + grid.h[t1];
                            let z1 = -hb + k2 as f64 * grid.h[t2];
                            let z2 = z1 + grid.h[t2];
                            let shape = match ic.profile {
                                InletProfile::Uniform => 1.0,
                                InletProfile::ParabolaProduct => {
                                    2.25 * profile::parabola_average(y1 / ha, y2 / ha)
                                        * profile::parabola_average(z1 / hb, z2 / hb)
                                }
                                InletProfile::SquareDuctExact => {
                                    profile::duct_face_average_coeff(ha, hb, y1, y2, z1, z2)
                                        / mean_c
                                }
                            };
                            if faces[a].open[f] > 0.0 {
                                list.push((f, shape));
                            }
                        }
                    }
                    inlets.push(Inlet {
                        axis: a,
                        sign: if s == 0 { 1.0 } else { -1.0 },
                        cfg: ic.clone(),
                        faces: list,
                    });
                }
            }
        }

        let nc = grid.ncells();
        let mut active = vec![false; nc];
        for (a, fs) in faces.iter().enumerate() {
            for f in 0..grid.nfaces(a) {
                if !fs.fixed[f] {
                    for c in [fs.lo[f], fs.hi[f]] {
                        if c != NONE {
                            active[c as usize] = true;
                        }
                    }
                }
            }
        }
        let mut prow = vec![NONE; nc];
        let mut pcells = Vec::new();
        for c in 0..nc {
            if active[c] {
                prow[c] = pcells.len() as u32;
                pcells.push(c as u32);
            }
        }
        let ref_cell = if has_outlet || pcells.is_empty() {
            None
        } else {
            Some(0)
        };
        let u: [Vec<f64>; 3] = std::array::from_fn(|a| vec![0.0; grid.nfaces(a)]);
        let mut solver = FluidSolver {
            inputs: CouplingInputs {
                phi_f: vec![1.0; nc],
                u_s: std::array::from_fn(|_| vec![0.0; nc]),
                force: std::array::from_fn(|_| vec![0.0; nc]),
            },
            mom: std::array::from_fn(|a| Stencil::new(faces[a].rows.len())),
            rhs: std::array::from_fn(|a| vec![0.0; faces[a].rows.len()]),
            phif: std::array::from_fn(|a| vec![1.0; grid.nfaces(a)]),
            pmat: Stencil::new(pcells.len()),
            prhs: vec![0.0; pcells.len()],
            pcoords: pcells
                .iter()
                .map(|&c| {
                    let q = grid.cell_ijk(c as usize);
                    [q[0] as u32, q[1] as u32, q[2] as u32]
                })
                .collect(),
            cfl: std::array::from_fn(|a| (0..nc).map(|c| grid.cell_faces(a, c).0 as u32).collect()),
            cfh: std::array::from_fn(|a| (0..nc).map(|c| grid.cell_faces(a, c).1 as u32).collect()),
            prow,
            pcells,
            p: vec![0.0; nc],
            u,
            cfg,
            grid,
            faces,
            inlets,
            volume_fraction,
            active,
            has_outlet,
            ref_cell,
            time: 0.0,
            step: 0,
            last: StepStats::default(),
            totals: RunTotals::default(),
            mrows: Default::default(),
            grows: Default::default(),
            oa: Default::default(),
            fixed_bnd: Vec::new(),
            prows: Vec::new(),
            pfaces: Vec::new(),
            poutlets: Vec::new(),
            pmg: None,
            work: StepWork::default(),
            pool: None,
        };
        solver.build_plans();
        solver.apply_inlets(0.0);
        Ok(solver)
    }

    /// Precompute the geometry-only parts of the per-step assembly: the momentum and pressure row
    /// tables, the (fixed) sparsity of the momentum and pressure matrices, open area per face.
    fn build_plans(&mut self) {
        let grid = self.grid;
        for a in 0..3 {
            let fs = &self.faces[a];
            let ar = grid.face_area(a);
            self.oa[a] = fs.open.iter().map(|&o| o * ar).collect();
            let mut mat = Stencil::new(fs.rows.len());
            let mut rows = Vec::with_capacity(fs.rows.len());
            for (r, &fu) in fs.rows.iter().enumerate() {
                let f = fu as usize;
                let (lo, hi) = (fs.lo[f], fs.hi[f]);
                let mut adv = [[NONE; 4]; 3];
                for d in (0..3).filter(|&d| d != a) {
                    let pair = |cf: &[u32]| -> [u32; 2] {
                        match (lo != NONE, hi != NONE) {
                            (true, true) => [cf[lo as usize], cf[hi as usize]],
                            (true, false) => [cf[lo as usize], NONE],
                            (false, true) => [cf[hi as usize], NONE],
                            (false, false) => unreachable!("a face without cells"),
                        }
                    };
                    let (m, p) = (pair(&self.cfl[d]), pair(&self.cfh[d]));
                    adv[d] = [m[0], m[1], p[0], p[1]];
                }
                let mut val = [NONE; 6];
                let mut far = [NONE; 6];
                let mut kind = [K_WALL; 6];
                let mut ns = 0;
                for slot in 0..6 {
                    let nb = fs.nb[f][slot];
                    debug_assert!(nb != NONE, "unknown face with an unset neighbour");
                    val[slot] = match nb {
                        WALL => ZERO,
                        NEUMANN => fu,
                        _ => nb,
                    };
                    if nb != WALL && nb != NEUMANN && !fs.fixed[nb as usize] {
                        far[slot] = match fs.nb[nb as usize][slot] {
                            WALL => ZERO,
                            NEUMANN => nb,
                            m => m,
                        };
                    }
                    kind[slot] = if nb == WALL {
                        K_WALL
                    } else if nb == NEUMANN || nb == fu {
                        K_DIAG
                    } else if fs.fixed[nb as usize] {
                        K_FIXED
                    } else {
                        mat.nb[r][ns] = fs.row[nb as usize];
                        ns += 1;
                        fs.row[nb as usize]
                    };
                }
                let gg = &fs.geo[r];
                rows.push(MomRow {
                    f: fu,
                    avg: fs.avg[f],
                    interior: lo != NONE && hi != NONE,
                    adv,
                    val,
                    far,
                    kind,
                    geo: std::array::from_fn(|d| [gg[d][0], gg[d][1]]),
                    free: kind
                        .iter()
                        .all(|&k| k != K_WALL && k != K_DIAG && k != K_FIXED),
                });
            }
            mat.finalize();
            self.mom[a] = mat;
            self.grows[a] = GradRows {
                avg: rows.iter().map(|r| r.avg).collect(),
                bnd: (0..rows.len() as u32)
                    .filter(|&r| !rows[r as usize].interior)
                    .collect(),
            };
            self.mrows[a] = rows;
            let w = &mut self.work;
            w.x[a] = vec![0.0; fs.rows.len()];
            w.au[a] = vec![0.0; fs.rows.len()];
            w.kf[a] = vec![0.0; fs.rows.len()];
            w.id[a] = vec![0.0; fs.rows.len()];
            w.ut[a] = vec![0.0; grid.nfaces(a)];
            w.flux[a] = vec![0.0; grid.nfaces(a)];
            w.qs[a] = vec![0.0; grid.nfaces(a)];
        }
        self.fixed_bnd.clear();
        for a in 0..3 {
            let fs = &self.faces[a];
            for f in 0..grid.nfaces(a) {
                if fs.fixed[f] {
                    if fs.lo[f] == NONE {
                        self.fixed_bnd.push((a as u32, f as u32, 1.0));
                    } else if fs.hi[f] == NONE {
                        self.fixed_bnd.push((a as u32, f as u32, -1.0));
                    }
                }
            }
        }
        let np = self.pcells.len();
        let mut pm = Stencil::new(np);
        self.prows.clear();
        for row in 0..np {
            let c = self.pcells[row] as usize;
            let mut pr = PRow {
                faces: [[NONE; 2]; 3],
                outlet: [[NONE; 2]; 3],
                has_outlet: false,
                nterms: 0,
                terms: [PTerm {
                    axis: 0,
                    kind: 0,
                    mrow: NONE,
                }; 6],
            };
            let mut ns = 0;
            for a in 0..3 {
                let fs = &self.faces[a];
                let (fl, fh) = (self.cfl[a][c] as usize, self.cfh[a][c] as usize);
                pr.faces[a] = [fl as u32, fh as u32];
                for (side, (f, other)) in [(fl, fs.lo[fl]), (fh, fs.hi[fh])].into_iter().enumerate()
                {
                    if fs.fixed[f] {
                        continue;
                    }
                    if fs.lo[f] == NONE || fs.hi[f] == NONE {
                        pr.outlet[a][side] = fs.row[f];
                        pr.has_outlet = true;
                    }
                    let kind = if other == NONE {
                        0
                    } else if other as usize != c {
                        pm.nb[row][ns] = self.prow[other as usize];
                        ns += 1;
                        1
                    } else {
                        continue;
                    };
                    pr.terms[pr.nterms as usize] = PTerm {
                        axis: a as u8,
                        kind,
                        mrow: fs.row[f],
                    };
                    pr.nterms += 1;
                }
            }
            self.prows.push(pr);
        }
        pm.finalize();
        self.pmat = pm;
        self.pfaces = self.prows.iter().map(|pr| pr.faces).collect();
        self.poutlets = (0..np as u32)
            .filter(|&r| self.prows[r as usize].has_outlet)
            .collect();
        self.work.b = Vec::new();
        self.work.pc = vec![0.0; np];
        self.work.mp = vec![0.0; np];
        self.prhs = vec![0.0; np];
    }

    pub fn grid(&self) -> &Grid {
        &self.grid
    }
    pub fn config(&self) -> &FluidConfig {
        &self.cfg
    }
    pub fn time(&self) -> f64 {
        self.time
    }
    pub fn step_count(&self) -> usize {
        self.step
    }
    /// Face velocities normal to `axis` (index [`Grid::face`]).
    pub fn face_velocity(&self, axis: usize) -> &[f64] {
        &self.u[axis]
    }
    /// Mutable face velocities (for initial conditions); fixed (boundary/solid) faces are reset each step.
    pub fn face_velocity_mut(&mut self, axis: usize) -> &mut [f64] {
        &mut self.u[axis]
    }
    /// Open-area fraction of the faces normal to `axis` (0 = closed).
    pub fn face_open_fraction(&self, axis: usize) -> &[f64] {
        &self.faces[axis].open
    }
    /// Pressure p (Pa) at cell centres.
    pub fn pressure(&self) -> &[f64] {
        &self.p
    }
    /// Fluid volume fraction of each cell from the embedded geometry (cut fraction; 1 without solid).
    pub fn cut_fraction(&self) -> &[f64] {
        &self.volume_fraction
    }
    /// Cells that carry a pressure unknown.
    pub fn active_cells(&self) -> &[bool] {
        &self.active
    }
    pub fn inputs(&self) -> &CouplingInputs {
        &self.inputs
    }
    /// The coupling's handle: fill φ_f, U_s and the force density before [`FluidSolver::step`].
    pub fn inputs_mut(&mut self) -> &mut CouplingInputs {
        &mut self.inputs
    }
    /// Running totals over all steps so far.
    pub fn totals(&self) -> &RunTotals {
        &self.totals
    }
    /// A serialisable summary (grid, totals, last step) for `summary.json`.
    pub fn summary(&self) -> serde_json::Value {
        let g = &self.grid;
        let (qi, qo) = self.boundary_fluxes();
        serde_json::json!({
            "grid": { "cells": g.n, "origin": g.origin, "cell_size": g.h, "periodic": g.periodic },
            "fluid_volume": self.volume_fraction.iter().sum::<f64>() * g.cell_volume(),
            "active_cells": self.pcells.len(),
            "dt": self.cfg.numerics.dt,
            "totals": self.totals,
            "last_step": self.last,
            "inflow": qi,
            "outflow": qo,
        })
    }
    /// Statistics of the last step.
    pub fn last_stats(&self) -> &StepStats {
        &self.last
    }
    /// Mean inlet velocity of inlet `i` at time t (m/s).
    pub fn inlet_mean(&self, i: usize, t: f64) -> Option<f64> {
        self.inlets.get(i).map(|x| x.cfg.mean_at(t))
    }
    /// Open-area-weighted mean of the imposed normal velocity over inlet `i` (m/s).
    pub fn inlet_imposed_mean(&self, i: usize) -> Option<f64> {
        let inl = self.inlets.get(i)?;
        let a = inl.axis;
        let ar = self.grid.face_area(a);
        let (mut q, mut s) = (0.0, 0.0);
        for &(f, _) in &inl.faces {
            q += self.faces[a].open[f] * ar * self.u[a][f] * inl.sign;
            s += self.faces[a].open[f] * ar;
        }
        let (t1, t2) = ((a + 1) % 3, (a + 2) % 3);
        let _ = s;
        Some(q / (self.cfg.grid.size[t1] * self.cfg.grid.size[t2]))
    }

    /// Cell-centred fluid velocity (average of the two face values per axis).
    pub fn cell_velocity(&self, c: usize) -> [f64; 3] {
        std::array::from_fn(|a| {
            let (l, h) = (self.cfl[a][c] as usize, self.cfh[a][c] as usize);
            0.5 * (self.u[a][l] + self.u[a][h])
        })
    }

    /// Cell-centred pressure gradient ∇p (Pa/m) for the particle force −V_p ∇p: per axis the mean of
    /// the gradients on the cell's free (or outlet) faces; closed faces (walls, solid) do not count.
    pub fn pressure_gradient(&self, c: usize) -> [f64; 3] {
        std::array::from_fn(|a| {
            let (l, h) = (self.cfl[a][c] as usize, self.cfh[a][c] as usize);
            let fs = &self.faces[a];
            match (fs.fixed[l], fs.fixed[h]) {
                (false, false) => 0.5 * (self.grad_p(a, l) + self.grad_p(a, h)),
                (false, true) => self.grad_p(a, l),
                (true, false) => self.grad_p(a, h),
                (true, true) => 0.0,
            }
        })
    }

    /// Set the fluid velocity at every free face from a function of position (initial condition).
    pub fn set_velocity<F: Fn([f64; 3]) -> [f64; 3]>(&mut self, f: F) {
        for a in 0..3 {
            for i in 0..self.grid.nfaces(a) {
                if !self.faces[a].fixed[i] {
                    self.u[a][i] = f(self.grid.face_center(a, i))[a];
                }
            }
        }
    }

    fn apply_inlets(&mut self, t: f64) {
        for inl in &self.inlets {
            let um = inl.cfg.mean_at(t);
            for &(f, s) in &inl.faces {
                self.u[inl.axis][f] = inl.sign * um * s;
            }
        }
    }

    fn check_inputs(&self) -> Result<(), FluidError> {
        let nc = self.grid.ncells();
        let inp = &self.inputs;
        if inp.phi_f.len() != nc
            || inp
                .u_s
                .iter()
                .chain(inp.force.iter())
                .any(|v| v.len() != nc)
        {
            return Err(FluidError::Input {
                what: "lengths",
                msg: format!("every field needs {nc} cells"),
            });
        }
        // a branch-free pass first (it vectorises); the bad cell is searched only on failure
        let in_range = |x: f64| x > 0.0 && x <= 1.0;
        if !inp.phi_f.iter().fold(true, |ok, &x| ok & in_range(x)) {
            let c = inp.phi_f.iter().position(|&x| !in_range(x)).unwrap_or(0);
            return Err(FluidError::Input {
                what: "phi_f",
                msg: format!("cell {c} has φ_f = {} outside (0, 1]", inp.phi_f[c]),
            });
        }
        if inp
            .u_s
            .iter()
            .chain(inp.force.iter())
            .any(|v| !all_finite(v))
        {
            return Err(FluidError::Input {
                what: "u_s/force",
                msg: "non-finite value".into(),
            });
        }
        Ok(())
    }

    /// Courant number max |u| Δt / h over all faces.
    pub fn courant(&self) -> f64 {
        let dt = self.cfg.numerics.dt;
        (0..3)
            .map(|a| max_abs(&self.u[a]) * dt / self.grid.h[a])
            .fold(0.0, f64::max)
    }

    fn grad_p(&self, a: usize, f: usize) -> f64 {
        grad_p(&self.faces[a], &self.p, 1.0 / self.grid.h[a], f)
    }

    /// Change the time step Δt (the coupling chooses Δt_CFD after the geometry is known).
    pub fn set_dt(&mut self, dt: f64) {
        self.cfg.numerics.dt = dt;
    }

    /// Advance one time step Δt. Returns the step statistics (also kept in [`FluidSolver::last_stats`]).
    pub fn step(&mut self) -> Result<StepStats, FluidError> {
        if !(self.cfg.numerics.dt > 0.0 && self.cfg.numerics.dt.is_finite()) {
            return Err(FluidError::Config(format!(
                "numerics.dt must be a positive time step (got {})",
                self.cfg.numerics.dt
            )));
        }
        self.check_inputs()?;
        let nm = self.cfg.numerics.clone();
        let ph = self.cfg.physics.clone();
        let dt = nm.dt;
        let rho = ph.rho;
        let step = self.step + 1;
        let t_new = self.time + dt;
        let courant = self.courant();
        if !courant.is_finite() {
            return Err(FluidError::NonFinite {
                step,
                what: "velocity",
            });
        }
        if courant > nm.max_courant {
            return Err(FluidError::Courant {
                courant,
                limit: nm.max_courant,
                step,
            });
        }
        self.apply_inlets(t_new);
        let grid = self.grid;
        let mut stats = StepStats {
            step,
            time: t_new,
            courant,
            ..Default::default()
        };

        // ---- face φ_f and momentum assembly (compact rows = unknown faces) ----
        for a in 0..3 {
            self.face_phi_f(a);
        }
        self.assemble_momentum(dt, &ph);

        // ---- momentum predictor ----
        if nm.momentum_predictor {
            for a in 0..3 {
                let fs = &self.faces[a];
                let w = &mut self.work;
                let ih = 1.0 / grid.h[a];
                w.b.clear();
                w.b.extend(
                    self.mrows[a]
                        .iter()
                        .zip(&self.rhs[a])
                        .map(|(mr, &r)| r - row_grad_p(fs, mr, &self.p, ih) / rho),
                );
                for (x, &f) in w.x[a].iter_mut().zip(&fs.rows) {
                    *x = self.u[a][f as usize];
                }
                let st = sgs_or_bicgstab_work(
                    &self.mom[a],
                    &w.b,
                    &mut w.x[a],
                    Tolerance {
                        tol: nm.u_tolerance,
                        rel_tol: 0.0,
                        max_iter: nm.u_max_iter,
                        abs_sum_tol: None,
                    },
                    20,
                    &mut w.solver,
                )
                .map_err(|e| FluidError::Solve {
                    step,
                    what: "momentum",
                    source: e,
                })?;
                stats.u_iterations[a] = st.iterations;
                for (&x, &f) in w.x[a].iter().zip(&fs.rows) {
                    self.u[a][f as usize] = x;
                }
            }
        }

        // ---- pressure matrix over active cells (fixed within the step) ----
        self.assemble_pressure(rho);
        let np = self.pcells.len();

        let use_mg = matches!(
            nm.p_preconditioner,
            crate::config::PressurePreconditioner::Multigrid
        );
        if use_mg {
            match &mut self.pmg {
                Some(PressureMg::Structured(b)) => b.refresh(&self.pmat),
                Some(PressureMg::Compact(m)) => m.refresh(&self.pmat),
                None => {
                    self.pmg = Some(match BoxPcg::new(&self.pmat, &self.pcells, grid.n) {
                        Some(b) => PressureMg::Structured(Box::new(b)),
                        None => {
                            PressureMg::Compact(Multigrid::new(&self.pmat, &self.pcoords, grid.n))
                        }
                    })
                }
            }
        }
        // ---- PISO correctors ----
        let mut inflow_ref = 0.0;
        for (x, &c) in self.work.pc.iter_mut().zip(&self.pcells) {
            *x = self.p[c as usize];
        }
        for a in 0..3 {
            let w = &mut self.work;
            w.ut[a].copy_from_slice(&self.u[a]);
            let fs = &self.faces[a];
            let us = &self.inputs.u_s[a];
            let faces = self.oa[a].iter().zip(&self.phif[a]);
            let cells = fs.lo.iter().zip(&fs.hi).zip(&fs.avg);
            for ((qs, (&oa, &pf)), ((&l, &r), &[al, ar])) in
                w.qs[a].iter_mut().zip(faces).zip(cells)
            {
                // the face average's cells are always valid (a boundary face's one cell twice),
                // so the value is computed for every face and selected without a branch
                let us = 0.5 * (us[al as usize] + us[ar as usize]);
                let q = oa * (1.0 - pf) * us;
                *qs = if l != NONE && r != NONE { q } else { -0.0 };
            }
        }
        for corr in 0..nm.n_correctors {
            let last = corr + 1 == nm.n_correctors;
            let qin = self.corrector_rhs(&grid);
            inflow_ref = qin;
            let abs_sum_tol = if last {
                nm.mass_tolerance.map(|m| {
                    let q = if qin > 0.0 {
                        qin
                    } else {
                        self.prhs.iter().map(|x| x.abs()).sum::<f64>().max(1e-300)
                    };
                    m * q
                })
            } else {
                None
            };
            let tol = Tolerance {
                tol: nm.p_tolerance,
                rel_tol: if last { 0.0 } else { nm.p_rel_tol },
                max_iter: nm.p_max_iter,
                abs_sum_tol,
            };
            let w = &mut self.work;
            let (a, b) = (&self.pmat, &self.prhs);
            let res = match (&mut self.pmg, use_mg) {
                (Some(PressureMg::Structured(m)), true) => m.solve(b, &mut w.pc, tol),
                (Some(PressureMg::Compact(m)), true) => {
                    pcg_with_work(a, b, &mut w.pc, tol, Precond::Multigrid(m), &mut w.solver)
                }
                _ => pcg_with_work(a, b, &mut w.pc, tol, Precond::Dic, &mut w.solver),
            };
            let st = res.map_err(|e| FluidError::Solve {
                step,
                what: "pressure",
                source: e,
            })?;
            for (&x, &c) in w.pc.iter().zip(&self.pcells) {
                self.p[c as usize] = x;
            }
            stats.p_iterations.push(st.iterations);
            stats.p_residuals.push(st.final_residual);
            // velocity correction
            let irho = 1.0 / rho;
            for a in 0..3 {
                let fs = &self.faces[a];
                let ih = 1.0 / grid.h[a];
                let (u, ut, gr, p) = (&mut self.u[a], &w.ut[a], &self.grows[a], &self.p);
                // every row as if interior (a boundary row's `avg` is its cell twice), then the
                // boundary rows again with their boundary pressure
                for ((&f, &[l, r]), &id) in fs.rows.iter().zip(&gr.avg).zip(&w.id[a]) {
                    let g = (p[r as usize] - p[l as usize]) * ih;
                    u[f as usize] = ut[f as usize] - g * (id * irho);
                }
                for &r in &gr.bnd {
                    let (r, f) = (r as usize, fs.rows[r as usize] as usize);
                    let g = grad_p(fs, p, ih, f);
                    u[f] = ut[f] - g * (w.id[a][r] * irho);
                }
            }
        }
        if self.u.iter().any(|v| !all_finite(v)) || !all_finite(&self.p) {
            return Err(FluidError::NonFinite {
                step,
                what: "velocity or pressure",
            });
        }
        self.time = t_new;
        self.step = step;
        let (qi, qo) = self.boundary_fluxes();
        stats.inflow = qi;
        stats.mass_imbalance = if qi > 0.0 {
            (qi - qo).abs() / qi
        } else {
            (qi - qo).abs()
        };
        let qref = if inflow_ref > 0.0 {
            inflow_ref
        } else {
            self.reference_flux()
        };
        // The continuity residual of the final corrector is minus the cell mixture divergence.
        let w = &mut self.work;
        self.pmat.apply_dense(&w.pc, &mut w.mp);
        let maxr = w.mp[..np]
            .iter()
            .zip(&self.prhs)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        stats.max_divergence = maxr / qref.max(1e-300);
        let t = &mut self.totals;
        t.steps = step;
        t.time = t_new;
        t.p_iterations += stats.p_iterations.iter().sum::<usize>();
        t.u_iterations += stats.u_iterations.iter().sum::<usize>();
        t.max_courant = t.max_courant.max(stats.courant);
        t.max_mass_imbalance = t.max_mass_imbalance.max(stats.mass_imbalance);
        t.max_divergence = t.max_divergence.max(stats.max_divergence);
        t.max_p_residual = stats
            .p_residuals
            .iter()
            .fold(t.max_p_residual, |m, &r| m.max(r));
        self.last = stats.clone();
        Ok(stats)
    }

    /// Face φ_f of axis `a`: the mean of the two cells' φ_f, 1 on inlet faces.
    fn face_phi_f(&mut self, a: usize) {
        let fs = &self.faces[a];
        let phi_in = &self.inputs.phi_f;
        let phif = &mut self.phif[a];
        for (pf, &[l, r]) in phif.iter_mut().zip(&fs.avg) {
            *pf = 0.5 * (phi_in[l as usize] + phi_in[r as usize]);
        }
        // pure fluid enters through an inlet (SediFoam: α fixedValue 0 there), so the imposed
        // inlet velocity is superficial whatever the solid fraction of the first cell
        for inl in self.inlets.iter().filter(|i| i.axis == a) {
            for &(f, _) in &inl.faces {
                phif[f] = 1.0;
            }
        }
    }

    /// The momentum rows of all three axes (after [`Self::face_phi_f`]); on a lent pool of two or
    /// more threads the first half of every axis's rows on one thread, the second on another.
    fn assemble_momentum(&mut self, dt: f64, ph: &crate::Physics) {
        let grid = self.grid;
        let conv = self.cfg.numerics.convection;
        let rows: [RowInputs; 3] = std::array::from_fn(|a| {
            let fields = (&self.phif[a][..], &self.inputs.force[a][..], &self.u);
            RowInputs::new(fields, a, &grid, dt, ph)
        });
        let [m0, m1, m2] = &mut self.mom;
        let [r0, r1, r2] = &mut self.rhs;
        let outs = [(m0, r0), (m1, r1), (m2, r2)];
        let [j0, j1, j2] = outs.map(|(m, r)| (&mut m.diag[..], &mut m.coef[..], &mut r[..]));
        let run = |jobs: [(&[MomRow], RowOut); 3]| {
            for (a, (mrows, out)) in jobs.into_iter().enumerate() {
                match conv {
                    Convection::Central => assemble_rows::<CENTRAL>(mrows, &rows[a], out),
                    Convection::Upwind => assemble_rows::<UPWIND>(mrows, &rows[a], out),
                    Convection::LimitedLinear => assemble_rows::<LIMITED>(mrows, &rows[a], out),
                }
            }
        };
        let [q0, q1, q2] = [&self.mrows[0][..], &self.mrows[1][..], &self.mrows[2][..]];
        match self.pool.as_deref().filter(|p| p.current_num_threads() > 1) {
            Some(pool) => {
                let ([l0, h0], [l1, h1], [l2, h2]) =
                    (halves(q0, j0), halves(q1, j1), halves(q2, j2));
                pool.join(|| run([l0, l1, l2]), || run([h0, h1, h2]));
            }
            None => run([(q0, j0), (q1, j1), (q2, j2)]),
        }
    }

    /// Lend the solver threads (see the `pool` field); `None` runs everything on the caller.
    pub fn set_pool(&mut self, pool: Option<Arc<rayon::ThreadPool>>) {
        self.pool = pool;
    }

    /// k_f per momentum row and the pressure matrix (its sparsity is fixed, see `build_plans`).
    fn assemble_pressure(&mut self, rho: f64) {
        let grid = self.grid;
        let irho = 1.0 / rho;
        for a in 0..3 {
            let w = &mut self.work;
            let (kf, id, oa, phif) = (&mut w.kf[a], &mut w.id[a], &self.oa[a], &self.phif[a]);
            for (((k, i), &f), &d) in kf
                .iter_mut()
                .zip(id.iter_mut())
                .zip(&self.faces[a].rows)
                .zip(&self.mom[a].diag)
            {
                let f = f as usize;
                *i = 1.0 / d;
                *k = oa[f] * phif[f] * (*i * irho);
            }
        }
        let ih: [f64; 3] = std::array::from_fn(|a| 1.0 / grid.h[a]);
        let kf = &self.work.kf;
        let pm = &mut self.pmat;
        for ((pr, pd), pc) in self
            .prows
            .iter()
            .zip(pm.diag.iter_mut())
            .zip(pm.coef.iter_mut())
        {
            let mut diag = 0.0;
            let mut coefs = [0.0; 6];
            let mut ns = 0;
            for t in &pr.terms[..pr.nterms as usize] {
                let a = t.axis as usize;
                let k = kf[a][t.mrow as usize] * ih[a];
                if t.kind == 0 {
                    diag += 2.0 * k;
                } else {
                    diag += k;
                    coefs[ns] = -k;
                    ns += 1;
                }
            }
            *pd = diag;
            *pc = coefs;
        }
        if let Some(rc) = self.ref_cell {
            pm.diag[rc] *= 2.0;
        }
    }

    /// One PISO corrector's explicit part: U_t = (b − Σ a_nb u_nb)/a_P, the face fluxes
    /// open A (φ_f U_t + φ_s U_s) and the pressure right-hand side. Returns the inflow through
    /// fixed boundary faces.
    fn corrector_rhs(&mut self, grid: &Grid) -> f64 {
        let w = &mut self.work;
        for a in 0..3 {
            let fs = &self.faces[a];
            let (x, au, ut) = (&mut w.x[a], &mut w.au[a], &mut w.ut[a]);
            for (x, &f) in x.iter_mut().zip(&fs.rows) {
                *x = self.u[a][f as usize];
            }
            // U_t = (b − Σ a_nb u_nb) / a_P on the rows; a fixed face keeps its value (copied
            // into `ut` once per step, before the first corrector)
            self.mom[a].apply_offdiag(x, au);
            for (((&f, &id), &rhs), &h) in fs
                .rows
                .iter()
                .zip(&w.id[a])
                .zip(&self.rhs[a])
                .zip(au.iter())
            {
                ut[f as usize] = (rhs - h) * id;
            }
            let faces = self.oa[a].iter().zip(&self.phif[a]).zip(ut.iter());
            for ((fl, ((&oa, &pf), &ut)), &qs) in w.flux[a].iter_mut().zip(faces).zip(&w.qs[a]) {
                *fl = oa * pf * ut + qs;
            }
        }
        let mut qin = 0.0;
        // branch-free (the sign alternates from face to face); q · (−1) is −q exactly
        for &(a, f, sign) in &self.fixed_bnd {
            let q = w.flux[a as usize][f as usize];
            qin += (sign * q).max(0.0);
        }
        let flux = &w.flux;
        for (pf, pb) in self.pfaces.iter().zip(self.prhs.iter_mut()) {
            let mut b = 0.0;
            for a in 0..3 {
                let [fl, fh] = pf[a];
                b += flux[a][fl as usize] - flux[a][fh as usize];
            }
            *pb = b;
        }
        // an open outlet face adds k_f p_b / (h/2)
        for &r in &self.poutlets {
            let pr = &self.prows[r as usize];
            let mut b = self.prhs[r as usize];
            for a in 0..3 {
                for (side, &f) in pr.faces[a].iter().enumerate() {
                    let mrow = pr.outlet[a][side];
                    if mrow != NONE {
                        b += w.kf[a][mrow as usize]
                            * (2.0 / grid.h[a])
                            * self.faces[a].pb[f as usize];
                    }
                }
            }
            self.prhs[r as usize] = b;
        }
        qin
    }

    /// Σ over faces of |open A φ_f u| / number of faces: a flux scale for closed/periodic domains.
    fn reference_flux(&self) -> f64 {
        let mut s = 0.0;
        let mut n = 0usize;
        for a in 0..3 {
            let ar = self.grid.face_area(a);
            for f in 0..self.grid.nfaces(a) {
                s += (self.faces[a].open[f] * ar * self.phif[a][f] * self.u[a][f]).abs();
                n += 1;
            }
        }
        s / n.max(1) as f64
    }

    /// Fluid volume flux φ_f U_f through the faces normal to `axis` (m³/s, positive along +axis).
    pub fn face_flux(&self, axis: usize, f: usize) -> f64 {
        self.faces[axis].open[f] * self.grid.face_area(axis) * self.phif[axis][f] * self.u[axis][f]
    }

    /// (inflow, outflow) of the fluid volume flux through the domain boundary (m³/s).
    pub fn boundary_fluxes(&self) -> (f64, f64) {
        let (mut qi, mut qo) = (0.0, 0.0);
        for a in 0..3 {
            let fs = &self.faces[a];
            for &f in &fs.bnd {
                let f = f as usize;
                let q = self.face_flux(a, f);
                let inward = if fs.lo[f] == NONE {
                    q
                } else if fs.hi[f] == NONE {
                    -q
                } else {
                    continue;
                };
                if inward > 0.0 {
                    qi += inward;
                } else {
                    qo -= inward;
                }
            }
        }
        (qi, qo)
    }

    /// Per-cell net outflow of the mixture flux φ_s U_s + φ_f U_f (m³/s), the discrete
    /// ∇·(φ_s U_s + φ_f U_f) V_c (solid flux only through interior faces, as SediFoam).
    pub fn mixture_divergence(&self) -> Vec<f64> {
        let g = &self.grid;
        let mut div = vec![0.0; g.ncells()];
        for a in 0..3 {
            let ar = g.face_area(a);
            let fs = &self.faces[a];
            for f in 0..g.nfaces(a) {
                let (l, r) = (fs.lo[f], fs.hi[f]);
                let mut q = self.face_flux(a, f);
                if l != NONE && r != NONE {
                    let us =
                        0.5 * (self.inputs.u_s[a][l as usize] + self.inputs.u_s[a][r as usize]);
                    q += fs.open[f] * ar * (1.0 - self.phif[a][f]) * us;
                }
                if l != NONE {
                    div[l as usize] += q;
                }
                if r != NONE {
                    div[r as usize] -= q;
                }
            }
        }
        for (c, d) in div.iter_mut().enumerate() {
            if !self.active[c] {
                *d = 0.0;
            }
        }
        div
    }

    /// y–z plane averages along x, weighted by the cut fraction: (x, p, u_x, φ_f) per layer.
    pub fn plane_averages(&self) -> Vec<[f64; 4]> {
        let g = &self.grid;
        (0..g.n[0])
            .map(|i| {
                let (mut w, mut p, mut u, mut pf) = (0.0, 0.0, 0.0, 0.0);
                for k in 0..g.n[2] {
                    for j in 0..g.n[1] {
                        let c = g.cell(i, j, k);
                        let vf = self.volume_fraction[c];
                        if vf <= 0.0 || !self.active[c] {
                            continue;
                        }
                        w += vf;
                        p += vf * self.p[c];
                        u += vf * self.cell_velocity(c)[0];
                        pf += vf * self.inputs.phi_f[c];
                    }
                }
                let x = g.origin[0] + (i as f64 + 0.5) * g.h[0];
                if w > 0.0 {
                    [x, p / w, u / w, pf / w]
                } else {
                    [x, f64::NAN, f64::NAN, f64::NAN]
                }
            })
            .collect()
    }

    /// Whether the domain has a fixed-pressure (outlet) boundary.
    pub fn has_outlet(&self) -> bool {
        self.has_outlet
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::{orifice_bench_solver, GrainCloud};

    #[test]
    fn max_abs_and_all_finite_match_the_plain_loops() {
        for n in 0..11 {
            let mut v: Vec<f64> = (0..n).map(|i| (i as f64 - 4.3) * 1.7).collect();
            let plain = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            assert_eq!(max_abs(&v), plain);
            assert!(all_finite(&v));
            if n > 2 {
                v[n - 2] = f64::NAN;
                // NaN is ignored by the maximum, as by f64::max, and caught by all_finite
                let plain = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                assert_eq!(max_abs(&v), plain);
                assert!(!all_finite(&v));
                v[n - 2] = f64::NEG_INFINITY;
                assert!(!all_finite(&v));
            }
        }
    }

    /// The interior-row copy of the momentum row kernel (no per-slot classification) gives
    /// bitwise the rows of the general kernel, for every convection scheme, on the orifice grid
    /// with a moving solid fraction and drag force after some steps (non-trivial velocities).
    #[test]
    fn interior_momentum_rows_equal_the_general_kernel_bitwise() {
        let mut s = orifice_bench_solver().unwrap();
        let blobs = GrainCloud::default();
        for k in 0..20 {
            blobs.apply(&mut s, k);
            s.step().unwrap();
        }
        let ph = s.cfg.physics.clone();
        let grid = s.grid;
        let mut free_rows = 0;
        for a in 0..3 {
            let fields = (&s.phif[a][..], &s.inputs.force[a][..], &s.u);
            let inp = RowInputs::new(fields, a, &grid, s.cfg.numerics.dt, &ph);
            for mr in s.mrows[a].iter().filter(|m| m.free) {
                free_rows += 1;
                // the output array starts as garbage: the kernels must write all of it
                let bits = |row: fn(&MomRow, &RowInputs, &mut [f64; 6]) -> (f64, f64)| {
                    let mut c = [f64::NAN; 6];
                    let (d, b) = row(mr, &inp, &mut c);
                    (d.to_bits(), c.map(f64::to_bits), b.to_bits())
                };
                assert_eq!(
                    bits(mom_row::<CENTRAL, true>),
                    bits(mom_row::<CENTRAL, false>)
                );
                assert_eq!(
                    bits(mom_row::<UPWIND, true>),
                    bits(mom_row::<UPWIND, false>)
                );
                assert_eq!(
                    bits(mom_row::<LIMITED, true>),
                    bits(mom_row::<LIMITED, false>)
                );
            }
        }
        // the fast path covers a good share of the rows on this grid
        let rows: usize = s.mrows.iter().map(|m| m.len()).sum();
        assert!(free_rows * 3 > rows, "{free_rows} interior rows of {rows}");
    }
}
