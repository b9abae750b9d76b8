//! Normalised final scores, as rliable reports them (Agarwal et al. 2021): every run's final
//! return on every task, P[m][N] of one seed, put on the scale of that task's reference
//! policies, z = (P[m][N] − R_m) / (S_m − R_m), where R_m is the uniformly random policy's
//! and S_m the scripted controller's mean return on task m (`score` stages, averaged over the
//! pipeline's seeds). 0 is "no better than random", 1 "as good as the hand-written
//! controller"; above 1 is possible.
//!
//! - `aggregate_scores`: per method and benchmark, the mean and the interquartile mean (IQM:
//!   the mean of the middle half of the runs' scores, ⌊n/4⌋ cut at each end, scipy's
//!   `trim_mean(·, 0.25)`) over all tasks × seeds, each with a stratified-bootstrap interval:
//!   the seeds are resampled with replacement within each task, so every resample keeps
//!   every task (docs/reports.md). Bold: the highest value, where its interval overlaps no
//!   other method's.
//! - `performance_profile`: per benchmark, the fraction of runs whose score exceeds τ, against
//!   τ, one line per method, with the pointwise stratified-bootstrap band.
//!
//! Every resample is seeded from what it is of (entry, series, statistic), so a report's
//! bytes repeat.

use super::aggregate::{Order, SeriesKey, Stat};
use super::figure::{Figure, Written, draw_legend, series_color, titled_with_legend, write_figure};
use super::input::{EvalRecord, ReferenceScore};
use super::interval::{IntervalSpec, quantile_sorted, stratified_interval, stratified_resamples};
use super::table::{Cell, Row, Table, clear_of, same};
use super::ReportError;
use plotters::coord::Shift;
use plotters::prelude::*;
use polars::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// The normalised final scores of one series: per task (1-based, in order), its seeds' scores.
#[derive(Debug, Clone)]
pub(crate) struct SeriesScores {
    /// The series.
    pub key: SeriesKey,
    /// (task, [(seed, z)]) for every task that has reference scores and final evaluations.
    pub tasks: Vec<(usize, Vec<(u64, f64)>)>,
}

impl SeriesScores {
    /// The scores of each task, the strata of the bootstrap.
    fn strata(&self) -> Vec<Vec<f64>> {
        self.tasks.iter().map(|(_, v)| v.iter().map(|&(_, z)| z).collect()).collect()
    }

    /// Every run's score, task by task.
    fn all(&self) -> Vec<f64> {
        self.tasks.iter().flat_map(|(_, v)| v.iter().map(|&(_, z)| z)).collect()
    }
}

/// (seed, value) pairs.
type SeedValues = Vec<(u64, f64)>;

/// Every series' scores, and what could not be normalised.
#[derive(Debug, Clone, Default)]
pub(crate) struct Scores {
    /// In report order.
    pub series: Vec<SeriesScores>,
    /// Tasks left out, one sentence each.
    pub notes: Vec<String>,
}

/// Per (benchmark, task): (R_m, S_m), the random policy's and the scripted controller's means.
pub(crate) type Normalisers = BTreeMap<(String, usize), (f64, f64)>;

/// The reference scale of every task that has one: per (benchmark, task), the random
/// policy's and the scripted controller's mean returns (R_m, S_m) over the seeds that have
/// them, summed in seed order; and a note for each task whose two print alike (it is not
/// normalised).
pub(crate) fn normalisers(refs: &[ReferenceScore]) -> (Normalisers, Vec<String>) {
    // (benchmark, task) → (random returns, scripted returns) over seeds
    let mut by_task: BTreeMap<(&str, usize), (SeedValues, SeedValues)> = BTreeMap::new();
    for r in refs {
        let entry = by_task.entry((r.benchmark.as_str(), r.task)).or_default();
        match r.policy.as_str() {
            "random" => entry.0.push((r.seed, r.mean_return)),
            _ => entry.1.push((r.seed, r.mean_return)),
        }
    }
    let mean = |v: &mut Vec<(u64, f64)>| {
        v.sort_by_key(|p| p.0);
        (!v.is_empty()).then(|| v.iter().map(|p| p.1).sum::<f64>() / v.len() as f64)
    };
    let mut normaliser = BTreeMap::new();
    let mut notes = Vec::new();
    for ((b, t), (random, scripted)) in &mut by_task {
        match (mean(random), mean(scripted)) {
            (Some(lo), Some(hi)) if !same(lo, hi) => {
                normaliser.insert((b.to_string(), *t), (lo, hi));
            }
            (Some(lo), Some(_)) => notes.push(format!("{b} task {t}: the random policy and the scripted controller score alike ({lo:.2}), so it is not normalised")),
            _ => {}
        }
    }
    (normaliser, notes)
}

