//! Learning curves: training return over the global env step, one figure per benchmark, one
//! line per method and grid point with a band of ± one std over seeds, and the task
//! boundaries as vertical lines.
//!
//! Episodes of different seeds end at different steps, so the step axis is cut into `bins`
//! equal bins: each seed's episodes are averaged per bin first, then the bins are averaged
//! over the seeds that have episodes there (polars, as for the tables). A bin no seed has is
//! a gap in the line, not a zero.

use super::aggregate::{Order, group_stats};
use super::figure::{Figure, Written, draw_legend, series_color, titled_with_legend, write_figure};
use super::input::TrainEpisode;
use super::ReportError;
use plotters::coord::Shift;
use plotters::prelude::*;
use polars::prelude::*;
use std::path::Path;

/// One line: label and, per bin with data, (bin centre, mean, mean − std, mean + std).
type Line = (String, Vec<(f64, f64, f64, f64)>);

/// The curves of one benchmark.
struct CurvesFigure {
    title: String,
    lines: Vec<Line>,
    /// (task k, step where task k starts), k ≥ 2 (task 1 starts at 0).
    boundaries: Vec<(usize, f64)>,
    x_max: f64,
    y_range: (f64, f64),
}

/// Renders one curves figure per benchmark of `episodes` into `dir` as `<prefix>-<bench>`.
pub(crate) fn render(
    episodes: &[&TrainEpisode],
    bins: usize,
    order: &Order,
    dir: &Path,
    prefix: &str,
) -> Result<Vec<Written>, ReportError> {
    let mut out = Vec::new();
    for bench in order.benchmarks() {
        let eps: Vec<&TrainEpisode> = episodes.iter().copied().filter(|e| &e.benchmark == bench).collect();
        if eps.is_empty() {
            continue;
        }
        if let Some(bad) = eps.iter().find(|e| !e.episode_return.is_finite() || e.task == 0) {
            return Err(ReportError::Input(format!(
                "training episode of {} {} seed {} task {} ending at step {}: return {} (tasks are 1-based, returns finite)",
                bad.benchmark, bad.method, bad.seed, bad.task, bad.end_step, bad.episode_return
            )));
        }
        let series = order.series(eps.iter().map(|e| (e.benchmark.as_str(), e.method.as_str(), &e.params)));
        let mut seeds: Vec<u64> = eps.iter().map(|e| e.seed).collect();
        seeds.sort_unstable();
        seeds.dedup();
        let spread = super::aggregate::over_seeds(seeds.len());
        let max_step = eps.iter().map(|e| e.end_step).max().unwrap_or(0);
        let width = (max_step / bins as u64 + 1).max(1);

        // Per (series, seed, bin): mean return; then per (series, bin): stats over seeds.
        let (mut s_col, mut seed_col, mut bin_col, mut v_col) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for e in &eps {
            let s = series.iter().position(|k| k.method == e.method && k.params == e.params).unwrap_or(0);
            s_col.push(s as u32);
            seed_col.push(seeds.binary_search(&e.seed).unwrap_or(0) as u32);
            bin_col.push((e.end_step / width) as u32);
            v_col.push(e.episode_return);
        }
        let per_seed = df!("series" => s_col, "seed" => seed_col, "bin" => bin_col, "value" => v_col)?;
        let per_seed = group_stats(&per_seed, &["series", "seed", "bin"])?;
        let s_col: Vec<u32> = per_seed.iter().map(|(k, _)| k[0]).collect();
        let bin_col: Vec<u32> = per_seed.iter().map(|(k, _)| k[2]).collect();
        let v_col: Vec<f64> = per_seed.iter().map(|(_, st)| st.mean).collect();
        let over_seeds = df!("series" => s_col, "bin" => bin_col, "value" => v_col)?;
        let mut lines: Vec<Line> = series.iter().map(|k| (order.label(k), Vec::new())).collect();
        for (keys, st) in group_stats(&over_seeds, &["series", "bin"])? {
            let x = (keys[1] as f64 + 0.5) * width as f64;
            let sd = st.std.unwrap_or(0.0);
            lines[keys[0] as usize].1.push((x, st.mean, st.mean - sd, st.mean + sd));
        }
        for (_, pts) in &mut lines {
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        }

        let max_task = eps.iter().map(|e| e.task).max().unwrap_or(1);
        let mut boundaries = Vec::new();
        for k in 2..=max_task {
            let end_prev = eps.iter().filter(|e| e.task == k - 1).map(|e| e.end_step).max();
            let start = eps.iter().filter(|e| e.task == k).map(|e| e.end_step).min();
            if let (Some(a), Some(b)) = (end_prev, start) {
                boundaries.push((k, (a as f64 + b as f64) / 2.0));
            }
        }
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (_, pts) in &lines {
            for p in pts {
                lo = lo.min(p.2);
                hi = hi.max(p.3);
            }
        }
        if !(lo.is_finite() && hi.is_finite()) {
            (lo, hi) = (0.0, 1.0);
        }
        let pad = ((hi - lo) * 0.05).max(1e-3);
        let fig = CurvesFigure {
            title: format!("{}: training return per episode, {}, in bins of {width} steps", order.bench_name(bench), spread),
            lines,
            boundaries,
            x_max: (max_step as f64).max(1.0),
            y_range: (lo - pad, hi + pad),
        };
        let stem = format!("{prefix}-{}", super::slug(bench));
        let caption = format!("Learning curves on {}: training episode return over env steps; dashed lines mark task boundaries.", order.bench_name(bench));
        out.push(write_figure(&fig, dir, &stem, caption)?);
    }
    Ok(out)
}

impl Figure for CurvesFigure {
    fn size(&self) -> (u32, u32) {
        (1000, 600)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let (plot, legend) = titled_with_legend(root, &self.title)?;
        let (y0, y1) = self.y_range;
        let mut chart = ChartBuilder::on(&plot)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0f64..self.x_max, y0..y1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("env step")
            .y_desc("episode return")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .label_style(("sans-serif", 13))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(e)?;
        // Every task is labelled at its start: task 1 at step 0, the others at their dashed line.
        let label_at = |x: f64| (x + self.x_max * 0.005, y1 - (y1 - y0) * 0.02);
        chart.draw_series(std::iter::once(Text::new("task 1".to_string(), label_at(0.0), ("sans-serif", 12)))).map_err(e)?;
        for &(k, x) in &self.boundaries {
            let style = ShapeStyle::from(&RGBColor(90, 90, 90)).stroke_width(1);
            chart
                .draw_series(DashedLineSeries::new(vec![(x, y0), (x, y1)], 6, 4, style))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(Text::new(format!("task {k}"), label_at(x), ("sans-serif", 12))))
                .map_err(e)?;
        }
        for (i, (_, pts)) in self.lines.iter().enumerate() {
            let color = series_color(i);
            if pts.len() > 1 {
                let mut band: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.3)).collect();
                band.extend(pts.iter().rev().map(|p| (p.0, p.2)));
                chart.draw_series(std::iter::once(Polygon::new(band, color.mix(0.18)))).map_err(e)?;
            }
            chart
                .draw_series(LineSeries::new(pts.iter().map(|p| (p.0, p.1)), color.stroke_width(2)))
                .map_err(e)?;
        }
        draw_legend(&legend, self.lines.iter().map(|(label, _)| label.as_str()))
    }
}
