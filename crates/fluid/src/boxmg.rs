//! The pressure equation on the structured box of cells: the symmetric 7-point matrix stored as a
//! diagonal and one coupling per axis (`A(c, c + s_a)`, s_a the index stride of axis a), and CG
//! preconditioned with the aggregation multigrid of [`crate::linsolve::Multigrid`] written for that
//! storage.
//!
//! Same algorithm as `pcg_with(…, Precond::Multigrid)` on the compact active-cell matrix — 2 × 2 × 2
//! aggregates, Galerkin coarse matrices, forward Gauss–Seidel sweeps before and backward sweeps
//! after the coarse correction (scaled by the over-correction), a dense Cholesky solve on
//! the coarsest level, the OpenFOAM-normalised residual — but without index gathers: the
//! neighbours of cell c are at fixed offsets, so the matrix–vector products vectorise and need no
//! index table (32 B of matrix per cell; the sweeps read a second copy of the couplings divided by
//! the diagonal). Inactive cells (solid, outside the fluid) are kept in the box as decoupled rows
//! whose unknown stays exactly 0, so they add nothing to any sum; the kernels skip the part of each
//! x-line outside its first and last active cell. Used when the pressure matrix couples only face neighbours
//! (no periodic axis); [`BoxPcg::new`] returns `None` otherwise and the solver keeps the compact
//! path.

use crate::linsolve::{
    fail, DenseCholesky, SolveError, SolveStats, Stencil, Tolerance, MG_OVER_CORRECTION, MG_SWEEPS,
    NONE,
};

/// (i, j, k) of box cell `k` in a box of `n` cells (x fastest, as [`crate::grid::Grid::cell_ijk`]).
fn coords(n: [usize; 3], k: usize) -> [usize; 3] {
    [k % n[0], (k / n[0]) % n[1], k / (n[0] * n[1])]
}

/// One x-line `k0..k1` of a Gauss–Seidel sweep ([`Level::sweep`]), forward (west to east) or
/// backward. The line is updated through slices of exactly its length (the line, its ±s1 and ±s2
/// neighbours, b, 1/diag and the pre-divided couplings), so the loop runs without bounds checks:
/// a line is at most n_x = s1 ≤ s2 long, so its −s1/−s2 neighbours lie before it and its
/// +s1/+s2 neighbours after it. The just-updated neighbour along the line is carried in a
/// register, so the loop-carried chain is one multiply-add.
fn sweep_line<const FORWARD: bool>(
    x: &mut [f64],
    (b, inv, sc): (&[f64], &[f64], &[[f64; 6]]),
    (p, s1, s2): (usize, usize, usize),
    (k0, k1): (usize, usize),
) {
    let (i0, i1, len) = (p + k0, p + k1, k1 - k0);
    let (lower, upper) = x.split_at_mut(i0);
    let (cur, rest) = upper.split_at_mut(len);
    let (west, east) = (lower[i0 - 1], rest[0]);
    // equal lengths, visible to the compiler
    let (xn, xt) = (&rest[s1 - len..s1], &rest[s2 - len..s2]);
    let (xs, xb) = (
        &lower[i0 - s1..i1 - s1][..len],
        &lower[i0 - s2..i1 - s2][..len],
    );
    let (xn, xt) = (&xn[..len], &xt[..len]);
    let (bl, il, cl) = (&b[i0..i1][..len], &inv[k0..k1][..len], &sc[k0..k1][..len]);
    // the update of cell j from its not yet updated neighbour along the line (`ahead`) and the
    // just updated one (`carried`): forward, east is ahead (c[1]) and west carried (c[0])
    let (ia, ic) = if FORWARD { (1, 0) } else { (0, 1) };
    let update = |j: usize, ahead: f64, carried: f64| {
        let c = &cl[j];
        let o = bl[j] * il[j]
            - c[ia] * ahead
            - c[3] * xn[j]
            - c[2] * xs[j]
            - c[5] * xt[j]
            - c[4] * xb[j];
        o - c[ic] * carried
    };
    if FORWARD {
        let mut xw = west;
        for j in 0..len {
            xw = update(j, if j + 1 < len { cur[j + 1] } else { east }, xw);
            cur[j] = xw;
        }
    } else {
        let mut xe = east;
        for j in (0..len).rev() {
            xe = update(j, if j > 0 { cur[j - 1] } else { west }, xe);
            cur[j] = xe;
        }
    }
}

