//! Axis-split backward-Euler smoothing: per step, (1 − Δτ L_x)⁻¹, then y, then z, each an exact
//! solve of the per-axis finite-volume system on every grid-line segment
//!
//!   (V_f,i/Δτ) q_i − k_{i−1}(q_{i−1} − q_i) − k_i(q_{i+1} − q_i) = (V_f,i/Δτ) q_i^old,
//!
//! where a segment is a maximal run of fluid cells linked by faces with K > 0 (a closed face or a
//! cell without fluid ends it; on a periodic axis a run may wrap around). Open segments: Thomas
//! algorithm, factorised once. Fully open periodic lines (cyclic): one node (the one with the
//! largest fluid volume) is eliminated through its Schur complement — y = T⁻¹f on the remaining
//! chain, q₀ = (f₀ + k_first y₁ + k_last y_last)/σ, q = y + z q₀ with z = T⁻¹(k_first e₁ + k_last e_last)
//! and σ = s₀ + k_first u₁ + k_last u_last, u = T⁻¹s (= 1 − z, computed without cancellation).
//! Every precomputed coefficient is positive and every solve is sums and products of them, so a
//! non-negative field stays non-negative exactly, and each line keeps Σ V_f q to round-off.

use jamflow_fluid::grid::Grid;

use super::NONE;

#[derive(Debug, Clone, Copy)]
struct Entry {
    cell: u32,
    /// s_i / w_i (s = V_f/Δτ; w the Thomas pivot).
    a: f64,
    /// k_{i−1} / w_i (0 for the first).
    b: f64,
    /// k_i / w_i (0 for the last).
    e: f64,
    /// Cyclic lines: response of the chain to the eliminated head node (0 otherwise).
    z: f64,
}

#[derive(Debug, Clone, Copy)]
struct Seg {
    start: u32,
    end: u32,
    /// Index into `heads` for a cyclic line, NONE for an open segment.
    head: u32,
}

#[derive(Debug, Clone, Copy)]
struct Head {
    cell: u32,
    scale: f64,
    k_first: f64,
    k_last: f64,
    inv_denom: f64,
}

#[derive(Debug, Clone, Default)]
struct AxisOp {
    entries: Vec<Entry>,
    segs: Vec<Seg>,
    heads: Vec<Head>,
}

#[derive(Debug, Clone)]
pub(crate) struct SplitOp {
    axes: [AxisOp; 3],
}

/// Thomas pivots and coefficients of a chain with scales s (diagonal part s_i + links) and links k
/// (k[i] between i and i+1), plus extra diagonal terms `extra` (links to an eliminated node).
fn factor(s: &[f64], k: &[f64], extra: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let m = s.len();
    let mut w = vec![0.0; m];
    let mut e = vec![0.0; m];
    for i in 0..m {
        let kl = if i > 0 { k[i - 1] } else { 0.0 };
        let kr = if i + 1 < m { k[i] } else { 0.0 };
        let d = s[i] + kl + kr + extra[i];
        w[i] = if i > 0 { d - kl * e[i - 1] } else { d };
        e[i] = kr / w[i];
    }
    (w, e)
}

/// Solve the chain system for a raw right-hand side.
fn solve_raw(k: &[f64], w: &[f64], e: &[f64], f: &[f64]) -> Vec<f64> {
    let m = f.len();
    let mut g = vec![0.0; m];
    for i in 0..m {
        let prev = if i > 0 { k[i - 1] * g[i - 1] } else { 0.0 };
        g[i] = (f[i] + prev) / w[i];
    }
    for i in (0..m.saturating_sub(1)).rev() {
        g[i] += e[i] * g[i + 1];
    }
    g
}

impl AxisOp {
    fn push_chain(&mut self, cells: &[usize], s: &[f64], k: &[f64], extra: &[f64], z: &[f64]) {
        let (w, e) = factor(s, k, extra);
        for i in 0..cells.len() {
            let b = if i > 0 { k[i - 1] / w[i] } else { 0.0 };
            self.entries.push(Entry {
                cell: cells[i] as u32,
                a: s[i] / w[i],
                b,
                e: e[i],
                z: z[i],
            });
        }
    }

