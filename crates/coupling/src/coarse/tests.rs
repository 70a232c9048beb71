use std::sync::OnceLock;

use jamflow_fluid::grid::Grid;

use super::checks::*;
use super::*;

const METHODS: [SmoothingMethod; 2] = [SmoothingMethod::Implicit, SmoothingMethod::Split];

fn orifice() -> &'static Fractions {
    static F: OnceLock<Fractions> = OnceLock::new();
    F.get_or_init(|| orifice_fractions().expect("orifice grid"))
}

fn periodic_pipe() -> &'static Fractions {
    static F: OnceLock<Fractions> = OnceLock::new();
    F.get_or_init(|| periodic_pipe_fractions().expect("periodic pipe grid"))
}

fn opts(m: SmoothingMethod) -> SmoothingOptions {
    SmoothingOptions {
        bandwidth: B,
        steps: 4,
        method: m,
    }
}

/// Deterministic pseudo-random numbers in [0, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn all_grids() -> Vec<Fractions> {
    vec![
        variance_box([false; 3]),
        variance_box([true, false, false]),
        orifice().clone(),
        periodic_pipe().clone(),
    ]
}

fn sums_at_every_placement(m: SmoothingMethod) {
    let grids = all_grids();
    let cgs: Vec<CoarseGrid> = grids.iter().map(|f| f.coarse(opts(m))).collect();
    for p in v9_placements(&grids) {
        let (v, mo, fo) = particle_sums(&cgs[p.grid], p.x)
            .unwrap_or_else(|| panic!("{} is outside its grid", p.name));
        println!(
            "{m:?} {:<30} volume {v:.2e} momentum {mo:.2e} force {fo:.2e}",
            p.name
        );
        assert!(
            v <= 1e-12 && mo <= 1e-12 && fo <= 1e-12,
            "{m:?} {}: {v:e} {mo:e} {fo:e}",
            p.name
        );
    }
}

#[test]
fn volume_momentum_force_sums_are_conserved_at_every_placement_implicit() {
    sums_at_every_placement(SmoothingMethod::Implicit);
}

#[test]
fn volume_momentum_force_sums_are_conserved_at_every_placement_split() {
    sums_at_every_placement(SmoothingMethod::Split);
}

#[test]
fn placements_cover_solid_and_small_cut_cells() {
    for (name, fr) in [("orifice", orifice()), ("periodic pipe", periodic_pipe())] {
        let mut cuts: Vec<f64> = fr
            .cut
            .iter()
            .cloned()
            .filter(|&c| c > 0.0 && c < 1.0)
            .collect();
        cuts.sort_by(f64::total_cmp);
        println!(
            "{name}: {} cut cells, smallest {:?}",
            cuts.len(),
            &cuts[..cuts.len().min(6)]
        );
    }
    let f = orifice();
    let cg = f.coarse(opts(SmoothingMethod::Split));
    let grids = all_grids();
    let pl = v9_placements(&grids);
    let solid = pl.iter().find(|p| p.name == "orifice-solid-cell").unwrap();
    let c = cg.containing_cell(solid.x).unwrap();
    assert_eq!(f.cut[c], 0.0, "the solid-cell placement is in a solid cell");
    let h = cg.host_cell(solid.x).unwrap();
    assert!(f.cut[h] > 0.0 && h != c);
    let small = pl.iter().find(|p| p.name == "pipe-small-cut-cell").unwrap();
    let pp = periodic_pipe();
    let cs = pp
        .coarse(opts(SmoothingMethod::Split))
        .host_cell(small.x)
        .unwrap();
    assert!(
        pp.cut[cs] > 0.0 && pp.cut[cs] < 0.1,
        "small cut cell {}",
        pp.cut[cs]
    );
}

#[test]
fn implicit_mass_is_exact_even_with_a_loose_cg_tolerance() {
    let f = orifice();
    let mut cg = f.coarse(opts(SmoothingMethod::Implicit));
    cg.set_cg_tolerance(1e-2);
    cg.set_cg_max_iterations(3);
    let nc = f.grid.ncells();
    let vp = particle_volume();
    let mut q = vec![0.0; nc];
    let mut u = vec![0.0; nc];
    let mut rng = Lcg(7);
    let mut expect_u = 0.0;
    let mut n = 0;
    while n < 40 {
        let x = [0.072 * rng.next(), 0.0072 * rng.next(), 0.0072 * rng.next()];
        let c = cg.host_cell(x).unwrap();
        let ux = rng.next() - 0.5;
        cg.deposit(&mut q, c, vp);
        cg.deposit(&mut u, c, vp * ux);
        expect_u += vp * ux;
        n += 1;
    }
    let st = cg.smooth_many_with_stats(&mut [&mut q, &mut u]);
    println!("loose CG: {st:?}");
    assert!(
        st.max_residual > 1e-6 && st.max_mass_correction > 1e-10,
        "the loose solve must actually be inexact: {st:?}"
    );
    let ev = (cg.total(&q) - 40.0 * vp).abs() / (40.0 * vp);
    let eu = (cg.total(&u) - expect_u).abs() / (40.0 * vp);
    assert!(ev <= 1e-13 && eu <= 1e-13, "{ev:e} {eu:e}");
    assert!(q.iter().all(|&v| v >= 0.0));
}