/// One multigrid level: an `n[0] × n[1] × n[2]` box. Vectors over the box are stored with `pad`
/// (= n[0] n[1]) zeros before and after the cells, so that the six neighbours of every cell can be
/// read without bounds logic.
#[derive(Debug, Clone)]
struct Level {
    n: [usize; 3],
    len: usize,
    pad: usize,
    /// Diagonal (1 in inactive cells), unpadded.
    diag: Vec<f64>,
    /// 1/diag in active cells, 0 in inactive ones (so a sweep leaves them at 0), unpadded.
    inv: Vec<f64>,
    /// Per axis, padded: `c[a][pad + k]` = A(k, k + s_a); 0 where there is no such neighbour.
    c: [Vec<f64>; 3],
    /// 1 in active cells, 0 elsewhere, unpadded.
    mask: Vec<f64>,
    /// Per cell, the six couplings divided by the diagonal (0 in inactive cells), in the order
    /// −x, +x, −y, +y, −z, +z: the Gauss–Seidel update is then x = b/d − Σ (c/d) x_nb, and its
    /// loop-carried dependency (through the just-updated x neighbour) a single multiply-add.
    sc: Vec<[f64; 6]>,
    nactive: usize,
    /// Cell ranges [k0, k1) along x that hold every active cell (per x-line of the box, its
    /// first to last active cell): the kernels visit only these, so the solid part of the box
    /// costs nothing.
    lines: Vec<(usize, usize)>,
    /// Coarse cell of every cell (all but the coarsest level).
    agg: Vec<u32>,
    /// Per cell, bit a set when its coordinate along a is odd (its +a neighbour is in the next
    /// aggregate).
    odd: Vec<u8>,
}

impl Level {
    fn empty(n: [usize; 3]) -> Self {
        let len = n[0] * n[1] * n[2];
        let pad = (n[0] * n[1]).max(1);
        let mut odd = vec![0u8; len];
        for (k, o) in odd.iter_mut().enumerate() {
            let q = coords(n, k);
            *o = (q[0] & 1) as u8 | (((q[1] & 1) as u8) << 1) | (((q[2] & 1) as u8) << 2);
        }
        Level {
            n,
            len,
            pad,
            diag: vec![1.0; len],
            inv: vec![0.0; len],
            c: std::array::from_fn(|_| vec![0.0; len + 2 * pad]),
            mask: vec![0.0; len],
            sc: vec![[0.0; 6]; len],
            nactive: 0,
            lines: Vec::new(),
            agg: Vec::new(),
            odd,
        }
    }

    fn vec(&self) -> Vec<f64> {
        vec![0.0; self.len + 2 * self.pad]
    }

    fn strides(&self) -> [usize; 3] {
        [1, self.n[0], self.pad]
    }

    /// The x-line ranges of the active cells (from `mask`) and their count.
    fn set_lines(&mut self) {
        let nx = self.n[0];
        self.lines.clear();
        for row in 0..self.n[1] * self.n[2] {
            let base = row * nx;
            let m = &self.mask[base..base + nx];
            if let (Some(i0), Some(i1)) = (
                m.iter().position(|&v| v != 0.0),
                m.iter().rposition(|&v| v != 0.0),
            ) {
                self.lines.push((base + i0, base + i1 + 1));
            }
        }
        self.nactive = self.mask.iter().filter(|&&m| m != 0.0).count();
    }

