//! The colour scale of cell maps (viridis) and "nice" tick values for the colour bar.
//!
//! Viridis (van der Walt & Smith, matplotlib's default) runs from dark purple to yellow with
//! lightness rising monotonically, so the order of values reads in grey-scale print and for
//! colour-blind readers. Here it is the piecewise-linear interpolation of nine published stops.

/// Viridis at `t = 0, 1/8, …, 1` (sRGB).
const VIRIDIS: [[u8; 3]; 9] = [
    [0x44, 0x01, 0x54],
    [0x47, 0x2c, 0x7a],
    [0x3b, 0x52, 0x8b],
    [0x2c, 0x72, 0x8e],
    [0x21, 0x91, 0x8c],
    [0x28, 0xae, 0x80],
    [0x5e, 0xc9, 0x62],
    [0xad, 0xdc, 0x30],
    [0xfd, 0xe7, 0x25],
];

/// Colour of a cell without data.
pub(crate) const NO_DATA: [u8; 3] = [225, 225, 225];

/// Viridis colour of `t` in `[0, 1]` (clamped; a non-finite `t` gives [`NO_DATA`]).
pub(crate) fn viridis(t: f64) -> [u8; 3] {
    if !t.is_finite() {
        return NO_DATA;
    }
    let s = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let i = (s.floor() as usize).min(VIRIDIS.len() - 2);
    let f = s - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |k: usize| (f64::from(a[k]) + f * (f64::from(b[k]) - f64::from(a[k]))).round() as u8;
    [mix(0), mix(1), mix(2)]
}

/// Colour of value `v` on the scale `lo..hi`.
pub(crate) fn scale_color(v: f64, (lo, hi): (f64, f64)) -> [u8; 3] {
    if !v.is_finite() {
        return NO_DATA;
    }
    viridis((v - lo) / (hi - lo))
}

/// Relative luminance (Rec. 709 weights on linearised sRGB), `0..=1` (for the monotonicity
/// test of the scale).
#[cfg(test)]
pub(crate) fn luminance(c: [u8; 3]) -> f64 {
    let lin = |u: u8| {
        let v = f64::from(u) / 255.0;
        if v <= 0.040_45 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    };
    0.2126 * lin(c[0]) + 0.7152 * lin(c[1]) + 0.0722 * lin(c[2])
}

/// Round tick values in `lo..=hi`: steps of 1, 2 or 5 times a power of ten, about `n` of them.
pub(crate) fn nice_ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite() && hi > lo) || n == 0 {
        return Vec::new();
    }
    let raw = (hi - lo) / n as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last)
        .map(|k| k as f64 * step)
        .map(|v| if v.abs() < 1e-12 * step { 0.0 } else { v })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_lightness_is_monotone_and_ends_match_the_stops() {
        let mut prev = -1.0;
        for k in 0..=512 {
            let l = luminance(viridis(f64::from(k) / 512.0));
            // 8-bit rounding of one channel may cost at most one step's worth of luminance
            assert!(
                l >= prev - 1e-3,
                "luminance never falls, step {k}: {l} after {prev}"
            );
            prev = l;
        }
        let coarse: Vec<f64> = (0..=64)
            .map(|k| luminance(viridis(f64::from(k) / 64.0)))
            .collect();
        assert!(
            coarse.windows(2).all(|w| w[1] > w[0]),
            "strictly rising at 1/64 steps"
        );
        assert!(
            VIRIDIS
                .windows(2)
                .all(|w| luminance(w[1]) > luminance(w[0])),
            "the stops rise strictly"
        );
        assert_eq!(viridis(0.0), VIRIDIS[0]);
        assert_eq!(viridis(1.0), VIRIDIS[8]);
        assert_eq!(viridis(-3.0), VIRIDIS[0]);
        assert_eq!(viridis(f64::NAN), NO_DATA);
        assert_eq!(scale_color(5.0, (0.0, 10.0)), viridis(0.5));
    }

    #[test]
    fn nice_ticks_are_round_and_inside() {
        let t = nice_ticks(0.0, 1.0, 5);
        let want = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0];
        assert_eq!(t.len(), want.len(), "{t:?}");
        assert!(
            t.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12),
            "{t:?}"
        );
        let t = nice_ticks(0.13, 0.87, 4);
        assert!(t.iter().all(|&v| (0.13..=0.87).contains(&v)), "{t:?}");
        assert_eq!(t.len(), 4);
        assert!(nice_ticks(1.0, 1.0, 5).is_empty());
    }
}
