//! Seeded initial packings of spheres in a box region (SPEC §1, issue 2).
//!
//! [`pack`] places a given list of sphere radii inside an axis-aligned box. Periodic axes wrap;
//! every non-periodic face is a flat wall that each sphere must lie fully inside (centre at a
//! distance of at least `r` from the face). Fixed obstacle spheres (e.g. wall-lining spheres)
//! may be supplied and are never moved.
//!
//! Protocol (see `docs/packing.md`):
//!
//! 1. **Random sequential insertion** (RSA): spheres are inserted one at a time, largest first,
//!    at uniformly random positions, rejecting any position that overlaps an already placed
//!    sphere, an obstacle or a wall. Used alone when the target fraction is at most
//!    [`PackingOptions::random_insertion_max_fraction`] (≈ 0.35; RSA saturates near 0.38).
//! 2. **Radius growth with relaxation**: above that, spheres are inserted by RSA at reduced radii
//!    `s·r` with `s = (φ_start/φ)^(1/3)`, then the scale `s` is grown in small adaptive steps up
//!    to 1; after each step the overlaps are removed by a frictionless soft-sphere energy
//!    minimisation (FIRE, harmonic overlaps, hard wall projection) until the largest overlap is
//!    below half the tolerance. A stage that does not relax is undone and retried with half the
//!    step.
//! 3. **Thermal compression** when the athermal growth jams (in the 7.2 d duct this happens near
//!    φ ≈ 0.595 because of the walls): the last relaxed state is shrunk by 2 %, then compressed
//!    again by soft-sphere molecular dynamics at a fixed small temperature (pressure-limited,
//!    Lubachevsky–Stillinger-like), which lets the spheres rearrange and layer at the walls;
//!    then step 2 resumes. Up to [`PackingOptions::anneal_attempts`] such compressions, each
//!    four times slower than the previous one.
//!
//! Everything is serial and driven by one [`ChaCha8Rng`] seeded with [`PackingOptions::seed`], so
//! the same inputs and seed give bit-identical output on every run (and independently of any
//! rayon thread count). Neighbours are found with a uniform cell list and a Verlet list with a
//! skin, so the cost per relaxation sweep is linear in the number of spheres.

// Axis loops `for a in 0..3` index several arrays at once; indices read better here.
#![allow(clippy::needless_range_loop)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use thiserror::Error;

/// Axis-aligned box in which spheres are placed.
///
/// `periodic[a]` makes axis `a` wrap (length `hi[a] - lo[a]`); on a non-periodic axis both faces
/// are flat walls and every sphere must lie fully inside (centre at distance `>= r` from them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PackingRegion {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    pub periodic: [bool; 3],
}

impl PackingRegion {
    /// Box `[lo, hi]` with the given periodic axes.
    pub fn new(lo: [f64; 3], hi: [f64; 3], periodic: [bool; 3]) -> Self {
        Self { lo, hi, periodic }
    }

    /// Edge lengths `hi - lo`.
    pub fn lengths(&self) -> [f64; 3] {
        [
            self.hi[0] - self.lo[0],
            self.hi[1] - self.lo[1],
            self.hi[2] - self.lo[2],
        ]
    }

    /// Box volume.
    pub fn volume(&self) -> f64 {
        let l = self.lengths();
        l[0] * l[1] * l[2]
    }
}

/// Parameters of [`pack`]. `PackingOptions::default()` gives the values documented per field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PackingOptions {
    /// Seed of the `ChaCha8Rng` that drives every random choice.
    pub seed: u64,
    /// Largest accepted overlap of a pair, as a fraction of the pair's smaller diameter
    /// (default 0.01). Relaxation aims at half of it to leave a margin.
    pub max_overlap_fraction: f64,
    /// Budget of relaxation sweeps (FIRE iterations plus thermal steps) for the whole growth
    /// protocol (default 200 000).
    pub max_sweeps: usize,
    /// Largest accepted solid fraction `(V_spheres + V_obstacles∩region) / V_region`
    /// (default 0.62); above it [`pack`] returns [`PackingError::FractionInfeasible`].
    pub max_fraction: f64,
    /// Targets at or below this fraction are packed by random insertion alone (default 0.35).
    /// If insertion saturates first, the growth protocol takes over.
    pub random_insertion_max_fraction: f64,
    /// Fraction at which the reduced-radius insertion of the growth protocol is done
    /// (default 0.30).
    pub growth_start_fraction: f64,
    /// Random trial positions per sphere before insertion is declared saturated (default 20 000).
    pub max_insertion_attempts: usize,
    /// Initial relative growth step of the radius scale per stage (default 0.01; adapted).
    pub growth_step: f64,
    /// Thermal compressions tried when the athermal growth jams (default 3; each is 4× slower
    /// than the previous one). 0 disables them.
    pub anneal_attempts: usize,
    /// Relative radius growth per thermal step of the first thermal compression
    /// (default 1e-5).
    pub anneal_rate: f64,
    /// RMS velocity component of the thermal compression, as a fraction of the smallest
    /// diameter per unit time (unit stiffness and mass, step 0.1; default 0.02).
    pub thermal_velocity: f64,
}

impl Default for PackingOptions {
    fn default() -> Self {
        Self {
            seed: 0,
            max_overlap_fraction: 0.01,
            max_sweeps: 200_000,
            max_fraction: 0.62,
            random_insertion_max_fraction: 0.35,
            growth_start_fraction: 0.30,
            max_insertion_attempts: 20_000,
            growth_step: 0.01,
            anneal_attempts: 3,
            anneal_rate: 1e-5,
            thermal_velocity: 0.02,
        }
    }
}

/// How a packing was produced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum PackingMethod {
    /// Random sequential insertion at full radii (no overlaps at all).
    RandomInsertion,
    /// Insertion at reduced radii, then radius growth with overlap relaxation.
    GrowthRelaxation,
}

/// Result of [`pack`]; particle `i` has `radii[i]` equal to the `i`-th input radius.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Packing {
    /// Sphere centres, in the order of the input radii. Periodic coordinates lie in `[lo, hi)`.
    pub centres: Vec<[f64; 3]>,
    /// Sphere radii (a copy of the input).
    pub radii: Vec<f64>,
    /// Solid fraction of the placed spheres, `Σ V_p / V_region` (obstacles not included).
    pub achieved_phi: f64,
    /// Largest overlap of any sphere–sphere or sphere–obstacle pair divided by the pair's
    /// smaller diameter (0 when nothing touches).
    pub max_overlap_over_d: f64,
    /// Protocol that produced the packing.
    pub method: PackingMethod,
    /// Relaxation sweeps used (FIRE iterations plus thermal-compression steps, each one pass
    /// over the neighbour list); 0 for pure random insertion.
    pub sweeps: usize,
}

