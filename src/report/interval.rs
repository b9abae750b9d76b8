//! Confidence intervals of a mean over seeds: Student's t-interval and the percentile
//! bootstrap, as the field reports them (COOM: t-intervals; Continual World: bootstrap, 4000
//! resamples). docs/reports.md gives the formulas.
//!
//! A bootstrap draws from a generator seeded by what the interval is of (the report entry,
//! the series, the cell or measure, the level and the resamples), never by time or order of
//! rendering, so a report's bytes are the same on every render of the same data.

use crate::rng::rng_from_seed;
use rand::Rng;

/// An interval (lower, upper) of a mean over seeds.
pub(crate) type Interval = (f64, f64);

/// How an interval is computed (`interval: {method: …}` of a table entry).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IntervalMethod {
    /// mean ± t_{(1+level)/2, n−1} · s/√n (Student's t, n − 1 degrees of freedom).
    T,
    /// The (1 − level)/2 and (1 + level)/2 quantiles of the means of `resamples` resamples
    /// of the seeds' values, drawn with replacement (percentile bootstrap).
    Bootstrap,
}

/// An interval over seeds of a table's values (`interval:` of `summary_table` and
/// `pnm_table`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IntervalSpec {
    /// `t` (Student's t over the seeds) or `bootstrap` (percentile bootstrap).
    pub method: IntervalMethod,
    /// Coverage, in (0, 1); 0.95 by default.
    pub level: f64,
    /// Resamples of a bootstrap (100 to 1 000 000; 4000 as Continual World draws).
    pub resamples: usize,
}

impl Default for IntervalSpec {
    fn default() -> Self {
        IntervalSpec { method: IntervalMethod::T, level: 0.95, resamples: 4000 }
    }
}

impl IntervalSpec {
    /// What is wrong with it, naming the field and its range; `None` when it is valid.
    pub fn problem(&self) -> Option<String> {
        if !(self.level > 0.0 && self.level < 1.0) {
            return Some(format!("interval.level = {}: must lie in (0, 1), e.g. 0.95", self.level));
        }
        if !(100..=1_000_000).contains(&self.resamples) {
            return Some(format!("interval.resamples = {}: must lie in 100..=1000000 (4000 is usual)", self.resamples));
        }
        None
    }

    /// The interval of the mean of `values` (one per seed), or `None` for fewer than two
    /// values; `label` says what it is of and seeds a bootstrap's resamples.
    pub fn of(&self, values: &[f64], label: &str) -> Option<(f64, f64)> {
        if values.len() < 2 {
            return None;
        }
        Some(match self.method {
            IntervalMethod::T => t_interval(values, self.level),
            IntervalMethod::Bootstrap => bootstrap_interval(values, self.level, self.resamples, label),
        })
    }

    /// What the interval is, for captions: `95 % t-interval over seeds`.
    pub fn caption(&self) -> String {
        let level = format!("{:.1}", self.level * 100.0);
        let level = level.trim_end_matches(".0");
        match self.method {
            IntervalMethod::T => format!("[lower, upper]: {level} % t-interval of the mean over seeds"),
            IntervalMethod::Bootstrap => {
                format!("[lower, upper]: {level} % percentile-bootstrap interval of the mean over seeds ({} resamples)", self.resamples)
            }
        }
    }
}

/// Mean and sample standard deviation (ddof 1) of `v` (at least two values).
fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// Student's t-interval of the mean of `v` at coverage `level`.
pub fn t_interval(v: &[f64], level: f64) -> (f64, f64) {
    let (mean, sd) = mean_sd(v);
    let half = t_quantile(0.5 + level / 2.0, v.len() - 1) * sd / (v.len() as f64).sqrt();
    (mean - half, mean + half)
}

/// The percentile-bootstrap interval of the mean of `v`: `resamples` means of n values drawn
/// with replacement, from a generator seeded by `label`, `level` and `resamples`; the
/// quantiles interpolate linearly between order statistics (R's type 7).
pub fn bootstrap_interval(v: &[f64], level: f64, resamples: usize, label: &str) -> (f64, f64) {
    let seed_text = format!("report interval bootstrap\n{label}\nlevel {level:?}\nresamples {resamples}");
    let hash = blake3::hash(seed_text.as_bytes());
    let seed = u64::from_le_bytes(hash.as_bytes()[..8].try_into().unwrap_or([0; 8]));
    let mut rng = rng_from_seed(seed);
    let n = v.len();
    let mut means: Vec<f64> = (0..resamples)
        .map(|_| (0..n).map(|_| v[rng.random_range(0..n)]).sum::<f64>() / n as f64)
        .collect();
    means.sort_by(f64::total_cmp);
    let alpha = (1.0 - level) / 2.0;
    (quantile_sorted(&means, alpha), quantile_sorted(&means, 1.0 - alpha))
}

