//! Time and memory per task: for each benchmark, the time of every train stage (on a CPU,
//! where every stage recorded it: wall time counts whatever else ran beside the stage) and
//! the agent's `memory_bytes()` after it, against the task index, one line per method and grid
//! point (mean over seeds). The figure of the held-out scale check (`pipelines/scale-check.yaml`):
//! the paper claims ARL needs constant time and memory per task, where a replay buffer
//! grows until it is full.

use super::aggregate::{Order, SeriesKey};
use super::figure::{Figure, Written, draw_legend, series_color, titled_with_legend, write_figure};
use super::input::TaskCost;
use super::ReportError;
use plotters::coord::Shift;
use plotters::prelude::*;
use polars::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// One line: label and, per task, (task, mean seconds, mean memory in MB).
type Line = (String, Vec<(f64, f64, f64)>);

/// Which value of a line's point a panel plots.
type Value = fn(&(f64, f64, f64)) -> f64;

/// The two panels of one benchmark.
struct TaskCostsFigure {
    title: String,
    /// The top panel's axis: which time it plots.
    time_desc: &'static str,
    lines: Vec<Line>,
    max_task: f64,
    max_seconds: f64,
    max_mb: f64,
}

/// Renders one figure per benchmark of `points` into `dir` as `<prefix>-<bench>`, and
/// returns them with the points as a tidy frame (one row per train stage) for the CSV.
pub(crate) fn render(points: &[&TaskCost], order: &Order, dir: &Path, prefix: &str) -> Result<(Vec<Written>, DataFrame), ReportError> {
    if let Some(bad) = points.iter().find(|p| p.task == 0 || !p.wall_seconds.is_finite() || p.wall_seconds < 0.0) {
        return Err(ReportError::Input(format!(
            "train stage cost of {} {} seed {} task {}: {} s (tasks are 1-based, times finite and ≥ 0)",
            bad.benchmark, bad.method, bad.seed, bad.task, bad.wall_seconds
        )));
    }
    let mut out = Vec::new();
    for bench in order.benchmarks() {
        let pts: Vec<&TaskCost> = points.iter().copied().filter(|p| &p.benchmark == bench).collect();
        if pts.is_empty() {
            continue;
        }
        let series = order.series(pts.iter().map(|p| (p.benchmark.as_str(), p.method.as_str(), &p.params)));
        let seeds = super::aggregate::distinct_seeds(pts.iter().map(|p| p.seed));
        let on_cpu = pts.iter().all(|p| p.cpu_seconds.is_some());
        let (time, time_desc): (Time, _) =
            if on_cpu { (|p| p.cpu_seconds.unwrap_or(p.wall_seconds), "train stage, seconds on a CPU") } else { (|p| p.wall_seconds, "train stage, wall seconds") };
        let lines = lines(&pts, &series, order, time);
        let fig = TaskCostsFigure {
            time_desc,
            title: format!("{}: time of each train stage and the agent's memory after it, {}", order.bench_name(bench), super::aggregate::over_seeds_mean(seeds)),
            max_task: pts.iter().map(|p| p.task).max().unwrap_or(1) as f64,
            max_seconds: lines.iter().flat_map(|l| l.1.iter().map(|p| p.1)).fold(0.0, f64::max),
            max_mb: lines.iter().flat_map(|l| l.1.iter().map(|p| p.2)).fold(0.0, f64::max),
            lines,
        };
        let stem = format!("{prefix}-{}", super::slug(bench));
        let caption = format!(
            "Time per task and memory on {}: {} of the train stage of each task (top) and memory_bytes() of the agent after it (bottom), {}.",
            order.bench_name(bench),
            if on_cpu { "time on a CPU" } else { "wall time" },
            super::aggregate::over_seeds_mean(seeds)
        );
        out.push(write_figure(&fig, dir, &stem, caption)?);
    }
    let frame = df!(
        "benchmark" => points.iter().map(|p| p.benchmark.as_str()).collect::<Vec<_>>(),
        "series" => points.iter().map(|p| super::series_label(&p.method, &p.params)).collect::<Vec<_>>(),
        "seed" => points.iter().map(|p| p.seed).collect::<Vec<_>>(),
        "task" => points.iter().map(|p| p.task as u64).collect::<Vec<_>>(),
        "wall_seconds" => points.iter().map(|p| p.wall_seconds).collect::<Vec<_>>(),
        "cpu_seconds" => points.iter().map(|p| p.cpu_seconds).collect::<Vec<_>>(),
        "memory_bytes" => points.iter().map(|p| p.memory_bytes).collect::<Vec<_>>(),
    )?;
    Ok((out, frame))
}

/// Which time of a train stage the top panel plots.
type Time = fn(&TaskCost) -> f64;