    /// y = A x over the cells of the lines (x padded, y padded; nothing else of y is written).
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        let p = self.pad;
        let [_, s1, s2] = self.strides();
        for &(k0, k1) in &self.lines {
            let (i0, i1) = (p + k0, p + k1);
            let x0 = &x[i0..i1];
            let (xe, xw) = (&x[i0 + 1..i1 + 1], &x[i0 - 1..i1 - 1]);
            let (xn, xs) = (&x[i0 + s1..i1 + s1], &x[i0 - s1..i1 - s1]);
            let (xt, xb) = (&x[i0 + s2..i1 + s2], &x[i0 - s2..i1 - s2]);
            let (cx, cxw) = (&self.c[0][i0..i1], &self.c[0][i0 - 1..i1 - 1]);
            let (cy, cys) = (&self.c[1][i0..i1], &self.c[1][i0 - s1..i1 - s1]);
            let (cz, czb) = (&self.c[2][i0..i1], &self.c[2][i0 - s2..i1 - s2]);
            let d = &self.diag[k0..k1];
            let y = &mut y[i0..i1];
            for k in 0..k1 - k0 {
                y[k] = d[k] * x0[k]
                    + cx[k] * xe[k]
                    + cxw[k] * xw[k]
                    + cy[k] * xn[k]
                    + cys[k] * xs[k]
                    + cz[k] * xt[k]
                    + czb[k] * xb[k];
            }
        }
    }

    /// One Gauss–Seidel sweep in cell order (forward) or reverse order, line by line
    /// ([`sweep_line`]); b and x padded, the couplings pre-divided by the diagonal (`sc`).
    fn sweep(&self, b: &[f64], x: &mut [f64], forward: bool) {
        let [_, s1, s2] = self.strides();
        let geo = (self.pad, s1, s2);
        let coef = (b, &self.inv[..], &self.sc[..]);
        if forward {
            for &line in &self.lines {
                sweep_line::<true>(x, coef, geo, line);
            }
        } else {
            for &line in self.lines.iter().rev() {
                sweep_line::<false>(x, coef, geo, line);
            }
        }
    }

    /// Coarse dimensions (2 × 2 × 2 aggregation).
    fn coarse_dims(&self) -> [usize; 3] {
        std::array::from_fn(|a| self.n[a].div_ceil(2))
    }

    /// The aggregate map onto `coarse` and the coarse active mask.
    fn aggregate(&mut self, coarse: &mut Level) {
        let nc = coarse.n;
        self.agg = (0..self.len)
            .map(|k| {
                let q = coords(self.n, k);
                (q[0] / 2 + nc[0] * (q[1] / 2 + nc[1] * (q[2] / 2))) as u32
            })
            .collect();
        coarse.mask.iter_mut().for_each(|m| *m = 0.0);
        for (&ag, &m) in self.agg.iter().zip(&self.mask) {
            if m != 0.0 {
                coarse.mask[ag as usize] = 1.0;
            }
        }
        coarse.set_lines();
    }

    /// Galerkin product Pᵀ A P of this level into `coarse` (piecewise-constant P over the active
    /// cells; inactive coarse cells get the identity row).
    fn galerkin(&self, coarse: &mut Level) {
        let pc = coarse.pad;
        coarse.diag.iter_mut().for_each(|v| *v = 0.0);
        coarse
            .c
            .iter_mut()
            .for_each(|v| v.iter_mut().for_each(|x| *x = 0.0));
        let p = self.pad;
        // every active cell lies on a line, and the lines run in cell order: the same sums in
        // the same order as over all cells
        for k in self.lines.iter().flat_map(|&(k0, k1)| k0..k1) {
            if self.mask[k] == 0.0 {
                continue;
            }
            let ic = self.agg[k] as usize;
            let mut d = self.diag[k];
            for a in 0..3 {
                let v = self.c[a][p + k];
                if self.odd[k] >> a & 1 == 1 {
                    // the +a neighbour lies in the next aggregate along a
                    coarse.c[a][pc + ic] += v;
                } else {
                    d += 2.0 * v;
                }
            }
            coarse.diag[ic] += d;
        }
        for (d, &m) in coarse.diag.iter_mut().zip(&coarse.mask) {
            if m == 0.0 {
                *d = 1.0;
            }
        }
    }

    /// `inv` and `sc` from `diag` and `c`, over the lines: the cells off every line are
    /// inactive, and their 0 from [`Level::empty`] is never overwritten.
    fn refresh_inv(&mut self) {
        let p = self.pad;
        let [_, s1, s2] = self.strides();
        let c = &self.c;
        for &(k0, k1) in &self.lines {
            let cells = self.diag[k0..k1].iter().zip(&self.mask[k0..k1]);
            for (iv, (&d, &m)) in self.inv[k0..k1].iter_mut().zip(cells) {
                *iv = if m != 0.0 && d != 0.0 { 1.0 / d } else { 0.0 };
            }
            for (k, (sc, &iv)) in self.sc[k0..k1]
                .iter_mut()
                .zip(&self.inv[k0..k1])
                .enumerate()
            {
                let i = p + k0 + k;
                *sc = [
                    c[0][i - 1] * iv,
                    c[0][i] * iv,
                    c[1][i - s1] * iv,
                    c[1][i] * iv,
                    c[2][i - s2] * iv,
                    c[2][i] * iv,
                ];
            }
        }
    }
}

