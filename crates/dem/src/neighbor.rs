//! Neighbour search: uniform cell bins and a Verlet skin (half list, j > i), rebuilt when any
//! particle has moved more than half the skin since the last build (LAMMPS `neigh_modify check yes`).
//!
//! Each list entry carries the periodic image of `j` (a code into [`SHIFTS`]) and the pair's
//! tangential history, which survives rebuilds (transferred by pair identity) and is cleared when
//! a contact opens, as LAMMPS's `fix neigh/history` does.

use jamflow_core::vec3::V3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Default Verlet skin in units of the smallest particle diameter, for a case without
/// `contact.skin` (and the anchor systems of `jamflow bench dem`). 0.05 since the cell-pair build:
/// against 0.1 the dense `cases/dem_bed.toml` runs ≈ 14 % faster and the φ = 0.6 anchor gas ≈ 7 %
/// (12 % fewer instructions), the φ = 0.3 gas within the noise (1.5 % fewer instructions), with
/// fewer list entries (φ = 0.6: 967 → 856 B per particle); docs/performance.md. A particle must
/// not cross the skin in one step: at 0.05 d and 1 mm grains with Δt = 2 µs, 25 m/s.
pub const DEFAULT_SKIN_OVER_DMIN: f64 = 0.05;

/// Periodic box description used by the search.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct BoxDims {
    pub lo: V3,
    pub hi: V3,
    pub periodic: [bool; 3],
}

impl BoxDims {
    pub fn len(&self) -> V3 {
        [
            self.hi[0] - self.lo[0],
            self.hi[1] - self.lo[1],
            self.hi[2] - self.lo[2],
        ]
    }
}

/// Half neighbour list in CSR form with per-entry history and per-pair force buffers.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct NeighborList {
    /// Row offsets, length n + 1.
    pub offs: Vec<u32>,
    /// Particle i of each entry (rows are contiguous: a flat pair list).
    pub i: Vec<u32>,
    /// Neighbour index j (> i) of each entry.
    pub j: Vec<u32>,
    /// Image code of j (index into the shift table of this list).
    pub code: Vec<u8>,
    /// Tangential history of each entry (zero unless touching).
    pub shear: Vec<V3>,
    /// Incoming entries of each particle (entries whose j is this particle), CSR.
    pub in_offs: Vec<u32>,
    pub in_k: Vec<u32>,
    /// j of each incoming entry (parallel to `in_k`).
    pub in_j: Vec<u32>,
    /// Shift vectors added to x_i − x_j for each image code.
    pub shifts: Vec<V3>,
}

/// Image code for shift multipliers (sx, sy, sz) ∈ {−1, 0, 1}³.
#[inline]
fn code_of(s: [i32; 3]) -> u8 {
    ((s[0] + 1) * 9 + (s[1] + 1) * 3 + (s[2] + 1)) as u8
}

/// Shift table for a box: shift[code] = −(sx Lx, sy Ly, sz Lz)... stored so that
/// del = x_i − x_j + shift gives the minimum image.
pub fn shift_table(b: &BoxDims) -> Vec<V3> {
    let l = b.len();
    let mut t = vec![[0.0; 3]; 27];
    for sx in -1..=1 {
        for sy in -1..=1 {
            for sz in -1..=1 {
                t[code_of([sx, sy, sz]) as usize] =
                    [sx as f64 * l[0], sy as f64 * l[1], sz as f64 * l[2]];
            }
        }
    }
    t
}

/// Code of the zero shift.
pub const ZERO_CODE: u8 = 13;

/// Inputs of a rebuild.
pub struct BuildInput<'a> {
    pub x: &'a [V3],
    pub radius: &'a [f64],
    /// true for particles that never move (fixed or held): pairs of two such are skipped.
    pub immobile: &'a [bool],
    /// true for particles outside the contact problem (parked at a queued re-entry): no entry.
    pub absent: &'a [bool],
    pub bx: &'a BoxDims,
    pub skin: f64,
    /// Axes through which contacts between a moving and an immobile particle are not taken
    /// (SPEC §4 [D]: never through the periodic x boundary).
    pub no_immobile_wrap: [bool; 3],
    /// Axes through which no contact at all is taken (queued re-entry, SPEC §4 [D] option).
    pub no_wrap: [bool; 3],
    pub threads: usize,
}

/// The cell grid of a build: cells at least `2 r_max + skin` wide, so every pair that can touch
/// before the next build lies in the same or in adjacent cells.
struct BinGrid {
    nc: [usize; 3],
    cs: [f64; 3],
    lo: V3,
}

