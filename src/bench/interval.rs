//! Intervals and verdicts of timing studies: medians with a distribution-free 95 %
//! interval, the ratio of two medians with a bootstrap interval, and the verdict `diff`
//! gives.
//!
//! The median's interval is the order-statistic one: for n independent values of any
//! continuous distribution, P(x₍ₗ₎ ≤ median ≤ x₍ᵤ₎) = 1 − 2·P(Bin(n, ½) < l) with u = n + 1 − l,
//! so its coverage is known exactly ([`median_interval_coverage`]) and is at least the nominal
//! 95 % wherever n ≥ 6 (below that no pair of ranks reaches 95 %: the interval is the range).
//! The ratio of two independent samples' medians has no such closed form; its interval is a
//! percentile bootstrap with a fixed seed, so a report is reproducible from its numbers.

/// Median (the mean of the two middle values for an even count); NaN for no values.
pub fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// P(Bin(n, ½) ≤ k), exactly enough for n ≤ 1000 (f64 sums of binomial terms).
fn binomial_half_cdf(n: usize, k: usize) -> f64 {
    let mut term = 0.5f64.powi(n as i32); // C(n, 0) / 2^n
    let mut sum = 0.0;
    for i in 0..=k.min(n) {
        sum += term;
        term *= (n - i) as f64 / (i + 1) as f64;
    }
    sum
}

/// The 1-based ranks (l, u) of the order-statistic interval for the median of `n` values:
/// the narrowest symmetric pair whose coverage is ≥ 95 % (the whole range when none is).
pub fn median_interval_ranks(n: usize) -> (usize, usize) {
    if n == 0 {
        return (0, 0);
    }
    let mut l = 1;
    // Narrow the pair while the next one inwards still covers ≥ 95 %.
    while 2 * (l + 1) <= n + 1 && 1.0 - 2.0 * binomial_half_cdf(n, l) >= 0.95 {
        l += 1;
    }
    (l, n + 1 - l)
}

/// The exact coverage of [`median_interval`] for `n` values of a continuous distribution.
pub fn median_interval_coverage(n: usize) -> f64 {
    let (l, _) = median_interval_ranks(n);
    if l == 0 {
        return 0.0;
    }
    1.0 - 2.0 * binomial_half_cdf(n, l - 1)
}

/// The median's 95 % interval [x₍ₗ₎, x₍ᵤ₎] (see the module's note); NaNs for no values.
pub fn median_interval(values: &[f64]) -> (f64, f64) {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    v.sort_by(f64::total_cmp);
    let (l, u) = median_interval_ranks(v.len());
    (v[l - 1], v[u - 1])
}

/// SplitMix64: a small, well-mixed generator (Steele, Lea, Flood 2014), enough for
/// resampling; seeded, so a bootstrap is reproducible.
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in 0..n (the modulo bias is below 2⁻⁵⁰ for the sizes here).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Resamples drawn for a bootstrap interval: the 2.5 % and 97.5 % quantiles of 2000 ratios
/// sit about 50 resamples from each end, where their Monte-Carlo error is ~1 % of the
/// interval's width.
pub const BOOTSTRAP_RESAMPLES: usize = 2000;
pub const BOOTSTRAP_SEED: u64 = 0x7e7a_d15b;

/// The ratio median(b) / median(a) and its 95 % percentile-bootstrap interval, resampling
/// each sample independently (two runs: their rounds are not paired).
pub fn ratio_interval(a: &[f64], b: &[f64]) -> (f64, f64, f64) {
    let ratio = median(b) / median(a);
    if a.is_empty() || b.is_empty() {
        return (ratio, f64::NAN, f64::NAN);
    }
    let mut rng = SplitMix(BOOTSTRAP_SEED);
    let mut ra = vec![0.0; a.len()];
    let mut rb = vec![0.0; b.len()];
    let mut ratios: Vec<f64> = (0..BOOTSTRAP_RESAMPLES)
        .map(|_| {
            for x in ra.iter_mut() {
                *x = a[rng.below(a.len())];
            }
            for x in rb.iter_mut() {
                *x = b[rng.below(b.len())];
            }
            median(&rb) / median(&ra)
        })
        .collect();
    ratios.sort_by(f64::total_cmp);
    let at =
        |q: f64| ratios[((q * (ratios.len() - 1) as f64).round() as usize).min(ratios.len() - 1)];
    (ratio, at(0.025), at(0.975))
}

/// What `diff` concludes about B against A.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Faster,
    Slower,
    NoChange,
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Verdict::Faster => "faster",
            Verdict::Slower => "slower",
            Verdict::NoChange => "no change within noise",
        })
    }
}

/// Changes smaller than this are called no change even where the interval excludes 1
/// (criterion's noise threshold, 2 % by default there too): a real but tiny shift is not
/// worth a verdict on a host that drifts by more within minutes.
pub const NOISE_THRESHOLD: f64 = 0.02;

/// Slower where the whole interval of the time ratio B/A lies above 1 + threshold, faster
/// where it lies below 1 − threshold, else no change.
pub fn verdict(lo: f64, hi: f64) -> Verdict {
    if lo > 1.0 + NOISE_THRESHOLD {
        Verdict::Slower
    } else if hi < 1.0 - NOISE_THRESHOLD {
        Verdict::Faster
    } else {
        Verdict::NoChange
    }
}