/// The coarsest level's exact solve: dense Cholesky over its active cells. The compact matrix's
/// sparsity (every face-neighbour pair of active cells) is set once; each factorisation copies the
/// level's current values into it.
#[derive(Debug, Clone)]
struct Coarsest {
    cells: Vec<u32>,
    s: Stencil,
    /// Per compact row and slot: (axis, padded index into the level's `c[axis]`) of the entry.
    src: Vec<[(usize, usize); 6]>,
    chol: DenseCholesky,
    b: Vec<f64>,
    x: Vec<f64>,
}

impl Coarsest {
    fn new(l: &Level) -> Self {
        let cells: Vec<u32> = (0..l.len)
            .filter(|&k| l.mask[k] != 0.0)
            .map(|k| k as u32)
            .collect();
        let mut row = vec![NONE; l.len];
        for (r, &k) in cells.iter().enumerate() {
            row[k as usize] = r as u32;
        }
        let m = cells.len();
        let mut s = Stencil::new(m);
        let mut src = vec![[(0, 0); 6]; m];
        let st = l.strides();
        for (r, &k) in cells.iter().enumerate() {
            let k = k as usize;
            let mut q = 0;
            for a in 0..3 {
                // the +a neighbour (coupling stored at k) and the −a one (stored at k − s_a)
                if k + st[a] < l.len && row[k + st[a]] != NONE {
                    s.nb[r][q] = row[k + st[a]];
                    src[r][q] = (a, l.pad + k);
                    q += 1;
                }
                if k >= st[a] && row[k - st[a]] != NONE {
                    s.nb[r][q] = row[k - st[a]];
                    src[r][q] = (a, l.pad + k - st[a]);
                    q += 1;
                }
            }
        }
        Coarsest {
            cells,
            s,
            src,
            chol: DenseCholesky::default(),
            b: vec![0.0; m],
            x: vec![0.0; m],
        }
    }

    fn factor(&mut self, l: &Level) {
        for (r, &k) in self.cells.iter().enumerate() {
            self.s.diag[r] = l.diag[k as usize];
            for q in 0..6 {
                if self.s.nb[r][q] != NONE {
                    let (a, i) = self.src[r][q];
                    self.s.coef[r][q] = l.c[a][i];
                }
            }
        }
        self.chol.factor(&self.s);
    }
}

/// CG with the box multigrid preconditioner for the pressure matrix of a fixed sparsity.
#[derive(Debug, Clone)]
pub struct BoxPcg {
    levels: Vec<Level>,
    /// Box cell of every compact row of the matrix given to [`BoxPcg::new`].
    cells: Vec<u32>,
    /// The forward couplings of the matrix given to [`BoxPcg::new`]: (compact row, slot, axis)
    /// of each, in row order (a backward coupling is the neighbour's forward one).
    forward: Vec<(u32, u8, u8)>,
    coarsest: std::cell::RefCell<Coarsest>,
    /// Row sums (0 in inactive cells), unpadded.
    row_sums: Vec<f64>,
    /// Per level but the coarsest: coarse right-hand side, coarse correction, fine residual.
    scratch: std::cell::RefCell<Vec<[Vec<f64>; 3]>>,
    /// Padded fine vectors: b, x, r, z, p, q.
    vecs: [Vec<f64>; 6],
}

const SLOT_NONE: u8 = 3;