impl BinGrid {
    fn new(inp: &BuildInput) -> Self {
        let n = inp.x.len();
        let l = inp.bx.len();
        let rmax = inp.radius.iter().cloned().fold(0.0, f64::max);
        let cut = 2.0 * rmax + inp.skin;
        let mut nc = [1usize; 3];
        let mut cs = [0.0; 3];
        for a in 0..3 {
            nc[a] = ((l[a] / cut).floor() as usize).clamp(1, 1 << 20);
            cs[a] = l[a] / nc[a] as f64;
        }
        // keep the number of bins proportional to the number of particles (large empty boxes)
        let limit = (2 * n).max(64) as f64;
        let total = nc[0] as f64 * nc[1] as f64 * nc[2] as f64;
        if total > limit {
            let grow = (total / limit).cbrt();
            for a in 0..3 {
                nc[a] = ((nc[a] as f64 / grow).floor() as usize).max(1);
                cs[a] = l[a] / nc[a] as f64;
            }
        }
        BinGrid {
            nc,
            cs,
            lo: inp.bx.lo,
        }
    }

    fn count(&self) -> usize {
        self.nc[0] * self.nc[1] * self.nc[2]
    }

    fn cell_of(&self, p: &V3) -> usize {
        let mut c = [0usize; 3];
        for a in 0..3 {
            let t = ((p[a] - self.lo[a]) / self.cs[a]).floor();
            let t = if t < 0.0 { 0 } else { t as usize };
            c[a] = t.min(self.nc[a] - 1);
        }
        (c[0] * self.nc[1] + c[1]) * self.nc[2] + c[2]
    }

    /// Per axis and cell coordinate, the coordinates of the adjacent cells (itself included),
    /// each once: wrapped on periodic axes, cut off at the others; sorted.
    fn adjacent(&self, periodic: [bool; 3]) -> [Vec<Vec<usize>>; 3] {
        std::array::from_fn(|a| {
            let m = self.nc[a] as i64;
            (0..m)
                .map(|t| {
                    let mut v: Vec<usize> = Vec::with_capacity(3);
                    for d in -1..=1 {
                        let u = if periodic[a] {
                            (t + d).rem_euclid(m)
                        } else if (0..m).contains(&(t + d)) {
                            t + d
                        } else {
                            continue;
                        };
                        if !v.contains(&(u as usize)) {
                            v.push(u as usize);
                        }
                    }
                    v.sort_unstable();
                    v
                })
                .collect()
        })
    }
}

/// Sorted cell coordinates as inclusive runs of consecutive values.
fn runs(v: &[usize]) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::with_capacity(2);
    for &t in v {
        match out.last_mut() {
            Some(r) if r.1 + 1 == t => r.1 = t,
            _ => out.push((t, t)),
        }
    }
    out
}

/// One group of particles (the moving ones, or the immobile ones) sorted by cell, in index
/// order within a cell, with position and radius side by side.
struct Bins {
    /// Cell c holds slots `start[c]..start[c + 1]`.
    start: Vec<u32>,
    /// Particle index of each slot.
    pid: Vec<u32>,
    /// (x, y, z, radius) of each slot.
    pos: Vec<[f64; 4]>,
}

impl Bins {
    /// The particles `i` with `take(i)`, `cells[i]` their cells.
    fn new(inp: &BuildInput, cells: &[u32], ncell: usize, take: impl Fn(usize) -> bool) -> Self {
        let mut start = vec![0u32; ncell + 1];
        for (i, &c) in cells.iter().enumerate() {
            if take(i) {
                start[c as usize + 1] += 1;
            }
        }
        for c in 0..ncell {
            start[c + 1] += start[c];
        }
        let mut fill = start[..ncell].to_vec();
        let total = start[ncell] as usize;
        let mut pid = vec![0u32; total];
        let mut pos = vec![[0.0; 4]; total];
        for (i, &c) in cells.iter().enumerate() {
            if !take(i) {
                continue;
            }
            let s = fill[c as usize] as usize;
            fill[c as usize] += 1;
            pid[s] = i as u32;
            let x = inp.x[i];
            pos[s] = [x[0], x[1], x[2], inp.radius[i]];
        }
        Bins { start, pid, pos }
    }

    /// Slots of the cells `c0..=c1`.
    #[inline(always)]
    fn slots(&self, c0: usize, c1: usize) -> (u32, u32) {
        (self.start[c0], self.start[c1 + 1])
    }
}