/// Why [`pack`] could not produce a packing.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PackingError {
    #[error("invalid packing region: {0}")]
    InvalidRegion(String),
    #[error("invalid packing options: {0}")]
    InvalidOptions(String),
    #[error("radius #{index} = {radius} is not a positive finite number")]
    InvalidRadius { index: usize, radius: f64 },
    #[error(
        "sphere #{index} (diameter {diameter}) does not fit between the walls of axis {axis} \
         (length {length})"
    )]
    ParticleTooLarge {
        index: usize,
        diameter: f64,
        axis: usize,
        length: f64,
    },
    #[error(
        "periodic axis {axis} has length {length}, shorter than twice the largest \
         interaction range {min}; enlarge the region"
    )]
    PeriodicTooShort { axis: usize, length: f64, min: f64 },
    #[error(
        "target solid fraction {phi:.4} (spheres {phi_particles:.4} + obstacles inside the \
         region {phi_obstacles:.4}) exceeds the feasible maximum {max:.4}"
    )]
    FractionInfeasible {
        phi: f64,
        phi_particles: f64,
        phi_obstacles: f64,
        max: f64,
    },
    #[error(
        "random insertion saturated: placed {placed} of {total} spheres at radius scale \
         {scale:.3} ({attempts} attempts for the last one)"
    )]
    InsertionFailed {
        placed: usize,
        total: usize,
        scale: f64,
        attempts: usize,
    },
    #[error(
        "packing did not converge after {sweeps} relaxation sweeps: radius scale {scale:.4}, \
         largest overlap {max_overlap_over_d:.4} of d (tolerance {tolerance})"
    )]
    NotConverged {
        sweeps: usize,
        scale: f64,
        max_overlap_over_d: f64,
        tolerance: f64,
    },
}

/// `N = round(phi · V_region / V_p)` equal spheres of diameter `d` (radius `d/2`).
pub fn radii_for_fraction(region: &PackingRegion, d: f64, phi: f64) -> Vec<f64> {
    let vp = PI / 6.0 * d * d * d;
    let n = (phi * region.volume() / vp).round();
    let n = if n.is_finite() && n > 0.0 {
        n as usize
    } else {
        0
    };
    vec![0.5 * d; n]
}

/// Sum of sphere volumes.
fn sphere_volume(radii: &[f64]) -> f64 {
    radii.iter().map(|r| 4.0 / 3.0 * PI * r * r * r).sum()
}

// ---------------------------------------------------------------------------------------------
// Geometry helpers
// ---------------------------------------------------------------------------------------------

#[derive(Clone, Copy, Debug)]
struct Geom {
    lo: [f64; 3],
    hi: [f64; 3],
    len: [f64; 3],
    periodic: [bool; 3],
}

impl Geom {
    #[inline]
    fn min_image(&self, d: &mut [f64; 3]) {
        for a in 0..3 {
            // Arguments are differences of wrapped coordinates, so |d| < L: one shift suffices
            // (and avoids a libm `round` call in the hot loop).
            if self.periodic[a] {
                let h = 0.5 * self.len[a];
                if d[a] > h {
                    d[a] -= self.len[a];
                } else if d[a] < -h {
                    d[a] += self.len[a];
                }
            }
        }
    }

    #[inline]
    fn wrap(&self, x: &mut [f64; 3]) {
        for a in 0..3 {
            if self.periodic[a] {
                let l = self.len[a];
                let mut t = x[a] - self.lo[a];
                t -= l * (t / l).floor();
                if t >= l {
                    t = 0.0;
                }
                x[a] = self.lo[a] + t;
            }
        }
    }

    /// Interval of allowed centre positions on a wall axis for radius `r` (slightly shrunk so
    /// that `x - lo >= r` and `hi - x >= r` hold exactly in floating point).
    #[inline]
    fn wall_bounds(&self, a: usize, r: f64) -> (f64, f64) {
        let eps = 8.0 * f64::EPSILON * (self.lo[a].abs().max(self.hi[a].abs()) + r);
        (self.lo[a] + r + eps, self.hi[a] - r - eps)
    }
}

/// Uniform cell grid over the region; `stencil[c]` lists the distinct cells adjacent to `c`
/// (itself included), with periodic wrap.
struct Grid {
    n: [usize; 3],
    w: [f64; 3],
    stencil_start: Vec<u32>,
    stencil: Vec<u32>,
}

impl Grid {
    fn new(geom: &Geom, min_cell: f64, n_particles: usize) -> Self {
        let mut cell = min_cell;
        let cap = (4 * n_particles + 64) as f64;
        loop {
            let cells: f64 = (0..3)
                .map(|a| (geom.len[a] / cell).floor().max(1.0))
                .product();
            if cells <= cap {
                break;
            }
            cell *= (cells / cap).cbrt() * 1.01;
        }
        let mut n = [1usize; 3];
        let mut w = [0.0; 3];
        for a in 0..3 {
            n[a] = ((geom.len[a] / cell).floor() as usize).max(1);
            w[a] = geom.len[a] / n[a] as f64;
        }
        let total = n[0] * n[1] * n[2];
        let mut stencil_start = Vec::with_capacity(total + 1);
        let mut stencil = Vec::with_capacity(total * 27);
        stencil_start.push(0u32);
        let axis_neighbours = |a: usize, c: usize| -> Vec<usize> {
            let mut v: Vec<usize> = Vec::with_capacity(3);
            for dc in [-1i64, 0, 1] {
                let k = c as i64 + dc;
                let k = if geom.periodic[a] {
                    k.rem_euclid(n[a] as i64)
                } else if k < 0 || k >= n[a] as i64 {
                    continue;
                } else {
                    k
                } as usize;
                if !v.contains(&k) {
                    v.push(k);
                }
            }
            v
        };
        for cz in 0..n[2] {
            for cy in 0..n[1] {
                for cx in 0..n[0] {
                    let nx = axis_neighbours(0, cx);
                    let ny = axis_neighbours(1, cy);
                    let nz = axis_neighbours(2, cz);
                    for &kz in &nz {
                        for &ky in &ny {
                            for &kx in &nx {
                                stencil.push((kx + n[0] * (ky + n[1] * kz)) as u32);
                            }
                        }
                    }
                    stencil_start.push(stencil.len() as u32);
                }
            }
        }
        Self {
            n,
            w,
            stencil_start,
            stencil,
        }
    }

    #[inline]
    fn total(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }

    #[inline]
    fn axis_cell(&self, geom: &Geom, a: usize, x: f64) -> usize {
        let k = ((x - geom.lo[a]) / self.w[a]).floor();
        if k <= 0.0 {
            0
        } else {
            (k as usize).min(self.n[a] - 1)
        }
    }

    #[inline]
    fn cell_of(&self, geom: &Geom, x: &[f64; 3]) -> usize {
        let cx = self.axis_cell(geom, 0, x[0]);
        let cy = self.axis_cell(geom, 1, x[1]);
        let cz = self.axis_cell(geom, 2, x[2]);
        cx + self.n[0] * (cy + self.n[1] * cz)
    }

    #[inline]
    fn neighbours(&self, c: usize) -> &[u32] {
        &self.stencil[self.stencil_start[c] as usize..self.stencil_start[c + 1] as usize]
    }

