//! P[m][n] heat maps: one figure per benchmark, one panel per method and grid point, the
//! mean over seeds in each cell (rows: evaluated task m, columns: after training task n).
//!
//! All panels of a benchmark share one colour scale (viridis from the lowest to the highest
//! mean), drawn as a colour bar with its values beside the panels, so they compare at a
//! glance; each cell also prints its value. Both axes name the benchmark's tasks (`2 blue ·
//! light`) where the input has their names. Cells with m > n are blank, cells no seed has
//! are grey and say `missing`. The layout is drawn by hand rather than with plotters'
//! charts: rotated task names under the columns and the bar need positions a chart's mesh
//! does not offer.

use super::aggregate::{Aggregate, Order, over_seeds_mean};
use super::figure::{Figure, Written, text_width, viridis, write_figure};
use super::ReportError;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::collections::BTreeMap;
use std::path::Path;

const TITLE: i32 = 40;
const CAPTION: i32 = 26;
/// Size of the axis labels (task names) and of the axis descriptions.
const LABEL: f32 = 11.0;
/// The colour bar's column: bar, ticks and their values.
const BAR_COLUMN: i32 = 110;
const BAR_WIDTH: i32 = 16;

/// One panel: title and the N×N cells (row m, column n, 0-based; `None` = missing, m > n
/// drawn blank).
struct Panel {
    title: String,
    cells: Vec<Vec<Option<f64>>>,
}

struct HeatmapFigure {
    title: String,
    panels: Vec<Panel>,
    columns: usize,
    range: (f64, f64),
    /// Axis labels of the tasks, task 1 first (`1 red · heavy`, or `1`).
    tasks: Vec<String>,
    /// Side of one cell.
    cell: i32,
    /// Width of the row labels' column, height of the column labels' row (rotated names).
    label_w: i32,
}

/// Renders one heat-map figure per benchmark of `agg` into `dir` as `<prefix>-<bench>`.
pub(crate) fn render(
    agg: &Aggregate,
    order: &Order,
    task_names: &BTreeMap<String, Vec<String>>,
    dir: &Path,
    prefix: &str,
) -> Result<Vec<Written>, ReportError> {
    let mut out = Vec::new();
    for bench in order.benchmarks() {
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
                Panel { title: order.label(&agg.series[s]), cells }
            })
            .collect();
        if !(lo.is_finite() && hi.is_finite()) {
            (lo, hi) = (0.0, 1.0);
        }
        let n = panels.iter().map(|p| p.cells.len()).max().unwrap_or(1).max(1);
        let names = task_names.get(bench);
        let tasks: Vec<String> = (1..=n)
            .map(|t| match names.and_then(|v| v.get(t - 1)) {
                Some(name) => format!("{t}  {name}"),
                None => t.to_string(),
            })
            .collect();
        let widest = tasks.iter().map(|t| text_width(t, LABEL)).fold(0.0, f32::max).ceil() as i32;
        let seeds = idx.iter().map(|&s| agg.seeds[s].len()).max().unwrap_or(0);
        let bench_name = order.bench_name(bench);
        let fig = HeatmapFigure {
            title: format!("{bench_name}: P[m][n], {}", over_seeds_mean(seeds)),
            columns: (panels.len() as f64).sqrt().ceil().max(1.0) as usize,
            panels,
            range: (lo, hi),
            tasks,
            cell: (240 / n as i32).clamp(22, 64),
            label_w: widest + 8,
        };
        let stem = format!("{prefix}-{}", super::slug(bench));
        let caption = format!(
            "P[m][n] on {bench_name}: return on task m (rows) after training task n (columns), one panel per method, {}; one colour scale for all panels.",
            over_seeds_mean(seeds)
        );
        out.push(write_figure(&fig, dir, &stem, caption)?);
    }
    Ok(out)
}

impl HeatmapFigure {
    /// Tasks per panel side (the largest panel).
    fn n(&self) -> i32 {
        self.panels.iter().map(|p| p.cells.len()).max().unwrap_or(1).max(1) as i32
    }

    /// Left of a panel to its grid: the rotated axis description, then the row labels.
    fn left(&self) -> i32 {
        18 + self.label_w
    }

    /// Size of one panel with its labels.
    fn panel_size(&self) -> (i32, i32) {
        let grid = self.n() * self.cell;
        let title_w = self.panels.iter().map(|p| text_width(&p.title, 14.0)).fold(0.0, f32::max).ceil() as i32;
        let w = (self.left() + grid + 16).max(title_w + 16);
        (w, CAPTION + grid + self.label_w + 8 + 22)
    }
}