/// Outliers by Tukey's fence: values beyond 3 interquartile ranges from the quartiles ("far
/// out"), which a frame-time distribution's ordinary right skew rarely reaches.
pub fn far_outliers(values: &[f64]) -> usize {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.len() < 4 {
        return 0;
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
    let (q1, q3) = (q(0.25), q(0.75));
    let iqr = q3 - q1;
    v.iter()
        .filter(|&&x| x < q1 - 3.0 * iqr || x > q3 + 3.0 * iqr)
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A log-normal sample (frame times are right-skewed): median `m`, spread `sigma`.
    fn lognormal(rng: &mut SplitMix, n: usize, m: f64, sigma: f64) -> Vec<f64> {
        (0..n)
            .map(|_| {
                // Box–Muller.
                let (u1, u2) = (rng.unit().max(1e-300), rng.unit());
                let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                m * (sigma * z).exp()
            })
            .collect()
    }

    #[test]
    fn median_and_its_ranks() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
        // Tabulated order-statistic intervals (e.g. Conover, Practical Nonparametric
        // Statistics, table A3): n = 6 → (1, 6), n = 10 → (2, 9), n = 30 → (10, 21).
        assert_eq!(median_interval_ranks(6), (1, 6));
        assert_eq!(median_interval_ranks(10), (2, 9));
        assert_eq!(median_interval_ranks(30), (10, 21));
        for n in 6..200 {
            let c = median_interval_coverage(n);
            assert!(c >= 0.95, "n = {n}: {c}");
        }
        assert!((median_interval_coverage(10) - 0.978_515_625).abs() < 1e-12);
    }

    /// The interval covers the true median at its exact rate. 4000 trials of n = 30
    /// log-normal values; the exact coverage p is 0.9572. By Hoeffding's inequality,
    /// P(|p̂ − p| ≥ 0.045) ≤ 2·exp(−2·4000·0.045²) = 1.8e-7, the test's false-failure
    /// probability. Negative control: the narrower ranks (12, 19) cover 0.80, and fail.
    #[test]
    fn the_median_interval_covers_at_its_nominal_rate() {
        let (trials, n) = (4000, 30);
        let p = median_interval_coverage(n);
        let mut rng = SplitMix(1);
        let (mut hits, mut narrow_hits) = (0, 0);
        for _ in 0..trials {
            let mut v = lognormal(&mut rng, n, 10.0, 0.3);
            let (lo, hi) = median_interval(&v);
            hits += usize::from(lo <= 10.0 && 10.0 <= hi);
            v.sort_by(f64::total_cmp);
            narrow_hits += usize::from(v[11] <= 10.0 && 10.0 <= v[18]);
        }
        let rate = hits as f64 / trials as f64;
        eprintln!("coverage {rate} against the exact {p}");
        assert!((rate - p).abs() < 0.045, "coverage {rate} against {p}");
        let narrow = narrow_hits as f64 / trials as f64;
        assert!((narrow - p).abs() >= 0.045, "the control covers {narrow}");
    }

    /// Two samples of one distribution give no change; a 10 % slower B gives slower, at the
    /// sizes the bench uses (6 rounds) and a round-to-round spread of 3 % (what interleaved
    /// rounds on this host show). Over 200 pairs each: the bootstrap's interval misses the
    /// true ratio in ~5 % of pairs, and the 2 % threshold must also be crossed for a false
    /// verdict, so at most 10 % false "changed" are allowed, and at least 90 % of the
    /// shifted pairs must be called slower (the power at 6 rounds). Seeded: deterministic.
    #[test]
    fn diff_verdicts_on_synthetic_rounds() {
        let mut rng = SplitMix(7);
        let (mut false_changes, mut detected) = (0, 0);
        for _ in 0..200 {
            let a = lognormal(&mut rng, 6, 20.0, 0.03);
            let same = lognormal(&mut rng, 6, 20.0, 0.03);
            let slower = lognormal(&mut rng, 6, 22.0, 0.03);
            let (_, lo, hi) = ratio_interval(&a, &same);
            false_changes += usize::from(verdict(lo, hi) != Verdict::NoChange);
            let (_, lo, hi) = ratio_interval(&a, &slower);
            detected += usize::from(verdict(lo, hi) == Verdict::Slower);
        }
        eprintln!("{false_changes} of 200 same-distribution pairs called changed, {detected} of 200 shifted pairs called slower");
        assert!(false_changes <= 20, "{false_changes} of 200 called changed");
        assert!(detected >= 180, "{detected} of 200 called slower");
        let a = [10.0, 10.5, 9.8, 10.1, 10.2, 9.9];
        assert_eq!(ratio_interval(&a, &a).0, 1.0);
        let (_, lo, hi) = ratio_interval(&a, &a);
        assert_eq!(verdict(lo, hi), Verdict::NoChange);
    }

    #[test]
    fn far_outliers_by_the_fence() {
        let mut v: Vec<f64> = (0..100).map(|i| 10.0 + 0.01 * f64::from(i)).collect();
        assert_eq!(far_outliers(&v), 0);
        v.push(100.0);
        assert_eq!(far_outliers(&v), 1);
    }
}