    /// Cells whose box lies within `reach` of the point `x` (per-axis range test), used to
    /// register obstacles in every cell from which they can be touched.
    fn cells_within(&self, geom: &Geom, x: &[f64; 3], reach: f64) -> Vec<usize> {
        let mut ranges: [Vec<usize>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        for a in 0..3 {
            let k0 = ((x[a] - reach - geom.lo[a]) / self.w[a]).floor() as i64;
            let k1 = ((x[a] + reach - geom.lo[a]) / self.w[a]).floor() as i64;
            let n = self.n[a] as i64;
            if geom.periodic[a] {
                if k1 - k0 + 1 >= n {
                    ranges[a] = (0..self.n[a]).collect();
                } else {
                    for k in k0..=k1 {
                        let kk = k.rem_euclid(n) as usize;
                        if !ranges[a].contains(&kk) {
                            ranges[a].push(kk);
                        }
                    }
                }
            } else {
                let lo = k0.max(0);
                let hi = k1.min(n - 1);
                for k in lo..=hi {
                    ranges[a].push(k as usize);
                }
            }
        }
        let mut out = Vec::new();
        for &kz in &ranges[2] {
            for &ky in &ranges[1] {
                for &kx in &ranges[0] {
                    out.push(kx + self.n[0] * (ky + self.n[1] * kz));
                }
            }
        }
        out
    }
}

/// Volume of the part of a sphere inside the region (periodic axes are not clipped), by a
/// midpoint rule in x and y with the z extent integrated exactly.
fn sphere_volume_in_region(geom: &Geom, c: &[f64; 3], r: f64) -> f64 {
    const N: usize = 48;
    let clip = |a: usize, lo: f64, hi: f64| -> (f64, f64) {
        if geom.periodic[a] {
            (lo, hi)
        } else {
            (lo.max(geom.lo[a]), hi.min(geom.hi[a]))
        }
    };
    let (x0, x1) = clip(0, c[0] - r, c[0] + r);
    if x1 <= x0 {
        return 0.0;
    }
    let hx = (x1 - x0) / N as f64;
    let mut vol = 0.0;
    for i in 0..N {
        let x = x0 + (i as f64 + 0.5) * hx;
        let rx2 = r * r - (x - c[0]) * (x - c[0]);
        if rx2 <= 0.0 {
            continue;
        }
        let rx = rx2.sqrt();
        let (y0, y1) = clip(1, c[1] - rx, c[1] + rx);
        if y1 <= y0 {
            continue;
        }
        let hy = (y1 - y0) / N as f64;
        let mut area = 0.0;
        for j in 0..N {
            let y = y0 + (j as f64 + 0.5) * hy;
            let ry2 = rx2 - (y - c[1]) * (y - c[1]);
            if ry2 <= 0.0 {
                continue;
            }
            let ry = ry2.sqrt();
            let (z0, z1) = clip(2, c[2] - ry, c[2] + ry);
            if z1 > z0 {
                area += (z1 - z0) * hy;
            }
        }
        vol += area * hx;
    }
    vol
}

// ---------------------------------------------------------------------------------------------
// The packing system
// ---------------------------------------------------------------------------------------------

const DT0: f64 = 0.1;
const DT_MAX: f64 = 0.5;
const DT_MIN: f64 = 0.002;
const F_INC: f64 = 1.1;
const F_DEC: f64 = 0.5;
const ALPHA0: f64 = 0.25;
const F_ALPHA: f64 = 0.99;
const N_DELAY: usize = 5;
/// Time step of the thermal dynamics (unit stiffness and mass).
const DT_MD: f64 = 0.1;
/// Relaxation sweeps allowed per growth stage before it is undone and retried smaller.
const STAGE_SWEEPS: usize = 3000;
/// Smallest relative growth step before the packing is declared jammed.
const MIN_GROWTH_STEP: f64 = 1e-5;
/// After the first thermal compression, another one is tried once the athermal growth step
/// has been halved below this.
const ANNEAL_BELOW_STEP: f64 = 1e-3;
/// Relative radius reduction before a thermal compression.
const ANNEAL_BACK_OFF: f64 = 0.02;
/// Thermal compression grows the radii only while the mean overlap of touching pairs is below
/// this fraction of d (pressure limit).
const ANNEAL_MEAN_OVERLAP: f64 = 0.03;
/// Thermal steps allowed beyond twice the nominal compression time.
const ANNEAL_EXTRA_STEPS: usize = 5000;

struct System<'a> {
    geom: Geom,
    radii: &'a [f64],
    r_max: f64,
    skin: f64,
    grid: Grid,
    x: Vec<[f64; 3]>,
    obst: Vec<([f64; 3], f64)>,
    obst_cells: Vec<Vec<u32>>,
    pairs: Vec<[u32; 2]>,
    opairs: Vec<[u32; 2]>,
    x_ref: Vec<[f64; 3]>,
    /// Scratch linked-cell arrays.
    head: Vec<u32>,
    next: Vec<u32>,
}

const NONE: u32 = u32::MAX;

struct RelaxOutcome {
    converged: bool,
    iters: usize,
    max_ov: f64,
}

/// Overlap ov = sum − |d| and unit normal d/|d| of two spheres whose centres are `d` apart and
/// whose (scaled) radii add to `sum`, if they overlap; the normal is +x for coincident centres.
#[inline(always)]
fn overlap_normal(d: &[f64; 3], sum: f64) -> Option<(f64, [f64; 3])> {
    let d2 = dot(d, d);
    if d2 < sum * sum {
        let dist = d2.sqrt();
        let nrm = if dist > 1e-12 * sum {
            [d[0] / dist, d[1] / dist, d[2] / dist]
        } else {
            [1.0, 0.0, 0.0]
        };
        Some((sum - dist, nrm))
    } else {
        None
    }
}

impl<'a> System<'a> {
    fn new(geom: Geom, radii: &'a [f64], obstacles: &[([f64; 3], f64)]) -> Self {
        let r_max = radii.iter().cloned().fold(0.0, f64::max);
        let skin = 0.3 * r_max;
        let grid = Grid::new(&geom, 2.0 * r_max + skin, radii.len());
        // Keep only obstacles that can touch a sphere inside the region; wrap periodic axes.
        let reach = r_max + skin;
        let mut obst = Vec::new();
        for &(c, r) in obstacles {
            let mut relevant = true;
            for a in 0..3 {
                if !geom.periodic[a]
                    && (c[a] + r + reach < geom.lo[a] || c[a] - r - reach > geom.hi[a])
                {
                    relevant = false;
                }
            }
            if relevant {
                let mut cw = c;
                geom.wrap(&mut cw);
                obst.push((cw, r));
            }
        }
        let mut obst_cells = vec![Vec::new(); grid.total()];
        for (k, (c, r)) in obst.iter().enumerate() {
            // A sphere in cell `q` is at distance <= diag(q) from any point in it; registering
            // the obstacle in every cell within `r + reach` (per axis) is sufficient.
            for q in grid.cells_within(&geom, c, r + reach) {
                obst_cells[q].push(k as u32);
            }
        }
        let n = radii.len();
        Self {
            geom,
            radii,
            r_max,
            skin,
            x: vec![[0.0; 3]; n],
            x_ref: vec![[0.0; 3]; n],
            head: vec![NONE; grid.total()],
            next: vec![NONE; n],
            grid,
            obst,
            obst_cells,
            pairs: Vec::new(),
            opairs: Vec::new(),
        }
    }