/// A found pair: row i < j, the image code of j.
#[derive(Clone, Copy)]
struct Found {
    i: u32,
    j: u32,
    code: u8,
}

/// The distance test of candidate pairs. The test itself is order-free: with d = x_k − x_m, the
/// minimum-image |d| and so the squared distance are bitwise those of x_m − x_k (IEEE negation
/// is exact and rounding symmetric). Only a pair that passes is redone in the order of the
/// list's row (del = x_i − x_j, i the smaller particle index) for its image code. `PER`: the
/// periodic axes as bits (one compiled search per pattern, no per-axis test in the loop).
struct PairTest<const PER: u8> {
    l: V3,
    half: V3,
    skin: f64,
    no_immobile_wrap: [bool; 3],
    no_wrap: [bool; 3],
}

impl<const PER: u8> PairTest<PER> {
    /// Slot `k` of `bk` against slots `ms` of `bm`; `IMM`: the `bm` particles are immobile (for
    /// the no-wrap rule).
    #[inline(always)]
    fn test<const IMM: bool>(
        &self,
        (bk, k): (&Bins, usize),
        (bm, ms): (&Bins, std::ops::Range<usize>),
        out: &mut Vec<Found>,
    ) {
        let pk = bk.pos[k];
        for (m, pm) in ms.clone().zip(&bm.pos[ms]) {
            let mut rsq = 0.0;
            for a in 0..3 {
                let mut d = pk[a] - pm[a];
                if PER & (1 << a) != 0 {
                    if d > self.half[a] {
                        d -= self.l[a];
                    } else if d < -self.half[a] {
                        d += self.l[a];
                    }
                }
                rsq += d * d;
            }
            let rc = pk[3] + pm[3] + self.skin;
            if rsq < rc * rc {
                self.found::<IMM>((bk, k), (bm, m), out);
            }
        }
    }

    /// A pair within range: its row, image code and the no-wrap rules, as the reference search.
    #[cold]
    #[inline(never)]
    fn found<const IMM: bool>(
        &self,
        (bk, k): (&Bins, usize),
        (bm, m): (&Bins, usize),
        out: &mut Vec<Found>,
    ) {
        let (a, b) = (bk.pid[k], bm.pid[m]);
        let (i, j, pi, pj) = if a < b {
            (a, b, &bk.pos[k], &bm.pos[m])
        } else {
            (b, a, &bm.pos[m], &bk.pos[k])
        };
        let mut s = [0i32; 3];
        for ax in 0..3 {
            let del = pi[ax] - pj[ax];
            if PER & (1 << ax) != 0 {
                if del > self.half[ax] {
                    s[ax] = -1;
                } else if del < -self.half[ax] {
                    s[ax] = 1;
                }
            }
        }
        if (0..3).any(|ax| s[ax] != 0 && (self.no_wrap[ax] || (IMM && self.no_immobile_wrap[ax]))) {
            return;
        }
        out.push(Found {
            i,
            j,
            code: code_of(s),
        });
    }
}

/// The cell grid and the two particle groups of a build.
struct Search<'a> {
    nc: [usize; 3],
    /// Adjacent x and y coordinates per coordinate.
    adj: [Vec<Vec<usize>>; 3],
    /// Adjacent z coordinates per coordinate as runs: all of them, and those ≥ the coordinate.
    zall: Vec<Vec<(usize, usize)>>,
    zfwd: Vec<Vec<(usize, usize)>>,
    mov: &'a Bins,
    imm: &'a Bins,
}

