//! What every figure shares: the bundled fonts, the colour palette, and writing one drawing
//! as PNG and SVG.
//!
//! Text in PNGs needs a font the rasteriser can read. plotters' `ttf` feature finds system
//! fonts through fontconfig (Debian packages a fresh machine may lack); its `ab_glyph`
//! feature renders a font registered from bytes. The report bundles DejaVu Sans and DejaVu
//! Sans Mono (Bitstream Vera licence, `fonts/LICENSE-DejaVu.txt`), so figures and the PDF
//! look the same on every machine and need nothing installed.

use super::ReportError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// DejaVu Sans: figure text and PDF prose.
pub(crate) static SANS: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");
/// DejaVu Sans Mono: PDF tables, pipeline text, fingerprints.
pub(crate) static MONO: &[u8] = include_bytes!("fonts/DejaVuSansMono.ttf");

/// Registers the bundled sans font as plotters' `sans-serif` (once per process).
pub(crate) fn register_fonts() -> Result<(), ReportError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, SANS).is_ok()
            && plotters::style::register_font("monospace", FontStyle::Normal, MONO).is_ok()
    });
    if ok { Ok(()) } else { Err(ReportError::plot("fonts", "the bundled DejaVu fonts could not be parsed")) }
}

/// Ten distinguishable colours (matplotlib's tab10), cycled by series index.
pub(crate) fn series_color(i: usize) -> RGBColor {
    const TAB10: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    let (r, g, b) = TAB10[i % TAB10.len()];
    RGBColor(r, g, b)
}

/// A drawing that can be rendered on any plotters backend.
pub(crate) trait Figure {
    /// Size in pixels (PNG) and user units (SVG).
    fn size(&self) -> (u32, u32);
    /// Draws the figure on `root` (already filled white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// A figure written to disk.
#[derive(Debug, Clone)]
pub(crate) struct Written {
    /// File stem.
    pub stem: String,
    /// Caption for the PDF.
    pub caption: String,
    /// The SVG text (the PDF draws it as vectors).
    pub svg: String,
    /// The PNG and SVG paths.
    pub paths: [PathBuf; 2],
}

/// Renders `fig` as `<stem>.png` and `<stem>.svg` in `dir`.
pub(crate) fn write_figure<F: Figure>(fig: &F, dir: &Path, stem: &str, caption: String) -> Result<Written, ReportError> {
    register_fonts()?;
    let (w, h) = fig.size();
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| ReportError::plot(stem, e))?;
        fig.draw(&root).map_err(|e| ReportError::plot(stem, e))?;
        root.present().map_err(|e| ReportError::plot(stem, e))?;
    }
    let png_path = dir.join(format!("{stem}.png"));
    write_png(&png_path, w, h, &rgb)?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| ReportError::plot(stem, e))?;
        fig.draw(&root).map_err(|e| ReportError::plot(stem, e))?;
        root.present().map_err(|e| ReportError::plot(stem, e))?;
    }
    // plotters-svg writes embedded bitmaps as `data:png;…`; browsers and usvg want the MIME
    // type `image/png`.
    let svg = svg.replace("href=\"data:png;base64,", "href=\"data:image/png;base64,");
    let svg_path = dir.join(format!("{stem}.svg"));
    std::fs::write(&svg_path, &svg).map_err(|e| ReportError::io(&svg_path, e))?;
    Ok(Written { stem: stem.to_string(), caption, svg, paths: [png_path, svg_path] })
}

/// Writes an 8-bit RGB PNG.
fn write_png(path: &Path, w: u32, h: u32, rgb: &[u8]) -> Result<(), ReportError> {
    let file = std::fs::File::create(path).map_err(|e| ReportError::io(path, e))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let to_io = |e: png::EncodingError| ReportError::io(path, std::io::Error::other(e.to_string()));
    let mut writer = enc.write_header().map_err(to_io)?;
    writer.write_image_data(rgb).map_err(to_io)?;
    writer.finish().map_err(to_io)
}

/// Maps `t` in [0, 1] to a perceptually ordered colour (viridis, linearly between 5 stops).
pub(crate) fn viridis(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] =
        [(68.0, 1.0, 84.0), (59.0, 82.0, 139.0), (33.0, 145.0, 140.0), (94.0, 201.0, 98.0), (253.0, 231.0, 37.0)];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let lerp = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}