/// The normalised final scores of `evals` by `refs`: each series' evaluations after its last
/// trained task, task by task.
pub(crate) fn scores(evals: &[&EvalRecord], refs: &[ReferenceScore], order: &Order) -> Scores {
    let (normaliser, notes) = normalisers(refs);
    let mut out = Scores { notes, ..Scores::default() };
    // the sequence's own evaluations (a reference run's is of one task trained alone)
    let evals: Vec<&EvalRecord> = evals.iter().copied().filter(|r| !r.reference).collect();
    let keys = order.series(evals.iter().map(|r| (r.benchmark.as_str(), r.method.as_str(), &r.params)));
    for key in keys {
        let own: Vec<&&EvalRecord> = evals.iter().filter(|r| r.benchmark == key.benchmark && r.method == key.method && r.params == key.params).collect();
        let Some(last) = own.iter().map(|r| r.trained_task).max() else { continue };
        let mut tasks = Vec::new();
        for task in 1..=last {
            let mut runs: Vec<(u64, f64)> = own.iter().filter(|r| r.trained_task == last && r.eval_task == task).map(|r| (r.seed, r.mean_return)).collect();
            if runs.is_empty() {
                continue;
            }
            let Some(&(lo, hi)) = normaliser.get(&(key.benchmark.clone(), task)) else {
                let note = format!("{} task {task}: no reference scores computed yet, left out", key.benchmark);
                if !out.notes.contains(&note) {
                    out.notes.push(note);
                }
                continue;
            };
            runs.sort_by_key(|p| p.0);
            tasks.push((task, runs.into_iter().map(|(s, x)| (s, (x - lo) / (hi - lo))).collect()));
        }
        if !tasks.is_empty() {
            out.series.push(SeriesScores { key, tasks });
        }
    }
    out
}

/// A series' grid values as `M=5000,chi=0.1` (empty without a grid), for the CSV.
fn params_text(p: &super::input::Params) -> String {
    p.iter().map(|(k, v)| format!("{k}={}", super::input::param_text(v))).collect::<Vec<_>>().join(",")
}

/// The mean of `v` (NaN when empty).
pub(crate) fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The interquartile mean of `v`: sorted, ⌊n/4⌋ values cut at each end, the rest averaged
/// (scipy's `trim_mean(v, 0.25)`, as rliable computes it).
pub(crate) fn iqm(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let cut = s.len() / 4;
    mean(&s[cut..s.len() - cut])
}

/// A statistic of a set of scores.
type Statistic = fn(&[f64]) -> f64;

/// The two statistics, by name.
const STATISTICS: [(&str, Statistic); 2] = [("mean", mean), ("IQM", iqm)];

/// A statistic's value, its interval and the runs behind it.
type Valued = (f64, (f64, f64), usize);

/// A built `aggregate_scores` table and its tidy frame.
pub(crate) struct ScoresTable {
    /// Rows and columns as laid out.
    pub table: Table,
    /// One row per series and statistic.
    pub frame: DataFrame,
}