impl Search<'_> {
    /// The pairs of the moving particles of cells `cells`. Each moving–moving pair is found
    /// once, from the cell with the smaller index (the same cell: from the particle in the
    /// earlier slot); each moving–immobile pair once, from the moving particle.
    fn cells<const PER: u8>(
        &self,
        pt: &PairTest<PER>,
        cells: std::ops::Range<usize>,
    ) -> Vec<Found> {
        let (mov, imm) = (self.mov, self.imm);
        let [_, ny, nz] = self.nc;
        let mut out = Vec::new();
        let mut mm: Vec<(u32, u32)> = Vec::with_capacity(18);
        let mut mi: Vec<(u32, u32)> = Vec::with_capacity(18);
        for c in cells {
            let (ks, ke) = (mov.start[c] as usize, mov.start[c + 1] as usize);
            if ks == ke {
                continue;
            }
            let (cz, cy, cx) = (c % nz, (c / nz) % ny, c / (ny * nz));
            let ccol = cx * ny + cy;
            // end of the run of moving slots that starts at this cell (its later slots and the
            // adjacent cells above it along z)
            let mut own_end: Option<u32> = None;
            mm.clear();
            mi.clear();
            for &x2 in &self.adj[0][cx] {
                for &y2 in &self.adj[1][cy] {
                    let col = x2 * ny + y2;
                    let base = col * nz;
                    for &(lo, hi) in &self.zall[cz] {
                        let r = imm.slots(base + lo, base + hi);
                        if r.0 < r.1 {
                            mi.push(r);
                        }
                    }
                    if col > ccol {
                        for &(lo, hi) in &self.zall[cz] {
                            let r = mov.slots(base + lo, base + hi);
                            if r.0 < r.1 {
                                mm.push(r);
                            }
                        }
                    } else if col == ccol {
                        for &(lo, hi) in &self.zfwd[cz] {
                            let r = mov.slots(base + lo, base + hi);
                            if lo == cz {
                                own_end = Some(r.1);
                            } else if r.0 < r.1 {
                                mm.push(r);
                            }
                        }
                    }
                }
            }
            for k in ks..ke {
                if let Some(e) = own_end {
                    pt.test::<false>((mov, k), (mov, k + 1..e as usize), &mut out);
                }
                for &(a, b) in &mm {
                    pt.test::<false>((mov, k), (mov, a as usize..b as usize), &mut out);
                }
                for &(a, b) in &mi {
                    pt.test::<true>((mov, k), (imm, a as usize..b as usize), &mut out);
                }
            }
        }
        out
    }
}

/// The pairs of all cells, in fixed-size blocks of cells (independent of the thread count).
fn find_pairs<const PER: u8>(inp: &BuildInput, sr: &Search) -> Vec<Vec<Found>> {
    let l = inp.bx.len();
    let pt = PairTest::<PER> {
        l,
        half: [0.5 * l[0], 0.5 * l[1], 0.5 * l[2]],
        skin: inp.skin,
        no_immobile_wrap: inp.no_immobile_wrap,
        no_wrap: inp.no_wrap,
    };
    const BLOCK: usize = 256;
    let ncell = sr.nc[0] * sr.nc[1] * sr.nc[2];
    let block = |b: usize| sr.cells(&pt, b * BLOCK..((b + 1) * BLOCK).min(ncell));
    let nblocks = ncell.div_ceil(BLOCK);
    if inp.threads > 1 {
        (0..nblocks).into_par_iter().map(block).collect()
    } else {
        (0..nblocks).map(block).collect()
    }
}