    fn open_segment(&mut self, cells: &[usize], links: &[f64], vol: &[f64], dtau: f64) {
        if cells.len() < 2 {
            return;
        }
        let s: Vec<f64> = cells.iter().map(|&c| vol[c] / dtau).collect();
        let start = self.entries.len() as u32;
        let zero = vec![0.0; cells.len()];
        self.push_chain(cells, &s, links, &zero, &zero);
        self.segs.push(Seg {
            start,
            end: self.entries.len() as u32,
            head: NONE,
        });
    }

    /// `cells` around a periodic line, `links[i]` between cells i and i+1 (mod n), all > 0.
    fn cyclic_segment(&mut self, cells: &[usize], links: &[f64], vol: &[f64], dtau: f64) {
        let n = cells.len();
        let mut h = 0;
        for i in 1..n {
            if vol[cells[i]] > vol[cells[h]] {
                h = i;
            }
        }
        let r: Vec<usize> = (0..n).map(|t| cells[(h + t) % n]).collect();
        let m: Vec<f64> = (0..n).map(|t| links[(h + t) % n]).collect();
        let s: Vec<f64> = r.iter().map(|&c| vol[c] / dtau).collect();
        let chain = &r[1..];
        let sc = &s[1..];
        let kc = &m[1..n - 1];
        let mut extra = vec![0.0; n - 1];
        extra[0] += m[0];
        extra[n - 2] += m[n - 1];
        let (w, e) = factor(sc, kc, &extra);
        let z = solve_raw(kc, &w, &e, &extra);
        let u = solve_raw(kc, &w, &e, sc);
        let denom = s[0] + m[0] * u[0] + m[n - 1] * u[n - 2];
        self.heads.push(Head {
            cell: r[0] as u32,
            scale: s[0],
            k_first: m[0],
            k_last: m[n - 1],
            inv_denom: 1.0 / denom,
        });
        let start = self.entries.len() as u32;
        self.push_chain(chain, sc, kc, &extra, &z);
        self.segs.push(Seg {
            start,
            end: self.entries.len() as u32,
            head: (self.heads.len() - 1) as u32,
        });
    }

    #[inline]
    fn solve(&self, seg: &Seg, q: &mut [f64]) {
        let ch = &self.entries[seg.start as usize..seg.end as usize];
        let mut prev = 0.0;
        for en in ch {
            let c = en.cell as usize;
            let g = en.a * q[c] + en.b * prev;
            q[c] = g;
            prev = g;
        }
        let mut next = 0.0;
        for en in ch.iter().rev() {
            let c = en.cell as usize;
            let v = q[c] + en.e * next;
            q[c] = v;
            next = v;
        }
        if seg.head != NONE {
            let hd = &self.heads[seg.head as usize];
            let first = ch[0].cell as usize;
            let last = ch[ch.len() - 1].cell as usize;
            let hc = hd.cell as usize;
            let q0 =
                (hd.scale * q[hc] + hd.k_first * q[first] + hd.k_last * q[last]) * hd.inv_denom;
            q[hc] = q0;
            for en in ch {
                q[en.cell as usize] += en.z * q0;
            }
        }
    }
}