/// The line of each series: per task, the means over seeds of the stage's `time` and the
/// memory (MB).
fn lines(pts: &[&TaskCost], series: &[SeriesKey], order: &Order, time: Time) -> Vec<Line> {
    // (series, task) → (Σ seconds, Σ bytes, seeds)
    let mut sums: BTreeMap<(usize, usize), (f64, f64, usize)> = BTreeMap::new();
    for p in pts {
        let s = series.iter().position(|k| k.method == p.method && k.params == p.params).unwrap_or(0);
        let e = sums.entry((s, p.task)).or_insert((0.0, 0.0, 0));
        e.0 += time(p);
        e.1 += p.memory_bytes as f64;
        e.2 += 1;
    }
    let mut lines: Vec<Line> = series.iter().map(|k| (order.label(k), Vec::new())).collect();
    for (&(s, task), &(secs, bytes, n)) in &sums {
        lines[s].1.push((task as f64, secs / n as f64, bytes / n as f64 / 1e6));
    }
    lines
}

impl Figure for TaskCostsFigure {
    fn size(&self) -> (u32, u32) {
        (1000, 760)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let (plots, legend) = titled_with_legend(root, &self.title)?;
        let (_, h) = plots.dim_in_pixel();
        let (top, bottom) = plots.split_vertically(h / 2);
        let x_range = 0.5f64..self.max_task + 0.5;
        let panels: [(&DrawingArea<DB, Shift>, &str, f64, Value); 2] = [
            (&top, self.time_desc, self.max_seconds, |p| p.1),
            (&bottom, "memory after the task, MB", self.max_mb, |p| p.2),
        ];
        for (panel, y_desc, y_max, value) in panels {
            let mut chart = ChartBuilder::on(panel)
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(64)
                .build_cartesian_2d(x_range.clone(), 0f64..(y_max * 1.08).max(1e-3))
                .map_err(e)?;
            chart
                .configure_mesh()
                .x_desc("task")
                .y_desc(y_desc)
                .x_labels(self.max_task as usize)
                .x_label_formatter(&|x| format!("{x:.0}"))
                .label_style(("sans-serif", 13))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(e)?;
            for (i, (_, pts)) in self.lines.iter().enumerate() {
                let color = series_color(i);
                chart.draw_series(LineSeries::new(pts.iter().map(|p| (p.0, value(p))), color.stroke_width(2))).map_err(e)?;
                chart.draw_series(pts.iter().map(|p| Circle::new((p.0, value(p)), 3, color.filled()))).map_err(e)?;
            }
        }
        draw_legend(&legend, self.lines.iter().map(|(label, _)| label.as_str()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cost(method: &str, seed: u64, task: usize, wall: f64, mb: u64) -> TaskCost {
        TaskCost {
            benchmark: "po".into(),
            method: method.into(),
            params: Default::default(),
            seed,
            task,
            wall_seconds: wall,
            cpu_seconds: Some(wall),
            memory_bytes: mb * 1_000_000,
        }
    }

    #[test]
    fn one_figure_per_benchmark_means_over_seeds_and_a_row_per_stage() {
        let dir = tempfile::tempdir().unwrap();
        let pts = [cost("arl", 1, 1, 120.0, 29), cost("arl", 2, 1, 130.0, 29), cost("ddqn", 1, 1, 10.0, 40), cost("ddqn", 1, 2, 11.0, 80)];
        let refs: Vec<&TaskCost> = pts.iter().collect();
        let order = Order::new(pts.iter().map(|p| (p.benchmark.as_str(), p.method.as_str())));
        let (written, frame) = render(&refs, &order, dir.path(), "task-costs").unwrap();
        assert_eq!(written.len(), 1);
        assert!(dir.path().join("task-costs-po.png").is_file() && dir.path().join("task-costs-po.svg").is_file());
        assert_eq!(frame.height(), 4);
        let series: Vec<SeriesKey> = ["arl", "ddqn"].iter().map(|m| SeriesKey { benchmark: "po".into(), method: m.to_string(), params: Default::default() }).collect();
        let l = lines(&refs, &series, &order, |p| p.wall_seconds);
        assert_eq!(l[0].1, vec![(1.0, 125.0, 29.0)], "arl: the mean of its two seeds");
        let on_cpu = lines(&refs, &series, &order, |p| p.cpu_seconds.unwrap() / 2.0);
        assert_eq!(on_cpu[0].1, vec![(1.0, 62.5, 29.0)], "the time the caller picks");
        assert_eq!(l[1].1, vec![(1.0, 10.0, 40.0), (2.0, 11.0, 80.0)], "ddqn: one point per task");
        let bad = [cost("arl", 1, 0, 1.0, 1)];
        assert!(render(&bad.iter().collect::<Vec<_>>(), &order, dir.path(), "x").is_err(), "task 0 is an error");
    }
}
