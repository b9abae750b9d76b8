//! Ablation plots (`ablation_plot`): the measures P, F (and BWT) against each grid axis, the
//! paper's Table 3 as a figure. One figure per benchmark; one panel per axis (columns) and
//! metric (rows). A panel's points are the series that have the axis among their grid
//! values, at that value (in the grid's natural order); the series that share everything
//! else (method and the other grid values) are joined by a line. Error bars: the entry's
//! interval over seeds, or ± one std without one. `ablation.csv` holds every point drawn.

use super::aggregate::{Aggregate, Order, SeriesKey, cmp_value};
use super::figure::{Figure, Written, draw_legend, series_color, titled_with_legend, write_figure};
use super::input::param_text;
use super::interval::IntervalSpec;
use super::ReportError;
use plotters::coord::Shift;
use plotters::prelude::*;
use polars::prelude::*;
use std::path::Path;

/// One point of a panel: the axis value's position, the mean and its error bar.
#[derive(Debug, Clone, Copy)]
struct Point {
    x: usize,
    mean: f64,
    lo: f64,
    hi: f64,
}

/// One panel: an axis (its values in order) and a metric, with a line per series group.
struct Panel {
    axis: String,
    metric: &'static str,
    values: Vec<String>,
    lines: Vec<(usize, Vec<Point>)>,
}

/// The ablation figure of one benchmark.
struct AblationFigure {
    title: String,
    /// Panels by row (metric) then column (axis).
    panels: Vec<Panel>,
    rows: usize,
    cols: usize,
    /// The legend: one label per line group, in colour order.
    groups: Vec<String>,
}

/// A row of `ablation.csv`.
struct CsvRow {
    benchmark: String,
    axis: String,
    value: String,
    group: String,
    metric: &'static str,
    mean: f64,
    lower: f64,
    upper: f64,
    seeds: u32,
}

/// What joins the points of a line on the panel of `axis`: the series key without the axis.
fn group_key(s: &SeriesKey, axis: &str) -> SeriesKey {
    let mut k = s.clone();
    k.params.remove(axis);
    k
}