#[test]
fn many_particles_with_mixed_signs_keep_all_sums_both_methods() {
    for grid in [orifice(), periodic_pipe()] {
        for m in METHODS {
            let cg = grid.coarse(opts(m));
            let g = grid.grid;
            let nc = g.ncells();
            let l: [f64; 3] = std::array::from_fn(|a| g.n[a] as f64 * g.h[a]);
            let mut fields = vec![vec![0.0; nc]; 4];
            let mut expect = [0.0; 4];
            let mut scale = [0.0; 4];
            let mut rng = Lcg(11);
            for _ in 0..300 {
                let x = std::array::from_fn(|a| l[a] * rng.next());
                let c = cg.host_cell(x).unwrap();
                let vp = particle_volume() * (0.5 + rng.next());
                let amt = [
                    vp,
                    vp * (rng.next() - 0.5),
                    vp * (rng.next() - 0.5),
                    1e-6 * (rng.next() - 0.5),
                ];
                for k in 0..4 {
                    cg.deposit(&mut fields[k], c, amt[k]);
                    expect[k] += amt[k];
                    scale[k] += amt[k].abs();
                }
            }
            let mut refs: Vec<&mut [f64]> = fields.iter_mut().map(|f| f.as_mut_slice()).collect();
            cg.smooth_many(&mut refs);
            for k in 0..4 {
                let e = (cg.total(&fields[k]) - expect[k]).abs() / scale[k];
                assert!(e <= 1e-12, "{m:?} field {k}: {e:e}");
            }
        }
    }
}

fn variance_test(m: SmoothingMethod) {
    let f = variance_box([false; 3]);
    let cg = f.coarse(opts(m));
    let (err, var) = variance_error(&cg);
    println!(
        "{m:?}: variances {var:?} vs b²/2 = {:e}; worst rel. error {err:e}",
        0.5 * B * B
    );
    assert!(err <= 0.05, "{m:?}: {err}");
    // On an unbounded grid the growth is exactly 2Δτ per axis per step; the box only clips tails.
    assert!(err <= 1e-3, "{m:?}: {err}");
}

#[test]
fn variance_is_half_b_squared_per_axis_away_from_walls_implicit() {
    variance_test(SmoothingMethod::Implicit);
}

#[test]
fn variance_is_half_b_squared_per_axis_away_from_walls_split() {
    variance_test(SmoothingMethod::Split);
}

#[test]
fn variance_scales_with_bandwidth_both_methods() {
    // b = 1.6 mm and 2.4 mm: var = b²/2 (the kernel really is the b of the options).
    let f = variance_box([false; 3]);
    for m in METHODS {
        for b in [1.6e-3, 2.4e-3] {
            let cg = f.coarse(SmoothingOptions {
                bandwidth: b,
                steps: 6,
                method: m,
            });
            let (err, var) = variance_error(&cg);
            assert!(err <= 0.01, "{m:?} b = {b}: {var:?}");
        }
    }
}

#[test]
fn wall_reflects_mass_and_bounds_the_normal_variance() {
    let f = variance_box([false; 3]);
    let g = f.grid;
    for m in METHODS {
        let cg = f.coarse(opts(m));
        let target = 0.5 * B * B;
        // Wall at x = 0 (cell i = 0), corner (0, 0, 0).
        for (name, ijk) in [("wall", [0, 12, 11]), ("corner", [0, 0, 0])] {
            let c = g.cell(ijk[0], ijk[1], ijk[2]);
            let mut q = vec![0.0; g.ncells()];
            cg.deposit(&mut q, c, particle_volume());
            cg.smooth(&mut q);
            let (mass, var) = moments(&cg, &q, g.cell_center(c));
            let e = (mass - particle_volume()).abs() / particle_volume();
            println!("{m:?} {name}: mass error {e:e}, var {var:?} (b²/2 = {target:e})");
            assert!(e <= 1e-12, "{m:?} {name}: mass {e:e}");
            assert!(
                var[0] < 0.8 * target && var[0] > 0.1 * target,
                "{m:?} {name}: {var:?}"
            );
            if name == "wall" {
                assert!((var[1] / target - 1.0).abs() <= 0.05);
                assert!((var[2] / target - 1.0).abs() <= 0.05);
            } else {
                assert!(var[1] < 0.8 * target && var[2] < 0.8 * target);
            }
            // The reflected field is monotone away from the wall along the particle's line.
            for i in 0..g.n[0] - 1 {
                let a = q[g.cell(i, ijk[1], ijk[2])];
                let b = q[g.cell(i + 1, ijk[1], ijk[2])];
                assert!(a >= b, "{m:?} {name}: not monotone at i = {i}");
            }
        }
    }
}

