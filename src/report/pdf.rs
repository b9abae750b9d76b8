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
use super::formula::Item;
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

/// What the first page says besides the contents: who rendered the report from what.
pub(crate) struct FrontMatter {
    /// Lines under the title: the renderer's version and commit, the date of the results,
    /// the versions that computed the stages.
    pub provenance: Vec<String>,
    /// Seeds of the pipeline (the tables' n), for the legend of the cells.
    pub seeds: usize,
}

/// Assembles the PDF: a title page with `front`, the contents, `notes` and the measures'
/// definitions, then the parts in order.
pub(crate) fn assemble(title: &str, front: &FrontMatter, notes: &[String], parts: &[Part]) -> Result<Vec<u8>, ReportError> {
    let sans = Font::new(krilla::Data::from(SANS), 0).ok_or_else(|| ReportError::Pdf("bundled sans font".into()))?;
    let mono = Font::new(krilla::Data::from(MONO), 0).ok_or_else(|| ReportError::Pdf("bundled mono font".into()))?;
    let bold = Font::new(krilla::Data::from(SANS_BOLD), 0).ok_or_else(|| ReportError::Pdf("bundled bold font".into()))?;
    let metric = |data: &'static [u8]| ab_glyph::FontRef::try_from_slice(data).map_err(|e| ReportError::Pdf(format!("font metrics: {e}")));
    let metrics = (metric(SANS)?, metric(SANS_BOLD)?);
    let svg_options = super::figure::svg_options();
    let mut w = Writer { doc: Document::new(), sans, bold, mono, svg_options, metrics };
    w.doc.set_metadata(krilla::metadata::Metadata::new().title(title.to_string()).creator("arlpipe".to_string()));

    let contents: Vec<String> = parts
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let name = match p {
                Part::Table(t) => format!("Table: {}", t.title),
                Part::Figure(f) => format!("Figure {}: {}", f.stem, f.caption),
                Part::Text { title, .. } => title.clone(),
            };
            format!("{}. {name}", i + 1)
        })
        .collect();
    w.title_page(&format!("arlpipe report: {title}"), front, &contents, notes);

    for p in parts {
        match p {
            Part::Table(t) => w.table_pages(t),
            Part::Figure(f) => w.figure_page(f)?,
            Part::Text { title, lines } => w.text_pages(title, lines, 8.0, 13.0),
        }
    }
    w.doc.finish().map_err(|e| ReportError::Pdf(format!("{e:?}")))
}

/// Size of the first page's prose, in points (the document's body size).
pub(crate) const BODY: f32 = 10.0;
/// Size of the first page's formulas.
const FORMULA: f32 = 12.0;
/// Gap between the first page's two columns.
const GUTTER: f32 = 28.0;

/// One line of flowing text on the first pages.
struct Line {
    text: String,
    bold: bool,
    size: f32,
    /// Indent from the column's left edge.
    indent: f32,
    /// Space before the line (beyond the leading).
    before: f32,
}

/// `text` broken into lines of at most `width` points at `size` (at spaces; a word wider than
/// a line stands alone).
pub(crate) fn wrap(text: &str, size: f32, width: f32) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        let candidate = if line.is_empty() { word.to_string() } else { format!("{line} {word}") };
        if !line.is_empty() && super::figure::text_width(&candidate, size) > width {
            lines.push(std::mem::take(&mut line));
            line = word.to_string();
        } else {
            line = candidate;
        }
    }
    if !line.is_empty() || lines.is_empty() {
        lines.push(line);
    }
    lines
}

/// The measures of the tables, each a formula and what it means.
fn measures(seeds: usize) -> Vec<(super::formula::Math, String)> {
    use super::formula::{final_performance, forgetting, pmn};
    let cells = match seeds {
        0 | 1 => "Cells print the value of the one seed (no ± where there is nothing to spread).".to_string(),
        n => format!("Cells print mean ± sample standard deviation over the n = {n} seeds of the pipeline."),
    };
    vec![
        (
            pmn(),
            "R_e(m, n): the undiscounted return of evaluation episode e of the greedy policy after training task n, run on task m; E episodes per cell. Rows of the P[m][n] tables and heat maps are m, columns n; only m ≤ n is part of the protocol.".to_string(),
        ),
        (final_performance(), "Final performance: the mean return on every task after the last task N (higher is better).".to_string()),
        (
            forgetting(),
            format!("Forgetting: how much of its best return on each earlier task a method lost by the end (lower is better; negative: backward transfer). {cells} Bold: the best printed value of its comparison group; missing: not computed yet; (n=k): only k seeds have the value."),
        ),
    ]
}