    /// Random sequential insertion of all spheres at radius scale `s`, largest first.
    fn insert(
        &mut self,
        s: f64,
        rng: &mut ChaCha8Rng,
        max_attempts: usize,
    ) -> Result<(), PackingError> {
        let n = self.radii.len();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| self.radii[b].total_cmp(&self.radii[a]).then(a.cmp(&b)));
        let mut cells: Vec<Vec<u32>> = vec![Vec::new(); self.grid.total()];
        let geom = self.geom;
        for (placed, &i) in order.iter().enumerate() {
            let r = s * self.radii[i];
            let mut bounds = [(0.0, 0.0); 3];
            for (a, b) in bounds.iter_mut().enumerate() {
                *b = if geom.periodic[a] {
                    (geom.lo[a], geom.hi[a])
                } else {
                    geom.wall_bounds(a, r)
                };
            }
            let mut ok = false;
            let mut attempts = 0;
            while attempts < max_attempts {
                attempts += 1;
                let mut p = [0.0; 3];
                for a in 0..3 {
                    let u: f64 = rng.gen();
                    p[a] = bounds[a].0 + u * (bounds[a].1 - bounds[a].0);
                }
                geom.wrap(&mut p);
                let c = self.grid.cell_of(&geom, &p);
                let mut free = true;
                'outer: for &q in self.grid.neighbours(c) {
                    for &j in &cells[q as usize] {
                        let j = j as usize;
                        let mut d = sub(&self.x[j], &p);
                        geom.min_image(&mut d);
                        let sum = r + s * self.radii[j];
                        if dot(&d, &d) < sum * sum {
                            free = false;
                            break 'outer;
                        }
                    }
                }
                if free {
                    for &k in &self.obst_cells[c] {
                        let (oc, or) = self.obst[k as usize];
                        let mut d = sub(&oc, &p);
                        geom.min_image(&mut d);
                        let sum = r + or;
                        if dot(&d, &d) < sum * sum {
                            free = false;
                            break;
                        }
                    }
                }
                if free {
                    self.x[i] = p;
                    cells[c].push(i as u32);
                    ok = true;
                    break;
                }
            }
            if !ok {
                return Err(PackingError::InsertionFailed {
                    placed,
                    total: n,
                    scale: s,
                    attempts,
                });
            }
        }
        Ok(())
    }

    /// Rebuild the Verlet lists (sphere pairs and sphere–obstacle pairs) for scale `s`.
    fn rebuild(&mut self, s: f64) {
        let geom = self.geom;
        self.head.fill(NONE);
        let n = self.x.len();
        for i in (0..n).rev() {
            let c = self.grid.cell_of(&geom, &self.x[i]);
            self.next[i] = self.head[c];
            self.head[c] = i as u32;
        }
        self.pairs.clear();
        self.opairs.clear();
        for i in 0..n {
            let xi = self.x[i];
            let ri = s * self.radii[i];
            let c = self.grid.cell_of(&geom, &xi);
            for &q in self.grid.neighbours(c) {
                let mut j = self.head[q as usize];
                while j != NONE {
                    let ju = j as usize;
                    if ju > i {
                        let mut d = sub(&self.x[ju], &xi);
                        geom.min_image(&mut d);
                        let cut = ri + s * self.radii[ju] + self.skin;
                        if dot(&d, &d) < cut * cut {
                            self.pairs.push([i as u32, j]);
                        }
                    }
                    j = self.next[ju];
                }
            }
            for &k in &self.obst_cells[c] {
                let (oc, or) = self.obst[k as usize];
                let mut d = sub(&oc, &xi);
                geom.min_image(&mut d);
                let cut = ri + or + self.skin;
                if dot(&d, &d) < cut * cut {
                    self.opairs.push([i as u32, k]);
                }
            }
        }
        self.x_ref.clone_from(&self.x);
    }

    fn needs_rebuild(&self) -> bool {
        self.moved_more_than(0.5 * self.skin)
    }

    /// Harmonic overlap forces (unit stiffness) at scale `s`; returns the largest overlap over
    /// the pair's smaller diameter.
    fn forces(&self, s: f64, f: &mut [[f64; 3]]) -> f64 {
        self.forces_stats(s, f).0
    }

    /// [`Self::forces`], also returning the mean overlap over d of the touching pairs.
    fn forces_stats(&self, s: f64, f: &mut [[f64; 3]]) -> (f64, f64) {
        let mut sum_ov = 0.0;
        let mut n_ov = 0usize;
        let geom = &self.geom;
        for fi in f.iter_mut() {
            *fi = [0.0; 3];
        }
        let mut max_ov: f64 = 0.0;
        for &[i, j] in &self.pairs {
            let (i, j) = (i as usize, j as usize);
            let mut d = sub(&self.x[j], &self.x[i]);
            geom.min_image(&mut d);
            let (ri, rj) = (self.radii[i], self.radii[j]);
            let sum = s * (ri + rj);
            if let Some((ov, nrm)) = overlap_normal(&d, sum) {
                for a in 0..3 {
                    f[i][a] -= ov * nrm[a];
                    f[j][a] += ov * nrm[a];
                }
                let rel = ov / (2.0 * s * ri.min(rj));
                max_ov = max_ov.max(rel);
                sum_ov += rel;
                n_ov += 1;
            }
        }
        for &[i, k] in &self.opairs {
            let i = i as usize;
            let (oc, or) = self.obst[k as usize];
            let mut d = sub(&oc, &self.x[i]);
            geom.min_image(&mut d);
            let ri = s * self.radii[i];
            let sum = ri + or;
            if let Some((ov, nrm)) = overlap_normal(&d, sum) {
                for a in 0..3 {
                    f[i][a] -= ov * nrm[a];
                }
                let rel = ov / (2.0 * ri.min(or));
                max_ov = max_ov.max(rel);
                sum_ov += rel;
                n_ov += 1;
            }
        }
        // Constraint forces of the hard walls: drop outward components at the bounds.
        for (i, fi) in f.iter_mut().enumerate() {
            let r = s * self.radii[i];
            for a in 0..3 {
                if !geom.periodic[a] {
                    let (lo, hi) = geom.wall_bounds(a, r);
                    let xa = self.x[i][a];
                    if (xa <= lo && fi[a] < 0.0) || (xa >= hi && fi[a] > 0.0) {
                        fi[a] = 0.0;
                    }
                }
            }
        }
        (max_ov, sum_ov / n_ov.max(1) as f64)
    }

    /// Project every sphere inside the walls (and wrap periodic axes) at scale `s`; zero the
    /// outward velocity component of clamped spheres.
    fn project(&mut self, s: f64, mut v: Option<&mut [[f64; 3]]>) {
        let geom = self.geom;
        for i in 0..self.x.len() {
            let r = s * self.radii[i];
            for a in 0..3 {
                if !geom.periodic[a] {
                    let (lo, hi) = geom.wall_bounds(a, r);
                    let xa = self.x[i][a];
                    if xa < lo {
                        self.x[i][a] = lo;
                        if let Some(v) = v.as_deref_mut() {
                            v[i][a] = v[i][a].max(0.0);
                        }
                    } else if xa > hi {
                        self.x[i][a] = hi;
                        if let Some(v) = v.as_deref_mut() {
                            v[i][a] = v[i][a].min(0.0);
                        }
                    }
                }
            }
            self.geom.wrap(&mut self.x[i]);
        }
    }

    /// FIRE minimisation at fixed scale `s` until the largest overlap is `<= target` or
    /// `budget` iterations are spent.
    fn relax(&mut self, s: f64, target: f64, budget: usize) -> RelaxOutcome {
        let n = self.x.len();
        let mut v = vec![[0.0f64; 3]; n];
        let mut f = vec![[0.0f64; 3]; n];
        let mut dt = DT0;
        let mut alpha = ALPHA0;
        let mut n_pos = 0usize;
        self.project(s, None);
        self.rebuild(s);
        let mut iters = 0;
        loop {
            if iters > 0 && self.needs_rebuild() {
                self.rebuild(s);
            }
            let max_ov = self.forces(s, &mut f);
            if max_ov <= target || iters >= budget {
                return RelaxOutcome {
                    converged: max_ov <= target,
                    iters,
                    max_ov,
                };
            }
            iters += 1;
            let p: f64 = f.iter().zip(&v).map(|(fi, vi)| dot(fi, vi)).sum();
            if p > 0.0 {
                n_pos += 1;
                if n_pos > N_DELAY {
                    dt = (dt * F_INC).min(DT_MAX);
                    alpha *= F_ALPHA;
                }
            } else {
                n_pos = 0;
                dt = (dt * F_DEC).max(DT_MIN);
                alpha = ALPHA0;
                for (xi, vi) in self.x.iter_mut().zip(v.iter_mut()) {
                    for a in 0..3 {
                        xi[a] -= 0.5 * dt * vi[a];
                    }
                    *vi = [0.0; 3];
                }
            }
            for (vi, fi) in v.iter_mut().zip(&f) {
                for a in 0..3 {
                    vi[a] += dt * fi[a];
                }
            }
            let vn: f64 = v.iter().map(|vi| dot(vi, vi)).sum::<f64>().sqrt();
            let fnorm: f64 = f.iter().map(|fi| dot(fi, fi)).sum::<f64>().sqrt();
            if fnorm > 0.0 {
                let c = alpha * vn / fnorm;
                for (vi, fi) in v.iter_mut().zip(&f) {
                    for a in 0..3 {
                        vi[a] = (1.0 - alpha) * vi[a] + c * fi[a];
                    }
                }
            }
            for (xi, vi) in self.x.iter_mut().zip(&v) {
                for a in 0..3 {
                    xi[a] += dt * vi[a];
                }
            }
            self.project(s, Some(&mut v));
        }
    }

    /// Thermal soft-sphere dynamics (unit stiffness and mass, isokinetic thermostat holding the
    /// rms velocity component at `v_t`, elastic hard walls) for `steps` steps, growing the radius
    /// scale from `s` by the factor `1 + rate` per step, up to `s_end`, while the largest overlap
    /// stays below `cap` (a pressure-limited, Lubachevsky–Stillinger-like compression that lets
    /// the spheres rearrange and order at the walls). Returns the scale reached.
    #[allow(clippy::too_many_arguments)]
    fn anneal(
        &mut self,
        mut s: f64,
        s_end: f64,
        rate: f64,
        v_t: f64,
        cap: f64,
        steps: usize,
        rng: &mut ChaCha8Rng,
    ) -> (f64, usize) {
        let n = self.x.len();
        let mut v = vec![[0.0f64; 3]; n];
        for vi in v.iter_mut() {
            for c in vi.iter_mut() {
                let u: f64 = rng.gen();
                *c = 2.0 * u - 1.0;
            }
        }
        let target_ke = n as f64 * 3.0 * v_t * v_t;
        let rescale = |v: &mut [[f64; 3]]| {
            let ke: f64 = v.iter().map(|vi| dot(vi, vi)).sum();
            if ke > 0.0 {
                let c = (target_ke / ke).sqrt();
                for vi in v.iter_mut() {
                    for c2 in vi.iter_mut() {
                        *c2 *= c;
                    }
                }
            }
        };
        rescale(&mut v);
        let mut f = vec![[0.0f64; 3]; n];
        self.project(s, None);
        self.rebuild(s);
        let mut s_build = s;
        let mut mean_ov = self.forces_stats(s, &mut f).1;
        let mut used = 0;
        for _ in 0..steps {
            used += 1;
            for ((xi, vi), fi) in self.x.iter_mut().zip(v.iter_mut()).zip(&f) {
                for a in 0..3 {
                    vi[a] += DT_MD * fi[a];
                    xi[a] += DT_MD * vi[a];
                }
            }
            self.reflect(s, &mut v);
            if mean_ov < cap && s < s_end {
                s = (s * (1.0 + rate)).min(s_end);
            }
            if 2.0 * self.max_moved() + (s - s_build) * 2.0 * self.r_max > self.skin {
                self.rebuild(s);
                s_build = s;
            }
            mean_ov = self.forces_stats(s, &mut f).1;
            rescale(&mut v);
            if s >= s_end {
                break;
            }
        }
        (s, used)
    }

    /// Clamp inside the walls reflecting the normal velocity; wrap periodic axes.
    fn reflect(&mut self, s: f64, v: &mut [[f64; 3]]) {
        let geom = self.geom;
        for (i, (xi, vi)) in self.x.iter_mut().zip(v.iter_mut()).enumerate() {
            let r = s * self.radii[i];
            for a in 0..3 {
                if !geom.periodic[a] {
                    let (lo, hi) = geom.wall_bounds(a, r);
                    if xi[a] < lo {
                        xi[a] = lo;
                        vi[a] = vi[a].abs();
                    } else if xi[a] > hi {
                        xi[a] = hi;
                        vi[a] = -vi[a].abs();
                    }
                }
            }
            geom.wrap(xi);
        }
    }

    /// Largest displacement since the last Verlet-list build.
    fn max_moved(&self) -> f64 {
        let mut m: f64 = 0.0;
        for (x, x0) in self.x.iter().zip(&self.x_ref) {
            let mut d = sub(x, x0);
            self.geom.min_image(&mut d);
            m = m.max(dot(&d, &d));
        }
        m.sqrt()
    }

    fn moved_more_than(&self, lim: f64) -> bool {
        let lim2 = lim * lim;
        self.x.iter().zip(&self.x_ref).any(|(x, x0)| {
            let mut d = sub(x, x0);
            self.geom.min_image(&mut d);
            dot(&d, &d) > lim2
        })
    }

    /// Exact largest overlap (over the smaller diameter) at scale 1, from a fresh neighbour
    /// search (independent of the Verlet list).
    fn measure_overlap(&mut self) -> f64 {
        self.rebuild(1.0);
        let mut f = vec![[0.0; 3]; self.x.len()];
        self.forces(1.0, &mut f)
    }
}

