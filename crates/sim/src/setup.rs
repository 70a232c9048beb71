//! Case → DEM world: particles (packings, lists, LAMMPS data), walls, periodic axes, the contact
//! model and the SPEC §1 time-step rule.

use std::path::Path;

use jamflow_dem::contact::{Damping, HertzMindlin, HookeHistory};
use jamflow_dem::neighbor::BoxDims;
use jamflow_dem::packing::{pack, radii_for_fraction, PackingOptions, PackingRegion};
use jamflow_dem::timestep::{self, StepRuleInput};
use jamflow_dem::{DemParams, Particles, PlaneWall, State};
use jamflow_io::case::{
    Boundary, Case, CaseError, ContactModelName, DampingMode, Source, StateName, TimeStep,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// The contact model chosen by the case (dispatched once, generically, at run time).
#[derive(Debug, Clone, Copy)]
pub enum AnyModel {
    Hooke(HookeHistory),
    Hertz(HertzMindlin),
}

/// A packing that was generated for one particle group.
#[derive(Debug, Clone, Serialize)]
pub struct PackingReport {
    pub group: usize,
    pub particles: usize,
    pub target_phi: f64,
    pub achieved_phi: f64,
    pub max_overlap_over_d: f64,
    pub method: String,
    pub sweeps: usize,
}

/// Everything needed to start a run.
pub struct Built {
    pub params: DemParams,
    pub model: AnyModel,
    pub particles: Particles,
    /// t_0 of the step rule (s).
    pub t0: f64,
    /// Largest allowed step (s).
    pub dt_max: f64,
    pub packings: Vec<PackingReport>,
    pub damping_mode: &'static str,
}

fn invalid(file: &str, key: &str, reason: String) -> CaseError {
    CaseError::Invalid {
        file: file.to_string(),
        key: key.to_string(),
        line: None,
        reason,
    }
}

/// Build the world inputs for a case. `case_dir` resolves relative file names.
pub fn build(case: &Case, file: &str, case_dir: &Path) -> Result<Built, CaseError> {
    let d = &case.domain;
    let periodic = [0, 1, 2].map(|a| d.boundary[a] == Boundary::Periodic);
    let mut walls = Vec::new();
    for a in 0..3 {
        if d.boundary[a] == Boundary::Wall {
            walls.push(PlaneWall::axis(a, d.lo[a], true));
            walls.push(PlaneWall::axis(a, d.hi[a], false));
        }
    }
    for w in &case.walls {
        walls.push(PlaneWall::new(w.point, w.normal));
    }
    if walls.len() > 8 {
        return Err(invalid(
            file,
            "walls",
            format!("at most 8 flat walls are supported (got {})", walls.len()),
        ));
    }

    // particles
    let mut p = Particles::default();
    let mut rng = ChaCha8Rng::seed_from_u64(case.run.seed ^ 0x5eed_0f1e_10c1);
    let mut packings = Vec::new();
    let mut next_id = 1u64;
    for (gi, g) in case.particles.iter().enumerate() {
        let state = match g.state {
            StateName::Moving => State::Moving,
            StateName::Fixed => State::Fixed,
            StateName::Held => State::Held,
        };
        let key = |k: &str| format!("particles[{gi}].{k}");
        let v0 = g.velocity.unwrap_or([0.0; 3]);
        let mut push = |p: &mut Particles, x, v, w, r, rho, rng: &mut ChaCha8Rng| {
            let mut v: [f64; 3] = v;
            if g.velocity_rms > 0.0 {
                for c in v.iter_mut() {
                    *c += g.velocity_rms * gaussian(rng);
                }
            }
            p.push(next_id, x, v, w, r, rho, state);
            next_id += 1;
        };
        match g.source {
            Source::Pack => {
                let dia = g.diameter.unwrap_or_default();
                let rho = g.density.unwrap_or_default();
                let (lo, hi) = match &g.region {
                    Some(r) => (r.lo, r.hi),
                    None => (d.lo, d.hi),
                };
                let spans = [0, 1, 2].map(|a| periodic[a] && lo[a] <= d.lo[a] && hi[a] >= d.hi[a]);
                let region_periodic = match g.region.as_ref().and_then(|r| r.periodic) {
                    Some(asked) => asked,
                    None => spans,
                };
                let region = PackingRegion {
                    lo,
                    hi,
                    periodic: region_periodic,
                };
                let radii = radii_for_fraction(&region, dia, g.phi.unwrap_or_default());
                // On an axis that the region wraps over its own length (shorter than the
                // domain's period) the packer sees every obstacle through that shorter period:
                // keep only the obstacles that reach the region without wrapping, so that
                // obstacles far along the domain (e.g. the pipe lining of a trial) do not land
                // inside the region. Their images at the region's other end remain (a thin
                // band there avoids them; docs/packing.md, "The duct's ends").
                let forced = [0, 1, 2].map(|a| region_periodic[a] && !spans[a]);
                let reach = 0.65 * dia; // the packer's own reach: r_max + its 0.3 r_max skin
                let obstacles: Vec<([f64; 3], f64)> =
                    p.x.iter()
                        .zip(p.radius.iter())
                        .filter(|(x, r)| {
                            (0..3).all(|a| {
                                !forced[a]
                                    || (x[a] + **r + reach >= lo[a] && x[a] - **r - reach <= hi[a])
                            })
                        })
                        .map(|(x, r)| (*x, *r))
                        .collect();
                let opts = PackingOptions {
                    seed: case
                        .run
                        .seed
                        .wrapping_mul(1_000_003)
                        .wrapping_add(gi as u64),
                    ..Default::default()
                };
                let pk = pack(&region, &radii, &obstacles, &opts)
                    .map_err(|e| invalid(file, &key("phi"), format!("packing failed: {e}")))?;
                for (c, r) in pk.centres.iter().zip(pk.radii.iter()) {
                    push(&mut p, *c, v0, [0.0; 3], *r, rho, &mut rng);
                }
                packings.push(PackingReport {
                    group: gi,
                    particles: pk.centres.len(),
                    target_phi: g.phi.unwrap_or_default(),
                    achieved_phi: pk.achieved_phi,
                    max_overlap_over_d: pk.max_overlap_over_d,
                    method: format!("{:?}", pk.method),
                    sweeps: pk.sweeps,
                });
            }
            Source::List => {
                let pos = g.positions.clone().unwrap_or_default();
                let diams = match (&g.diameters, g.diameter) {
                    (Some(ds), _) => ds.clone(),
                    (None, Some(dd)) => vec![dd; pos.len()],
                    _ => vec![],
                };
                for (x, dia) in pos.iter().zip(diams) {
                    push(
                        &mut p,
                        *x,
                        v0,
                        [0.0; 3],
                        0.5 * dia,
                        g.density.unwrap_or_default(),
                        &mut rng,
                    );
                }
            }
            Source::LammpsData => {
                let rel = g.file.clone().unwrap_or_default();
                let path = if rel.is_absolute() {
                    rel.clone()
                } else {
                    case_dir.join(&rel)
                };
                let text = std::fs::read_to_string(&path).map_err(|e| {
                    invalid(
                        file,
                        &key("file"),
                        format!("cannot read {}: {e}", path.display()),
                    )
                })?;
                let data = jamflow_dem::lammps::parse_data(&text)
                    .map_err(|e| invalid(file, &key("file"), format!("{}: {e}", path.display())))?;
                for a in &data.atoms {
                    let st = if g.fixed_types.contains(&a.atom_type) {
                        State::Fixed
                    } else {
                        state
                    };
                    let rho = g.density.unwrap_or(a.density);
                    let (v, w) = if st == State::Moving {
                        (g.velocity.unwrap_or(a.v), a.omega)
                    } else {
                        ([0.0; 3], [0.0; 3])
                    };
                    if let Some(ax) = jamflow_io::case::outside(case, a.x, 0.5 * a.diameter) {
                        return Err(invalid(
                            file,
                            &key("file"),
                            format!(
                                "atom {} lies outside the domain along {}",
                                a.id,
                                ["x", "y", "z"][ax]
                            ),
                        ));
                    }
                    if !(a.diameter > 0.0 && rho > 0.0) {
                        return Err(invalid(
                            file,
                            &key("file"),
                            format!("atom {} has a non-positive diameter or density", a.id),
                        ));
                    }
                    p.push(next_id, a.x, v, w, 0.5 * a.diameter, rho, st);
                    next_id += 1;
                }
            }
        }
    }
    let n_moving = p.n_moving();
    if n_moving == 0 {
        return Err(invalid(file, "particles", "no moving particles".into()));
    }

    // contact model
    let ct = &case.contact;
    let model = match ct.model {
        ContactModelName::Hooke => {
            let damping = match ct.damping {
                DampingMode::Gamma => Damping::Gamma,
                DampingMode::Restitution => Damping::Restitution { e: ct.restitution },
            };
            AnyModel::Hooke(HookeHistory::new(
                ct.kn, ct.kt, ct.gamma_n, ct.gamma_t, ct.mu, damping,
            ))
        }
        ContactModelName::Hertz => AnyModel::Hertz(HertzMindlin::new(
            ct.youngs_modulus.unwrap_or_default(),
            ct.poisson_ratio,
            ct.restitution,
            ct.mu,
        )),
    };

    // step rule
    let mut masses: Vec<(f64, f64)> = (0..p.len())
        .filter(|&i| p.state[i].is_moving())
        .map(|i| (p.mass[i], p.radius[i]))
        .collect();
    masses.sort_by(|a, b| a.0.total_cmp(&b.0));
    let has_imm = !walls.is_empty() || p.len() > n_moving;
    let inp = StepRuleInput {
        m1: masses[0].0,
        m2: masses.get(1).map(|m| m.0),
        has_immobile_or_walls: has_imm,
    };
    let meff_min = timestep::min_meff(&inp);
    let (t0, gmax) = match model {
        AnyModel::Hooke(m) => (
            timestep::hooke_t0(ct.kn, &inp),
            jamflow_dem::ContactModel::max_gamma_n(&m, meff_min),
        ),
        AnyModel::Hertz(m) => {
            let vmax = (0..p.len())
                .map(|i| p.v[i].iter().map(|c| c * c).sum::<f64>().sqrt())
                .fold(0.0, f64::max);
            let v = ct.impact_speed.unwrap_or((2.0 * vmax).max(0.1));
            let r = masses[0].1;
            let pair = inp
                .m2
                .map(|m2| m.contact_time(inp.m1 * m2 / (inp.m1 + m2), 0.5 * r, v))
                .unwrap_or(f64::INFINITY);
            let wall = if has_imm {
                m.contact_time(inp.m1, r, v)
            } else {
                f64::INFINITY
            };
            (pair.min(wall), 0.0)
        }
    };
    let nc = case.run.collision_steps;
    let dt_max = timestep::max_dt(t0, nc, gmax);
    let dt = match case.run.dt {
        TimeStep::Value(dt) => {
            timestep::check_dt(dt, t0, nc, gmax).map_err(|e| {
                invalid(
                    file,
                    "run.dt",
                    format!("{e}; use dt = \"auto\" for the largest allowed step ({dt_max:.4e} s)"),
                )
            })?;
            dt
        }
        _ => dt_max,
    };

    let dmin = p.radius.iter().cloned().fold(f64::INFINITY, f64::min) * 2.0;
    let rmax = p.radius.iter().cloned().fold(0.0, f64::max);
    let skin = ct
        .skin
        .unwrap_or(jamflow_dem::neighbor::DEFAULT_SKIN_OVER_DMIN * dmin);
    let bx = BoxDims {
        lo: d.lo,
        hi: d.hi,
        periodic,
    };
    for a in 0..3 {
        if periodic[a] && d.hi[a] - d.lo[a] <= 2.0 * (2.0 * rmax + skin) {
            return Err(invalid(file, "domain.hi", format!("periodic axis {} must be longer than twice the interaction range (2·(d_max + skin) = {:.4e} m)", ["x", "y", "z"][a], 2.0 * (2.0 * rmax + skin))));
        }
    }
    let params = DemParams {
        dt,
        skin,
        gravity: d.gravity,
        bx,
        walls,
        no_immobile_wrap: if ct.immobile_contacts_through_periodic {
            [false; 3]
        } else {
            periodic
        },
        sort_every: 20,
        max_overlap_fraction: ct.max_overlap,
        escape_margin: 0.0,
        reflect_lo: [false; 3],
        queued_reentry: [false; 3],
    };
    Ok(Built {
        params,
        model,
        particles: p,
        t0,
        dt_max,
        packings,
        damping_mode: match (ct.model, ct.damping) {
            (ContactModelName::Hertz, _) => "hertz-restitution",
            (_, DampingMode::Gamma) => "gamma",
            (_, DampingMode::Restitution) => "restitution",
        },
    })
}

/// Standard normal deviate (Box–Muller) from the named generator.
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.gen::<f64>().max(1e-300);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}
