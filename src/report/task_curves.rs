//! Task curves (`task_curves`), as Continual World draws them: each task's greedy return over
//! the whole sequence, evaluated every K training steps by `eval_every`'s curve stages. One
//! figure per benchmark, one panel per method and grid point, one line per evaluated task
//! (mean over seeds) with a band (the entry's interval over seeds, or ± one std), the task
//! boundaries dashed. A task's line starts where it is first evaluated: with `eval_tasks:
//! seen` at its own training, with `all` at step K. `task-curves.csv` holds every point.

use super::aggregate::{Order, SeriesKey};
use super::figure::{Figure, Written, draw_legend, series_color, titled_with_legend, write_figure};
use super::input::CurveRecord;
use super::interval::IntervalSpec;
use super::ReportError;
use plotters::coord::Shift;
use plotters::prelude::*;
use polars::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// One point of a line: step, mean over seeds, band, seeds.
#[derive(Debug, Clone, Copy)]
struct Point {
    step: f64,
    mean: f64,
    lo: f64,
    hi: f64,
}

/// One panel: a series, a line per task.
struct Panel {
    title: String,
    lines: Vec<(usize, Vec<Point>)>,
}

/// The task curves of one benchmark.
struct TaskCurvesFigure {
    title: String,
    panels: Vec<Panel>,
    /// Where each task k ≥ 2 starts.
    boundaries: Vec<(usize, f64)>,
    x_max: f64,
    y_range: (f64, f64),
    /// Legend: task names, by task (1-based) order.
    tasks: Vec<String>,
}