impl BoxPcg {
    /// The box form of `a` (compact rows over the active cells `cells`, ascending, of a grid of
    /// `dims` cells), or `None` when `a` couples cells that are not face neighbours in the box
    /// (a periodic axis) or is not symmetric.
    pub fn new(a: &Stencil, cells: &[u32], dims: [usize; 3]) -> Option<Self> {
        let mut fine = Level::empty(dims);
        let st = fine.strides();
        let ijk = |c: usize| coords(dims, c);
        let mut slots = vec![[SLOT_NONE; 6]; a.len()];
        for r in 0..a.len() {
            let c = cells[r] as usize;
            let qc = ijk(c);
            for q in 0..6 {
                let j = a.nb[r][q];
                if j == NONE || j as usize == r {
                    continue;
                }
                let cj = cells[j as usize] as usize;
                let qj = ijk(cj);
                let diff: Vec<usize> = (0..3).filter(|&d| qc[d] != qj[d]).collect();
                if diff.len() != 1 {
                    return None;
                }
                let d = diff[0];
                if qj[d] == qc[d] + 1 {
                    // symmetric: the neighbour's backward entry must be this one
                    let back = (0..6).find(|&s| a.nb[j as usize][s] == r as u32)?;
                    if a.coef[j as usize][back].to_bits() != a.coef[r][q].to_bits() {
                        return None;
                    }
                    slots[r][q] = d as u8;
                } else if qc[d] != qj[d] + 1 {
                    return None; // not adjacent: a periodic wrap
                }
                debug_assert!(cj == c + st[d] || c == cj + st[d]);
            }
        }
        for &c in cells {
            fine.mask[c as usize] = 1.0;
        }
        fine.set_lines();
        let mut levels = vec![fine];
        while levels.last().map(|l| l.nactive > 64).unwrap_or(false) && levels.len() < 12 {
            let cur = levels.last_mut().expect("a level");
            let mut coarse = Level::empty(cur.coarse_dims());
            cur.aggregate(&mut coarse);
            if coarse.nactive * 2 > cur.nactive {
                cur.agg.clear();
                break; // coarsening stalls
            }
            levels.push(coarse);
        }
        let scratch = (0..levels.len() - 1)
            .map(|l| [levels[l + 1].vec(), levels[l + 1].vec(), levels[l].vec()])
            .collect();
        let f = &levels[0];
        let coarsest = Coarsest::new(levels.last().expect("a level"));
        let vecs = std::array::from_fn(|_| f.vec());
        let mut s = BoxPcg {
            row_sums: vec![0.0; f.len],
            levels,
            cells: cells.to_vec(),
            forward: (0..a.len())
                .flat_map(|r| (0..6).map(move |q| (r, q)))
                .filter(|&(r, q)| slots[r][q] != SLOT_NONE)
                .map(|(r, q)| (r as u32, q as u8, slots[r][q]))
                .collect(),
            coarsest: std::cell::RefCell::new(coarsest),
            scratch: std::cell::RefCell::new(scratch),
            vecs,
        };
        s.refresh(a);
        Some(s)
    }

    /// New coefficients of the matrix given to [`BoxPcg::new`] (same sparsity): the fine level,
    /// the Galerkin hierarchy and the coarsest factorisation.
    pub fn refresh(&mut self, a: &Stencil) {
        let f = &mut self.levels[0];
        let p = f.pad;
        for (&c, &d) in self.cells.iter().zip(&a.diag) {
            f.diag[c as usize] = d;
        }
        for &(r, q, s) in &self.forward {
            let c = self.cells[r as usize] as usize;
            f.c[s as usize][p + c] = a.coef[r as usize][q as usize];
        }
        for l in 0..self.levels.len() - 1 {
            let (lo, hi) = self.levels.split_at_mut(l + 1);
            lo[l].galerkin(&mut hi[0]);
        }
        for l in &mut self.levels {
            l.refresh_inv();
        }
        let last = self.levels.last().expect("a level");
        self.coarsest.borrow_mut().factor(last);
        // row sums of the fine matrix
        let f = &self.levels[0];
        let st = f.strides();
        // off the lines every cell is inactive: its row sum stays the 0 it was created with
        for k in f.lines.iter().flat_map(|&(k0, k1)| k0..k1) {
            let mut s = f.diag[k];
            for (a, &sa) in st.iter().enumerate() {
                s += f.c[a][p + k] + f.c[a][p + k - sa];
            }
            self.row_sums[k] = s * f.mask[k];
        }
    }

    fn vcycle(&self, l: usize, b: &[f64], x: &mut [f64], scratch: &mut [[Vec<f64>; 3]]) {
        let lv = &self.levels[l];
        let p = lv.pad;
        x.iter_mut().for_each(|v| *v = 0.0);
        if l + 1 == self.levels.len() {
            let mut cs = self.coarsest.borrow_mut();
            if cs.chol.ok {
                let Coarsest {
                    cells,
                    chol,
                    b: cb,
                    x: cx,
                    ..
                } = &mut *cs;
                for (v, &k) in cb.iter_mut().zip(cells.iter()) {
                    *v = b[p + k as usize];
                }
                chol.solve(cb, cx);
                for (&v, &k) in cx.iter().zip(cells.iter()) {
                    x[p + k as usize] = v;
                }
            } else {
                for _ in 0..10 {
                    lv.sweep(b, x, true);
                    lv.sweep(b, x, false);
                }
            }
            return;
        }
        for _ in 0..MG_SWEEPS {
            lv.sweep(b, x, true);
        }
        let ([bc, xc, ax], rest) = scratch
            .split_first_mut()
            .expect("multigrid scratch per level");
        lv.apply(x, ax);
        let pc = self.levels[l + 1].pad;
        bc.iter_mut().for_each(|v| *v = 0.0);
        for &(k0, k1) in &lv.lines {
            let fine = b[p + k0..p + k1].iter().zip(&ax[p + k0..p + k1]);
            for (&ag, (&bk, &ak)) in lv.agg[k0..k1].iter().zip(fine) {
                bc[pc + ag as usize] += bk - ak;
            }
        }
        self.vcycle(l + 1, bc, xc, rest);
        for &(k0, k1) in &lv.lines {
            let coarse = lv.agg[k0..k1].iter().zip(&lv.mask[k0..k1]);
            for (xk, (&ag, &m)) in x[p + k0..p + k1].iter_mut().zip(coarse) {
                *xk += MG_OVER_CORRECTION * xc[pc + ag as usize] * m;
            }
        }
        for _ in 0..MG_SWEEPS {
            lv.sweep(b, x, false);
        }
    }

