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

/// Indices of the configurations on the Pareto front of (time, error) within `group`:
/// no other point is at least as fast and at least as accurate, and strictly one of them.
pub fn pareto(points: &[(f64, f64)]) -> Vec<usize> {
    (0..points.len())
        .filter(|&i| {
            let (t, e) = points[i];
            t.is_finite()
                && e.is_finite()
                && !points
                    .iter()
                    .any(|&(t2, e2)| t2 <= t && e2 <= e && (t2 < t || e2 < e))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn order_statistics() {
        let v: Vec<f64> = (1..=100).map(|x| x as f64).collect();
        let (m, p) = super::median_p95(&v);
        assert_eq!((m, p), (51.0, 95.0));
    }

    #[test]
    fn pareto_front_keeps_only_undominated_points() {
        let pts = [(1.0, 10.0), (2.0, 5.0), (3.0, 6.0), (4.0, 1.0), (2.0, 5.0)];
        let f = super::pareto(&pts);
        assert_eq!(f, vec![0, 1, 3, 4]);
    }
}
