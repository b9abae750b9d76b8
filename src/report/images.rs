//! Image grids: GMM centroids (paper Fig. 6) and the highest-|TD| samples of a wake phase
//! (Fig. 7). One figure per run (benchmark, method, grid point, seed); its grids (`label`s:
//! "after babbling", "after task 1", …) are panels from left to right, in input order.
//!
//! Panels wrap into rows so the figure is about as wide as a landscape page is. Each grid
//! tiles its images with a 1-pixel gap, as square as the images' aspect allows
//! (or `columns` per row), scaled by a whole factor so a panel is about 480 pixels wide.
//! Values outside [0, 1] (a GMM mean can leave it) are clipped for display.

use super::aggregate::{Order, SeriesKey};
use super::figure::{Bitmap, Figure, Written, write_figure};
use super::input::ImageGrid;
use super::spec::ImagesSpec;
use super::ReportError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

const LABEL: u32 = 28;
const GAP: u32 = 1;
const MARGIN: u32 = 12;

/// One panel, already tiled into an RGB buffer.
struct Panel {
    label: String,
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

struct GridFigure {
    title: String,
    panels: Vec<Panel>,
    per_row: usize,
}

/// Checks one grid's images against its declared shape.
fn check(g: &ImageGrid) -> Result<(), ReportError> {
    let len = g.height * g.width * g.channels;
    let what = format!("image grid `{}` of {} {} seed {}", g.label, g.benchmark, g.method, g.seed);
    if g.height == 0 || g.width == 0 || g.height > 4096 || g.width > 4096 {
        return Err(ReportError::Input(format!("{what}: size {}×{} must be 1 ..= 4096 each", g.height, g.width)));
    }
    if g.channels != 1 && g.channels != 3 {
        return Err(ReportError::Input(format!("{what}: channels = {}, must be 1 (gray) or 3 (RGB)", g.channels)));
    }
    if let Some((i, img)) = g.images.iter().enumerate().find(|(_, img)| img.len() != len) {
        return Err(ReportError::Input(format!(
            "{what}: image {i} has {} values, expected {}×{}×{} = {len}",
            img.len(),
            g.height,
            g.width,
            g.channels
        )));
    }
    Ok(())
}

/// Tiles the images of `g` (at most `max` of them, 0: all) into one RGB panel.
fn tile(g: &ImageGrid, max: usize, columns: usize) -> Panel {
    let count = if max == 0 { g.images.len() } else { g.images.len().min(max) };
    let (h, w) = (g.height as u32, g.width as u32);
    let cols = if columns > 0 {
        columns
    } else {
        // Square panel: cols·w ≈ rows·h with rows = count / cols.
        ((count as f64 * h as f64 / w as f64).sqrt().ceil() as usize).clamp(1, count.max(1))
    } as u32;
    let rows = (count as u32).div_ceil(cols).max(1);
    let natural = cols * (w + GAP);
    let scale = (480 / natural.max(1)).clamp(1, 16);
    let (tw, th) = (cols * (w * scale + GAP) + GAP, rows * (h * scale + GAP) + GAP);
    let mut rgb = vec![255u8; (tw * th * 3) as usize];
    for (i, img) in g.images.iter().take(count).enumerate() {
        let (r, c) = (i as u32 / cols, i as u32 % cols);
        let (x0, y0) = (GAP + c * (w * scale + GAP), GAP + r * (h * scale + GAP));
        for y in 0..h * scale {
            for x in 0..w * scale {
                let p = ((y / scale) * w + x / scale) as usize * g.channels;
                let px = |k: usize| (img[p + k.min(g.channels - 1)].clamp(0.0, 1.0) * 255.0).round() as u8;
                let o = (((y0 + y) * tw + x0 + x) * 3) as usize;
                rgb[o] = px(0);
                rgb[o + 1] = px(1);
                rgb[o + 2] = px(2);
            }
        }
    }
    Panel { label: format!("{} ({count} images)", g.label), width: tw, height: th, rgb }
}

/// Renders one figure per run of `grids` into `dir` as `<prefix>-<bench>-<series>-seed<s>`.
pub(crate) fn render(
    grids: &[&ImageGrid],
    spec: &ImagesSpec,
    what: &str,
    order: &Order,
    dir: &Path,
    prefix: &str,
) -> Result<Vec<Written>, ReportError> {
    for g in grids {
        check(g)?;
    }
    let mut runs: Vec<(SeriesKey, u64)> = Vec::new();
    for g in grids {
        let k = (SeriesKey { benchmark: g.benchmark.clone(), method: g.method.clone(), params: g.params.clone() }, g.seed);
        if !runs.contains(&k) {
            runs.push(k);
        }
    }
    runs.sort_by(|a, b| order.cmp(&a.0, &b.0).then(a.1.cmp(&b.1)));
    let mut out = Vec::new();
    for (key, seed) in &runs {
        let panels: Vec<Panel> = grids
            .iter()
            .filter(|g| g.benchmark == key.benchmark && g.method == key.method && g.params == key.params && g.seed == *seed)
            .map(|g| tile(g, spec.max_images, spec.columns))
            .collect();
        let title = format!("{what}: {} {} seed {seed}", order.bench_name(&key.benchmark), order.label(key));
        // Panels per row: the layout whose shape comes closest to a landscape page (1.4:1).
        let (pw, ph) = panels.iter().fold((1u32, 1u32), |(w, h), p| (w.max(p.width + MARGIN), h.max(p.height + LABEL + MARGIN)));
        let per_row = (1..=panels.len().max(1))
            .min_by(|&a, &b| {
                let off = |k: usize| {
                    let rows = panels.len().div_ceil(k).max(1);
                    ((k as f64 * pw as f64) / (rows as f64 * ph as f64) / 1.4).ln().abs()
                };
                off(a).total_cmp(&off(b))
            })
            .unwrap_or(1);
        let fig = GridFigure { title: title.clone(), panels, per_row };
        let stem = format!("{prefix}-{}-{}-seed{seed}", super::slug(&key.benchmark), super::slug(&key.label()));
        out.push(write_figure(&fig, dir, &stem, title)?);
    }
    Ok(out)
}

impl GridFigure {
    /// Width of column `c` and height of row `r` of the panel layout.
    fn cell_sizes(&self) -> (Vec<u32>, Vec<u32>) {
        let rows = self.panels.len().div_ceil(self.per_row);
        let mut widths = vec![0u32; self.per_row];
        let mut heights = vec![0u32; rows];
        for (i, p) in self.panels.iter().enumerate() {
            let (r, c) = (i / self.per_row, i % self.per_row);
            widths[c] = widths[c].max(p.width.max(160) + MARGIN);
            heights[r] = heights[r].max(p.height + LABEL + MARGIN);
        }
        (widths, heights)
    }
}

impl Figure for GridFigure {
    fn size(&self) -> (u32, u32) {
        let (w, h) = self.cell_sizes();
        (w.iter().sum::<u32>() + MARGIN, h.iter().sum::<u32>() + 40 + MARGIN)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.draw(&Text::new(self.title.clone(), (MARGIN as i32, 10), ("sans-serif", 18))).map_err(e)?;
        let (widths, heights) = self.cell_sizes();
        for (i, p) in self.panels.iter().enumerate() {
            let (r, c) = (i / self.per_row, i % self.per_row);
            let x = MARGIN + widths[..c].iter().sum::<u32>();
            let y = 40 + heights[..r].iter().sum::<u32>();
            root.draw(&Text::new(p.label.clone(), (x as i32, y as i32 + 4), ("sans-serif", 14))).map_err(e)?;
        }
        Ok(())
    }

    fn bitmaps(&self) -> Vec<Bitmap<'_>> {
        let (widths, heights) = self.cell_sizes();
        self.panels
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let (r, c) = (i / self.per_row, i % self.per_row);
                let x = MARGIN + widths[..c].iter().sum::<u32>();
                let y = 40 + heights[..r].iter().sum::<u32>() + LABEL;
                Bitmap { x, y, width: p.width, height: p.height, rgb: &p.rgb }
            })
            .collect()
    }
}