/// The generator of a bootstrap of what `label` names, at `level` and `resamples`: seeded by
/// blake3 over the three, so the same report draws the same resamples on every render.
fn bootstrap_rng(kind: &str, label: &str, level: f64, resamples: usize) -> crate::rng::StageRng {
    let seed_text = format!("report interval {kind}\n{label}\nlevel {level:?}\nresamples {resamples}");
    let hash = blake3::hash(seed_text.as_bytes());
    rng_from_seed(u64::from_le_bytes(hash.as_bytes()[..8].try_into().unwrap_or([0; 8])))
}

/// `f` of each of `resamples` stratified resamples of `strata` (rliable's stratified
/// bootstrap: every stratum, a task, keeps its size and is resampled with replacement from
/// its own values, the seeds' runs), the strata concatenated in order; seeded by `label`.
pub(crate) fn stratified_resamples<T>(strata: &[Vec<f64>], level: f64, resamples: usize, label: &str, mut f: impl FnMut(&[f64]) -> T) -> Vec<T> {
    let mut rng = bootstrap_rng("stratified bootstrap", label, level, resamples);
    let mut draw = Vec::with_capacity(strata.iter().map(Vec::len).sum());
    (0..resamples)
        .map(|_| {
            draw.clear();
            for s in strata.iter().filter(|s| !s.is_empty()) {
                draw.extend((0..s.len()).map(|_| s[rng.random_range(0..s.len())]));
            }
            f(&draw)
        })
        .collect()
}

/// The percentile interval at `level` of `stat` over the stratified bootstrap of `strata`
/// (see [`stratified_resamples`]).
pub(crate) fn stratified_interval(strata: &[Vec<f64>], stat: impl Fn(&[f64]) -> f64, level: f64, resamples: usize, label: &str) -> Interval {
    let mut values = stratified_resamples(strata, level, resamples, label, stat);
    values.sort_by(f64::total_cmp);
    let alpha = (1.0 - level) / 2.0;
    (quantile_sorted(&values, alpha), quantile_sorted(&values, 1.0 - alpha))
}

/// The `q` quantile of sorted `v` (linear between order statistics; R's type 7).
pub(crate) fn quantile_sorted(v: &[f64], q: f64) -> f64 {
    let h = (v.len() - 1) as f64 * q.clamp(0.0, 1.0);
    let (lo, frac) = (h.floor() as usize, h - h.floor());
    if lo + 1 < v.len() { v[lo] + frac * (v[lo + 1] - v[lo]) } else { v[lo] }
}

/// The CDF of Student's t with `df` ≥ 1 degrees of freedom at `t`, in closed form for whole
/// degrees of freedom (Abramowitz & Stegun 26.7.3 and 26.7.4).
fn t_cdf(t: f64, df: usize) -> f64 {
    let theta = (t / (df as f64).sqrt()).atan();
    let (s, c) = theta.sin_cos();
    // A(t | ν): the probability that |T| < t.
    let a = if df % 2 == 1 {
        let mut sum = 0.0;
        let mut term = c;
        if df > 1 {
            sum = term;
            for k in (3..df).step_by(2) {
                term *= c * c * (k - 1) as f64 / k as f64;
                sum += term;
            }
        }
        2.0 / std::f64::consts::PI * (theta + s * sum)
    } else {
        let mut sum = 1.0;
        let mut term = 1.0;
        for k in (2..df).step_by(2) {
            term *= c * c * (k - 1) as f64 / k as f64;
            sum += term;
        }
        s * sum
    };
    0.5 + 0.5 * a.copysign(t)
}

