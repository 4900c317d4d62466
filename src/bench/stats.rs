//! Order statistics of timing samples.

/// Median and 95th percentile (nearest rank) of `v`; (NaN, NaN) when empty.
pub fn median_p95(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let rank = |q: f64| s[((s.len() - 1) as f64 * q).round() as usize];
    (rank(0.5), rank(0.95))
}

#[cfg(test)]
mod tests {
    #[test]
    fn order_statistics() {
        let v: Vec<f64> = (1..=100).map(|x| x as f64).collect();
        let (m, p) = super::median_p95(&v);
        assert_eq!((m, p), (51.0, 95.0));
    }
}
