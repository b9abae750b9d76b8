//! `report.pdf`: one document with everything a reader needs to trust a result — the
//! tables, the figures (drawn from their SVGs as vectors by krilla-svg), the pipeline file,
//! the code fingerprints and the ids of the runs behind every number.
//!
//! Pages are A4 landscape. Tables are set in the bundled monospace font, scaled down to fit
//! the page width; long texts flow over as many pages as they need. Nothing time- or
//! machine-dependent goes into the file, so the same input gives the same bytes.

use super::figure::{MONO, SANS, Written};
use super::table::Table;
use super::ReportError;
use krilla::Document;
use krilla::geom::{Point, Size, Transform};
use krilla::page::PageSettings;
use krilla::paint::Fill;
use krilla::text::{Font, TextDirection};
use krilla_svg::{SurfaceExt, SvgSettings};

const W: f32 = 842.0;
const H: f32 = 595.0;
const MARGIN: f32 = 36.0;
/// Advance of one DejaVu Sans Mono glyph, in em.
const MONO_ADVANCE: f32 = 0.602;

/// One section of the PDF, in order.
pub(crate) enum Part<'a> {
    /// A table, printed as aligned monospace text.
    Table(&'a Table),
    /// A figure.
    Figure(&'a Written),
    /// A titled block of monospace text (pipeline file, fingerprints, run ids).
    Text {
        /// Heading.
        title: String,
        /// The lines.
        lines: Vec<String>,
    },
}

struct Writer {
    doc: Document,
    sans: Font,
    mono: Font,
    svg_options: usvg::Options<'static>,
}

/// Assembles the PDF: a title page with `contents` and `notes`, then the parts in order.
pub(crate) fn assemble(title: &str, notes: &[String], parts: &[Part]) -> Result<Vec<u8>, ReportError> {
    let sans = Font::new(krilla::Data::from(SANS), 0).ok_or_else(|| ReportError::Pdf("bundled sans font".into()))?;
    let mono = Font::new(krilla::Data::from(MONO), 0).ok_or_else(|| ReportError::Pdf("bundled mono font".into()))?;
    let mut svg_options = usvg::Options::default();
    {
        let db = svg_options.fontdb_mut();
        db.load_font_data(SANS.to_vec());
        db.load_font_data(MONO.to_vec());
        db.set_sans_serif_family("DejaVu Sans");
        db.set_serif_family("DejaVu Sans");
        db.set_monospace_family("DejaVu Sans Mono");
    }
    svg_options.font_family = "DejaVu Sans".to_string();
    let mut w = Writer { doc: Document::new(), sans, mono, svg_options };
    w.doc.set_metadata(krilla::metadata::Metadata::new().title(title.to_string()).creator("arlpipe".to_string()));

    // Title page.
    let mut lines = vec![String::new(), "Contents".to_string()];
    for (i, p) in parts.iter().enumerate() {
        let name = match p {
            Part::Table(t) => format!("table: {}", t.title),
            Part::Figure(f) => format!("figure {}: {}", f.stem, f.caption),
            Part::Text { title, .. } => title.clone(),
        };
        lines.push(format!("{:>3}. {name}", i + 1));
    }
    if !notes.is_empty() {
        lines.push(String::new());
        lines.push("Notes".to_string());
        lines.extend(notes.iter().map(|n| format!("  - {n}")));
    }
    w.text_pages(&format!("arlpipe report: {title}"), &lines, 9.0, 18.0);

    for p in parts {
        match p {
            Part::Table(t) => w.text_pages(&t.title, &t.to_text_lines(), 9.0, 11.0),
            Part::Figure(f) => w.figure_page(f)?,
            Part::Text { title, lines } => w.text_pages(title, lines, 8.0, 13.0),
        }
    }
    w.doc.finish().map_err(|e| ReportError::Pdf(format!("{e:?}")))
}

impl Writer {
    /// Writes `lines` in the mono font under a sans heading, as many pages as needed.
    /// The font shrinks (down to 4 pt) so the longest line fits; longer lines still wrap.
    fn text_pages(&mut self, heading: &str, lines: &[String], max_size: f32, heading_size: f32) {
        let avail = W - 2.0 * MARGIN;
        let longest = lines.iter().map(|l| l.chars().count()).max().unwrap_or(1).max(1) as f32;
        let size = (avail / (longest * MONO_ADVANCE)).clamp(4.0, max_size);
        let per_line = (avail / (size * MONO_ADVANCE)).floor().max(10.0) as usize;
        let mut wrapped: Vec<String> = Vec::new();
        for l in lines {
            let chars: Vec<char> = l.chars().collect();
            if chars.is_empty() {
                wrapped.push(String::new());
            }
            for chunk in chars.chunks(per_line) {
                wrapped.push(chunk.iter().collect());
            }
        }
        let leading = size * 1.3;
        let top = MARGIN + heading_size * 1.8;
        let per_page = (((H - MARGIN - top) / leading).floor() as usize).max(1);
        let pages: Vec<&[String]> = if wrapped.is_empty() { vec![&[][..]] } else { wrapped.chunks(per_page).collect() };
        let count = pages.len();
        for (i, chunk) in pages.into_iter().enumerate() {
            let head = if count > 1 { format!("{heading} ({}/{count})", i + 1) } else { heading.to_string() };
            let (sans, mono) = (self.sans.clone(), self.mono.clone());
            let mut page = self.doc.start_page_with(page_settings());
            let mut s = page.surface();
            s.set_fill(Some(Fill::default()));
            draw_fitted(&mut s, &sans, &head, MARGIN, MARGIN + heading_size, heading_size, avail);
            for (j, line) in chunk.iter().enumerate() {
                if !line.trim().is_empty() {
                    let y = top + leading * (j as f32 + 1.0);
                    s.draw_text(Point::from_xy(MARGIN, y), mono.clone(), size, line, false, TextDirection::Auto);
                }
            }
            s.finish();
            page.finish();
        }
    }

    /// One page: the caption, then the figure scaled to fit.
    fn figure_page(&mut self, f: &Written) -> Result<(), ReportError> {
        let tree = usvg::Tree::from_str(&f.svg, &self.svg_options)
            .map_err(|e| ReportError::Pdf(format!("figure {}: {e}", f.stem)))?;
        let (fw, fh) = (tree.size().width(), tree.size().height());
        let top = MARGIN + 24.0;
        let (aw, ah) = (W - 2.0 * MARGIN, H - top - MARGIN);
        let scale = (aw / fw).min(ah / fh);
        let size = Size::from_wh(fw * scale, fh * scale)
            .ok_or_else(|| ReportError::Pdf(format!("figure {} has no area", f.stem)))?;
        let sans = self.sans.clone();
        let mut page = self.doc.start_page_with(page_settings());
        let mut s = page.surface();
        s.set_fill(Some(Fill::default()));
        draw_fitted(&mut s, &sans, &f.caption, MARGIN, MARGIN + 12.0, 11.0, aw);
        s.push_transform(&Transform::from_translate(MARGIN + (aw - size.width()) / 2.0, top));
        let drawn = s.draw_svg(&tree, size, SvgSettings::default());
        s.pop();
        s.finish();
        page.finish();
        drawn.ok_or_else(|| ReportError::Pdf(format!("figure {} could not be drawn", f.stem)))
    }
}

fn page_settings() -> PageSettings {
    // A4 landscape; both numbers are positive, so this cannot fail.
    PageSettings::from_wh(W, H).unwrap_or_default()
}

/// Draws one line of sans text, shrunk (to at most half) so it fits `width` by estimate.
fn draw_fitted(s: &mut krilla::surface::Surface, font: &Font, text: &str, x: f32, y: f32, size: f32, width: f32) {
    // DejaVu Sans averages ~0.55 em per glyph on Latin text.
    let est = text.chars().count() as f32 * 0.55 * size;
    let size = if est > width { (size * width / est).max(size / 2.0) } else { size };
    s.draw_text(Point::from_xy(x, y), font.clone(), size, text, false, TextDirection::Auto);
}