/// Build a new half list (history zero). Rows are sorted by j.
///
/// Moving and immobile particles are binned by cell separately; each moving–moving pair of
/// adjacent cells is visited once, each moving–immobile pair once from the moving particle,
/// and pairs of two immobile particles never. The list holds every pair i < j with at least one
/// moving member, neither absent, whose minimum-image distance is below r_i + r_j + skin (less
/// the pairs the no-wrap rules exclude), so it does not depend on the visiting order or the
/// thread count (test `cell_pair_search_finds_exactly_the_brute_force_pairs`).
pub fn build(inp: &BuildInput) -> NeighborList {
    let n = inp.x.len();
    let bx = inp.bx;
    let g = BinGrid::new(inp);
    let ncell = g.count();
    let cells: Vec<u32> = inp.x.iter().map(|p| g.cell_of(p) as u32).collect();
    let mov = Bins::new(inp, &cells, ncell, |i| !inp.absent[i] && !inp.immobile[i]);
    let imm = Bins::new(inp, &cells, ncell, |i| !inp.absent[i] && inp.immobile[i]);
    drop(cells);
    let adj = g.adjacent(bx.periodic);
    let zall: Vec<Vec<(usize, usize)>> = adj[2].iter().map(|v| runs(v)).collect();
    let zfwd: Vec<Vec<(usize, usize)>> = adj[2]
        .iter()
        .enumerate()
        .map(|(t, v)| runs(&v.iter().copied().filter(|&u| u >= t).collect::<Vec<_>>()))
        .collect();
    let sr = Search {
        nc: g.nc,
        adj,
        zall,
        zfwd,
        mov: &mov,
        imm: &imm,
    };
    let per = (0..3).fold(0u8, |m, a| m | (u8::from(bx.periodic[a]) << a));
    let found = match per {
        0 => find_pairs::<0>(inp, &sr),
        1 => find_pairs::<1>(inp, &sr),
        2 => find_pairs::<2>(inp, &sr),
        3 => find_pairs::<3>(inp, &sr),
        4 => find_pairs::<4>(inp, &sr),
        5 => find_pairs::<5>(inp, &sr),
        6 => find_pairs::<6>(inp, &sr),
        _ => find_pairs::<7>(inp, &sr),
    };
    drop((mov, imm));

    // rows (CSR by i), each sorted by j
    let mut offs = vec![0u32; n + 1];
    for f in found.iter().flatten() {
        offs[f.i as usize + 1] += 1;
    }
    for i in 0..n {
        offs[i + 1] += offs[i];
    }
    let total = offs[n] as usize;
    let mut packed = vec![0u64; total];
    let mut fill: Vec<u32> = offs[..n].to_vec();
    for f in found.iter().flatten() {
        let at = &mut fill[f.i as usize];
        packed[*at as usize] = (u64::from(f.j) << 8) | u64::from(f.code);
        *at += 1;
    }
    drop(found);
    let mut nl = NeighborList {
        offs: Vec::new(),
        i: Vec::with_capacity(total),
        j: Vec::with_capacity(total),
        code: Vec::with_capacity(total),
        shear: vec![[0.0; 3]; total],
        in_offs: vec![0; n + 1],
        in_k: vec![0; total],
        in_j: vec![0; total],
        shifts: shift_table(bx),
    };
    for i in 0..n {
        let r = &mut packed[offs[i] as usize..offs[i + 1] as usize];
        r.sort_unstable();
        nl.i.extend(std::iter::repeat_n(i as u32, r.len()));
        for &e in r.iter() {
            nl.j.push((e >> 8) as u32);
            nl.code.push(e as u8);
        }
    }
    nl.offs = offs;
    // incoming CSR (entries ordered by k)
    for &j in &nl.j {
        nl.in_offs[j as usize + 1] += 1;
    }
    for i in 0..n {
        nl.in_offs[i + 1] += nl.in_offs[i];
    }
    let mut fillin: Vec<u32> = nl.in_offs[..n].to_vec();
    for (k, &j) in nl.j.iter().enumerate() {
        nl.in_k[fillin[j as usize] as usize] = k as u32;
        nl.in_j[fillin[j as usize] as usize] = j;
        fillin[j as usize] += 1;
    }
    nl
}

impl NeighborList {
    pub fn len(&self) -> usize {
        self.j.len()
    }
    pub fn is_empty(&self) -> bool {
        self.j.is_empty()
    }
    pub fn row(&self, i: usize) -> std::ops::Range<usize> {
        self.offs[i] as usize..self.offs[i + 1] as usize
    }

    /// Find the entry (i, j) with i < j, if present.
    pub fn find(&self, i: usize, j: usize) -> Option<usize> {
        if i + 1 >= self.offs.len() {
            return None;
        }
        let r = self.row(i);
        self.j[r.clone()]
            .binary_search(&(j as u32))
            .ok()
            .map(|p| r.start + p)
    }

