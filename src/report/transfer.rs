//! Continual World's transfer measures (Wołczyk et al. 2021, awarelab/continual_world): the
//! area under each task's normalised curve while it is trained, and forward transfer against
//! a reference run of that task alone. Per run (one seed of a series):
//!
//! - **The curve of task m**: the greedy policy's mean return on task m at the evaluations
//!   during task m's training (`defaults.eval_every: K`: after K, 2K, … steps and at the
//!   task's end T), normalised by task m's reference policies, z = (r − R_m) / (S_m − R_m)
//!   (random 0, scripted 1, the means over the pipeline's seeds, as `aggregate_scores`
//!   takes them), then clipped to [0, 1]: the range of Continual World's success rates, so
//!   that 1 − AUC^ref is the room a task leaves to improve.
//! - **AUC_m** = Σ_i (s_i − s_{i−1}) z_i / T with s_0 = 0: each evaluation stands for the steps
//!   since the one before (Continual World averages evenly spaced evaluations, which is this
//!   where they are evenly spaced). A run's `AUC` is (1/N) Σ_m AUC_m.
//! - **FT_m** = (AUC_m − AUC_m^ref) / (1 − AUC_m^ref), AUC_m^ref the same area of the
//!   reference run: task m trained alone from the method's init (ε from `eps_first`, as a
//!   first task), evaluated during its training as the sequence is. Missing where
//!   AUC_m^ref = 1 (no room to transfer into). A run's `FT` is 1/(N−1) Σ_{m≥2} FT_m: task 1
//!   alone is the run's own first task (FT_1 = 0 by definition), left out as INT leaves it
//!   out; Continual World's mean over all N tasks is (N−1)/N of this.
//!
//! A measure of a run that lacks a point, a reference curve or a task's reference scores is
//! missing for that run, never zero; the notes say which.

use super::aggregate::RunMeasure;
use super::input::{CurveRecord, DeclaredSeries, Params, ReferenceScore};
use super::normalised::normalisers;
use std::collections::BTreeMap;

/// The transfer measures of every run that has them, and what kept the others from them.
#[derive(Debug, Clone, Default)]
pub(crate) struct Transfer {
    /// In series, then seed order.
    pub measures: Vec<RunMeasure>,
    /// One sentence per thing missing.
    pub notes: Vec<String>,
}

/// The area under one normalised curve: `points` as (steps since the task's start, z), in
/// any order, each z clipped to [0, 1] and weighted by the steps since the one before.
/// `None` for no points.
pub(crate) fn area(points: &[(u64, f64)]) -> Option<f64> {
    let mut sorted = points.to_vec();
    sorted.sort_by_key(|p| p.0);
    let end = sorted.last()?.0;
    if end == 0 {
        return None;
    }
    let (mut before, mut sum) = (0u64, 0.0);
    for (step, z) in sorted {
        sum += (step - before) as f64 * z.clamp(0.0, 1.0);
        before = step;
    }
    Some(sum / end as f64)
}

/// Forward transfer of one task: (AUC − AUC^ref) / (1 − AUC^ref); `None` where the
/// reference leaves no room (AUC^ref = 1).
pub(crate) fn forward_transfer(auc: f64, reference: f64) -> Option<f64> {
    (reference < 1.0 - 1e-12).then(|| (auc - reference) / (1.0 - reference))
}

/// A run: (benchmark, method, its grid values as JSON, seed).
type RunKey = (String, String, String, u64);

/// A run's grid values and, per (reference?, trained task), its own task's points
/// (steps since the task's start, raw return).
type RunCurves = (Params, BTreeMap<(bool, usize), Vec<(u64, f64)>>);