/// Renders one figure per benchmark of `points` into `dir` as `<prefix>-<bench>`, and the
/// frame of every point drawn; `task_names` name the lines.
pub(crate) fn render(
    points: &[&CurveRecord],
    interval: Option<&IntervalSpec>,
    order: &Order,
    task_names: &BTreeMap<String, Vec<String>>,
    dir: &Path,
    prefix: &str,
) -> Result<(Vec<Written>, DataFrame), ReportError> {
    let spread = match interval {
        Some(iv) => iv.caption().replace("[lower, upper]: ", "bands: "),
        None => "bands: ± one std over seeds".to_string(),
    };
    let mut written = Vec::new();
    let (mut c_b, mut c_s, mut c_t, mut c_step, mut c_mean, mut c_lo, mut c_hi, mut c_n) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for bench in order.benchmarks() {
        let pts: Vec<&CurveRecord> = points.iter().copied().filter(|p| &p.benchmark == bench).collect();
        if pts.is_empty() {
            continue;
        }
        if let Some(bad) = pts.iter().find(|p| p.task == 0 || p.trained == 0) {
            return Err(ReportError::Input(format!("curve point of {} {} seed {}: tasks are 1-based (task {}, trained {})", bad.benchmark, bad.method, bad.seed, bad.task, bad.trained)));
        }
        let series: Vec<SeriesKey> = order.series(pts.iter().map(|p| (p.benchmark.as_str(), p.method.as_str(), &p.params)));
        let n_tasks = pts.iter().map(|p| p.task.max(p.trained)).max().unwrap_or(1);
        let mut panels = Vec::new();
        for key in &series {
            // (task, step) → values over seeds, in seed order
            let mut at: BTreeMap<(usize, u64), Vec<(u64, f64)>> = BTreeMap::new();
            for p in pts.iter().filter(|p| p.method == key.method && p.params == key.params) {
                at.entry((p.task, p.step)).or_default().push((p.seed, p.mean_return));
            }
            let mut lines: Vec<(usize, Vec<Point>)> = Vec::new();
            for ((task, step), mut v) in at {
                v.sort_by_key(|x| x.0);
                let values: Vec<f64> = v.iter().map(|x| x.1).collect();
                let n = values.len() as f64;
                let mean = values.iter().sum::<f64>() / n;
                let label = format!("{bench}\n{}\ncurve task {task} step {step}", key.label());
                let (lo, hi) = match interval.and_then(|iv| iv.of(&values, &label)) {
                    Some(b) => b,
                    None if interval.is_some() || values.len() < 2 => (mean, mean),
                    None => {
                        let sd = (values.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
                        (mean - sd, mean + sd)
                    }
                };
                c_b.push(bench.clone());
                c_s.push(order.label(key));
                c_t.push(task as u32);
                c_step.push(step);
                c_mean.push(mean);
                c_lo.push(lo);
                c_hi.push(hi);
                c_n.push(values.len() as u32);
                let point = Point { step: step as f64, mean, lo, hi };
                match lines.iter_mut().find(|(t, _)| *t == task) {
                    Some((_, line)) => line.push(point),
                    None => lines.push((task, vec![point])),
                }
            }
            panels.push(Panel { title: order.label(key), lines });
        }
        let boundaries = task_starts(&pts, n_tasks);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in panels.iter().flat_map(|p| p.lines.iter().flat_map(|(_, l)| l.iter())) {
            lo = lo.min(p.lo);
            hi = hi.max(p.hi);
        }
        if !(lo.is_finite() && hi.is_finite()) {
            (lo, hi) = (0.0, 1.0);
        }
        let pad = ((hi - lo) * 0.05).max(1e-3);
        let names = task_names.get(bench);
        let tasks = (1..=n_tasks).map(|t| names.and_then(|n| n.get(t - 1)).map_or(format!("task {t}"), |n| format!("{t} {n}"))).collect();
        let fig = TaskCurvesFigure {
            title: format!("{}: greedy return on each task during the sequence; {spread}", order.bench_name(bench)),
            panels,
            boundaries,
            x_max: pts.iter().map(|p| p.step).max().unwrap_or(1) as f64,
            y_range: (lo - pad, hi + pad),
            tasks,
        };
        let stem = format!("{prefix}-{}", super::slug(bench));
        let caption = format!(
            "Task curves on {}: each task's greedy return, evaluated every K training steps (`eval_every`), over the whole sequence, one panel per method; dashed lines mark task boundaries; {spread}.",
            order.bench_name(bench)
        );
        written.push(write_figure(&fig, dir, &stem, caption)?);
    }
    let frame = df!(
        "benchmark" => c_b, "series" => c_s, "task" => c_t, "step" => c_step,
        "mean" => c_mean, "lower" => c_lo, "upper" => c_hi, "seeds" => c_n,
    )?;
    Ok((written, frame))
}

impl Figure for TaskCurvesFigure {
    fn size(&self) -> (u32, u32) {
        let rows = self.panels.len().div_ceil(2).max(1) as u32;
        (1100, 300 * rows + 80)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let (plot, legend) = titled_with_legend(root, &self.title)?;
        let cols = if self.panels.len() > 1 { 2 } else { 1 };
        let rows = self.panels.len().div_ceil(cols).max(1);
        let cells = plot.split_evenly((rows, cols));
        let (y0, y1) = self.y_range;
        for (area, panel) in cells.iter().zip(&self.panels) {
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .caption(&panel.title, ("sans-serif", 14))
                .x_label_area_size(30)
                .y_label_area_size(48)
                .build_cartesian_2d(0f64..self.x_max.max(1.0), y0..y1)
                .map_err(e)?;
            chart
                .configure_mesh()
                .x_desc("env step")
                .y_desc("greedy return")
                .x_label_formatter(&|x| format!("{x:.0}"))
                .label_style(("sans-serif", 11))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(e)?;
            for &(_, x) in &self.boundaries {
                let style = ShapeStyle::from(&RGBColor(90, 90, 90)).stroke_width(1);
                chart.draw_series(DashedLineSeries::new(vec![(x, y0), (x, y1)], 6, 4, style)).map_err(e)?;
            }
            for (task, pts) in &panel.lines {
                let color = series_color(task - 1);
                if pts.len() > 1 {
                    let mut band: Vec<(f64, f64)> = pts.iter().map(|p| (p.step, p.hi)).collect();
                    band.extend(pts.iter().rev().map(|p| (p.step, p.lo)));
                    chart.draw_series(std::iter::once(Polygon::new(band, color.mix(0.15)))).map_err(e)?;
                }
                chart.draw_series(LineSeries::new(pts.iter().map(|p| (p.step, p.mean)), color.stroke_width(2))).map_err(e)?;
                chart.draw_series(pts.iter().map(|p| Circle::new((p.step, p.mean), 2, color.filled()))).map_err(e)?;
            }
        }
        draw_legend(&legend, self.tasks.iter().map(String::as_str))
    }
}

/// Where each task k ≥ 2 starts on the sequence's step axis: `in_task` steps before any
/// point of its training (an input without `in_task`, written before it was recorded:
/// halfway between the last point of task k − 1 and the first of task k).
fn task_starts(pts: &[&CurveRecord], n_tasks: usize) -> Vec<(usize, f64)> {
    let mut starts = Vec::new();
    for k in 2..=n_tasks {
        let first = pts.iter().filter(|p| p.trained == k).min_by_key(|p| p.step);
        let end_prev = pts.iter().filter(|p| p.trained == k - 1).map(|p| p.step).max();
        match (first, end_prev) {
            (Some(p), _) if p.in_task > 0 && p.in_task <= p.step => starts.push((k, (p.step - p.in_task) as f64)),
            (Some(p), Some(a)) => starts.push((k, a as f64 + (p.step - a) as f64 / 2.0)),
            _ => {}
        }
    }
    starts
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(trained: usize, step: u64, in_task: u64) -> CurveRecord {
        CurveRecord {
            benchmark: "lf".into(),
            method: "arl".into(),
            params: Default::default(),
            seed: 1,
            trained,
            step,
            task: 1,
            mean_return: 0.0,
            in_task,
            reference: false,
        }
    }

    /// Evaluations every 1000 steps of 5000-step tasks: task 2 starts at step 5000, where
    /// task 1's last evaluation is, not halfway to task 2's first (5500).
    #[test]
    fn a_task_starts_where_its_training_does() {
        let pts: Vec<CurveRecord> = (1..=2).flat_map(|t| (1..=5).map(move |i| point(t, (t as u64 - 1) * 5000 + i * 1000, i * 1000))).collect();
        let refs: Vec<&CurveRecord> = pts.iter().collect();
        assert_eq!(task_starts(&refs, 2), vec![(2, 5000.0)]);
        // without `in_task` (an old input): halfway
        let old: Vec<CurveRecord> = pts.iter().map(|p| CurveRecord { in_task: 0, ..p.clone() }).collect();
        let refs: Vec<&CurveRecord> = old.iter().collect();
        assert_eq!(task_starts(&refs, 2), vec![(2, 5500.0)]);
    }
}
