//! Checks of a [`Figure`]'s data before anything is drawn; each message names what is wrong.

use crate::{CellMap, Figure};

/// `Err(message)` when `fig` cannot be drawn as given.
pub(crate) fn validate(fig: &Figure) -> Result<(), String> {
    for (name, r, log) in [
        ("x_range", fig.x_range, fig.log_x),
        ("y_range", fig.y_range, fig.log_y),
    ] {
        if let Some((lo, hi)) = r {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(format!("{name} ({lo}, {hi}) must be finite with lo < hi"));
            }
            if log && lo <= 0.0 {
                let axis = &name[..1];
                return Err(format!(
                    "{name} starts at {lo}, but a log {axis} axis needs lo > 0"
                ));
            }
        }
    }
    for s in &fig.series {
        for (what, v) in [
            ("error bars", &s.y_err),
            ("x error bars", &s.x_err),
            ("band values", &s.band),
        ] {
            if let Some(v) = v {
                if v.len() != s.points.len() {
                    return Err(format!(
                        "series {:?}: {} {what} for {} points",
                        s.label,
                        v.len(),
                        s.points.len()
                    ));
                }
            }
        }
    }
    for span in &fig.x_spans {
        if !(span.lo.is_finite() && span.hi.is_finite() && span.lo <= span.hi) {
            return Err(format!(
                "x span {:?} ({}, {}) must be finite with lo <= hi",
                span.label, span.lo, span.hi
            ));
        }
    }
    if let Some(map) = &fig.map {
        validate_map(map)?;
    }
    Ok(())
}

fn validate_map(map: &CellMap) -> Result<(), String> {
    for (axis, e) in [("x", &map.x_edges), ("y", &map.y_edges)] {
        if e.len() < 2 {
            return Err(format!(
                "cell map: {} {axis} edges, need at least 2",
                e.len()
            ));
        }
        if !e.iter().all(|v| v.is_finite()) || e.windows(2).any(|w| w[0] >= w[1]) {
            return Err(format!(
                "cell map: {axis} edges must be finite and increasing"
            ));
        }
    }
    let (nx, ny) = map.dims();
    if map.values.len() != nx * ny {
        return Err(format!(
            "cell map: {} values for {nx} x {ny} cells",
            map.values.len()
        ));
    }
    if let Some((lo, hi)) = map.range {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(format!(
                "cell map range ({lo}, {hi}) must be finite with lo < hi"
            ));
        }
    }
    Ok(())
}
