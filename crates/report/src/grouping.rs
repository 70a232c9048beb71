//! Grouping of sweep rows by a float key (R, φ0 or U_b), equal within a relative 1e-9.

/// Whether two keys are the same sweep value.
pub(crate) fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

/// The distinct finite values of `keys`, sorted.
pub(crate) fn distinct(keys: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = keys.filter(|k| k.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| same(*a, *b));
    v
}

/// `rows` split by `key`, groups in increasing key order, rows in their given order.
pub(crate) fn group_by<'a, T>(rows: &[&'a T], key: impl Fn(&T) -> f64) -> Vec<(f64, Vec<&'a T>)> {
    distinct(rows.iter().map(|r| key(r)))
        .into_iter()
        .map(|k| {
            let members = rows.iter().copied().filter(|r| same(key(r), k)).collect();
            (k, members)
        })
        .collect()
}

/// The key among `rows` whose group spans the most distinct `spread` values (ties: more rows,
/// then the smaller key); `None` for no rows.
pub(crate) fn busiest_key<T>(
    rows: &[&T],
    key: impl Fn(&T) -> f64,
    spread: impl Fn(&T) -> f64,
) -> Option<f64> {
    group_by(rows, &key)
        .into_iter()
        .map(|(k, g)| {
            let n_spread = distinct(g.iter().map(|r| spread(r))).len();
            (k, n_spread, g.len())
        })
        // max by (spread, rows); among equals the first (smallest key) wins
        .fold(None, |best: Option<(f64, usize, usize)>, c| match best {
            Some(b) if (b.1, b.2) >= (c.1, c.2) => Some(b),
            _ => Some(c),
        })
        .map(|(k, _, _)| k)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_by_tolerant_keys_in_order() {
        let rows = [(2.4, 1), (1.2, 2), (2.4 + 1e-12, 3), (f64::NAN, 4)];
        let refs: Vec<&(f64, i32)> = rows.iter().collect();
        let g = group_by(&refs, |r| r.0);
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].0, 1.2);
        assert_eq!(g[1].1.iter().map(|r| r.1).collect::<Vec<_>>(), vec![1, 3]);
    }

    #[test]
    fn busiest_key_prefers_spread_then_rows_then_small_keys() {
        // (key, spread)
        let rows = [
            (0.1, 1.0),
            (0.1, 2.0),
            (0.2, 1.0),
            (0.2, 1.0),
            (0.2, 1.0),
            (0.3, 5.0),
            (0.3, 6.0),
        ];
        let refs: Vec<&(f64, f64)> = rows.iter().collect();
        assert_eq!(busiest_key(&refs, |r| r.0, |r| r.1), Some(0.1));
        assert_eq!(busiest_key::<(f64, f64)>(&[], |r| r.0, |r| r.1), None);
    }
}
