//! What every figure shares: the bundled fonts, the colour palette, and writing one drawing
//! as PNG and SVG.
//!
//! Text in PNGs needs a font the rasteriser can read. plotters' `ttf` feature finds system
//! fonts through fontconfig (Debian packages a fresh machine may lack); its `ab_glyph`
//! feature renders a font registered from bytes. The report bundles DejaVu Sans and DejaVu
//! Sans Mono (Bitstream Vera licence, `fonts/LICENSE-DejaVu.txt`), so figures and the PDF
//! look the same on every machine and need nothing installed.

use super::ReportError;
use krilla::Document;
use krilla::geom::Size;
use krilla::page::PageSettings;
use krilla_svg::{SurfaceExt, SvgSettings};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// DejaVu Sans: figure text and PDF prose.
pub(crate) static SANS: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");
/// DejaVu Sans Mono: PDF tables, pipeline text, fingerprints.
pub(crate) static MONO: &[u8] = include_bytes!("fonts/DejaVuSansMono.ttf");
/// DejaVu Sans Bold, for the bold cells and headers of the PDF's tables.
pub(crate) static SANS_BOLD: &[u8] = include_bytes!("fonts/DejaVuSans-Bold.ttf");

/// Registers the bundled sans font as plotters' `sans-serif` (once per process).
pub(crate) fn register_fonts() -> Result<(), ReportError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, SANS).is_ok()
            && plotters::style::register_font("monospace", FontStyle::Normal, MONO).is_ok()
    });
    if ok { Ok(()) } else { Err(ReportError::plot("fonts", "the bundled DejaVu fonts could not be parsed")) }
}

/// Width of `text` in DejaVu Sans at `size` (points or SVG units alike), from its glyph
/// advances: for laying out labels before drawing them.
pub(crate) fn text_width(text: &str, size: f32) -> f32 {
    use ab_glyph::Font as _;
    static FONT: OnceLock<Option<ab_glyph::FontRef<'static>>> = OnceLock::new();
    let Some(f) = FONT.get_or_init(|| ab_glyph::FontRef::try_from_slice(SANS).ok()) else {
        return text.chars().count() as f32 * 0.55 * size; // not reached: the font is bundled
    };
    let em = f.units_per_em().unwrap_or(2048.0);
    text.chars().map(|c| f.h_advance_unscaled(f.glyph_id(c))).sum::<f32>() / em * size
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

/// A plot area and the legend column beside it.
pub(crate) type PlotAndLegend<DB> = (DrawingArea<DB, Shift>, DrawingArea<DB, Shift>);

/// The figure under its `title`, split into the plot area and a legend column on the right,
/// so the legend never covers data.
pub(crate) fn titled_with_legend<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, title: &str) -> Result<PlotAndLegend<DB>, String> {
    let area = root.titled(title, ("sans-serif", 18)).map_err(|e| e.to_string())?;
    let (w, _) = area.dim_in_pixel();
    Ok(area.split_horizontally(w.saturating_sub(230)))
}