/// One mark of the first pages, placed: text (baseline's left end at x, y) or a rule.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Mark {
    /// Text in DejaVu Sans (bold or regular).
    Text { text: String, bold: bool, size: f32, x: f32, y: f32, slanted: bool },
    /// A horizontal rule centred on y.
    Rule { x0: f32, x1: f32, y: f32, weight: f32 },
}

/// The first page (and, for a long contents list, the pages after it), placed: title,
/// provenance, the contents and notes in the left column, the measures with typeset formulas
/// in the right one; all in DejaVu Sans at [`BODY`] size, formulas at 12 pt.
pub(crate) fn front_pages(title: &str, front: &FrontMatter, contents: &[String], notes: &[String]) -> Vec<Vec<Mark>> {
    let col = (W - 2.0 * MARGIN - GUTTER) / 2.0;
    let text = |text: &str, bold: bool, size: f32, x: f32, y: f32| Mark::Text { text: text.to_string(), bold, size, x, y, slanted: false };
    let mut flow: Vec<Line> = Vec::new();
    let para = |flow: &mut Vec<Line>, text: &str, bold: bool, size: f32, hang: f32, before: f32| {
        for (k, l) in wrap(text, size, col - hang).into_iter().enumerate() {
            flow.push(Line { text: l, bold, size, indent: if k == 0 { 0.0 } else { hang }, before: if k == 0 { before } else { 0.0 } });
        }
    };
    para(&mut flow, "Contents", true, 12.0, 0.0, 0.0);
    for c in contents {
        para(&mut flow, c, false, BODY, 1.6 * BODY, 1.5);
    }
    if !notes.is_empty() {
        para(&mut flow, "Notes", true, 12.0, 0.0, 10.0);
        for n in notes {
            para(&mut flow, &format!("• {n}"), false, BODY, BODY, 1.5);
        }
    }
    let mut pages: Vec<Vec<Mark>> = vec![Vec::new()];
    let page = &mut pages[0];
    let mut y = MARGIN + 18.0;
    let title_size = (18.0 * (W - 2.0 * MARGIN) / super::figure::text_width(title, 18.0).max(1.0)).clamp(9.0, 18.0);
    page.push(text(title, true, title_size, MARGIN, y));
    y += 8.0;
    for p in &front.provenance {
        for l in wrap(p, 9.5, W - 2.0 * MARGIN) {
            y += 12.5;
            page.push(text(&l, false, 9.5, MARGIN, y));
        }
    }
    y += 6.0;
    page.push(Mark::Rule { x0: MARGIN, x1: W - MARGIN, y, weight: 0.6 });
    let top = y + 8.0;

    // Right column: the measures.
    let rx = MARGIN + col + GUTTER;
    let mut ry = top + 14.0;
    page.push(text("Measures (paper, section 2.4)", true, 12.0, rx, ry));
    ry += 6.0;
    for (math, explanation) in measures(front.seeds) {
        let laid = super::formula::layout(&math, FORMULA);
        ry += 8.0 + laid.ascent;
        for item in &laid.items {
            page.push(match item {
                Item::Glyphs { text, x, y, size, slanted } => {
                    Mark::Text { text: text.clone(), bold: false, size: *size, x: rx + 12.0 + x, y: ry + y, slanted: *slanted }
                }
                Item::Rule { x, y, width, height } => {
                    Mark::Rule { x0: rx + 12.0 + x, x1: rx + 12.0 + x + width, y: ry + y + height / 2.0, weight: *height }
                }
            });
        }
        ry += laid.descent + 4.0;
        for l in wrap(&explanation, BODY, col) {
            ry += BODY * 1.3;
            page.push(text(&l, false, BODY, rx, ry));
        }
        ry += 4.0;
    }

    // Left column, then further pages of two columns each.
    let (mut x, mut ly, mut columns_left) = (MARGIN, top, 0);
    for line in &flow {
        let step = line.size * 1.32 + line.before;
        if ly + step > H - MARGIN {
            if columns_left == 0 {
                pages.push(vec![text("Contents (continued)", true, 12.0, MARGIN, MARGIN + 12.0)]);
                (x, columns_left) = (MARGIN, 1);
            } else {
                (x, columns_left) = (rx, 0);
            }
            ly = MARGIN + 24.0;
        }
        ly += step;
        if let Some(page) = pages.last_mut() {
            page.push(text(&line.text, line.bold, line.size, x + line.indent, ly));
        }
    }
    pages
}