/// The `p` quantile of Student's t with `df` ≥ 1 degrees of freedom (bisection on the CDF,
/// to 1e-12).
pub fn t_quantile(p: f64, df: usize) -> f64 {
    let df = df.max(1);
    let (mut lo, mut hi) = (-1e6, 1e6);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t_cdf(mid, df) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-12 {
            break;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn t_quantiles_match_the_tables() {
        // Two-sided 95 % and 90 % critical values (any statistics table).
        for (df, q975, q95) in [(1, 12.7062, 6.3138), (2, 4.3027, 2.9200), (3, 3.1824, 2.3534), (4, 2.7764, 2.1318), (9, 2.2622, 1.8331), (29, 2.0452, 1.6991)] {
            assert!((t_quantile(0.975, df) - q975).abs() < 1e-3, "df {df}: {}", t_quantile(0.975, df));
            assert!((t_quantile(0.95, df) - q95).abs() < 1e-3, "df {df}: {}", t_quantile(0.95, df));
            assert!((t_quantile(0.025, df) + q975).abs() < 1e-3, "symmetric at df {df}");
        }
        assert!((t_quantile(0.975, 100_000) - 1.95996).abs() < 1e-3, "towards the normal's 1.96");
    }

    #[test]
    fn a_t_interval_of_known_values_is_the_hand_computed_one() {
        // mean 2, s = 1, n = 3: 2 ± 4.3027 / √3
        let (lo, hi) = t_interval(&[1.0, 2.0, 3.0], 0.95);
        let half = 4.302653 / 3f64.sqrt();
        assert!((lo - (2.0 - half)).abs() < 1e-4 && (hi - (2.0 + half)).abs() < 1e-4, "{lo} {hi}");
    }

    /// On normal data the intervals cover the true mean about as often as they say: 2000
    /// trials; the t-interval is exact for normal data (95 % ± 1.5 points, 3 standard errors),
    /// the percentile bootstrap of 20 values a little short of its level (within 3 points).
    #[test]
    fn intervals_cover_the_true_mean_at_about_their_level() {
        let normal = Normal::new(5.0, 2.0).unwrap();
        let mut rng = rng_from_seed(7);
        let trials = 2000;
        let (mut t_hits, mut b_hits) = (0, 0);
        for trial in 0..trials {
            let t_data: Vec<f64> = (0..5).map(|_| normal.sample(&mut rng)).collect();
            let (lo, hi) = t_interval(&t_data, 0.95);
            t_hits += (lo <= 5.0 && 5.0 <= hi) as usize;
            let b_data: Vec<f64> = (0..20).map(|_| normal.sample(&mut rng)).collect();
            let (lo, hi) = bootstrap_interval(&b_data, 0.95, 1000, &format!("trial {trial}"));
            b_hits += (lo <= 5.0 && 5.0 <= hi) as usize;
        }
        let (t_cov, b_cov) = (t_hits as f64 / trials as f64, b_hits as f64 / trials as f64);
        assert!((t_cov - 0.95).abs() < 0.015, "t-interval coverage {t_cov}");
        assert!(b_cov > 0.91 && b_cov < 0.97, "bootstrap coverage {b_cov}");
    }

    #[test]
    fn a_bootstrap_is_the_same_for_the_same_label_and_another_for_another() {
        // Ten irregular values: the resampled means are nearly continuous, so two streams
        // give two intervals (with four values they fall on the same few means).
        let v = [1.0, 4.0, 2.5, 3.0, 7.2, 0.3, 5.5, 2.2, 9.1, 4.4];
        let a = bootstrap_interval(&v, 0.9, 500, "po/arl/P");
        assert_eq!(a, bootstrap_interval(&v, 0.9, 500, "po/arl/P"));
        assert_ne!(a, bootstrap_interval(&v, 0.9, 500, "po/arl/F"));
        assert!(a.0 >= 0.3 && a.1 <= 9.1 && a.0 < a.1, "{a:?}");
    }

    #[test]
    fn a_bad_level_or_resample_count_names_the_field_and_its_range() {
        let bad = IntervalSpec { level: 1.0, ..IntervalSpec::default() };
        assert!(bad.problem().is_some_and(|p| p.contains("interval.level = 1") && p.contains("(0, 1)")));
        let bad = IntervalSpec { resamples: 10, ..IntervalSpec::default() };
        assert!(bad.problem().is_some_and(|p| p.contains("interval.resamples = 10")));
        assert!(IntervalSpec::default().problem().is_none());
        assert!(IntervalSpec::default().of(&[1.0], "one seed").is_none(), "no interval from one seed");
    }
}