    /// Solve A x = b (compact vectors over the rows given to [`BoxPcg::new`]; `x` holds the
    /// initial guess), with the stopping rules and residual norm of the compact PCG.
    pub fn solve(
        &mut self,
        b: &[f64],
        x: &mut [f64],
        tol: Tolerance,
    ) -> Result<SolveStats, SolveError> {
        let mut vecs = std::mem::take(&mut self.vecs);
        let res = self.solve_inner(b, x, tol, &mut vecs);
        self.vecs = vecs;
        res
    }

    fn solve_inner(
        &self,
        bc: &[f64],
        xc: &mut [f64],
        tol: Tolerance,
        vecs: &mut [Vec<f64>; 6],
    ) -> Result<SolveStats, SolveError> {
        let name = "PCG-MG";
        let f = &self.levels[0];
        let (n, p) = (f.len, f.pad);
        let [b, x, r, z, pv, q] = vecs;
        for (&c, (&bi, &xi)) in self.cells.iter().zip(bc.iter().zip(xc.iter())) {
            b[p + c as usize] = bi;
            x[p + c as usize] = xi;
        }
        let lines = &f.lines;
        let dot = |u: &[f64], v: &[f64]| -> f64 {
            let mut acc = [0.0f64; 4];
            for &(k0, k1) in lines {
                let (u, v) = (&u[p + k0..p + k1], &v[p + k0..p + k1]);
                let (uc, vc) = (u.chunks_exact(4), v.chunks_exact(4));
                let (ur, vr) = (uc.remainder(), vc.remainder());
                for (a, b) in uc.zip(vc) {
                    for l in 0..4 {
                        acc[l] += a[l] * b[l];
                    }
                }
                for (l, (a, b)) in ur.iter().zip(vr).enumerate() {
                    acc[l] += a * b;
                }
            }
            (acc[0] + acc[1]) + (acc[2] + acc[3])
        };
        f.apply(x, r);
        let xm = x[p..p + n].iter().sum::<f64>() / f.nactive.max(1) as f64;
        let mut nf = 1e-20;
        for &(k0, k1) in lines {
            for k in k0..k1 {
                let axr = self.row_sums[k] * xm;
                nf += (r[p + k] - axr).abs() + (b[p + k] - axr).abs();
                r[p + k] = b[p + k] - r[p + k];
            }
        }
        let sum_abs = |v: &[f64]| {
            lines
                .iter()
                .map(|&(k0, k1)| v[p + k0..p + k1].iter().map(|x| x.abs()).sum::<f64>())
                .sum::<f64>()
        };
        let mut sa = sum_abs(r);
        let mut res = sa / nf;
        let mut history = vec![res];
        let r0 = res;
        let done = |res: f64, sa: f64| tol.met(res, sa, r0);
        let gather = |x: &[f64], xc: &mut [f64]| {
            for (&c, xo) in self.cells.iter().zip(xc.iter_mut()) {
                *xo = x[p + c as usize];
            }
        };
        if done(res, sa) {
            gather(x, xc);
            return Ok(SolveStats {
                iterations: 0,
                initial_residual: r0,
                final_residual: res,
                history,
            });
        }
        let mut scratch = self.scratch.borrow_mut();
        let mut rho_old = 1.0;
        for it in 1..=tol.max_iter {
            self.vcycle(0, r, z, &mut scratch);
            let rho = dot(r, z);
            if it == 1 {
                pv.copy_from_slice(z);
            } else {
                let beta = rho / rho_old;
                for &(k0, k1) in lines {
                    let (a, b) = (p + k0, p + k1);
                    for (pk, &zk) in pv[a..b].iter_mut().zip(&z[a..b]) {
                        *pk = zk + beta * *pk;
                    }
                }
            }
            f.apply(pv, q);
            let pq = dot(pv, q);
            if pq == 0.0 || !pq.is_finite() {
                gather(x, xc);
                return Err(fail(name, it, tol.tol, history));
            }
            let alpha = rho / pq;
            let mut acc = [0.0f64; 4];
            for &(k0, k1) in lines {
                let (a, b) = (p + k0, p + k1);
                let xr = x[a..b].iter_mut().zip(r[a..b].iter_mut());
                let pq = pv[a..b].iter().zip(&q[a..b]);
                for (j, ((xk, rk), (&pk, &qk))) in xr.zip(pq).enumerate() {
                    *xk += alpha * pk;
                    *rk -= alpha * qk;
                    acc[(a + j) & 3] += rk.abs();
                }
            }
            sa = (acc[0] + acc[1]) + (acc[2] + acc[3]);
            rho_old = rho;
            res = sa / nf;
            history.push(res);
            if !res.is_finite() {
                gather(x, xc);
                return Err(fail(name, it, tol.tol, history));
            }
            if done(res, sa) {
                gather(x, xc);
                return Ok(SolveStats {
                    iterations: it,
                    initial_residual: r0,
                    final_residual: res,
                    history,
                });
            }
        }
        gather(x, xc);
        Err(fail(name, tol.max_iter, tol.tol, history))
    }