#[test]
fn zero_bandwidth_is_pcm_bit_exact() {
    for m in METHODS {
        assert!(pcm_bit_exact(orifice(), m), "{m:?}");
        // And smoothing an arbitrary field with b = 0 changes nothing.
        let cg = orifice().coarse(SmoothingOptions {
            bandwidth: 0.0,
            steps: 0,
            method: m,
        });
        let mut rng = Lcg(3);
        let q0: Vec<f64> = (0..orifice().grid.ncells()).map(|_| rng.next()).collect();
        let mut q = q0.clone();
        cg.smooth(&mut q);
        assert!(q.iter().zip(&q0).all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}

#[test]
fn tiny_bandwidth_approaches_pcm() {
    for m in METHODS {
        let f = variance_box([false; 3]);
        let cg = f.coarse(SmoothingOptions {
            bandwidth: 1e-6,
            steps: 4,
            method: m,
        });
        let g = f.grid;
        let c = g.cell(10, 12, 11);
        let mut q = vec![0.0; g.ncells()];
        cg.deposit(&mut q, c, 1.0);
        let peak = q[c];
        cg.smooth(&mut q);
        assert!((q[c] - peak).abs() / peak < 1e-5, "{m:?}");
    }
}

#[test]
fn periodic_wrap_gives_the_interior_profile_shifted_by_one_period() {
    let f = variance_box([true, false, false]);
    let g = f.grid;
    let n = g.n[0];
    for m in METHODS {
        let mut cg = f.coarse(opts(m));
        // Round-off comparison: converge the implicit solves fully.
        cg.set_cg_tolerance(1e-14);
        let (j, k) = (12, 11);
        let shift = n / 2;
        let mut edge = vec![0.0; g.ncells()];
        let mut mid = vec![0.0; g.ncells()];
        cg.deposit(&mut edge, g.cell(0, j, k), particle_volume());
        cg.deposit(&mut mid, g.cell(shift, j, k), particle_volume());
        cg.smooth_many(&mut [&mut edge, &mut mid]);
        let peak = mid.iter().cloned().fold(0.0, f64::max);
        let mut worst: f64 = 0.0;
        for c in 0..g.ncells() {
            let [i, jj, kk] = g.cell_ijk(c);
            let d = edge[c] - mid[g.cell((i + shift) % n, jj, kk)];
            worst = worst.max(d.abs() / peak);
        }
        println!("{m:?}: max |wrapped − shifted interior| / peak = {worst:e}");
        assert!(worst <= 1e-11, "{m:?}: {worst:e}");
        // Mass on the far side of the periodic boundary (i = n − 1) equals mass at i = 1.
        let (a, b) = (edge[g.cell(n - 1, j, k)], edge[g.cell(1, j, k)]);
        assert!((a - b).abs() <= 1e-11 * peak, "{m:?}: {a} vs {b}");
    }
}

#[test]
fn a_point_one_period_away_has_the_same_host_and_profile() {
    let f = variance_box([true, false, false]);
    let l = f.grid.n[0] as f64 * f.grid.h[0];
    for m in METHODS {
        let cg = f.coarse(opts(m));
        let x = [0.4e-3, 9.0e-3, 10.0e-3];
        let hosts: Vec<usize> = [0.0, l, -l, 3.0 * l]
            .iter()
            .map(|s| cg.host_cell([x[0] + s, x[1], x[2]]).unwrap())
            .collect();
        assert!(hosts.iter().all(|&h| h == hosts[0]), "{hosts:?}");
        let mut a = vec![0.0; f.grid.ncells()];
        let mut b = vec![0.0; f.grid.ncells()];
        cg.deposit_at(&mut a, x, 1.0).unwrap();
        cg.deposit_at(&mut b, [x[0] - l, x[1], x[2]], 1.0).unwrap();
        cg.smooth(&mut a);
        cg.smooth(&mut b);
        assert!(a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()));
        // Non-periodic sides: outside → None.
        assert_eq!(cg.host_cell([x[0], -1e-9, x[2]]), None);
        assert_eq!(cg.host_cell([x[0], x[1], 1.0]), None);
    }
}

#[test]
fn non_negative_fields_stay_non_negative() {
    for grid in [orifice(), periodic_pipe()] {
        for m in METHODS {
            let cg = grid.coarse(opts(m));
            let g = grid.grid;
            let l: [f64; 3] = std::array::from_fn(|a| g.n[a] as f64 * g.h[a]);
            let mut q = vec![0.0; g.ncells()];
            let mut rng = Lcg(5);
            for _ in 0..25 {
                let x = std::array::from_fn(|a| l[a] * rng.next());
                cg.deposit_at(&mut q, x, particle_volume()).unwrap();
            }
            // Also a deposit in the smallest cut cell (largest density jump).
            cg.deposit(&mut q, smallest_cut_cell(grid), particle_volume());
            cg.smooth(&mut q);
            let min = q.iter().cloned().fold(f64::INFINITY, f64::min);
            assert!(min >= 0.0, "{m:?}: min {min:e}");
            // Solid cells carry nothing.
            for c in 0..g.ncells() {
                if grid.cut[c] == 0.0 {
                    assert_eq!(q[c], 0.0);
                }
            }
        }
    }
}

#[test]
fn smooth_many_equals_smoothing_each_field() {
    // the orifice grid (open lines only) and a small periodic one (cyclic lines); the split
    // solver interleaves fields in groups of up to 8 (10 fields: a group of 8 and one of 2)
    let small = random_fractions(4);
    for f in [orifice(), &small] {
        for m in METHODS {
            let cg = f.coarse(opts(m));
            let nc = f.grid.ncells();
            let mut rng = Lcg(9);
            for nf in [2, 3, 5, 7, 10] {
                let base: Vec<Vec<f64>> = (0..nf)
                    .map(|_| (0..nc).map(|c| f.cut[c].min(rng.next())).collect())
                    .collect();
                let mut many = base.clone();
                let mut refs: Vec<&mut [f64]> = many.iter_mut().map(|v| v.as_mut_slice()).collect();
                cg.smooth_many(&mut refs);
                for (b, mm) in base.iter().zip(&many) {
                    let mut one = b.clone();
                    cg.smooth(&mut one);
                    assert!(
                        one.iter().zip(mm).all(|(x, y)| x.to_bits() == y.to_bits()),
                        "{m:?}, {nf} fields on {:?}",
                        f.grid.n
                    );
                }
            }
        }
    }
}

/// Random small geometry: some solid cells, closed and partly open faces, a periodic axis with
/// n = 5 (cyclic lines) and one with n = 2.
fn random_fractions(seed: u64) -> Fractions {
    let grid = Grid {
        n: [5, 2, 4],
        origin: [0.1, -0.2, 0.0],
        h: [1.0e-3, 0.8e-3, 0.9e-3],
        periodic: [true, true, false],
    };
    let mut rng = Lcg(seed);
    let cut: Vec<f64> = (0..grid.ncells())
        .map(|_| {
            let r = rng.next();
            if r < 0.1 {
                0.0
            } else if r < 0.2 {
                0.01 + 0.1 * rng.next()
            } else if r < 0.7 {
                1.0
            } else {
                0.05 + 0.95 * rng.next()
            }
        })
        .collect();
    let open = std::array::from_fn(|a| {
        (0..grid.nfaces(a))
            .map(|_| {
                let r = rng.next();
                if r < 0.12 {
                    0.0
                } else if r < 0.6 {
                    1.0
                } else {
                    0.1 + 0.9 * rng.next()
                }
            })
            .collect()
    });
    Fractions { grid, cut, open }
}

/// Dense reference: per-cell neighbours by index arithmetic and `cell_faces` (independent of the
/// face loop in the operator), Gaussian elimination with partial pivoting.
fn dense_step(f: &Fractions, axes: &[usize], dtau: f64, q: &[f64]) -> Vec<f64> {
    let g = f.grid;
    let rows: Vec<usize> = (0..g.ncells()).filter(|&c| f.cut[c] > 0.0).collect();
    let n = rows.len();
    let pos = |c: usize| rows.iter().position(|&r| r == c);
    let mut a = vec![vec![0.0; n + 1]; n];
    for (r, &c) in rows.iter().enumerate() {
        let cap = f.cut[c] * g.cell_volume();
        a[r][r] += cap / dtau;
        a[r][n] = cap / dtau * q[c];
        let ijk = g.cell_ijk(c);
        for &ax in axes {
            let (flo, fhi) = g.cell_faces(ax, c);
            for (side, face) in [(-1i64, flo), (1, fhi)] {
                let v = ijk[ax] as i64 + side;
                let nn = g.n[ax] as i64;
                let w = if g.periodic[ax] {
                    v.rem_euclid(nn)
                } else if v < 0 || v >= nn {
                    continue;
                } else {
                    v
                };
                let mut nb = ijk;
                nb[ax] = w as usize;
                let cn = g.cell(nb[0], nb[1], nb[2]);
                if cn == c || f.cut[cn] == 0.0 {
                    continue;
                }
                let k = f.open[ax][face] * g.face_area(ax) / g.h[ax];
                a[r][r] += k;
                a[r][pos(cn).unwrap()] -= k;
            }
        }
    }
    for col in 0..n {
        let p = (col..n)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap();
        a.swap(col, p);
        for i in col + 1..n {
            let fct = a[i][col] / a[col][col];
            for j in col..=n {
                a[i][j] -= fct * a[col][j];
            }
        }
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let mut s = a[i][n];
        for j in i + 1..n {
            s -= a[i][j] * x[j];
        }
        x[i] = s / a[i][i];
    }
    let mut out = q.to_vec();
    for (r, &c) in rows.iter().enumerate() {
        out[c] = x[r];
    }
    out
}

#[test]
fn both_methods_match_a_dense_reference_solve_on_random_cut_geometry() {
    for seed in 1..6 {
        let f = random_fractions(seed);
        let g = f.grid;
        let nc = g.ncells();
        let mut rng = Lcg(100 + seed);
        let q0: Vec<f64> = (0..nc)
            .map(|c| if f.cut[c] > 0.0 { rng.next() } else { 0.0 })
            .collect();
        let b = 1.5e-3;
        let steps = 2;
        let dtau = 0.25 * b * b / steps as f64;
        let mut full = q0.clone();
        let mut split = q0.clone();
        for _ in 0..steps {
            full = dense_step(&f, &[0, 1, 2], dtau, &full);
            for ax in 0..3 {
                split = dense_step(&f, &[ax], dtau, &split);
            }
        }
        for (m, reference) in [
            (SmoothingMethod::Implicit, &full),
            (SmoothingMethod::Split, &split),
        ] {
            let mut cg = f.coarse(SmoothingOptions {
                bandwidth: b,
                steps,
                method: m,
            });
            cg.set_cg_tolerance(1e-13);
            let mut q = q0.clone();
            cg.smooth(&mut q);
            let peak = reference.iter().cloned().fold(0.0, f64::max);
            let err = q
                .iter()
                .zip(reference.iter())
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
                / peak;
            assert!(err <= 1e-10, "seed {seed} {m:?}: {err:e}");
            let e = (cg.total(&q) - cg.total(&q0)).abs() / cg.total(&q0);
            assert!(e <= 1e-13, "seed {seed} {m:?}: mass {e:e}");
        }
        // The two methods differ (splitting error) but only at second order.
        let diff = full
            .iter()
            .zip(&split)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(diff > 0.0);
    }
}

#[test]
fn disconnected_regions_keep_their_own_mass_and_isolated_cells_are_not_hosts() {
    // A closed plane of faces at x-face index 6 splits the box; cell (2, 2, 2) is isolated.
    let mut f = box_fractions([12, 5, 5], [1e-3; 3], [false; 3]);
    let g = f.grid;
    for k in 0..5 {
        for j in 0..5 {
            let fi = g.face(0, [6, j, k]);
            f.open[0][fi] = 0.0;
        }
    }
    let iso = g.cell(2, 2, 2);
    for a in 0..3 {
        let (lo, hi) = g.cell_faces(a, iso);
        f.open[a][lo] = 0.0;
        f.open[a][hi] = 0.0;
    }
    for m in METHODS {
        let cg = f.coarse(opts(m));
        // A deposit into the isolated cell goes to the nearest connected cell.
        let host = cg.fluid_cell_for(iso);
        assert!(host != iso && g.cell_ijk(host)[0] < 6);
        let mut q = vec![0.0; g.ncells()];
        cg.deposit(&mut q, g.cell(4, 2, 2), 1.0);
        cg.deposit(&mut q, iso, 0.25);
        assert_eq!(q[iso], 0.0);
        // A value put there directly stays (the cell is its own component).
        q[iso] = 0.25 / cg.fluid_volume(iso);
        cg.smooth(&mut q);
        let right: f64 = (0..g.ncells())
            .filter(|&c| g.cell_ijk(c)[0] >= 6)
            .map(|c| q[c].abs())
            .sum();
        assert_eq!(right, 0.0, "{m:?}: mass crossed the closed plane");
        let e = (q[iso] * cg.fluid_volume(iso) - 0.25).abs();
        assert!(e <= 1e-15, "{m:?}: isolated cell {e:e}");
        assert!((cg.total(&q) - 1.5).abs() <= 1e-14);
    }
}

#[test]
fn host_cell_maps_solid_cells_to_the_nearest_fluid_cell() {
    let f = orifice();
    let cg = f.coarse(opts(SmoothingMethod::Split));
    let g = f.grid;
    let fluid: Vec<usize> = (0..g.ncells()).filter(|&c| f.cut[c] > 0.0).collect();
    let mut solid = 0;
    for c in 0..g.ncells() {
        if f.cut[c] > 0.0 {
            assert_eq!(cg.fluid_cell_for(c), c);
            continue;
        }
        solid += 1;
        let xc = g.cell_center(c);
        let d2 = |t: usize| {
            let y = g.cell_center(t);
            (0..3).map(|a| (y[a] - xc[a]).powi(2)).sum::<f64>()
        };
        let best = fluid
            .iter()
            .cloned()
            .min_by(|&a, &b| d2(a).total_cmp(&d2(b)).then(a.cmp(&b)))
            .unwrap();
        let got = cg.fluid_cell_for(c);
        assert!(
            (d2(got) - d2(best)).abs() <= 1e-12 * d2(best),
            "cell {c}: got {got}, nearest {best}"
        );
        // Deposits into a solid cell land in that fluid cell.
        let mut q = vec![0.0; g.ncells()];
        cg.deposit(&mut q, c, 1.0);
        assert_eq!(q[c], 0.0);
        assert!((cg.total(&q) - 1.0).abs() < 1e-15);
    }
    assert!(solid > 1000, "orifice grid has {solid} solid cells");
}

#[test]
fn interpolation_is_exact_for_linear_fields_and_falls_back_near_solid() {
    let f = variance_box([true, false, false]);
    let g = f.grid;
    let cg = f.coarse(opts(SmoothingMethod::Split));
    let lin = |x: [f64; 3]| 1.0 + 200.0 * x[1] - 50.0 * x[2];
    let q: Vec<f64> = (0..g.ncells()).map(|c| lin(g.cell_center(c))).collect();
    let x = [7.3e-3, 9.13e-3, 11.77e-3];
    assert!((cg.interpolate(&q, x) - lin(x)).abs() < 1e-12);
    // Periodic x: a field linear in x's periodic image is not linear, but the wrap is continuous.
    let qx: Vec<f64> = (0..g.ncells())
        .map(|c| (g.cell_ijk(c)[0] as f64).min(3.0))
        .collect();
    let a = cg.interpolate(&qx, [-1e-9, 9.13e-3, 11.77e-3]);
    let b = cg.interpolate(&qx, [1e-9, 9.13e-3, 11.77e-3]);
    assert!((a - b).abs() < 1e-5, "{a} {b}");
    // Zero gradient at a wall: below the first centre the value is the wall cell's.
    let y0 = [x[0], 0.1e-3, x[2]];
    let yc = [x[0], 0.5 * g.h[1], x[2]];
    assert!((cg.interpolate(&q, y0) - lin(yc)).abs() < 1e-12);
    assert!((cg.interpolate(&q, [x[0], -1.0, x[2]]) - lin(yc)).abs() < 1e-12);
    // Orifice: next to the pipe wall the stencil touches solid cells → host-cell value.
    let o = orifice();
    let co = o.coarse(opts(SmoothingMethod::Split));
    let qo: Vec<f64> = (0..o.grid.ncells()).map(|c| c as f64).collect();
    let xp = [0.0605, 0.0036, 0.0046];
    let h = co.host_cell(xp).unwrap();
    assert_eq!(co.interpolate(&qo, xp), qo[h]);
}

#[test]
fn new_rejects_invalid_inputs() {
    let f = box_fractions([4, 3, 2], [1e-3; 3], [false; 3]);
    let open = [&f.open[0][..], &f.open[1][..], &f.open[2][..]];
    let mk = |o: SmoothingOptions, cut: &[f64], open: [&[f64]; 3]| {
        CoarseGrid::new(&f.grid, cut, open, o).err()
    };
    let good = opts(SmoothingMethod::Implicit);
    assert!(mk(good, &f.cut, open).is_none());
    for b in [-1.0, f64::NAN, f64::INFINITY] {
        let o = SmoothingOptions {
            bandwidth: b,
            ..good
        };
        assert!(matches!(
            mk(o, &f.cut, open),
            Some(CoarseError::Bandwidth(_))
        ));
    }
    let o = SmoothingOptions { steps: 0, ..good };
    assert_eq!(mk(o, &f.cut, open), Some(CoarseError::Steps));
    assert!(matches!(
        mk(good, &f.cut[1..], open),
        Some(CoarseError::Length { .. })
    ));
    let mut bad = f.cut.clone();
    bad[3] = 1.5;
    assert!(matches!(
        mk(good, &bad, open),
        Some(CoarseError::Fraction { index: 3, .. })
    ));
    let mut bo = f.open[1].clone();
    bo[0] = f64::NAN;
    assert!(matches!(
        mk(good, &f.cut, [open[0], &bo, open[2]]),
        Some(CoarseError::Fraction { .. })
    ));
    let zero = vec![0.0; f.cut.len()];
    assert_eq!(mk(good, &zero, open), Some(CoarseError::NoFluid));
    let mut g = f.grid;
    g.h[1] = 0.0;
    assert!(matches!(
        CoarseGrid::new(&g, &f.cut, open, good),
        Err(CoarseError::Grid(_))
    ));
}

#[test]
fn options_serde_round_trip_and_defaults() {
    let o: SmoothingOptions = serde_json::from_str(r#"{"bandwidth": 0.0015}"#).unwrap();
    assert_eq!(o.steps, 4);
    assert_eq!(o.method, SmoothingMethod::Implicit);
    let s: SmoothingOptions =
        serde_json::from_str(r#"{"bandwidth": 0.001, "steps": 3, "method": "split"}"#).unwrap();
    assert_eq!(s.method, SmoothingMethod::Split);
    assert!(serde_json::from_str::<SmoothingOptions>(r#"{"bandwidth": 1, "foo": 2}"#).is_err());
    let d = SmoothingOptions::for_diameter(1e-3);
    assert_eq!(d.bandwidth, 2e-3);
    assert_eq!(d.steps, 4);
}

/// Wall-clock cost on the paper's orifice grid (printed, not asserted: the machine is shared).
/// Each figure is the best of 3 repetitions of `reps` coupling steps of 10 fields.
#[test]
fn smoothing_cost_on_the_orifice_grid() {
    use std::time::Instant;
    let f = orifice();
    let nc = f.grid.ncells();
    let fluid = f.cut.iter().filter(|&&c| c > 0.0).count();
    let mut rng = Lcg(1);
    let base: Vec<Vec<f64>> = (0..10)
        .map(|_| {
            let mut q = vec![0.0; nc];
            for _ in 0..200 {
                let c = (rng.next() * nc as f64) as usize;
                q[c.min(nc - 1)] += rng.next();
            }
            q.iter()
                .enumerate()
                .map(|(c, &v)| if f.cut[c] > 0.0 { v } else { 0.0 })
                .collect()
        })
        .collect();
    let cases = [
        (SmoothingMethod::Split, None),
        (SmoothingMethod::Implicit, None),
        (SmoothingMethod::Implicit, Some(1e-12)),
        (SmoothingMethod::Implicit, Some(1e-8)),
        (SmoothingMethod::Split, None),
        (SmoothingMethod::Implicit, None),
    ];
    for (m, tol) in cases {
        let t0 = Instant::now();
        let mut cg = f.coarse(opts(m));
        let t_new = t0.elapsed().as_secs_f64();
        if let Some(t) = tol {
            cg.set_cg_tolerance(t);
        }
        let reps = if m == SmoothingMethod::Split { 20 } else { 3 };
        let mut fields = base.clone();
        let mut st = SmoothStats::default();
        let (mut best_many, mut best_one) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..3 {
            let t1 = Instant::now();
            for _ in 0..reps {
                fields.clone_from(&base);
                let mut refs: Vec<&mut [f64]> =
                    fields.iter_mut().map(|v| v.as_mut_slice()).collect();
                st = cg.smooth_many_with_stats(&mut refs);
            }
            best_many = best_many.min(t1.elapsed().as_secs_f64() / (reps * 10) as f64);
            let t2 = Instant::now();
            for _ in 0..reps {
                for (fl, b) in fields.iter_mut().zip(&base) {
                    fl.clone_from(b);
                    cg.smooth(fl);
                }
            }
            best_one = best_one.min(t2.elapsed().as_secs_f64() / (reps * 10) as f64);
        }
        println!(
            "TIMING {m:?} (CG tol {:e}) on {:?} ({nc} cells, {fluid} with fluid), b = {B}, N = 4: \
             new {:.2} ms, smooth_many(10 fields) {:.0} µs/field, smooth {:.0} µs/field, \
             CG iterations per field {:.1}",
            cg.cg_tolerance(),
            f.grid.n,
            t_new * 1e3,
            best_many * 1e6,
            best_one * 1e6,
            st.cg_iterations as f64 / 10.0
        );
        for (fl, b) in fields.iter().zip(&base) {
            let e = (cg.total(fl) - cg.total(b)).abs() / cg.total(b);
            assert!(e <= 1e-12);
        }
    }
    // the coupler's own calls per coupling step with the split solver: the fluid velocity
    // (3 fields), then φ_s, the momentum and the drag source (7 fields)
    let cg = f.coarse(opts(SmoothingMethod::Split));
    let (mut three, mut seven) = (base[..3].to_vec(), base[3..].to_vec());
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let reps = 20;
        let mut spent = 0.0;
        for _ in 0..reps {
            three.clone_from_slice(&base[..3]);
            seven.clone_from_slice(&base[3..]);
            let t = Instant::now();
            let mut r3: Vec<&mut [f64]> = three.iter_mut().map(|v| v.as_mut_slice()).collect();
            cg.smooth_many(&mut r3);
            let mut r7: Vec<&mut [f64]> = seven.iter_mut().map(|v| v.as_mut_slice()).collect();
            cg.smooth_many(&mut r7);
            spent += t.elapsed().as_secs_f64();
        }
        best = best.min(spent / reps as f64);
    }
    println!(
        "TIMING Split, the coupler's calls of one coupling step (3 + 7 fields): {:.0} µs",
        best * 1e6
    );
    // the coupler's 7-field set on a two-thread pool (runs with two or more DEM threads): as
    // one group, and as groups of four and three side by side (the coupler's split); the same
    // for the 3-field set split 2 + 1, which the coupler does not do
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    for (name, set, at) in [("7 fields", &base[3..], 4), ("3 fields", &base[..3], 2)] {
        let mut fields = set.to_vec();
        let (mut whole, mut split) = (f64::INFINITY, f64::INFINITY);
        pool.install(|| {
            for _ in 0..5 {
                for two in [false, true] {
                    let t = Instant::now();
                    for _ in 0..20 {
                        fields.clone_from_slice(set);
                        let mut r: Vec<&mut [f64]> =
                            fields.iter_mut().map(|v| v.as_mut_slice()).collect();
                        if two {
                            let (a, b) = r.split_at_mut(at);
                            rayon::join(|| cg.smooth_many(a), || cg.smooth_many(b));
                        } else {
                            cg.smooth_many(&mut r);
                        }
                    }
                    let e = t.elapsed().as_secs_f64() / 20.0;
                    if two {
                        split = split.min(e);
                    } else {
                        whole = whole.min(e);
                    }
                }
            }
        });
        println!(
            "TIMING Split, {name} on two threads: one group {:.0} µs, two groups side by side {:.0} µs",
            whole * 1e6,
            split * 1e6
        );
    }
}

#[test]
fn v9_checks_all_pass() {
    let checks = v9_checks();
    for c in &checks {
        println!(
            "{} pass={} measured={} note={}",
            c.id,
            c.pass,
            c.measured,
            c.note.as_deref().unwrap_or("")
        );
    }
    assert_eq!(checks.len(), 12);
    for base in [
        "V9-volume-sum",
        "V9-momentum-sum",
        "V9-force-sum",
        "V9-variance",
        "V9-pcm-limit",
        "V9-wall-reflection",
    ] {
        for id in [base.to_string(), format!("{base}-split")] {
            let c = checks.iter().find(|c| c.id == id).expect(&id);
            assert!(c.pass, "{id}: {:?}", c);
        }
    }
}

#[test]
fn isolated_sliver_cells_pass_their_deposit_to_a_connected_cell() {
    // In a periodic pipe of radius 3 mm (8³ samples) some cut cells have fluid but every face
    // closed (face centres in the solid); a particle there is hosted by the nearest connected
    // cell and is smoothed.
    let f = &periodic_pipe_fractions_with(0.003, 8).unwrap();
    let g = f.grid;
    let fluid: Vec<bool> = f.cut.iter().map(|&c| c > 0.0).collect();
    let k = conductances(&g, &fluid, [&f.open[0], &f.open[1], &f.open[2]]);
    let isolated: Vec<usize> = (0..g.ncells())
        .filter(|&c| {
            fluid[c]
                && (0..3).all(|a| {
                    let (l, h) = g.cell_faces(a, c);
                    k[a][l] == 0.0 && k[a][h] == 0.0
                })
        })
        .collect();
    println!("periodic pipe: {} isolated fluid cells", isolated.len());
    assert!(
        !isolated.is_empty(),
        "the test geometry must have isolated cut cells"
    );
    for m in METHODS {
        let cg = f.coarse(opts(m));
        for &c in &isolated {
            let h = cg.host_cell(g.cell_center(c)).unwrap();
            assert!(h != c && f.cut[h] > 0.0 && cg.fluid_cell_for(h) == h);
            let mut q = vec![0.0; g.ncells()];
            cg.deposit(&mut q, c, particle_volume());
            assert_eq!(q[c], 0.0);
            let peak = q[h];
            cg.smooth(&mut q);
            assert!(q[h] < 0.5 * peak, "{m:?}: the deposit must spread");
            let e = (cg.total(&q) - particle_volume()).abs() / particle_volume();
            assert!(e <= 1e-12);
        }
    }
}