impl SplitOp {
    pub(crate) fn new(grid: &Grid, vol: &[f64], k: &[Vec<f64>; 3], dtau: f64) -> Self {
        let axes = std::array::from_fn(|a| {
            let mut op = AxisOp::default();
            let n = grid.n[a];
            let (b, c) = ((a + 1) % 3, (a + 2) % 3);
            // Lines ordered by the flat index of their first cell (deterministic).
            let mut starts: Vec<[usize; 3]> = Vec::new();
            for jc in 0..grid.n[c] {
                for jb in 0..grid.n[b] {
                    let mut idx = [0usize; 3];
                    idx[b] = jb;
                    idx[c] = jc;
                    starts.push(idx);
                }
            }
            starts.sort_by_key(|idx| grid.cell(idx[0], idx[1], idx[2]));
            let mut line = vec![0usize; n];
            let mut link = vec![0.0; n];
            let mut cells = Vec::with_capacity(n);
            let mut links = Vec::with_capacity(n);
            for base in starts {
                for i in 0..n {
                    let mut idx = base;
                    idx[a] = i;
                    line[i] = grid.cell(idx[0], idx[1], idx[2]);
                    let mut fi = base;
                    fi[a] = if i + 1 < n {
                        i + 1
                    } else if grid.periodic[a] {
                        0
                    } else {
                        n
                    };
                    link[i] = k[a][grid.face(a, fi)];
                }
                if n >= 2 && grid.periodic[a] && link.iter().all(|&l| l > 0.0) {
                    op.cyclic_segment(&line, &link, vol, dtau);
                    continue;
                }
                let Some(brk) = link.iter().position(|&l| l <= 0.0) else {
                    continue;
                };
                cells.clear();
                links.clear();
                for t in 0..n {
                    let i = (brk + 1 + t) % n;
                    cells.push(line[i]);
                    if link[i] > 0.0 && t + 1 < n {
                        links.push(link[i]);
                    } else {
                        op.open_segment(&cells, &links, vol, dtau);
                        cells.clear();
                        links.clear();
                    }
                }
            }
            op
        });
        SplitOp { axes }
    }

    pub(crate) fn smooth_many(&self, fields: &mut [&mut [f64]], steps: usize) {
        let nf = fields.len();
        if nf == 0 {
            return;
        }
        if nf == 1 {
            for _ in 0..steps {
                for ax in &self.axes {
                    for seg in &ax.segs {
                        ax.solve(seg, fields[0]);
                    }
                }
            }
            return;
        }
        // Interleave the fields (cell-major, field-minor) in groups of up to 8: every line solve
        // then runs the same recurrence on the group's fields held side by side as one
        // `[f64; N]` row per cell, with N fixed at compile time, so each cell's update unrolls
        // into whole-row vector operations and the chains' latencies overlap. Fields are
        // independent and per field the arithmetic is exactly that of `solve`, so the result is
        // bitwise the same as smoothing the fields one at a time, whatever the grouping. (The
        // coupler's sets, 3 and 7 fields, are one group each.)
        for group in fields.chunks_mut(8) {
            match group.len() {
                1 => self.smooth_fixed::<1>(group, steps),
                2 => self.smooth_fixed::<2>(group, steps),
                3 => self.smooth_fixed::<3>(group, steps),
                4 => self.smooth_fixed::<4>(group, steps),
                5 => self.smooth_fixed::<5>(group, steps),
                6 => self.smooth_fixed::<6>(group, steps),
                7 => self.smooth_fixed::<7>(group, steps),
                _ => self.smooth_fixed::<8>(group, steps),
            }
        }
    }

    /// [`SplitOp::smooth_many`] of one group of exactly `N` fields.
    fn smooth_fixed<const N: usize>(&self, fields: &mut [&mut [f64]], steps: usize) {
        debug_assert_eq!(fields.len(), N);
        let nc = fields[0].len();
        let mut buf: Vec<[f64; N]> = vec![[0.0; N]; nc];
        for (f, q) in fields.iter().enumerate() {
            for (row, &v) in buf.iter_mut().zip(q.iter()) {
                row[f] = v;
            }
        }
        for _ in 0..steps {
            for ax in &self.axes {
                // two segments at a time: their recurrences are independent chains (the
                // segments of one axis share no cell), so interleaving them hides the latency of
                // each chain's multiply–add without changing any operation
                let pairs = ax.segs.chunks_exact(2);
                let rest = pairs.remainder();
                for pair in pairs {
                    ax.solve_fixed2(&pair[0], &pair[1], &mut buf);
                }
                for seg in rest {
                    ax.solve_fixed(seg, &mut buf);
                }
            }
        }
        for (f, q) in fields.iter_mut().enumerate() {
            for (v, row) in q.iter_mut().zip(&buf) {
                *v = row[f];
            }
        }
    }
}

