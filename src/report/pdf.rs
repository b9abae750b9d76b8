//! `report.pdf`: one document with everything a reader needs to trust a result — the
//! tables, the figures (drawn from their SVGs as vectors by krilla-svg), the pipeline file,
//! the code fingerprints and the ids of the runs behind every number.
//!
//! Pages are A4 landscape. Tables are typeset as tables, in the manner of LaTeX's booktabs:
//! rules above and below the header and at the end, column groups centred over their
//! columns with a rule under each, labels left-aligned, numbers right-aligned, the best value
//! of each comparison group in DejaVu Sans Bold; the font shrinks so the widest table fits
//! the page, and long tables continue on further pages under a repeated header. The pipeline
//! file and the run ids flow as monospace text. Nothing time- or machine-dependent goes into
//! the file, so the same input gives the same bytes.

use super::figure::{MONO, SANS, SANS_BOLD, Written};
use super::table::{Cell, Row, Table};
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
    bold: Font,
    mono: Font,
    svg_options: usvg::Options<'static>,
    /// Glyph advances of the sans faces, to measure text for alignment.
    metrics: (ab_glyph::FontRef<'static>, ab_glyph::FontRef<'static>),
}

/// Assembles the PDF: a title page with `contents` and `notes`, then the parts in order.
pub(crate) fn assemble(title: &str, notes: &[String], parts: &[Part]) -> Result<Vec<u8>, ReportError> {
    let sans = Font::new(krilla::Data::from(SANS), 0).ok_or_else(|| ReportError::Pdf("bundled sans font".into()))?;
    let mono = Font::new(krilla::Data::from(MONO), 0).ok_or_else(|| ReportError::Pdf("bundled mono font".into()))?;
    let bold = Font::new(krilla::Data::from(SANS_BOLD), 0).ok_or_else(|| ReportError::Pdf("bundled bold font".into()))?;
    let metric = |data: &'static [u8]| ab_glyph::FontRef::try_from_slice(data).map_err(|e| ReportError::Pdf(format!("font metrics: {e}")));
    let metrics = (metric(SANS)?, metric(SANS_BOLD)?);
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
    let mut w = Writer { doc: Document::new(), sans, bold, mono, svg_options, metrics };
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
    lines.push(String::new());
    lines.push("Measures (paper, section 2.4)".to_string());
    lines.extend(MEASURES.iter().map(|l| l.to_string()));
    w.text_pages(&format!("arlpipe report: {title}"), &lines, 9.0, 18.0);

    for p in parts {
        match p {
            Part::Table(t) => w.table_pages(t),
            Part::Figure(f) => w.figure_page(f)?,
            Part::Text { title, lines } => w.text_pages(title, lines, 8.0, 13.0),
        }
    }
    w.doc.finish().map_err(|e| ReportError::Pdf(format!("{e:?}")))
}

/// What the tables' numbers are, for the title page.
const MEASURES: &[&str] = &[
    "  P[m][n]  mean undiscounted return of the greedy policy on task m (rows), evaluated right after",
    "           training task n (columns), over the evaluation episodes; only m <= n is part of the protocol.",
    "  P        final performance: (1/N) sum over m of P[m][N], the mean return on every task after the last.",
    "  F        forgetting: 1/(N-1) sum over m < N of ( max over m <= n < N of P[m][n]  -  P[m][N] ),",
    "           how much of its best return on each earlier task a method lost by the end (lower is better).",
    "  Cells are means ± sample std over seeds; bold marks the best printed value of its comparison group;",
    "  missing: not computed yet; (n=k): only k of the pipeline's seeds have the value.",
];

/// Gap between two table columns, in em.
const COLUMN_GAP: f32 = 1.1;

impl Writer {
    /// Width of `text` at `size` points in the sans (or bold) face.
    fn text_width(&self, text: &str, size: f32, bold: bool) -> f32 {
        use ab_glyph::Font as _;
        let f = if bold { &self.metrics.1 } else { &self.metrics.0 };
        let em = f.units_per_em().unwrap_or(2048.0);
        text.chars().map(|c| f.h_advance_unscaled(f.glyph_id(c))).sum::<f32>() / em * size
    }