    /// Number of multigrid levels.
    pub fn n_levels(&self) -> usize {
        self.levels.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linsolve::{pcg_with, Multigrid, Precond};

    const DIMS: [usize; 3] = [12, 7, 5];

    /// A duct-and-pipe pattern: every cell for i < 8, only the 3 × 3 centre cells beyond.
    fn active(q: [usize; 3]) -> bool {
        q[0] < 8 || ((2..5).contains(&q[1]) && (1..4).contains(&q[2]))
    }

    /// The compact form the fluid solver builds: rows over the active cells (ascending), face
    /// couplings −w (w varying over [0.2, 5.2]), an outlet-like anchor on the last x column.
    fn matrix(seed: u64) -> (Stencil, Vec<u32>, Vec<[u32; 3]>) {
        let [nx, ny, nz] = DIMS;
        let ijk = |c: usize| [c % nx, (c / nx) % ny, c / (nx * ny)];
        let cells: Vec<u32> = (0..nx * ny * nz)
            .filter(|&c| active(ijk(c)))
            .map(|c| c as u32)
            .collect();
        let mut row = vec![NONE; nx * ny * nz];
        for (r, &c) in cells.iter().enumerate() {
            row[c as usize] = r as u32;
        }
        // symmetric face weight of the face between c and c + s_a
        let w = |c: usize, a: usize| {
            let h = (c as u64 * 3 + a as u64 + seed)
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            0.2 + 5.0 * ((h >> 11) as f64 / (1u64 << 53) as f64)
        };
        let st = [1, nx, nx * ny];
        let mut a = Stencil::new(cells.len());
        for (r, &c) in cells.iter().enumerate() {
            let c = c as usize;
            let q = ijk(c);
            let mut ns = 0;
            let mut d = if q[0] + 1 == nx { 2.0 * w(c, 0) } else { 0.0 };
            for ax in 0..3 {
                let lims = [q[ax] > 0, q[ax] + 1 < DIMS[ax]];
                for (side, ok) in lims.into_iter().enumerate() {
                    if !ok {
                        continue;
                    }
                    let (cn, face) = if side == 0 {
                        (c - st[ax], c - st[ax])
                    } else {
                        (c + st[ax], c)
                    };
                    if row[cn] == NONE {
                        continue;
                    }
                    let v = w(face, ax);
                    a.nb[r][ns] = row[cn];
                    a.coef[r][ns] = -v;
                    d += v;
                    ns += 1;
                }
            }
            a.diag[r] = d;
        }
        a.finalize();
        let coords = cells
            .iter()
            .map(|&c| {
                let q = ijk(c as usize);
                [q[0] as u32, q[1] as u32, q[2] as u32]
            })
            .collect();
        (a, cells, coords)
    }

    fn rhs(n: usize) -> Vec<f64> {
        (0..n).map(|i| ((i * 7) % 13) as f64 - 6.0).collect()
    }

    fn tol(t: f64) -> Tolerance {
        Tolerance {
            tol: t,
            rel_tol: 0.0,
            max_iter: 200,
            abs_sum_tol: None,
        }
    }

    #[test]
    fn box_pcg_matches_the_compact_multigrid_pcg_on_a_duct_and_pipe_with_variable_coefficients() {
        let (a, cells, coords) = matrix(1);
        let b = rhs(a.len());
        let mg = Multigrid::new(&a, &coords, DIMS);
        let mut xc = vec![0.0; a.len()];
        let sc = pcg_with(&a, &b, &mut xc, tol(1e-13), Precond::Multigrid(&mg)).unwrap();
        let mut bp = BoxPcg::new(&a, &cells, DIMS).expect("face couplings only");
        assert!(bp.n_levels() >= 2);
        let mut xb = vec![0.0; a.len()];
        let sb = bp.solve(&b, &mut xb, tol(1e-13)).unwrap();
        // the same preconditioner up to round-off: the same iterations, the same residual path
        assert!(
            sb.iterations.abs_diff(sc.iterations) <= 1,
            "box {} vs compact {} iterations",
            sb.iterations,
            sc.iterations
        );
        assert!((sb.initial_residual - sc.initial_residual).abs() <= 1e-12 * sc.initial_residual);
        let scale = xc.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let err = xc
            .iter()
            .zip(&xb)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        assert!(
            err <= 1e-10 * scale,
            "max |x_box − x_compact| = {err:e} (scale {scale:e})"
        );
        // and it solves the system: A x = b to the tolerance
        let mut ax = vec![0.0; a.len()];
        a.apply(&xb, &mut ax);
        let res: f64 = ax.iter().zip(&b).map(|(p, q)| (p - q).abs()).sum();
        let bsum: f64 = b.iter().map(|v| v.abs()).sum();
        assert!(res <= 1e-10 * bsum, "Σ|Ax − b| = {res:e}");
    }

    #[test]
    fn refreshed_box_hierarchy_solves_bitwise_as_a_new_one() {
        let (a1, cells, _) = matrix(1);
        let (a2, _, _) = matrix(9);
        let b = rhs(a1.len());
        let mut refreshed = BoxPcg::new(&a1, &cells, DIMS).unwrap();
        refreshed.refresh(&a2);
        let mut fresh = BoxPcg::new(&a2, &cells, DIMS).unwrap();
        let (mut x1, mut x2) = (vec![0.0; b.len()], vec![0.0; b.len()]);
        let s1 = refreshed.solve(&b, &mut x1, tol(1e-12)).unwrap();
        let s2 = fresh.solve(&b, &mut x2, tol(1e-12)).unwrap();
        assert_eq!(s1.iterations, s2.iterations);
        assert!(x1.iter().zip(&x2).all(|(p, q)| p.to_bits() == q.to_bits()));
    }

    #[test]
    fn box_form_is_refused_for_periodic_or_asymmetric_couplings() {
        // a coupling between cells that are not face neighbours, as a periodic wrap makes: the
        // two ends (i = 0 and i = 7) of the first x-line
        let (mut a, cells, _) = matrix(1);
        let (first, last) = (0usize, 7usize);
        assert_eq!((cells[first], cells[last]), (0, 7));
        let free = |a: &Stencil, r: usize| (0..6).find(|&q| a.nb[r][q] == r as u32).unwrap();
        let (qf, ql) = (free(&a, first), free(&a, last));
        a.nb[first][qf] = last as u32;
        a.coef[first][qf] = -1.0;
        a.nb[last][ql] = first as u32;
        a.coef[last][ql] = -1.0;
        assert!(BoxPcg::new(&a, &cells, DIMS).is_none());
        // an asymmetric entry
        let (mut a, cells, _) = matrix(1);
        a.coef[0][0] *= 1.5;
        assert!(BoxPcg::new(&a, &cells, DIMS).is_none());
    }

    #[test]
    fn box_pcg_reports_non_convergence_with_its_history() {
        let (a, cells, _) = matrix(1);
        let b = rhs(a.len());
        let mut bp = BoxPcg::new(&a, &cells, DIMS).unwrap();
        let mut x = vec![0.0; a.len()];
        let t = Tolerance {
            tol: 1e-300,
            rel_tol: 0.0,
            max_iter: 3,
            abs_sum_tol: None,
        };
        let e = bp.solve(&b, &mut x, t).unwrap_err();
        assert_eq!(e.iterations, 3);
        assert_eq!(e.history.len(), 4);
        assert!(e.history[3] < e.history[0]);
    }
}