/// One cell of the forward (Thomas elimination) sweep on `N` interleaved fields.
#[inline(always)]
fn fwd<const N: usize>(en: &Entry, buf: &mut [[f64; N]], carry: &mut [f64; N]) {
    let row = &mut buf[en.cell as usize];
    for f in 0..N {
        let g = en.a * row[f] + en.b * carry[f];
        row[f] = g;
        carry[f] = g;
    }
}

/// One cell of the backward (substitution) sweep on `N` interleaved fields.
#[inline(always)]
fn bwd<const N: usize>(en: &Entry, buf: &mut [[f64; N]], carry: &mut [f64; N]) {
    let row = &mut buf[en.cell as usize];
    for f in 0..N {
        let v = row[f] + en.e * carry[f];
        row[f] = v;
        carry[f] = v;
    }
}

impl AxisOp {
    /// [`AxisOp::solve`] on `N` interleaved fields: rows are `[f64; N]`, the same arithmetic per field.
    #[inline]
    fn solve_fixed<const N: usize>(&self, seg: &Seg, buf: &mut [[f64; N]]) {
        let ch = &self.entries[seg.start as usize..seg.end as usize];
        let mut carry = [0.0; N];
        for en in ch {
            fwd(en, buf, &mut carry);
        }
        let mut carry = [0.0; N];
        for en in ch.iter().rev() {
            bwd(en, buf, &mut carry);
        }
        self.head_fixed(seg, buf);
    }

    /// [`AxisOp::solve_fixed`] of two segments (no shared cell) with their sweeps interleaved:
    /// each segment sees exactly the operations, in the order, of `solve_fixed`.
    #[inline]
    fn solve_fixed2<const N: usize>(&self, sa: &Seg, sb: &Seg, buf: &mut [[f64; N]]) {
        let ca = &self.entries[sa.start as usize..sa.end as usize];
        let cb = &self.entries[sb.start as usize..sb.end as usize];
        let m = ca.len().min(cb.len());
        let (mut pa, mut pb) = ([0.0; N], [0.0; N]);
        for (ea, eb) in ca[..m].iter().zip(&cb[..m]) {
            fwd(ea, buf, &mut pa);
            fwd(eb, buf, &mut pb);
        }
        for en in &ca[m..] {
            fwd(en, buf, &mut pa);
        }
        for en in &cb[m..] {
            fwd(en, buf, &mut pb);
        }
        let (mut pa, mut pb) = ([0.0; N], [0.0; N]);
        for (ea, eb) in ca.iter().rev().zip(cb.iter().rev()) {
            bwd(ea, buf, &mut pa);
            bwd(eb, buf, &mut pb);
        }
        for en in ca[..ca.len() - m].iter().rev() {
            bwd(en, buf, &mut pa);
        }
        for en in cb[..cb.len() - m].iter().rev() {
            bwd(en, buf, &mut pb);
        }
        self.head_fixed(sa, buf);
        self.head_fixed(sb, buf);
    }

    /// The head node of a cyclic segment and its correction of the chain (nothing for an open
    /// segment).
    #[inline]
    fn head_fixed<const N: usize>(&self, seg: &Seg, buf: &mut [[f64; N]]) {
        let ch = &self.entries[seg.start as usize..seg.end as usize];
        if seg.head != NONE {
            let hd = &self.heads[seg.head as usize];
            let first = buf[ch[0].cell as usize];
            let last = buf[ch[ch.len() - 1].cell as usize];
            let hc = hd.cell as usize;
            let mut q0 = [0.0; N];
            for f in 0..N {
                q0[f] = (hd.scale * buf[hc][f] + hd.k_first * first[f] + hd.k_last * last[f])
                    * hd.inv_denom;
            }
            buf[hc] = q0;
            for en in ch {
                let row = &mut buf[en.cell as usize];
                for f in 0..N {
                    row[f] += en.z * q0[f];
                }
            }
        }
    }
}