    /// Typesets `t` over as many pages as it needs (see the module doc).
    fn table_pages(&mut self, t: &Table) {
        let ncol = t.columns.len();
        let text_of = |c: &Cell| (c.plain(), matches!(c, Cell::Value { bold: true, .. }));
        // Natural column widths at 1 pt, then the size that fits the page.
        let mut width = vec![0f32; ncol];
        for (c, h) in t.columns.iter().enumerate() {
            width[c] = self.text_width(h, 1.0, true);
        }
        for row in &t.rows {
            if let Row::Cells(cells) = row {
                for (c, cell) in cells.iter().enumerate().take(ncol) {
                    let (text, bold) = text_of(cell);
                    width[c] = width[c].max(self.text_width(&text, 1.0, bold));
                }
            }
        }
        let mut start = t.label_columns;
        for (label, span) in &t.groups {
            let have: f32 = width[start..start + span].iter().sum::<f32>() + COLUMN_GAP * (*span as f32 - 1.0);
            let need = self.text_width(label, 1.0, true);
            if need > have {
                width[start + span - 1] += need - have;
            }
            start += span;
        }
        let natural: f32 = width.iter().sum::<f32>() + COLUMN_GAP * ncol.saturating_sub(1) as f32;
        let avail = W - 2.0 * MARGIN;
        let size = (avail / natural.max(1e-3)).clamp(4.5, 9.5);
        let x_of: Vec<f32> = width
            .iter()
            .scan(MARGIN, |x, w| {
                let here = *x;
                *x += (w + COLUMN_GAP) * size;
                Some(here)
            })
            .collect();
        let right = |c: usize| x_of[c] + width[c] * size;
        let table_right = right(ncol - 1).min(W - MARGIN);
        let leading = size * 1.55;
        let head_lines = if t.groups.is_empty() { 1.0 } else { 2.0 };
        let top = MARGIN + 11.0 * 1.8;
        let footer = 4.0 * size * 1.3;
        let body_rows = (((H - MARGIN - footer - top) / leading) - head_lines - 1.0).floor().max(3.0) as usize;
        let pages: Vec<&[Row]> = t.rows.chunks(body_rows).collect();
        let count = pages.len().max(1);
        for (p, chunk) in pages.into_iter().enumerate() {
            let head = if count > 1 { format!("{} ({}/{count})", t.title, p + 1) } else { t.title.clone() };
            let (sans, bold) = (self.sans.clone(), self.bold.clone());
            let widths: Vec<(String, bool, f32)> = chunk
                .iter()
                .flat_map(|row| match row {
                    Row::Cells(cells) => cells.iter().map(|c| {
                        let (text, b) = text_of(c);
                        let w = self.text_width(&text, size, b);
                        (text, b, w)
                    }).collect::<Vec<_>>(),
                    _ => Vec::new(),
                })
                .collect();
            let header_widths: Vec<f32> = t.columns.iter().map(|h| self.text_width(h, size, true)).collect();
            let group_widths: Vec<f32> = t.groups.iter().map(|(l, _)| self.text_width(l, size, true)).collect();
            let mut page = self.doc.start_page_with(page_settings());
            let mut s = page.surface();
            s.set_fill(Some(Fill::default()));
            draw_fitted(&mut s, &sans, &head, MARGIN, MARGIN + 11.0, 11.0, avail);
            let mut y = top;
            rule(&mut s, MARGIN, table_right, y, 0.8);
            if !t.groups.is_empty() {
                y += leading;
                let mut start = t.label_columns;
                for ((label, span), lw) in t.groups.iter().zip(&group_widths) {
                    let (l, r) = (x_of[start], right(start + span - 1));
                    s.draw_text(Point::from_xy((l + r - lw) / 2.0, y - size * 0.35), bold.clone(), size, label, false, TextDirection::Auto);
                    rule(&mut s, l + size * 0.2, r - size * 0.2, y + size * 0.15, 0.4);
                    start += span;
                }
            }
            y += leading;
            for (c, (h, hw)) in t.columns.iter().zip(&header_widths).enumerate() {
                let x = if c < t.label_columns { x_of[c] } else { right(c) - hw };
                s.draw_text(Point::from_xy(x, y - size * 0.35), bold.clone(), size, h, false, TextDirection::Auto);
            }
            y += size * 0.25;
            rule(&mut s, MARGIN, table_right, y, 0.5);
            let mut k = 0;
            for (r, row) in chunk.iter().enumerate() {
                match row {
                    Row::Section(text) => {
                        if r > 0 {
                            rule(&mut s, MARGIN, table_right, y + size * 0.25, 0.4);
                        }
                        y += leading;
                        s.draw_text(Point::from_xy(MARGIN, y - size * 0.2), bold.clone(), size, text, false, TextDirection::Auto);
                    }
                    Row::Cells(cells) => {
                        y += leading;
                        for (c, _) in cells.iter().enumerate().take(ncol) {
                            let (text, b, w) = &widths[k];
                            k += 1;
                            if text.is_empty() {
                                continue;
                            }
                            let x = if c < t.label_columns { x_of[c] } else { right(c) - w };
                            let font = if *b { bold.clone() } else { sans.clone() };
                            s.draw_text(Point::from_xy(x, y - size * 0.2), font, size, text, false, TextDirection::Auto);
                        }
                        k += cells.len().saturating_sub(ncol);
                    }
                    Row::Rule => y += leading * 0.4,
                }
            }
            y += size * 0.5;
            rule(&mut s, MARGIN, table_right, y, 0.8);
            if p + 1 == count {
                let note = "bold: best printed value of its comparison group · missing: not computed yet · -: not part of the protocol (m > n) · (n=k): only k seeds have the value";
                draw_fitted(&mut s, &sans, note, MARGIN, y + size * 2.2, size * 0.85, avail);
            }
            s.finish();
            page.finish();
        }
    }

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

/// A horizontal rule from `x0` to `x1` at `y`, `weight` points thick.
fn rule(s: &mut krilla::surface::Surface, x0: f32, x1: f32, y: f32, weight: f32) {
    let mut pb = krilla::geom::PathBuilder::new();
    if let Some(r) = krilla::geom::Rect::from_xywh(x0, y - weight / 2.0, (x1 - x0).max(0.1), weight) {
        pb.push_rect(r);
    }
    if let Some(path) = pb.finish() {
        s.draw_path(&path);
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