/// The `aggregate_scores` table of `scores`: one row per method and grid point, a mean and an
/// IQM column per benchmark; `entry` (its name) seeds the bootstrap.
pub(crate) fn table(scores: &Scores, interval: &IntervalSpec, order: &Order, entry: &str) -> Result<ScoresTable, ReportError> {
    let benchmarks: Vec<&String> = order.benchmarks().iter().filter(|b| scores.series.iter().any(|s| &&s.key.benchmark == b)).collect();
    // (series index, statistic) → (value, interval, runs)
    let mut values: BTreeMap<(usize, &str), Valued> = BTreeMap::new();
    for (i, s) in scores.series.iter().enumerate() {
        let (all, strata) = (s.all(), s.strata());
        for (name, stat) in STATISTICS {
            let label = format!("{entry}\n{}\n{}\n{name}", s.key.benchmark, s.key.label());
            let iv = stratified_interval(&strata, stat, interval.level, interval.resamples, &label);
            values.insert((i, name), (stat(&all), iv, all.len()));
        }
    }
    let mut rows_keys: Vec<(&str, &super::input::Params)> = Vec::new();
    for s in &scores.series {
        if !rows_keys.iter().any(|(m, p)| *m == s.key.method && *p == &s.key.params) {
            rows_keys.push((&s.key.method, &s.key.params));
        }
    }
    rows_keys.sort_by(|a, b| order.cmp_method(a.0, b.0).then_with(|| super::aggregate::cmp_params(a.1, b.1)));
    let bold = |i: usize, name: &str| {
        let b = &scores.series[i].key.benchmark;
        let group: Vec<(usize, f64, (f64, f64))> =
            (0..scores.series.len()).filter(|&j| &scores.series[j].key.benchmark == b).filter_map(|j| values.get(&(j, name)).map(|v| (j, v.0, v.1))).collect();
        let hi = group.iter().map(|g| g.1).fold(f64::NEG_INFINITY, f64::max);
        let lo = group.iter().map(|g| g.1).fold(f64::INFINITY, f64::min);
        let Some(&(_, value, iv)) = group.iter().find(|g| g.0 == i) else { return false };
        let others: Vec<(f64, Option<(f64, f64)>)> = group.iter().filter(|g| g.0 != i).map(|g| (g.1, Some(g.2))).collect();
        group.len() >= 2 && !same(hi, lo) && same(value, hi) && clear_of((value, Some(iv)), &others)
    };
    let mut columns = vec!["method".to_string()];
    let mut groups = Vec::new();
    for b in &benchmarks {
        columns.extend(STATISTICS.iter().map(|(n, _)| n.to_string()));
        groups.push((order.bench_name(b).to_string(), STATISTICS.len()));
    }
    let mut rows = Vec::new();
    for (method, params) in &rows_keys {
        let mut cells = vec![Cell::Text(order.labels().series(method, params))];
        for b in &benchmarks {
            let i = scores.series.iter().position(|s| &&s.key.benchmark == b && s.key.method == *method && &s.key.params == *params);
            for (name, _) in STATISTICS {
                cells.push(match i.and_then(|i| values.get(&(i, name)).map(|v| (i, v))) {
                    None => Cell::Missing,
                    Some((i, &(value, iv, runs))) => {
                        Cell::Value { stat: Stat { mean: value, std: None, n: runs }, bold: bold(i, name), of: runs, interval: Some(iv) }
                    }
                });
            }
        }
        rows.push(Row::Cells(cells));
    }
    let level = format!("{:.1}", interval.level * 100.0);
    let title = format!(
        "Normalised final return (random policy 0, scripted controller 1): mean and interquartile mean over tasks × seeds per benchmark; [lower, upper]: {} % stratified-bootstrap interval ({} resamples, seeds resampled within each task)",
        level.trim_end_matches(".0"),
        interval.resamples
    );
    let table = Table { title, columns, groups, label_columns: 1, rows };
    let mut cols: [Vec<String>; 4] = Default::default();
    let mut nums: [Vec<f64>; 3] = Default::default();
    let mut runs = Vec::new();
    for (i, s) in scores.series.iter().enumerate() {
        for (name, _) in STATISTICS {
            let Some(&(value, (lo, hi), n)) = values.get(&(i, name)) else { continue };
            cols[0].push(s.key.benchmark.clone());
            cols[1].push(s.key.method.clone());
            cols[2].push(params_text(&s.key.params));
            cols[3].push(name.to_string());
            nums[0].push(value);
            nums[1].push(lo);
            nums[2].push(hi);
            runs.push(n as u32);
        }
    }
    let frame = df!(
        "benchmark" => &cols[0], "method" => &cols[1], "params" => &cols[2], "statistic" => &cols[3],
        "value" => &nums[0], "lower" => &nums[1], "upper" => &nums[2], "runs" => runs,
    )?;
    Ok(ScoresTable { table, frame })
}

/// τ points of a profile: from min(0, lowest score) to max(1, highest score).
const TAU_POINTS: usize = 101;

/// The fraction of `v` above each of `taus`.
fn above(v: &[f64], taus: &[f64]) -> Vec<f64> {
    taus.iter().map(|&t| v.iter().filter(|&&x| x > t).count() as f64 / v.len() as f64).collect()
}

