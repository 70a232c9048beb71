use jamflow_dem::validate::*;
use jamflow_dem::*;
use std::time::Instant;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let sys = args.get(1).cloned().unwrap_or("phi060_N2970".into());
    let t = std::fs::read_to_string(format!("/work/shared/anchors/data/{sys}.data")).unwrap();
    let data = jamflow_dem::lammps::parse_data(&t).unwrap();
    let p = particles_from_data(&data, &[]);
    let n = p.len();
    let mut params = lammps_params(&data, 2e-6);
    params.sort_every = 20;
    let mut w = DemWorld::new(params, HookeHistory::paper_table1(), p, 1);
    w.setup().unwrap();
    let warm: u64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(5000);
    w.run(warm).unwrap();
    let steps: u64 = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(5000);
    let t0 = Instant::now();
    let mut tf = 0.0;
    for _ in 0..steps {
        let a = Instant::now();
        w.compute_forces(true);
        tf += a.elapsed().as_secs_f64();
    }
    let total = t0.elapsed().as_secs_f64();
    println!(
        "{sys}: compute_forces only: {:.1} ns/particle ({} entries/particle, {} contacts)",
        tf / (steps as f64 * n as f64) * 1e9,
        w.state.nl.len() as f64 / n as f64,
        w.state.last.pair_contacts
    );
    let t0 = Instant::now();
    w.run(steps).unwrap();
    let full = t0.elapsed().as_secs_f64();
    println!(
        "full step: {:.1} ns/particle; rebuilds {}",
        full / (steps as f64 * n as f64) * 1e9,
        w.state.rebuilds
    );
    let _ = total;
}