/// `AUC` and `FT` of every run of `points` (the sequence's and the reference runs'
/// evaluations during training), normalised by `refs`; N of a run is its `declared` series'
/// tasks, else the last task its curves train.
pub(crate) fn transfer(points: &[CurveRecord], refs: &[ReferenceScore], declared: &[DeclaredSeries]) -> Transfer {
    let (normaliser, _) = normalisers(refs);
    let mut out = Transfer::default();
    let note = |text: String, out: &mut Vec<String>| {
        if !out.contains(&text) {
            out.push(text);
        }
    };
    let mut runs: BTreeMap<RunKey, RunCurves> = BTreeMap::new();
    for p in points.iter().filter(|p| p.task == p.trained) {
        let key = (p.benchmark.clone(), p.method.clone(), serde_json::to_string(&p.params).unwrap_or_default(), p.seed);
        let run = runs.entry(key).or_insert_with(|| (p.params.clone(), BTreeMap::new()));
        run.1.entry((p.reference, p.trained)).or_default().push((p.in_task, p.mean_return));
    }
    for ((benchmark, method, _, seed), (params, curves)) in &runs {
        let n = declared
            .iter()
            .find(|d| &d.benchmark == benchmark && &d.method == method && &d.params == params)
            .map(|d| d.tasks)
            .unwrap_or_else(|| curves.keys().filter(|(r, _)| !r).map(|(_, t)| *t).max().unwrap_or(0));
        let label = super::input::series_label(method, params);
        // the normalised area of task m's curve, of the sequence or of its reference run
        let auc_of = |reference: bool, m: usize, notes: &mut Vec<String>| -> Option<f64> {
            let Some(&(lo, hi)) = normaliser.get(&(benchmark.clone(), m)) else {
                note(format!("{benchmark} task {m}: no reference scores yet, so no AUC or FT on it"), notes);
                return None;
            };
            let Some(raw) = curves.get(&(reference, m)) else {
                let whose = if reference { "reference run" } else { "run" };
                note(format!("{benchmark} {label} seed {seed}: the {whose} of task {m} has no curve yet"), notes);
                return None;
            };
            let z: Vec<(u64, f64)> = raw.iter().map(|&(s, r)| (s, (r - lo) / (hi - lo))).collect();
            area(&z)
        };
        let own: Option<Vec<f64>> = (1..=n).map(|m| auc_of(false, m, &mut out.notes)).collect();
        let Some(own) = own.filter(|v| !v.is_empty()) else { continue };
        let push = |metric: &'static str, value: f64, out: &mut Vec<RunMeasure>| {
            out.push(RunMeasure { benchmark: benchmark.clone(), method: method.clone(), params: params.clone(), seed: *seed, metric, value });
        };
        push("AUC", own.iter().sum::<f64>() / n as f64, &mut out.measures);
        if n < 2 || !curves.keys().any(|(r, _)| *r) {
            continue; // no reference runs: the pipeline asked for AUC alone
        }
        let ft: Option<f64> = (2..=n)
            .map(|m| {
                let reference = auc_of(true, m, &mut out.notes)?;
                let ft = forward_transfer(own[m - 1], reference);
                if ft.is_none() {
                    note(format!("{benchmark} {label} seed {seed}: task {m}'s reference run scores 1 all along, so FT has no room on it"), &mut out.notes);
                }
                ft
            })
            .sum();
        if let Some(sum) = ft {
            push("FT", sum / (n - 1) as f64, &mut out.measures);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(trained: usize, task: usize, in_task: u64, r: f64, reference: bool) -> CurveRecord {
        CurveRecord {
            benchmark: "po".into(),
            method: "arl".into(),
            params: Params::new(),
            seed: 1,
            trained,
            step: in_task + if reference { 0 } else { (trained as u64 - 1) * 100 },
            task,
            mean_return: r,
            in_task,
            reference,
        }
    }

    fn scale(task: usize, random: f64, scripted: f64) -> [ReferenceScore; 2] {
        let s = |policy: &str, mean_return| ReferenceScore { benchmark: "po".into(), seed: 1, task, policy: policy.into(), mean_return };
        [s("random", random), s("scripted", scripted)]
    }

    /// Continual World's AUC is the mean of evenly spaced evaluations; a last, shorter
    /// interval counts for its steps only, and scores outside [0, 1] are clipped.
    #[test]
    fn area_weights_each_evaluation_by_its_steps_and_clips() {
        assert_eq!(area(&[(50, 0.2), (100, 0.6)]), Some(0.4));
        // 50 steps at 0.5, 50 at 1 (clipped from 1.5), 20 at 0 (clipped from −1): 75 / 120
        assert_eq!(area(&[(120, -1.0), (50, 0.5), (100, 1.5)]), Some(75.0 / 120.0));
        assert_eq!(area(&[]), None);
    }

    #[test]
    fn forward_transfer_is_the_gain_over_the_reference_in_its_room() {
        assert_eq!(forward_transfer(0.5, 0.5), Some(0.0));
        assert_eq!(forward_transfer(0.75, 0.5), Some(0.5));
        assert_eq!(forward_transfer(0.25, 0.5), Some(-0.5));
        assert_eq!(forward_transfer(0.9, 1.0), None, "no room to transfer into");
    }

    /// A two-task run by hand: returns 0..10 normalise as r / 10 (random 0, scripted 10 on
    /// both tasks). Task 1's curve 2, 6 → AUC 0.4; task 2's 5, 9 → 0.7; AUC = 0.55. Task 2
    /// alone: 0, 4 → 0.2, so FT = (0.7 − 0.2) / 0.8 = 0.625.
    #[test]
    fn auc_and_ft_of_a_hand_computed_run() {
        let points = vec![
            point(1, 1, 50, 2.0, false),
            point(1, 1, 100, 6.0, false),
            point(2, 1, 50, 3.0, false), // task 1 while task 2 trains: no part of either area
            point(2, 2, 50, 5.0, false),
            point(2, 2, 100, 9.0, false),
            point(2, 2, 50, 0.0, true),
            point(2, 2, 100, 4.0, true),
        ];
        let refs: Vec<ReferenceScore> = [scale(1, 0.0, 10.0), scale(2, 0.0, 10.0)].into_iter().flatten().collect();
        let t = transfer(&points, &refs, &[]);
        let get = |metric: &str| t.measures.iter().find(|m| m.metric == metric).map(|m| m.value);
        assert!((get("AUC").unwrap() - 0.55).abs() < 1e-12, "{t:?}");
        assert!((get("FT").unwrap() - 0.625).abs() < 1e-12, "{t:?}");
        assert!(t.notes.is_empty(), "{:?}", t.notes);
        // without the reference runs there is AUC alone
        let own: Vec<CurveRecord> = points.iter().filter(|p| !p.reference).cloned().collect();
        let t = transfer(&own, &refs, &[]);
        assert_eq!(t.measures.iter().map(|m| m.metric).collect::<Vec<_>>(), vec!["AUC"]);
    }

    /// A task without reference scores, or a run with a task's curve missing, has no measure
    /// rather than a zero, and a note says why.
    #[test]
    fn a_missing_curve_or_scale_makes_the_measures_missing() {
        let points = vec![point(1, 1, 100, 2.0, false), point(2, 2, 100, 5.0, false), point(2, 2, 100, 1.0, true)];
        let t = transfer(&points, &scale(1, 0.0, 10.0), &[]);
        assert!(t.measures.is_empty(), "{t:?}");
        assert!(t.notes.iter().any(|n| n.contains("task 2: no reference scores")), "{:?}", t.notes);
        let declared = [DeclaredSeries { benchmark: "po".into(), method: "arl".into(), params: Params::new(), tasks: 3 }];
        let refs: Vec<ReferenceScore> = (1..=3).flat_map(|m| scale(m, 0.0, 10.0)).collect();
        let t = transfer(&points, &refs, &declared);
        assert!(t.measures.is_empty(), "task 3 has no curve: {t:?}");
        assert!(t.notes.iter().any(|n| n.contains("the run of task 3 has no curve yet")), "{:?}", t.notes);
    }
}