impl Figure for HeatmapFigure {
    fn size(&self) -> (u32, u32) {
        let (pw, ph) = self.panel_size();
        let rows = self.panels.len().div_ceil(self.columns) as i32;
        ((pw * self.columns as i32 + BAR_COLUMN) as u32, (TITLE + rows * ph + 8) as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let font = |size: f32| ("sans-serif", size as f64).into_font();
        let at = |h: HPos, v: VPos| Pos::new(h, v);
        let (w, _) = root.dim_in_pixel();
        root.draw(&Text::new(self.title.clone(), (w as i32 / 2, 14), TextStyle::from(font(18.0)).pos(at(HPos::Center, VPos::Center))))
            .map_err(e)?;
        let (pw, ph) = self.panel_size();
        let (lo, hi) = self.range;
        let t_of = |v: f64| if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
        let c = self.cell;
        let value_size: f32 = if c >= 48 { 12.0 } else if c >= 34 { 10.0 } else { 8.0 };
        for (i, panel) in self.panels.iter().enumerate() {
            let (x0, y0) = ((i % self.columns) as i32 * pw, TITLE + (i / self.columns) as i32 * ph);
            let n = panel.cells.len() as i32;
            let (gx, gy) = (x0 + self.left(), y0 + CAPTION);
            let grid = n * c;
            let centre = TextStyle::from(font(14.0)).pos(at(HPos::Center, VPos::Center));
            root.draw(&Text::new(panel.title.clone(), (x0 + pw / 2, y0 + 12), centre)).map_err(e)?;
            for (m, row) in panel.cells.iter().enumerate() {
                for (k, v) in row.iter().enumerate() {
                    if m > k {
                        continue;
                    }
                    let (cx, cy) = (gx + k as i32 * c, gy + m as i32 * c);
                    let (fill, text, ink) = match v {
                        Some(v) => {
                            let t = t_of(*v);
                            (viridis(t), format!("{v:.2}"), if t > 0.6 { BLACK } else { WHITE })
                        }
                        None => (RGBColor(200, 200, 200), "missing".to_string(), BLACK),
                    };
                    root.draw(&Rectangle::new([(cx, cy), (cx + c, cy + c)], fill.filled())).map_err(e)?;
                    let size = if v.is_none() { value_size.min(9.0) } else { value_size };
                    let style = TextStyle::from(font(size)).color(&ink).pos(at(HPos::Center, VPos::Center));
                    root.draw(&Text::new(text, (cx + c / 2, cy + c / 2), style)).map_err(e)?;
                }
            }
            root.draw(&Rectangle::new([(gx, gy), (gx + grid, gy + grid)], BLACK.mix(0.6).stroke_width(1))).map_err(e)?;
            // Row labels right-aligned left of the grid, column labels rotated below it.
            for (t, label) in self.tasks.iter().take(n as usize).enumerate() {
                let mid = t as i32 * c + c / 2;
                let row = TextStyle::from(font(LABEL)).pos(at(HPos::Right, VPos::Center));
                root.draw(&Text::new(label.clone(), (gx - 5, gy + mid), row)).map_err(e)?;
                let col = TextStyle::from(font(LABEL).transform(FontTransform::Rotate270)).pos(at(HPos::Right, VPos::Center));
                root.draw(&Text::new(label.clone(), (gx + mid, gy + grid + 5), col)).map_err(e)?;
            }
            let desc = TextStyle::from(font(LABEL)).pos(at(HPos::Center, VPos::Center));
            let below = gy + grid + self.label_w + 8 + 8;
            root.draw(&Text::new("after training task n", (gx + grid / 2, below), desc.clone())).map_err(e)?;
            let side = TextStyle::from(font(LABEL).transform(FontTransform::Rotate270)).pos(at(HPos::Center, VPos::Center));
            root.draw(&Text::new("evaluated task m", (x0 + 9, gy + grid / 2), side)).map_err(e)?;
        }
        // The colour bar: the shared scale, top = highest mean, with five values.
        let grid = self.n() * c;
        let (bx, by) = (self.columns as i32 * pw + 14, TITLE + CAPTION);
        let bar_h = grid.max(120);
        const STEPS: i32 = 64;
        for k in 0..STEPS {
            let (top, bottom) = (by + bar_h * k / STEPS, by + bar_h * (k + 1) / STEPS);
            let t = 1.0 - (k as f64 + 0.5) / STEPS as f64;
            root.draw(&Rectangle::new([(bx, top), (bx + BAR_WIDTH, bottom)], viridis(t).filled())).map_err(e)?;
        }
        root.draw(&Rectangle::new([(bx, by), (bx + BAR_WIDTH, by + bar_h)], BLACK.mix(0.6).stroke_width(1))).map_err(e)?;
        for k in 0..=4 {
            let y = by + bar_h * k / 4;
            let v = hi - (hi - lo) * k as f64 / 4.0;
            root.draw(&PathElement::new(vec![(bx + BAR_WIDTH, y), (bx + BAR_WIDTH + 4, y)], BLACK.stroke_width(1))).map_err(e)?;
            let style = TextStyle::from(font(LABEL)).pos(at(HPos::Left, VPos::Center));
            root.draw(&Text::new(format!("{v:.2}"), (bx + BAR_WIDTH + 7, y), style)).map_err(e)?;
        }
        let style = TextStyle::from(font(LABEL)).pos(at(HPos::Left, VPos::Center));
        root.draw(&Text::new("P[m][n]", (bx - 4, by - 12), style)).map_err(e)?;
        Ok(())
    }
}
