//! Number formatting for tick labels and legend text.

/// Tick label formatter for a linear axis spanning `lo..hi`.
pub(crate) fn linear_tick_formatter(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let span = hi - lo;
    let mag = lo.abs().max(hi.abs());
    let sci = !(1e-3..1e5).contains(&mag);
    // enough decimals to tell ticks about span/10 apart
    let decimals = (2.0 - span.log10().floor()).clamp(0.0, 12.0) as usize;
    move |&v: &f64| {
        if v.abs() <= span * 1e-9 {
            return "0".to_string();
        }
        if sci {
            trim_sci(&format!("{:.2e}", v))
        } else {
            trim_zeros(&format!("{:.*}", decimals, v))
        }
    }
}

/// Tick label formatter for a log axis.
pub(crate) fn log_tick(v: &f64) -> String {
    let v = *v;
    let a = v.abs();
    if !(1e-2..1e4).contains(&a) {
        trim_sci(&format!("{:.1e}", v))
    } else {
        let decimals = (2.0 - a.log10().floor()).clamp(0.0, 6.0) as usize;
        trim_zeros(&format!("{:.*}", decimals, v))
    }
}

/// `v` with `sig` significant digits, for legend text (`1.23e-5`, `0.0123`, `1234`).
pub(crate) fn fmt_sig(v: f64, sig: usize) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        trim_sci(&format!("{:.*e}", sig.saturating_sub(1), v))
    } else {
        let decimals = (sig as f64 - 1.0 - a.log10().floor()).max(0.0) as usize;
        trim_zeros(&format!("{:.*}", decimals, v))
    }
}

/// Tick labels use U+2212 MINUS SIGN (as wide as `+`) instead of the hyphen.
pub(crate) fn typographic_minus(s: &str) -> String {
    s.replace('-', "\u{2212}")
}

fn trim_zeros(s: &str) -> String {
    let t = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    };
    if t == "-0" {
        "0".to_string()
    } else {
        t.to_string()
    }
}

fn trim_sci(s: &str) -> String {
    match s.split_once('e') {
        Some((m, e)) => format!("{}e{}", trim_zeros(m), e),
        None => s.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_formats() {
        let f = linear_tick_formatter(0.0, 1.0);
        assert_eq!(f(&0.30000000000000004), "0.3");
        assert_eq!(f(&5.5e-17), "0");
        assert_eq!(f(&1.0), "1");
        let g = linear_tick_formatter(0.0, 2.0e5);
        assert_eq!(g(&150000.0), "1.5e5");
        let h = linear_tick_formatter(-250.0, 1250.0);
        assert_eq!(h(&-200.0), "-200");
        assert_eq!(log_tick(&1e-3), "1e-3");
        assert_eq!(log_tick(&20.0), "20");
        assert_eq!(fmt_sig(0.012345, 3), "0.0123");
        assert_eq!(fmt_sig(-1.5e-6, 3), "-1.5e-6");
    }
}
