//! Neighbour search: uniform cell bins and a Verlet skin (half list, j > i), rebuilt when any
//! particle has moved more than half the skin since the last build (LAMMPS `neigh_modify check yes`).
//!
//! Each list entry carries the periodic image of `j` (a code into [`SHIFTS`]) and the pair's
//! tangential history, which survives rebuilds (transferred by pair identity) and is cleared when
//! a contact opens, as LAMMPS's `fix neigh/history` does.

use jamflow_core::vec3::V3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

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

/// Build a new half list (history zero). Rows are sorted by j.
pub fn build(inp: &BuildInput) -> NeighborList {
    let n = inp.x.len();
    let bx = inp.bx;
    let l = bx.len();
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
    let ncell = nc[0] * nc[1] * nc[2];
    let cell_of = |p: &V3| -> usize {
        let mut c = [0usize; 3];
        for a in 0..3 {
            let t = ((p[a] - bx.lo[a]) / cs[a]).floor();
            let t = if t < 0.0 { 0 } else { t as usize };
            c[a] = t.min(nc[a] - 1);
        }
        (c[0] * nc[1] + c[1]) * nc[2] + c[2]
    };
    // counting sort of particles into cells
    let cells: Vec<usize> = inp.x.iter().map(cell_of).collect();
    let mut start = vec![0u32; ncell + 1];
    for &c in &cells {
        start[c + 1] += 1;
    }
    for c in 0..ncell {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut list = vec![0u32; n];
    for (i, &c) in cells.iter().enumerate() {
        list[fill[c] as usize] = i as u32;
        fill[c] += 1;
    }
    // neighbour cell offsets per axis, deduplicated when an axis has fewer than 3 cells
    let offsets = |a: usize| -> Vec<i64> {
        match nc[a] {
            1 => vec![0],
            2 => {
                if bx.periodic[a] {
                    vec![0, 1]
                } else {
                    vec![-1, 0, 1]
                }
            }
            _ => vec![-1, 0, 1],
        }
    };
    let (ox, oy, oz) = (offsets(0), offsets(1), offsets(2));
    let half = [0.5 * l[0], 0.5 * l[1], 0.5 * l[2]];

    // rows past the last moving particle hold no pair: every j > i there is immobile
    let n_active = inp
        .immobile
        .iter()
        .rposition(|&im| !im)
        .map_or(0, |k| k + 1);
    let row = |i: usize, out: &mut Vec<(u32, u8)>| {
        out.clear();
        if i >= n_active || inp.absent[i] {
            return;
        }
        let xi = inp.x[i];
        let ci = cells[i];
        let cz = ci % nc[2];
        let cy = (ci / nc[2]) % nc[1];
        let cx = ci / (nc[1] * nc[2]);
        let c3 = [cx as i64, cy as i64, cz as i64];
        for &dx in &ox {
            for &dy in &oy {
                for &dz in &oz {
                    let d = [dx, dy, dz];
                    let mut cc = [0usize; 3];
                    let mut skip = false;
                    for a in 0..3 {
                        let mut t = c3[a] + d[a];
                        if t < 0 || t >= nc[a] as i64 {
                            if bx.periodic[a] {
                                t = t.rem_euclid(nc[a] as i64);
                            } else {
                                skip = true;
                            }
                        }
                        cc[a] = t as usize;
                    }
                    if skip {
                        continue;
                    }
                    let c = (cc[0] * nc[1] + cc[1]) * nc[2] + cc[2];
                    for &jj in &list[start[c] as usize..start[c + 1] as usize] {
                        let j = jj as usize;
                        if j <= i || (inp.immobile[i] && inp.immobile[j]) || inp.absent[j] {
                            continue;
                        }
                        let xj = inp.x[j];
                        let mut s = [0i32; 3];
                        let mut rsq = 0.0;
                        for a in 0..3 {
                            let mut del = xi[a] - xj[a];
                            if bx.periodic[a] {
                                if del > half[a] {
                                    del -= l[a];
                                    s[a] = -1;
                                } else if del < -half[a] {
                                    del += l[a];
                                    s[a] = 1;
                                }
                            }
                            rsq += del * del;
                        }
                        let rc = inp.radius[i] + inp.radius[j] + inp.skin;
                        if rsq >= rc * rc {
                            continue;
                        }
                        if (0..3).any(|a| {
                            s[a] != 0
                                && (inp.no_wrap[a]
                                    || (inp.no_immobile_wrap[a]
                                        && (inp.immobile[i] || inp.immobile[j])))
                        }) {
                            continue;
                        }
                        out.push((jj, code_of(s)));
                    }
                }
            }
        }
        out.sort_unstable_by_key(|e| e.0);
    };

    // rows in fixed-size blocks (independent of the thread count) so the result is identical
    const BLOCK: usize = 512;
    let nblocks = n.div_ceil(BLOCK);
    let build_block = |b: usize| -> (Vec<u32>, Vec<u32>, Vec<u8>) {
        let mut tmp = Vec::new();
        let mut counts = Vec::with_capacity(BLOCK);
        let mut js = Vec::new();
        let mut codes = Vec::new();
        for i in b * BLOCK..((b + 1) * BLOCK).min(n) {
            row(i, &mut tmp);
            counts.push(tmp.len() as u32);
            for &(j, c) in &tmp {
                js.push(j);
                codes.push(c);
            }
        }
        (counts, js, codes)
    };
    let blocks: Vec<(Vec<u32>, Vec<u32>, Vec<u8>)> = if inp.threads > 1 {
        (0..nblocks).into_par_iter().map(build_block).collect()
    } else {
        (0..nblocks).map(build_block).collect()
    };
    let total: usize = blocks.iter().map(|b| b.1.len()).sum();
    let mut nl = NeighborList {
        offs: Vec::with_capacity(n + 1),
        i: Vec::with_capacity(total),
        j: Vec::with_capacity(total),
        code: Vec::with_capacity(total),
        shear: vec![[0.0; 3]; total],
        in_offs: vec![0; n + 1],
        in_k: vec![0; total],
        in_j: vec![0; total],
        shifts: shift_table(bx),
    };
    nl.offs.push(0);
    for (counts, js, codes) in blocks {
        let mut o = *nl.offs.last().unwrap();
        for c in counts {
            let row = nl.offs.len() as u32 - 1;
            nl.i.extend(std::iter::repeat_n(row, c as usize));
            o += c;
            nl.offs.push(o);
        }
        nl.j.extend_from_slice(&js);
        nl.code.extend_from_slice(&codes);
    }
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
