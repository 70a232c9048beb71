//! Mesh convergence of the single-phase orifice ΔP (45 mm → outlet):
//! `cargo run --release -p jamflow-fluid --example orifice_refine -- REFINE UB circle|square TRANSITS`
//! prints one JSON line with the time-averaged ΔP and its standard deviation.

use jamflow_fluid::cases::{orifice_dp, v11_expected_dp};
use jamflow_fluid::Convection;
use jamflow_geom::PipeShape;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let refine: usize = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let ub: f64 = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.1);
    let shape = if a.get(3).map(|s| s == "square").unwrap_or(false) {
        PipeShape::Square
    } else {
        PipeShape::Circle
    };
    let transits: f64 = a.get(4).and_then(|s| s.parse().ok()).unwrap_or(3.0);
    match orifice_dp(refine, ub, shape, Convection::LimitedLinear, transits) {
        Ok(r) => {
            let (e, vo, re) = v11_expected_dp(ub, shape);
            println!(
                "{}",
                serde_json::json!({"refine": refine, "ub": ub, "shape": format!("{shape:?}"), "transits": transits,
                    "dp_mean": r.dp_mean, "dp_std": r.dp_std, "steps": r.steps, "dt": r.dt,
                    "seconds_per_step": r.seconds_per_step, "v11_expected": e, "v_o": vo, "re_o": re,
                    "max_mass_imbalance": r.max_mass_imbalance})
            );
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
