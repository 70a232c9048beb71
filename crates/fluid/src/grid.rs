//! Cartesian grid with per-axis cell size; cells (i, j, k) and staggered faces.

/// Cells `n` per axis of size `h` from `origin`; `periodic` axes wrap.
/// Faces normal to axis `a` are indexed like cells with `nf(a)[a] = n[a] + 1` (or `n[a]` when periodic:
/// face 0 is then also the high face of the last cell). Face index `i` along `a` is the low face of cell `i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    pub n: [usize; 3],
    pub origin: [f64; 3],
    pub h: [f64; 3],
    pub periodic: [bool; 3],
}

impl Grid {
    pub fn ncells(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }
    /// Face-array dimensions for faces normal to `a`.
    pub fn nf(&self, a: usize) -> [usize; 3] {
        let mut d = self.n;
        if !self.periodic[a] {
            d[a] += 1;
        }
        d
    }
    pub fn nfaces(&self, a: usize) -> usize {
        let d = self.nf(a);
        d[0] * d[1] * d[2]
    }
    #[inline]
    pub fn cell(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.n[0] * (j + self.n[1] * k)
    }
    #[inline]
    pub fn cell_ijk(&self, c: usize) -> [usize; 3] {
        [
            c % self.n[0],
            (c / self.n[0]) % self.n[1],
            c / (self.n[0] * self.n[1]),
        ]
    }
    #[inline]
    pub fn face(&self, a: usize, idx: [usize; 3]) -> usize {
        let d = self.nf(a);
        idx[0] + d[0] * (idx[1] + d[1] * idx[2])
    }
    #[inline]
    pub fn face_ijk(&self, a: usize, f: usize) -> [usize; 3] {
        let d = self.nf(a);
        [f % d[0], (f / d[0]) % d[1], f / (d[0] * d[1])]
    }
    pub fn cell_center(&self, c: usize) -> [f64; 3] {
        let ijk = self.cell_ijk(c);
        std::array::from_fn(|a| self.origin[a] + (ijk[a] as f64 + 0.5) * self.h[a])
    }
    pub fn face_center(&self, a: usize, f: usize) -> [f64; 3] {
        let ijk = self.face_ijk(a, f);
        std::array::from_fn(|b| {
            self.origin[b] + (ijk[b] as f64 + if b == a { 0.0 } else { 0.5 }) * self.h[b]
        })
    }
    pub fn cell_volume(&self) -> f64 {
        self.h[0] * self.h[1] * self.h[2]
    }
    pub fn face_area(&self, a: usize) -> f64 {
        self.h[(a + 1) % 3] * self.h[(a + 2) % 3]
    }
    /// The cells on the low and high side of face `idx` normal to `a` (None outside a non-periodic domain).
    pub fn face_cells(&self, a: usize, idx: [usize; 3]) -> (Option<usize>, Option<usize>) {
        let i = idx[a];
        let mut lo = idx;
        let mut hi = idx;
        let lo_ok = if i > 0 {
            lo[a] = i - 1;
            true
        } else if self.periodic[a] {
            lo[a] = self.n[a] - 1;
            true
        } else {
            false
        };
        let hi_ok = i < self.n[a];
        hi[a] = i.min(self.n[a].saturating_sub(1));
        (
            lo_ok.then(|| self.cell(lo[0], lo[1], lo[2])),
            hi_ok.then(|| self.cell(hi[0], hi[1], hi[2])),
        )
    }
    /// Low and high faces (normal to `a`) of cell `c`.
    pub fn cell_faces(&self, a: usize, c: usize) -> (usize, usize) {
        let ijk = self.cell_ijk(c);
        let mut hi = ijk;
        hi[a] = if self.periodic[a] {
            (ijk[a] + 1) % self.n[a]
        } else {
            ijk[a] + 1
        };
        (self.face(a, ijk), self.face(a, hi))
    }
}