/// One line of a profile: the fraction above each τ and its band.
struct ProfileLine {
    series: usize,
    fraction: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

/// The profile of one benchmark.
struct ProfileFigure {
    title: String,
    taus: Vec<f64>,
    lines: Vec<ProfileLine>,
    labels: Vec<String>,
}

/// Renders one performance profile per benchmark of `scores` into `dir` as
/// `<prefix>-<benchmark>`, with every curve point in the frame returned.
pub(crate) fn profile(scores: &Scores, interval: &IntervalSpec, order: &Order, dir: &Path, prefix: &str) -> Result<(Vec<Written>, DataFrame), ReportError> {
    let mut written = Vec::new();
    let (mut c_bench, mut c_method, mut c_params, mut c_tau, mut c_frac, mut c_lo, mut c_hi) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let level = format!("{:.1}", interval.level * 100.0);
    let level = level.trim_end_matches(".0");
    for bench in order.benchmarks() {
        let in_bench: Vec<(usize, &SeriesScores)> = scores.series.iter().enumerate().filter(|(_, s)| &s.key.benchmark == bench).collect();
        if in_bench.is_empty() {
            continue;
        }
        let every: Vec<f64> = in_bench.iter().flat_map(|(_, s)| s.all()).collect();
        let lo = every.iter().copied().fold(0.0f64, f64::min);
        let hi = every.iter().copied().fold(1.0f64, f64::max);
        let taus: Vec<f64> = (0..TAU_POINTS).map(|i| lo + (hi - lo) * i as f64 / (TAU_POINTS - 1) as f64).collect();
        let mut lines = Vec::new();
        let mut labels = Vec::new();
        for (k, (_, s)) in in_bench.iter().enumerate() {
            let fraction = above(&s.all(), &taus);
            let label = format!("{prefix}\n{bench}\n{}\nprofile", s.key.label());
            let curves = stratified_resamples(&s.strata(), interval.level, interval.resamples, &label, |draw| above(draw, &taus));
            let alpha = (1.0 - interval.level) / 2.0;
            let (mut lower, mut upper) = (Vec::with_capacity(TAU_POINTS), Vec::with_capacity(TAU_POINTS));
            for t in 0..TAU_POINTS {
                let mut at: Vec<f64> = curves.iter().map(|c| c[t]).collect();
                at.sort_by(f64::total_cmp);
                lower.push(quantile_sorted(&at, alpha));
                upper.push(quantile_sorted(&at, 1.0 - alpha));
            }
            for t in 0..TAU_POINTS {
                c_bench.push(bench.clone());
                c_method.push(s.key.method.clone());
                c_params.push(params_text(&s.key.params));
                c_tau.push(taus[t]);
                c_frac.push(fraction[t]);
                c_lo.push(lower[t]);
                c_hi.push(upper[t]);
            }
            labels.push(order.label(&s.key));
            lines.push(ProfileLine { series: k, fraction, lower, upper });
        }
        let runs = in_bench.iter().map(|(_, s)| s.all().len()).max().unwrap_or(0);
        let fig = ProfileFigure {
            title: format!("{}: fraction of runs with normalised final return > τ; bands: {level} % stratified bootstrap", order.bench_name(bench)),
            taus,
            lines,
            labels,
        };
        let stem = format!("{prefix}-{}", super::slug(bench));
        let caption = format!(
            "Performance profile on {}: the fraction of runs (tasks × seeds, up to {runs} per method) whose final return, normalised per task (random policy 0, scripted controller 1), exceeds τ; bands: pointwise {level} % stratified-bootstrap intervals ({} resamples).",
            order.bench_name(bench),
            interval.resamples
        );
        written.push(write_figure(&fig, dir, &stem, caption)?);
    }
    let frame = df!(
        "benchmark" => c_bench, "method" => c_method, "params" => c_params, "tau" => c_tau,
        "fraction" => c_frac, "lower" => c_lo, "upper" => c_hi,
    )?;
    Ok((written, frame))
}

impl Figure for ProfileFigure {
    fn size(&self) -> (u32, u32) {
        (760, 460)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let (plot, legend) = titled_with_legend(root, &self.title)?;
        let (x0, x1) = (self.taus[0], self.taus[self.taus.len() - 1]);
        let mut chart = ChartBuilder::on(&plot)
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d(x0..x1, 0.0f64..1.02)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("τ (normalised final return)")
            .y_desc("fraction of runs > τ")
            .label_style(("sans-serif", 12))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(e)?;
        for line in &self.lines {
            let color = series_color(line.series);
            let band: Vec<(f64, f64)> = self.taus.iter().zip(&line.upper).map(|(&t, &u)| (t, u)).chain(self.taus.iter().zip(&line.lower).rev().map(|(&t, &l)| (t, l))).collect();
            chart.draw_series(std::iter::once(Polygon::new(band, color.mix(0.18).filled()))).map_err(e)?;
            chart.draw_series(LineSeries::new(self.taus.iter().zip(&line.fraction).map(|(&t, &f)| (t, f)), color.stroke_width(2))).map_err(e)?;
        }
        draw_legend(&legend, self.labels.iter().map(String::as_str))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_iqm_cuts_a_quarter_at_each_end_as_scipys_trim_mean() {
        // 12 runs: 3 cut at each end, the middle 6 averaged
        let v: Vec<f64> = (1..=12).map(f64::from).collect();
        assert_eq!(iqm(&v), (4.0 + 5.0 + 6.0 + 7.0 + 8.0 + 9.0) / 6.0);
        // 5 runs: ⌊5/4⌋ = 1 cut at each end
        assert_eq!(iqm(&[10.0, 0.0, 3.0, 2.0, 1.0]), 2.0);
        // an outlier moves the mean, not the IQM
        assert_eq!(iqm(&[1.0, 1.0, 1.0, 100.0]), 1.0);
    }

    fn record(seed: u64, n: usize, m: usize, ret: f64) -> EvalRecord {
        EvalRecord {
            benchmark: "po".into(),
            method: "a".into(),
            params: Default::default(),
            seed,
            trained_task: n,
            eval_task: m,
            mean_return: ret,
            episodes: 1,
            run_id: String::new(),
            reference: false,
        }
    }

    fn reference(seed: u64, task: usize, policy: &str, ret: f64) -> ReferenceScore {
        ReferenceScore { benchmark: "po".into(), seed, task, policy: policy.into(), mean_return: ret }
    }

    #[test]
    fn a_final_return_is_normalised_by_its_tasks_random_and_scripted_means() {
        let evals = [record(1, 2, 1, 6.0), record(2, 2, 1, 11.0), record(1, 2, 2, 3.0), record(1, 1, 1, 99.0)];
        let refs = [
            reference(1, 1, "random", 1.0),
            reference(2, 1, "random", 1.0),
            reference(1, 1, "scripted", 10.0),
            reference(2, 1, "scripted", 12.0),
            // task 2: no scripted score yet
            reference(1, 2, "random", 0.0),
        ];
        let picked: Vec<&EvalRecord> = evals.iter().collect();
        let order = Order::new([("po", "a")]);
        let s = scores(&picked, &refs, &order);
        assert_eq!(s.series.len(), 1);
        // task 1: (6 − 1) / (11 − 1) and (11 − 1) / (11 − 1); P[1][1] is not a final return
        assert_eq!(s.series[0].tasks, vec![(1, vec![(1, 0.5), (2, 1.0)])]);
        assert!(s.notes.iter().any(|n| n.contains("task 2")), "{:?}", s.notes);
    }

    #[test]
    fn a_stratified_bootstrap_keeps_every_task_and_covers_a_known_mean() {
        // Coverage on synthetic data: 4 tasks × 5 seeds from normals of mean 0.5 + task/10
        // (σ 0.2); the true mean of a run is 0.65. The 90 % percentile interval of 20 values
        // covered it in 85 % of these 200 trials (a percentile bootstrap undercovers at small
        // n: 5 seeds a task); the test allows 80-97 %.
        use rand::Rng;
        let mut rng = crate::rng::rng_from_seed(7);
        let mut covered = 0;
        let trials = 200;
        for trial in 0..trials {
            let strata: Vec<Vec<f64>> = (0..4)
                .map(|t| {
                    (0..5)
                        .map(|_| {
                            let (u1, u2): (f64, f64) = (rng.random_range(1e-12..1.0), rng.random_range(0.0..1.0));
                            0.5 + t as f64 / 10.0 + 0.2 * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
                        })
                        .collect()
                })
                .collect();
            let (lo, hi) = stratified_interval(&strata, mean, 0.9, 1000, &format!("trial {trial}"));
            if lo <= 0.65 && 0.65 <= hi {
                covered += 1;
            }
        }
        let rate = covered as f64 / trials as f64;
        assert!((0.80..=0.97).contains(&rate), "coverage {rate}");
        // every resample has every stratum's size
        let strata = vec![vec![1.0, 1.0], vec![5.0]];
        for draw in stratified_resamples(&strata, 0.95, 50, "x", |d| d.to_vec()) {
            assert_eq!(draw.len(), 3);
            assert_eq!(draw[2], 5.0, "the single value of task 2 is in every resample");
        }
    }
}