/// Renders one ablation figure per benchmark of `agg` into `dir` as `<prefix>-<bench>`, and
/// `<prefix>.csv` with every point; `axes` empty: every grid axis of the series.
pub(crate) fn render(
    agg: &Aggregate,
    axes: &[String],
    metrics: &[&'static str],
    interval: Option<&IntervalSpec>,
    order: &Order,
    dir: &Path,
    prefix: &str,
) -> Result<(Vec<Written>, DataFrame), ReportError> {
    let mut axes: Vec<String> = axes.to_vec();
    if axes.is_empty() {
        for s in &agg.series {
            for k in s.params.keys() {
                if !axes.contains(k) {
                    axes.push(k.clone());
                }
            }
        }
    }
    let spread = match interval {
        Some(iv) => iv.caption().replace("[lower, upper]: ", "error bars: "),
        None => "error bars: ± one std over seeds".to_string(),
    };
    let intervals = agg.intervals(interval);
    let mut written = Vec::new();
    let mut csv: Vec<CsvRow> = Vec::new();
    for bench in order.benchmarks() {
        let in_bench: Vec<usize> = (0..agg.series.len()).filter(|&s| &agg.series[s].benchmark == bench).collect();
        // The line groups of the whole figure, so that a group keeps its colour on every panel.
        let mut groups: Vec<SeriesKey> = Vec::new();
        let mut panels = Vec::new();
        for &metric in metrics {
            for axis in &axes {
                let on_axis: Vec<usize> = in_bench.iter().copied().filter(|&s| agg.series[s].params.contains_key(axis)).collect();
                let mut values: Vec<&serde_json::Value> = on_axis.iter().map(|&s| &agg.series[s].params[axis]).collect();
                values.sort_by(|a, b| cmp_value(a, b));
                values.dedup();
                let mut lines: Vec<(usize, Vec<Point>)> = Vec::new();
                for &s in &on_axis {
                    let Some(stat) = agg.measures.get(&(s, metric)) else { continue };
                    let key = group_key(&agg.series[s], axis);
                    let g = groups.iter().position(|k| *k == key).unwrap_or_else(|| {
                        groups.push(key.clone());
                        groups.len() - 1
                    });
                    let x = values.iter().position(|v| *v == &agg.series[s].params[axis]).unwrap_or(0);
                    let (lo, hi) = match intervals.measures.get(&(s, metric)) {
                        Some(&b) => b,
                        None if interval.is_some() => (stat.mean, stat.mean),
                        None => {
                            let sd = stat.std.unwrap_or(0.0);
                            (stat.mean - sd, stat.mean + sd)
                        }
                    };
                    let point = Point { x, mean: stat.mean, lo, hi };
                    match lines.iter_mut().find(|(lg, _)| *lg == g) {
                        Some((_, pts)) => pts.push(point),
                        None => lines.push((g, vec![point])),
                    }
                    csv.push(CsvRow {
                        benchmark: bench.clone(),
                        axis: axis.clone(),
                        value: param_text(&agg.series[s].params[axis]),
                        group: order.label(&key),
                        metric,
                        mean: stat.mean,
                        lower: lo,
                        upper: hi,
                        seeds: stat.n as u32,
                    });
                }
                for (_, pts) in &mut lines {
                    pts.sort_by_key(|p| p.x);
                }
                panels.push(Panel { axis: axis.clone(), metric, values: values.iter().map(|v| param_text(v)).collect(), lines });
            }
        }
        if panels.iter().all(|p| p.lines.is_empty()) {
            continue;
        }
        let fig = AblationFigure {
            title: format!("{}: {} against each grid axis; {spread}", order.bench_name(bench), metrics.join(", ")),
            panels,
            rows: metrics.len(),
            cols: axes.len(),
            groups: groups.iter().map(|k| order.label(k)).collect(),
        };
        let stem = format!("{prefix}-{}", super::slug(bench));
        let caption = format!(
            "Ablation on {}: {} against each grid axis (columns), one line per method and other grid values; {spread}.",
            order.bench_name(bench),
            metrics.join(", ")
        );
        written.push(write_figure(&fig, dir, &stem, caption)?);
    }
    let frame = df!(
        "benchmark" => csv.iter().map(|r| r.benchmark.clone()).collect::<Vec<_>>(),
        "axis" => csv.iter().map(|r| r.axis.clone()).collect::<Vec<_>>(),
        "value" => csv.iter().map(|r| r.value.clone()).collect::<Vec<_>>(),
        "series" => csv.iter().map(|r| r.group.clone()).collect::<Vec<_>>(),
        "metric" => csv.iter().map(|r| r.metric.to_string()).collect::<Vec<_>>(),
        "mean" => csv.iter().map(|r| r.mean).collect::<Vec<_>>(),
        "lower" => csv.iter().map(|r| r.lower).collect::<Vec<_>>(),
        "upper" => csv.iter().map(|r| r.upper).collect::<Vec<_>>(),
        "seeds" => csv.iter().map(|r| r.seeds).collect::<Vec<_>>(),
    )?;
    Ok((written, frame))
}

impl Figure for AblationFigure {
    fn size(&self) -> (u32, u32) {
        (280 * self.cols.max(1) as u32 + 200, 250 * self.rows.max(1) as u32 + 60)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let (plot, legend) = titled_with_legend(root, &self.title)?;
        let cells = plot.split_evenly((self.rows.max(1), self.cols.max(1)));
        for (area, panel) in cells.iter().zip(&self.panels) {
            let pts = panel.lines.iter().flat_map(|(_, p)| p.iter());
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for p in pts {
                lo = lo.min(p.lo);
                hi = hi.max(p.hi);
            }
            if !(lo.is_finite() && hi.is_finite()) {
                (lo, hi) = (0.0, 1.0);
            }
            let pad = ((hi - lo) * 0.1).max(0.05);
            let n = panel.values.len().max(1);
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .caption(format!("{} against {}", panel.metric, panel.axis), ("sans-serif", 14))
                .x_label_area_size(28)
                .y_label_area_size(48)
                .build_cartesian_2d(-0.5f64..n as f64 - 0.5, lo - pad..hi + pad)
                .map_err(e)?;
            let values = &panel.values;
            chart
                .configure_mesh()
                .x_labels(n)
                .x_label_formatter(&|x| {
                    let i = x.round();
                    if (x - i).abs() < 1e-6 && i >= 0.0 { values.get(i as usize).cloned().unwrap_or_default() } else { String::new() }
                })
                .label_style(("sans-serif", 12))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(e)?;
            for (i, (g, pts)) in panel.lines.iter().enumerate() {
                let color = series_color(*g);
                // Lines of several groups on one panel sit side by side, not on top of each other.
                let offset = (i as f64 - (panel.lines.len() as f64 - 1.0) / 2.0) * 0.06;
                let at = |p: &Point| p.x as f64 + offset;
                chart.draw_series(LineSeries::new(pts.iter().map(|p| (at(p), p.mean)), color.stroke_width(2))).map_err(e)?;
                // Error bars: a vertical stroke from the lower to the upper bound, capped.
                let cap = 0.04;
                for p in pts {
                    let x = at(p);
                    for seg in [vec![(x, p.lo), (x, p.hi)], vec![(x - cap, p.lo), (x + cap, p.lo)], vec![(x - cap, p.hi), (x + cap, p.hi)]] {
                        chart.draw_series(std::iter::once(PathElement::new(seg, color.stroke_width(1)))).map_err(e)?;
                    }
                }
                chart.draw_series(pts.iter().map(|p| Circle::new((at(p), p.mean), 3, color.filled()))).map_err(e)?;
            }
        }
        draw_legend(&legend, self.groups.iter().map(String::as_str))
    }
}