impl Writer {
    /// Draws the first pages ([`front_pages`]); variables are slanted by a shear of the
    /// upright face (the bundle has no oblique DejaVu Sans).
    fn title_page(&mut self, title: &str, front: &FrontMatter, contents: &[String], notes: &[String]) {
        for marks in front_pages(title, front, contents, notes) {
            let (sans, bold) = (self.sans.clone(), self.bold.clone());
            let mut page = self.doc.start_page_with(page_settings());
            let mut s = page.surface();
            s.set_fill(Some(Fill::default()));
            for m in &marks {
                match m {
                    Mark::Text { text, bold: b, size, x, y, slanted } => {
                        let font = if *b { bold.clone() } else { sans.clone() };
                        if *slanted {
                            s.push_transform(&Transform::from_row(1.0, 0.0, -0.21, 1.0, *x, *y));
                            s.draw_text(Point::from_xy(0.0, 0.0), font, *size, text, false, TextDirection::Auto);
                            s.pop();
                        } else {
                            s.draw_text(Point::from_xy(*x, *y), font, *size, text, false, TextDirection::Auto);
                        }
                    }
                    Mark::Rule { x0, x1, y, weight } => rule(&mut s, *x0, *x1, *y, *weight),
                }
            }
            s.finish();
            page.finish();
        }
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

    fn texts(page: &[Mark]) -> Vec<(&str, f32, bool)> {
        page.iter()
            .filter_map(|m| match m {
                Mark::Text { text, size, slanted, .. } => Some((text.as_str(), *size, *slanted)),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn the_first_page_is_prose_at_body_size_with_typeset_formulas_and_its_provenance() {
        let front = FrontMatter { provenance: vec!["Rendered by arlpipe 9.9.9 (commit abcdef123456).".into()], seeds: 3 };
        let contents: Vec<String> = (1..=5).map(|i| format!("{i}. Table: P[m][n] of something")).collect();
        let pages = front_pages("arlpipe report: x", &front, &contents, &["a note".into()]);
        assert_eq!(pages.len(), 1, "a short contents list fits the first page");
        let t = texts(&pages[0]);
        let all: Vec<&str> = t.iter().map(|x| x.0).collect();
        assert!(all.iter().any(|s| s.contains("commit abcdef123456")), "{all:?}");
        assert!(all.contains(&"Contents") && all.iter().any(|s| s.contains("a note")), "{all:?}");
        // Formulas: three sums, fraction bars and slanted variables; the prose at ≥ 9 pt.
        assert_eq!(all.iter().filter(|s| **s == "∑").count(), 3, "{all:?}");
        // (the separator under the title spans the page; a fraction bar spans its formula)
        let bars = pages[0].iter().filter(|m| matches!(m, Mark::Rule { x0, x1, .. } if x1 - x0 < W / 2.0)).count();
        assert!(bars >= 3, "one fraction bar per formula: {bars}");
        assert!(t.iter().any(|x| x.0 == "P" && x.2), "P is a slanted variable");
        for (s, size, _) in &t {
            let script = s.chars().count() <= 6 && *size >= 8.0; // a formula's subscripts and limits
            assert!(*size >= 9.0 || script, "`{s}` is set at {size} pt");
        }
        assert!(all.iter().any(|s| s.contains("n = 3 seeds")), "the cells' legend says n: {all:?}");
    }

    #[test]
    fn a_long_contents_list_continues_on_further_pages() {
        let front = FrontMatter { provenance: vec![], seeds: 1 };
        let contents: Vec<String> = (1..=150).map(|i| format!("{i}. Figure heatmap-{i}: a caption long enough to wrap onto a second line of its column")).collect();
        let pages = front_pages("t", &front, &contents, &[]);
        assert!(pages.len() >= 3, "{} pages", pages.len());
        let last: Vec<&str> = texts(pages.last().unwrap()).iter().map(|x| x.0).collect();
        assert!(last.iter().any(|s| s.starts_with("150.")), "the last entry is on the last page");
        for page in &pages {
            for m in page {
                if let Mark::Text { y, .. } = m {
                    assert!(*y <= H - MARGIN + 0.01, "text below the bottom margin at {y}");
                }
            }
        }
    }
}