    /// Copy the tangential history from `old` into `self`. `old_index[i_new]` is the index the
    /// particle had in `old` (identity unless the particles were reordered). A pair stored as
    /// (b, a) in the old list carries the opposite-signed history.
    pub fn transfer_history(
        &mut self,
        old: &NeighborList,
        old_index: Option<&[u32]>,
        parallel: bool,
    ) {
        let (is, js) = (&self.i, &self.j);
        let fetch = |k: usize, s: &mut V3| {
            let (i, j) = (is[k] as usize, js[k] as usize);
            let (a, b) = match old_index {
                Some(m) => (m[i] as usize, m[j] as usize),
                None => (i, j),
            };
            let (lo, hi, sign) = if a < b { (a, b, 1.0) } else { (b, a, -1.0) };
            if let Some(ko) = old.find(lo, hi) {
                let o = old.shear[ko];
                *s = [sign * o[0], sign * o[1], sign * o[2]];
            }
        };
        if parallel {
            self.shear
                .par_iter_mut()
                .enumerate()
                .with_min_len(4096)
                .for_each(|(k, s)| fetch(k, s));
        } else {
            self.shear
                .iter_mut()
                .enumerate()
                .for_each(|(k, s)| fetch(k, s));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Every pair by the definition of [`build`]'s doc comment, tested pair by pair.
    fn brute_force(inp: &BuildInput) -> Vec<(u32, u32, u8)> {
        let (bx, l) = (inp.bx, inp.bx.len());
        let mut out = Vec::new();
        for i in 0..inp.x.len() {
            for j in i + 1..inp.x.len() {
                if inp.absent[i] || inp.absent[j] || (inp.immobile[i] && inp.immobile[j]) {
                    continue;
                }
                let mut s = [0i32; 3];
                let mut rsq = 0.0;
                for a in 0..3 {
                    let mut del = inp.x[i][a] - inp.x[j][a];
                    if bx.periodic[a] && del > 0.5 * l[a] {
                        del -= l[a];
                        s[a] = -1;
                    } else if bx.periodic[a] && del < -0.5 * l[a] {
                        del += l[a];
                        s[a] = 1;
                    }
                    rsq += del * del;
                }
                let rc = inp.radius[i] + inp.radius[j] + inp.skin;
                let imm = inp.immobile[i] || inp.immobile[j];
                let excluded = (0..3)
                    .any(|a| s[a] != 0 && (inp.no_wrap[a] || (imm && inp.no_immobile_wrap[a])));
                if rsq < rc * rc && !excluded {
                    out.push((i as u32, j as u32, code_of(s)));
                }
            }
        }
        out
    }

    #[test]
    fn cell_pair_search_finds_exactly_the_brute_force_pairs() {
        // (box length, periodic axes, no-wrap rules): long boxes with ≥ 3 cells per axis, and
        // boxes of one or two cells on periodic and walled axes, where neighbour cells repeat
        type Axes = [bool; 3];
        let boxes: [(V3, Axes, Axes, Axes); 5] = [
            (
                [12.0, 3.6, 3.6],
                [true, false, false],
                [true, false, false],
                [false; 3],
            ),
            (
                [2.0, 1.3, 6.0],
                [true, true, false],
                [false; 3],
                [false, true, false],
            ),
            (
                [1.1, 2.5, 1.9],
                [true, true, true],
                [false, false, true],
                [false; 3],
            ),
            ([3.0, 3.0, 3.0], [false; 3], [false; 3], [false; 3]),
            (
                [2.4, 3.0, 1.6],
                [false, true, true],
                [false, true, false],
                [false, false, true],
            ),
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for (case, &(len, periodic, no_immobile_wrap, no_wrap)) in boxes.iter().enumerate() {
            let bx = BoxDims {
                lo: [-0.5, 0.25, 0.0],
                hi: [-0.5 + len[0], 0.25 + len[1], len[2]],
                periodic,
            };
            let n = 300;
            let x: Vec<V3> = (0..n)
                .map(|k| {
                    std::array::from_fn(|a| {
                        // a few particles exactly on the low face of the box
                        if k % 37 == a {
                            bx.lo[a]
                        } else {
                            bx.lo[a] + rng.gen::<f64>() * len[a]
                        }
                    })
                })
                .collect();
            let radius: Vec<f64> = (0..n).map(|_| rng.gen_range(0.2..0.35)).collect();
            let immobile: Vec<bool> = (0..n).map(|k| k % 3 == 0 || k > 250).collect();
            let absent: Vec<bool> = (0..n).map(|k| k % 29 == 5).collect();
            let mut inp = BuildInput {
                x: &x,
                radius: &radius,
                immobile: &immobile,
                absent: &absent,
                bx: &bx,
                skin: 0.05,
                no_immobile_wrap,
                no_wrap,
                threads: 1,
            };
            let want = brute_force(&inp);
            assert!(want.len() > 100, "case {case}: {} pairs", want.len());
            for threads in [1, 2] {
                inp.threads = threads;
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let nl = pool.install(|| build(&inp));
                let got: Vec<(u32, u32, u8)> = (0..nl.len())
                    .map(|k| (nl.i[k], nl.j[k], nl.code[k]))
                    .collect();
                assert_eq!(got, want, "case {case}, {threads} threads");
                for i in 0..n {
                    assert!(nl.row(i).all(|k| nl.i[k] as usize == i));
                    let inc: Vec<u32> = (nl.in_offs[i]..nl.in_offs[i + 1])
                        .map(|q| nl.in_k[q as usize])
                        .collect();
                    let expect: Vec<u32> = (0..nl.len() as u32)
                        .filter(|&k| nl.j[k as usize] as usize == i)
                        .collect();
                    assert_eq!(inc, expect, "case {case}: incoming entries of {i}");
                }
            }
        }
    }
}