/// One legend entry per label in the legend column: a line in the series colour, the label.
pub(crate) fn draw_legend<'a, DB: DrawingBackend>(legend: &DrawingArea<DB, Shift>, labels: impl Iterator<Item = &'a str>) -> Result<(), String> {
    for (i, label) in labels.enumerate() {
        let y = 24 + 22 * i as i32;
        let color = series_color(i);
        legend.draw(&PathElement::new(vec![(8, y), (32, y)], color.stroke_width(2))).map_err(|e| e.to_string())?;
        legend.draw(&Text::new(label.to_string(), (40, y - 7), ("sans-serif", 13))).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// An RGB bitmap placed on a figure at (x, y), pixel for pixel.
pub(crate) struct Bitmap<'a> {
    /// Left edge.
    pub x: u32,
    /// Top edge.
    pub y: u32,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height × 3` bytes, row-major.
    pub rgb: &'a [u8],
}

/// A drawing that can be rendered on any plotters backend.
pub(crate) trait Figure {
    /// Size in pixels (PNG) and user units (SVG).
    fn size(&self) -> (u32, u32);
    /// Draws the figure on `root` (already filled white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
    /// Bitmaps laid over the drawing. They bypass plotters: copied into the PNG, and embedded
    /// in the SVG as well-compressed PNG data (plotters-svg would need the `image` crate and
    /// writes them several times larger).
    fn bitmaps(&self) -> Vec<Bitmap<'_>> {
        Vec::new()
    }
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
    /// The PNG, SVG and PDF paths.
    pub paths: [PathBuf; 3],
}

/// Print resolution of the PNGs, in dots per inch of the figure's printed size.
pub(crate) const PNG_DPI: f32 = 300.0;
/// The printed size of one SVG user unit (a CSS pixel), in PDF points: 1/96 inch, so a
/// 600-unit figure prints 6.25 inches wide (a text width) in its own PDF, and its 12-unit
/// labels print at 9 pt.
pub(crate) const POINTS_PER_UNIT: f32 = 0.75;

/// The usvg options every figure is read with: the bundled fonts as the only fonts, DejaVu
/// Sans for every generic family (the font database is loaded once per process).
pub(crate) fn svg_options() -> usvg::Options<'static> {
    static FONTS: OnceLock<std::sync::Arc<usvg::fontdb::Database>> = OnceLock::new();
    let db = FONTS.get_or_init(|| {
        let mut db = usvg::fontdb::Database::new();
        db.load_font_data(SANS.to_vec());
        db.load_font_data(SANS_BOLD.to_vec());
        db.load_font_data(MONO.to_vec());
        db.set_sans_serif_family("DejaVu Sans");
        db.set_serif_family("DejaVu Sans");
        db.set_monospace_family("DejaVu Sans Mono");
        std::sync::Arc::new(db)
    });
    usvg::Options { font_family: "DejaVu Sans".to_string(), fontdb: db.clone(), ..usvg::Options::default() }
}

/// Renders `fig` as `<stem>.svg` (plotters' SVG, bitmaps embedded), `<stem>.png` (that SVG
/// rasterised by resvg at [`PNG_DPI`] of its printed size, the resolution recorded in the
/// file) and `<stem>.pdf` (the SVG as vectors on a page of its printed size, for
/// `\includegraphics`) in `dir`.
pub(crate) fn write_figure<F: Figure>(fig: &F, dir: &Path, stem: &str, caption: String) -> Result<Written, ReportError> {
    register_fonts()?;
    let (w, h) = fig.size();
    let bitmaps = fig.bitmaps();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| ReportError::plot(stem, e))?;
        fig.draw(&root).map_err(|e| ReportError::plot(stem, e))?;
        root.present().map_err(|e| ReportError::plot(stem, e))?;
    }
    if !bitmaps.is_empty() {
        let mut images = String::new();
        for b in &bitmaps {
            let png = encode_png(b.width, b.height, b.rgb, None).map_err(|e| ReportError::plot(stem, e))?;
            images.push_str(&format!(
                "<image x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" style=\"image-rendering:pixelated\" href=\"data:image/png;base64,{}\"/>\n",
                b.x,
                b.y,
                b.width,
                b.height,
                base64(&png)
            ));
        }
        let end = svg.rfind("</svg>").ok_or_else(|| ReportError::plot(stem, "plotters wrote no </svg>"))?;
        svg.insert_str(end, &images);
    }
    let svg_path = dir.join(format!("{stem}.svg"));
    std::fs::write(&svg_path, &svg).map_err(|e| ReportError::io(&svg_path, e))?;

    let tree = usvg::Tree::from_str(&svg, &svg_options()).map_err(|e| ReportError::plot(stem, e))?;
    let scale = PNG_DPI / 96.0;
    let (pw, ph) = ((w as f32 * scale).ceil() as u32, (h as f32 * scale).ceil() as u32);
    let mut pixmap = resvg::tiny_skia::Pixmap::new(pw, ph).ok_or_else(|| ReportError::plot(stem, "figure has no area"))?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(&tree, resvg::tiny_skia::Transform::from_scale(scale, scale), &mut pixmap.as_mut());
    // opaque on white, so dropping alpha loses nothing
    let rgb: Vec<u8> = pixmap.data().chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
    let png_path = dir.join(format!("{stem}.png"));
    let png = encode_png(pw, ph, &rgb, Some(PNG_DPI)).map_err(|e| ReportError::io(&png_path, e))?;
    std::fs::write(&png_path, png).map_err(|e| ReportError::io(&png_path, e))?;

    let pdf_path = dir.join(format!("{stem}.pdf"));
    let pdf = figure_pdf(&tree, POINTS_PER_UNIT).map_err(|e| ReportError::plot(stem, e))?;
    std::fs::write(&pdf_path, pdf).map_err(|e| ReportError::io(&pdf_path, e))?;
    Ok(Written { stem: stem.to_string(), caption, svg, paths: [png_path, svg_path, pdf_path] })
}

/// An 8-bit RGB PNG of `rgb` (`w × h × 3` bytes), its resolution recorded where given.
fn encode_png(w: u32, h: u32, rgb: &[u8], dpi: Option<f32>) -> Result<Vec<u8>, std::io::Error> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Balanced);
    if let Some(dpi) = dpi {
        let per_metre = (dpi / 0.0254).round() as u32;
        enc.set_pixel_dims(Some(png::PixelDimensions { xppu: per_metre, yppu: per_metre, unit: png::Unit::Meter }));
    }
    let to_io = |e: png::EncodingError| std::io::Error::other(e.to_string());
    let mut writer = enc.write_header().map_err(to_io)?;
    writer.write_image_data(rgb).map_err(to_io)?;
    writer.finish().map_err(to_io)?;
    Ok(out)
}

/// Standard base64 (RFC 4648, with padding).
fn base64(data: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for chunk in data.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(ABC[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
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

/// One figure as a PDF of its own: a page of the SVG's size times `points_per_unit`, the
/// drawing as vectors (for `\includegraphics` in a LaTeX document).
pub(crate) fn figure_pdf(tree: &usvg::Tree, points_per_unit: f32) -> Result<Vec<u8>, String> {
    let (w, h) = (tree.size().width() * points_per_unit, tree.size().height() * points_per_unit);
    let size = Size::from_wh(w, h).ok_or("the figure has no area")?;
    let mut doc = Document::new();
    doc.set_metadata(krilla::metadata::Metadata::new().creator("arlpipe".to_string()));
    let mut page = doc.start_page_with(PageSettings::from_wh(w, h).ok_or("the figure has no area")?);
    let mut s = page.surface();
    let drawn = s.draw_svg(tree, size, SvgSettings::default());
    s.finish();
    page.finish();
    drawn.ok_or("krilla-svg could not draw the figure")?;
    doc.finish().map_err(|e| format!("{e:?}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (plain, coded) in
            [("", ""), ("f", "Zg=="), ("fo", "Zm8="), ("foo", "Zm9v"), ("foob", "Zm9vYg=="), ("fooba", "Zm9vYmE="), ("foobar", "Zm9vYmFy")]
        {
            assert_eq!(base64(plain.as_bytes()), coded);
        }
    }

    #[test]
    fn viridis_runs_from_dark_purple_to_yellow_and_clamps() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
    }
}