#[inline]
fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

// ---------------------------------------------------------------------------------------------
// Public entry point
// ---------------------------------------------------------------------------------------------

/// Place spheres of the given `radii` in `region`, avoiding the fixed `obstacles`
/// (`(centre, radius)`), with every pair overlap below `opts.max_overlap_fraction` of the pair's
/// smaller diameter. Deterministic for a given `opts.seed`.
pub fn pack(
    region: &PackingRegion,
    radii: &[f64],
    obstacles: &[([f64; 3], f64)],
    opts: &PackingOptions,
) -> Result<Packing, PackingError> {
    // --- validation -------------------------------------------------------------------------
    let len = region.lengths();
    for a in 0..3 {
        if !(region.lo[a].is_finite() && region.hi[a].is_finite())
            || len[a].is_nan()
            || len[a] <= 0.0
        {
            return Err(PackingError::InvalidRegion(format!(
                "axis {a}: lo = {} must be below hi = {} (both finite)",
                region.lo[a], region.hi[a]
            )));
        }
    }
    let tol = opts.max_overlap_fraction;
    if !(tol.is_finite() && tol > 0.0 && tol < 1.0) {
        return Err(PackingError::InvalidOptions(format!(
            "max_overlap_fraction = {tol} must lie in (0, 1)"
        )));
    }
    if !(opts.max_fraction > 0.0 && opts.max_fraction < 1.0) {
        return Err(PackingError::InvalidOptions(format!(
            "max_fraction = {} must lie in (0, 1)",
            opts.max_fraction
        )));
    }
    if !(opts.growth_start_fraction > 0.0 && opts.growth_start_fraction < 1.0) {
        return Err(PackingError::InvalidOptions(format!(
            "growth_start_fraction = {} must lie in (0, 1)",
            opts.growth_start_fraction
        )));
    }
    if !(opts.growth_step > 0.0 && opts.growth_step <= 0.5) {
        return Err(PackingError::InvalidOptions(format!(
            "growth_step = {} must lie in (0, 0.5]",
            opts.growth_step
        )));
    }
    if !(opts.anneal_rate > 0.0 && opts.anneal_rate < 0.1) {
        return Err(PackingError::InvalidOptions(format!(
            "anneal_rate = {} must lie in (0, 0.1)",
            opts.anneal_rate
        )));
    }
    if !(opts.thermal_velocity > 0.0 && opts.thermal_velocity < 1.0) {
        return Err(PackingError::InvalidOptions(format!(
            "thermal_velocity = {} must lie in (0, 1)",
            opts.thermal_velocity
        )));
    }
    if opts.max_insertion_attempts == 0 {
        return Err(PackingError::InvalidOptions(
            "max_insertion_attempts must be positive".into(),
        ));
    }
    for (index, &radius) in radii.iter().enumerate() {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(PackingError::InvalidRadius { index, radius });
        }
        for a in 0..3 {
            if !region.periodic[a] && 2.0 * radius > len[a] {
                return Err(PackingError::ParticleTooLarge {
                    index,
                    diameter: 2.0 * radius,
                    axis: a,
                    length: len[a],
                });
            }
        }
    }
    for (index, (c, r)) in obstacles.iter().enumerate() {
        if !(r.is_finite() && *r > 0.0 && c.iter().all(|x| x.is_finite())) {
            return Err(PackingError::InvalidOptions(format!(
                "obstacle #{index} has a non-finite centre or a non-positive radius"
            )));
        }
    }
    let geom = Geom {
        lo: region.lo,
        hi: region.hi,
        len,
        periodic: region.periodic,
    };
    if radii.is_empty() {
        return Ok(Packing {
            centres: Vec::new(),
            radii: Vec::new(),
            achieved_phi: 0.0,
            max_overlap_over_d: 0.0,
            method: PackingMethod::RandomInsertion,
            sweeps: 0,
        });
    }
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    let r_obs_max = obstacles.iter().map(|o| o.1).fold(0.0, f64::max);
    for a in 0..3 {
        // Minimum image must be unique: length >= 2 × (largest contact distance + skin).
        let min = 2.0 * (2.0 * r_max.max(r_obs_max) + 0.3 * r_max);
        if region.periodic[a] && len[a] < min {
            return Err(PackingError::PeriodicTooShort {
                axis: a,
                length: len[a],
                min,
            });
        }
    }
    let v_region = region.volume();
    let phi_particles = sphere_volume(radii) / v_region;
    let phi_obstacles = obstacles
        .iter()
        .map(|(c, r)| {
            let mut cw = *c;
            geom.wrap(&mut cw);
            sphere_volume_in_region(&geom, &cw, *r)
        })
        .sum::<f64>()
        / v_region
        + 0.0; // an empty sum is -0.0
    let phi = phi_particles + phi_obstacles;
    // Relative slack so that `radii_for_fraction(.., max_fraction)` itself is accepted.
    if phi > opts.max_fraction * (1.0 + 1e-9) {
        return Err(PackingError::FractionInfeasible {
            phi,
            phi_particles,
            phi_obstacles,
            max: opts.max_fraction,
        });
    }

    // --- insertion --------------------------------------------------------------------------
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut sys = System::new(geom, radii, obstacles);
    if phi <= opts.random_insertion_max_fraction
        && sys
            .insert(1.0, &mut rng, opts.max_insertion_attempts)
            .is_ok()
    {
        let max_ov = sys.measure_overlap();
        return Ok(Packing {
            centres: sys.x,
            radii: radii.to_vec(),
            achieved_phi: phi_particles,
            max_overlap_over_d: max_ov,
            method: PackingMethod::RandomInsertion,
            sweeps: 0,
        });
    }
    let mut s = (opts.growth_start_fraction / phi).cbrt().min(0.9);
    let mut tries = 0;
    loop {
        match sys.insert(s, &mut rng, opts.max_insertion_attempts) {
            Ok(()) => break,
            Err(e) => {
                tries += 1;
                if tries >= 12 {
                    return Err(e);
                }
                s *= 0.9;
            }
        }
    }

    // --- growth with relaxation -------------------------------------------------------------
    // Grow the radius scale in adaptive steps and relax after each (athermal compression). A
    // stage that does not relax within its budget is undone (back to the last relaxed state)
    // and retried with half the step. When the athermal compression jams, the packing is
    // backed off and compressed again with thermal motion (`anneal`), which lets the spheres
    // rearrange (and layer at the walls); the thermal compression is retried more slowly if
    // the athermal growth jams again.
    let target = 0.5 * tol;
    let g_max = opts.growth_step.max(0.0005);
    let mut g = opts.growth_step;
    let mut sweeps = 0usize;
    let mut s_ok = s;
    let mut x_ok = sys.x.clone();
    let mut anneals = 0usize;
    let d_min = 2.0 * radii.iter().cloned().fold(f64::INFINITY, f64::min);
    let debug = std::env::var_os("JAMFLOW_PACK_DEBUG").is_some();
    loop {
        let left = opts.max_sweeps.saturating_sub(sweeps);
        let out = sys.relax(s, target, left.min(STAGE_SWEEPS));
        sweeps += out.iters;
        if debug {
            eprintln!(
                "stage s={s:.5} g={g:.5} iters={} max_ov={:.5} conv={}",
                out.iters, out.max_ov, out.converged
            );
        }
        if out.converged {
            if s >= 1.0 {
                break;
            }
            s_ok = s;
            x_ok.clone_from(&sys.x);
            if out.iters < STAGE_SWEEPS / 10 {
                g = (g * 1.25).min(g_max);
            }
            s = (s * (1.0 + g)).min(1.0);
            continue;
        }
        let fail = |sweeps, s, max_ov| PackingError::NotConverged {
            sweeps,
            scale: s,
            max_overlap_over_d: max_ov,
            tolerance: tol,
        };
        if sweeps >= opts.max_sweeps {
            return Err(fail(sweeps, s, out.max_ov));
        }
        if anneals < opts.anneal_attempts && (anneals == 0 || 0.5 * g < ANNEAL_BELOW_STEP) {
            let rate = opts.anneal_rate * 0.25f64.powi(anneals as i32);
            anneals += 1;
            sys.x.clone_from(&x_ok);
            let s_from = s_ok * (1.0 - ANNEAL_BACK_OFF);
            let steps = (2.0 * (1.0 / s_from).ln() / rate) as usize + ANNEAL_EXTRA_STEPS;
            let steps = steps.min(opts.max_sweeps.saturating_sub(sweeps));
            let v_t = opts.thermal_velocity * d_min;
            let (s_reached, used) =
                sys.anneal(s_from, 1.0, rate, v_t, ANNEAL_MEAN_OVERLAP, steps, &mut rng);
            sweeps += used;
            if debug {
                eprintln!("anneal #{anneals}: scale {s_from:.5} -> {s_reached:.5} in {used} steps");
            }
            // Fallback state: the annealed configuration at the backed-off scale.
            let annealed = sys.x.clone();
            let back = sys.relax(s_from, target, STAGE_SWEEPS);
            sweeps += back.iters;
            if back.converged {
                s_ok = s_from;
                x_ok.clone_from(&sys.x);
            }
            sys.x = annealed;
            s = s_reached;
            g = opts.growth_step;
            continue;
        }
        g *= 0.5;
        if g < MIN_GROWTH_STEP {
            return Err(fail(sweeps, s, out.max_ov));
        }
        sys.x.clone_from(&x_ok);
        s = (s_ok * (1.0 + g)).min(1.0);
    }
    let max_ov = sys.measure_overlap();
    if max_ov >= tol {
        return Err(PackingError::NotConverged {
            sweeps,
            scale: 1.0,
            max_overlap_over_d: max_ov,
            tolerance: tol,
        });
    }
    Ok(Packing {
        centres: sys.x,
        radii: radii.to_vec(),
        achieved_phi: phi_particles,
        max_overlap_over_d: max_ov,
        method: PackingMethod::GrowthRelaxation,
        sweeps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    /// The paper's duct in metres: 50 × 7.2 × 7.2 mm, x periodic, y/z walls.
    fn duct() -> PackingRegion {
        PackingRegion::new([0.0; 3], [0.050, 0.0072, 0.0072], [true, false, false])
    }

    const D: f64 = 1e-3;

    /// Every sphere lies inside the walls; the reported overlap matches a brute-force check.
    fn check(region: &PackingRegion, p: &Packing, obstacles: &[([f64; 3], f64)], tol: f64) {
        let len = region.lengths();
        for (c, &r) in p.centres.iter().zip(&p.radii) {
            for a in 0..3 {
                if region.periodic[a] {
                    assert!(c[a] >= region.lo[a] && c[a] < region.hi[a]);
                } else {
                    assert!(
                        c[a] - region.lo[a] >= r,
                        "axis {a}: {} < {r}",
                        c[a] - region.lo[a]
                    );
                    assert!(region.hi[a] - c[a] >= r, "axis {a}");
                }
            }
        }
        let n = p.centres.len();
        let mut worst: f64 = 0.0;
        let mi = |mut d: [f64; 3]| {
            for a in 0..3 {
                if region.periodic[a] {
                    d[a] -= len[a] * (d[a] / len[a]).round();
                }
            }
            dot(&d, &d).sqrt()
        };
        for i in 0..n {
            for j in i + 1..n {
                let dist = mi(sub(&p.centres[j], &p.centres[i]));
                let ov = p.radii[i] + p.radii[j] - dist;
                worst = worst.max(ov / (2.0 * p.radii[i].min(p.radii[j])));
            }
            for (oc, or) in obstacles {
                let dist = mi(sub(oc, &p.centres[i]));
                let ov = p.radii[i] + or - dist;
                worst = worst.max(ov / (2.0 * p.radii[i].min(*or)));
            }
        }
        assert!(worst < tol, "max overlap {worst}");
        assert!(
            (worst - p.max_overlap_over_d).abs() < 1e-9,
            "{worst} vs {}",
            p.max_overlap_over_d
        );
    }

    fn duct_case(phi: f64, n_expected: usize) -> Packing {
        let region = duct();
        let radii = radii_for_fraction(&region, D, phi);
        assert_eq!(radii.len(), n_expected);
        let t = Instant::now();
        let p = pack(&region, &radii, &[], &PackingOptions::default()).unwrap();
        eprintln!(
            "phi {phi}: N {} method {:?} sweeps {} max overlap {:.5} d, achieved {:.4}, {:.2} s",
            radii.len(),
            p.method,
            p.sweeps,
            p.max_overlap_over_d,
            p.achieved_phi,
            t.elapsed().as_secs_f64()
        );
        check(&region, &p, &[], 0.01);
        assert!(
            (p.achieved_phi - phi).abs() < 0.5 * PI / 6.0 * D * D * D / region.volume() + 1e-12
        );
        p
    }

    #[test]
    fn duct_reaches_phi_0_05_by_random_insertion() {
        let p = duct_case(0.05, 248);
        assert_eq!(p.method, PackingMethod::RandomInsertion);
        assert_eq!(p.max_overlap_over_d, 0.0);
    }

    #[test]
    fn duct_reaches_phi_0_30_without_overlaps() {
        duct_case(0.30, 1485);
    }

    #[test]
    fn duct_reaches_phi_0_60_by_growth_with_overlap_below_1_percent() {
        let p = duct_case(0.60, 2970);
        assert_eq!(p.method, PackingMethod::GrowthRelaxation);
    }

    fn small_duct(len_mm: f64) -> PackingRegion {
        PackingRegion::new(
            [0.0; 3],
            [len_mm * 1e-3, 0.0072, 0.0072],
            [true, false, false],
        )
    }

    #[test]
    fn radii_for_fraction_matches_paper_counts() {
        let region = duct();
        assert_eq!(radii_for_fraction(&region, D, 0.05).len(), 248);
        assert_eq!(radii_for_fraction(&region, D, 0.30).len(), 1485);
        assert_eq!(radii_for_fraction(&region, D, 0.60).len(), 2970);
        assert!(radii_for_fraction(&region, D, 0.30)
            .iter()
            .all(|&r| r == 0.5 * D));
    }

    #[test]
    fn same_seed_is_bit_identical_and_other_seed_differs() {
        let region = small_duct(15.0);
        for phi in [0.2, 0.55] {
            let radii = radii_for_fraction(&region, D, phi);
            let opts = PackingOptions {
                seed: 7,
                ..Default::default()
            };
            let a = pack(&region, &radii, &[], &opts).unwrap();
            let b = pack(&region, &radii, &[], &opts).unwrap();
            assert_eq!(a, b);
            for (x, y) in a.centres.iter().zip(&b.centres) {
                for k in 0..3 {
                    assert_eq!(x[k].to_bits(), y[k].to_bits());
                }
            }
            let c = pack(&region, &radii, &[], &PackingOptions { seed: 8, ..opts }).unwrap();
            assert_ne!(a.centres, c.centres);
            check(&region, &c, &[], 0.01);
        }
    }

    #[test]
    fn mixed_sizes_pack_to_0_55_keeping_input_order() {
        let region = small_duct(20.0);
        // Three sizes, 0.8/1.0/1.2 mm, interleaved (as drawn from a size distribution).
        let mut radii = Vec::new();
        let target = 0.55 * region.volume();
        let mut v = 0.0;
        let mut k = 0;
        while v < target {
            let r = [0.4e-3, 0.5e-3, 0.6e-3][k % 3];
            v += 4.0 / 3.0 * PI * r * r * r;
            radii.push(r);
            k += 1;
        }
        radii.pop();
        let p = pack(&region, &radii, &[], &PackingOptions::default()).unwrap();
        assert_eq!(p.radii, radii);
        assert_eq!(p.method, PackingMethod::GrowthRelaxation);
        check(&region, &p, &[], 0.01);
    }

    #[test]
    fn wall_lining_obstacles_are_respected() {
        // Hemispheres (d = 1 mm) centred on both y walls at a 1.25 mm pitch.
        let region = small_duct(20.0);
        let mut obstacles = Vec::new();
        for y in [0.0, 0.0072] {
            for i in 0..16 {
                for k in 0..6 {
                    let c = [(i as f64 + 0.5) * 1.25e-3, y, (k as f64 + 0.6) * 1.2e-3];
                    obstacles.push((c, 0.5e-3));
                }
            }
        }
        for phi in [0.3, 0.5, 0.55] {
            let radii = radii_for_fraction(&region, D, phi);
            let p = pack(&region, &radii, &obstacles, &PackingOptions::default()).unwrap();
            check(&region, &p, &obstacles, 0.01);
        }
    }

    #[test]
    fn sub_box_of_a_larger_domain_with_all_walls() {
        let region =
            PackingRegion::new([0.010, -0.002, 0.003], [0.020, 0.0052, 0.0102], [false; 3]);
        let radii = radii_for_fraction(&region, D, 0.5);
        let p = pack(&region, &radii, &[], &PackingOptions::default()).unwrap();
        check(&region, &p, &[], 0.01);
    }

    #[test]
    fn infeasible_requests_return_errors() {
        let region = duct();
        let opts = PackingOptions::default();
        let too_dense = radii_for_fraction(&region, D, 0.63);
        assert!(matches!(
            pack(&region, &too_dense, &[], &opts),
            Err(PackingError::FractionInfeasible { .. })
        ));
        // Obstacles count towards the fraction: a slab of spheres filling part of the box.
        let mut obstacles = Vec::new();
        for i in 0..50 {
            for j in 0..7 {
                for k in 0..7 {
                    let c = [
                        (i as f64 + 0.5) * 1e-3,
                        (j as f64 + 0.6) * 1e-3,
                        (k as f64 + 0.6) * 1e-3,
                    ];
                    obstacles.push((c, 0.5e-3));
                }
            }
        }
        let some = radii_for_fraction(&region, D, 0.3);
        let e = pack(&region, &some, &obstacles, &opts).unwrap_err();
        assert!(matches!(e, PackingError::FractionInfeasible { .. }), "{e}");
        assert!(e.to_string().contains("exceeds the feasible maximum"));
        assert!(matches!(
            pack(&region, &[0.004], &[], &opts),
            Err(PackingError::ParticleTooLarge { axis: 1, .. })
        ));
        assert!(matches!(
            pack(&region, &[0.5e-3, -1.0], &[], &opts),
            Err(PackingError::InvalidRadius { index: 1, .. })
        ));
        assert!(matches!(
            pack(&region, &[f64::NAN], &[], &opts),
            Err(PackingError::InvalidRadius { index: 0, .. })
        ));
        let flat = PackingRegion::new([0.0; 3], [0.01, 0.0, 0.01], [false; 3]);
        assert!(matches!(
            pack(&flat, &[0.5e-3], &[], &opts),
            Err(PackingError::InvalidRegion(_))
        ));
        let thin = PackingRegion::new([0.0; 3], [0.002, 0.01, 0.01], [true, false, false]);
        assert!(matches!(
            pack(&thin, &[0.5e-3], &[], &opts),
            Err(PackingError::PeriodicTooShort { axis: 0, .. })
        ));
        let bad = PackingOptions {
            max_overlap_fraction: 0.0,
            ..Default::default()
        };
        assert!(matches!(
            pack(&region, &some, &[], &bad),
            Err(PackingError::InvalidOptions(_))
        ));
        assert!(pack(&region, &[], &[], &opts).unwrap().centres.is_empty());
    }

    #[test]
    fn exhausted_sweep_budget_gives_not_converged_error() {
        let region = small_duct(15.0);
        let radii = radii_for_fraction(&region, D, 0.6);
        let opts = PackingOptions {
            max_sweeps: 50,
            ..Default::default()
        };
        let e = pack(&region, &radii, &[], &opts).unwrap_err();
        assert!(matches!(e, PackingError::NotConverged { .. }), "{e}");
        assert!(e.to_string().contains("did not converge after"));
    }

    /// Timing runs for docs/packing.md: `cargo test --release -p jamflow-dem -- --ignored
    /// --nocapture bench_`.
    fn bench_box(n: usize, phi: f64) {
        let v = n as f64 * PI / 6.0 * D * D * D / phi;
        let w = (v / (50.0 / 7.2)).cbrt();
        let region = PackingRegion::new([0.0; 3], [w * 50.0 / 7.2, w, w], [true, false, false]);
        let radii = radii_for_fraction(&region, D, phi);
        let t = Instant::now();
        let p = pack(&region, &radii, &[], &PackingOptions::default()).unwrap();
        eprintln!(
            "N {} phi {phi} box {:.2} x {:.2} x {:.2} mm: {:?}, {} sweeps, max overlap {:.5} d, {:.2} s",
            radii.len(),
            w * 50e3 / 7.2,
            w * 1e3,
            w * 1e3,
            p.method,
            p.sweeps,
            p.max_overlap_over_d,
            t.elapsed().as_secs_f64()
        );
        assert!(p.max_overlap_over_d < 0.01);
    }

    #[test]
    #[ignore]
    fn bench_30000_particles_at_0_60() {
        bench_box(30_000, 0.60);
    }

    #[test]
    #[ignore]
    fn bench_30000_particles_at_0_62() {
        bench_box(30_000, 0.62);
    }

    #[test]
    #[ignore]
    fn bench_duct_at_0_62() {
        let region = duct();
        let radii = radii_for_fraction(&region, D, 0.62);
        assert_eq!(radii.len(), 3069);
        for seed in 0..5 {
            let t = Instant::now();
            let opts = PackingOptions {
                seed,
                ..Default::default()
            };
            let p = pack(&region, &radii, &[], &opts).unwrap();
            eprintln!(
                "duct phi 0.62 seed {seed}: {} sweeps, max overlap {:.5} d, {:.2} s",
                p.sweeps,
                p.max_overlap_over_d,
                t.elapsed().as_secs_f64()
            );
            check(&region, &p, &[], 0.01);
        }
    }
}
