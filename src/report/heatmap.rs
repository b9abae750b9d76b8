//! P[m][n] heat maps: one figure per benchmark, one panel per method and grid point, the
//! mean over seeds in each cell (rows: evaluated task m, columns: after training task n).
//!
//! All panels of a benchmark share one colour scale (viridis from the lowest to the highest
//! mean) so they compare at a glance; each cell also prints its value. Cells with m > n are
//! blank, cells no seed has are grey and say `missing`.

use super::aggregate::Aggregate;
use super::figure::{Figure, Written, viridis, write_figure};
use super::ReportError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

const PANEL: u32 = 300;
const TITLE: u32 = 40;

/// One panel: title and the N×N cells (row m, column n, 0-based; `None` = missing, m > n
/// drawn blank).
struct Panel {
    title: String,
    cells: Vec<Vec<Option<f64>>>,
}

struct HeatmapFigure {
    title: String,
    panels: Vec<Panel>,
    columns: u32,
    range: (f64, f64),
}

/// Renders one heat-map figure per benchmark of `agg` into `dir` as `<prefix>-<bench>`.
pub(crate) fn render(agg: &Aggregate, benchmarks: &[String], dir: &Path, prefix: &str) -> Result<Vec<Written>, ReportError> {
    let mut out = Vec::new();
    for bench in benchmarks {
        let idx: Vec<usize> = (0..agg.series.len()).filter(|&s| &agg.series[s].benchmark == bench).collect();
        if idx.is_empty() {
            continue;
        }
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let panels: Vec<Panel> = idx
            .iter()
            .map(|&s| {
                let n = agg.n_tasks[s];
                let cells: Vec<Vec<Option<f64>>> = (1..=n)
                    .map(|m| (1..=n).map(|k| agg.cells.get(&(s, m, k)).map(|st| st.mean)).collect())
                    .collect();
                for v in cells.iter().flatten().flatten() {
                    lo = lo.min(*v);
                    hi = hi.max(*v);
                }
                Panel { title: agg.series[s].label(), cells }
            })
            .collect();
        if !(lo.is_finite() && hi.is_finite()) {
            (lo, hi) = (0.0, 1.0);
        }
        let columns = (panels.len() as f64).sqrt().ceil().max(1.0) as u32;
        let fig = HeatmapFigure {
            title: format!("{bench}: P[m][n], mean over seeds (colour {lo:.2} .. {hi:.2})"),
            panels,
            columns,
            range: (lo, hi),
        };
        let stem = format!("{prefix}-{}", super::slug(bench));
        let caption = format!("P[m][n] on {bench}: return on task m (rows) after training task n (columns), one panel per method.");
        out.push(write_figure(&fig, dir, &stem, caption)?);
    }
    Ok(out)
}

impl Figure for HeatmapFigure {
    fn size(&self) -> (u32, u32) {
        let rows = (self.panels.len() as u32).div_ceil(self.columns);
        (self.columns * PANEL, rows * (PANEL + 10) + TITLE)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let area = root.titled(&self.title, ("sans-serif", 18)).map_err(e)?;
        let rows = (self.panels.len() as u32).div_ceil(self.columns);
        let parts = area.split_evenly((rows as usize, self.columns as usize));
        for (panel, part) in self.panels.iter().zip(parts) {
            let n = panel.cells.len().max(1);
            let mut chart = ChartBuilder::on(&part)
                .caption(&panel.title, ("sans-serif", 14))
                .margin(8)
                .x_label_area_size(34)
                .y_label_area_size(34)
                .build_cartesian_2d(0.5f64..n as f64 + 0.5, n as f64 + 0.5..0.5f64)
                .map_err(e)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_labels(n)
                .y_labels(n)
                .x_label_formatter(&|v| format!("{v:.0}"))
                .y_label_formatter(&|v| format!("{v:.0}"))
                .x_desc("after task n")
                .y_desc("task m")
                .label_style(("sans-serif", 12))
                .draw()
                .map_err(e)?;
            let (lo, hi) = self.range;
            for (m, row) in panel.cells.iter().enumerate() {
                for (k, v) in row.iter().enumerate() {
                    if m > k {
                        continue;
                    }
                    let (x, y) = (k as f64 + 1.0, m as f64 + 1.0);
                    let corners = [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)];
                    let (fill, text, ink) = match v {
                        Some(v) => {
                            let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
                            let c = viridis(t);
                            let ink = if t > 0.6 { BLACK } else { WHITE };
                            (c, format!("{v:.2}"), ink)
                        }
                        None => (RGBColor(200, 200, 200), "missing".to_string(), BLACK),
                    };
                    chart.draw_series(std::iter::once(Rectangle::new(corners, fill.filled()))).map_err(e)?;
                    let size = if n > 6 { 9 } else { 12 };
                    let style = TextStyle::from(("sans-serif", size).into_font())
                        .color(&ink)
                        .pos(plotters::style::text_anchor::Pos::new(
                            plotters::style::text_anchor::HPos::Center,
                            plotters::style::text_anchor::VPos::Center,
                        ));
                    chart.draw_series(std::iter::once(Text::new(text, (x, y), style))).map_err(e)?;
                }
            }
        }
        Ok(())
    }
}
