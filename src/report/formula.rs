//! Typeset formulas for the PDF's first page: a small box layout in the manner of TeX's
//! math mode (sums with limits above and below, fractions on the math axis, subscripts),
//! set in the bundled DejaVu Sans, with variables slanted. No LaTeX at run time: a formula
//! is laid out into glyph runs at positioned baselines and rules, which `pdf.rs` draws as
//! krilla text (selectable and searchable in the PDF) and filled rectangles.
//!
//! Coordinates are in points with y growing downwards, relative to the formula's left end
//! on its baseline.

use super::figure::text_width;

/// A piece of a formula.
#[derive(Debug, Clone)]
pub(crate) enum Math {
    /// Upright text (digits, operators, function names such as `max`).
    Text(&'static str),
    /// A variable, slanted.
    Var(&'static str),
    /// Horizontal space, in em.
    Space(f32),
    /// A row of pieces on one baseline.
    Row(Vec<Math>),
    /// A base with a subscript.
    Sub(Box<Math>, Box<Math>),
    /// A fraction: numerator over denominator.
    Frac(Box<Math>, Box<Math>),
    /// A big operator (`∑`, `max`) with limits below and (optionally) above.
    Op { symbol: &'static str, big: bool, under: Box<Math>, over: Option<Box<Math>> },
    /// Parentheses around the content, grown to its height.
    Paren(Box<Math>),
}

/// One drawn item of a laid-out formula.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Item {
    /// Text with its baseline's left end at (x, y).
    Glyphs { text: String, x: f32, y: f32, size: f32, slanted: bool },
    /// A filled rectangle (fraction bars).
    Rule { x: f32, y: f32, width: f32, height: f32 },
}

/// A laid-out formula: its items and its extent around the baseline.
#[derive(Debug, Clone, Default)]
pub(crate) struct Laid {
    /// What to draw.
    pub items: Vec<Item>,
    /// Width.
    pub width: f32,
    /// Height above the baseline.
    pub ascent: f32,
    /// Depth below the baseline.
    pub descent: f32,
}

/// Height of the math axis (the middle of a minus sign) above the baseline, in em.
const AXIS: f32 = 0.3;
/// Ascent and descent of a line of DejaVu Sans text, in em (digits and capitals; descenders).
const ASCENT: f32 = 0.76;
const DESCENT: f32 = 0.24;
/// Size of subscripts and limits relative to their base.
const SCRIPT: f32 = 0.7;

impl Laid {
    fn shifted(mut self, dx: f32, dy: f32) -> Vec<Item> {
        for item in &mut self.items {
            match item {
                Item::Glyphs { x, y, .. } | Item::Rule { x, y, .. } => {
                    *x += dx;
                    *y += dy;
                }
            }
        }
        self.items
    }
}

/// Lays `m` out at font size `size` (points).
pub(crate) fn layout(m: &Math, size: f32) -> Laid {
    match m {
        Math::Text(t) | Math::Var(t) => Laid {
            items: vec![Item::Glyphs { text: t.to_string(), x: 0.0, y: 0.0, size, slanted: matches!(m, Math::Var(_)) }],
            // a slanted glyph leans out of its advance: a little room after it
            width: text_width(t, size) + if matches!(m, Math::Var(_)) { 0.06 * size } else { 0.0 },
            ascent: ASCENT * size,
            descent: DESCENT * size,
        },
        Math::Space(em) => Laid { items: Vec::new(), width: em * size, ascent: 0.0, descent: 0.0 },
        Math::Row(parts) => {
            let mut out = Laid::default();
            for p in parts {
                let l = layout(p, size);
                let (w, a, d) = (l.width, l.ascent, l.descent);
                out.items.extend(l.shifted(out.width, 0.0));
                out.width += w;
                out.ascent = out.ascent.max(a);
                out.descent = out.descent.max(d);
            }
            out
        }
        Math::Sub(base, sub) => {
            let b = layout(base, size);
            let s = layout(sub, size * SCRIPT);
            let drop = 0.22 * size;
            let (bw, ba, bd) = (b.width, b.ascent, b.descent);
            let (sw, sa, sd) = (s.width, s.ascent, s.descent);
            let mut items = b.shifted(0.0, 0.0);
            items.extend(s.shifted(bw, drop));
            Laid { items, width: bw + sw, ascent: ba.max(sa - drop), descent: bd.max(sd + drop) }
        }
        Math::Frac(num, den) => {
            let n = layout(num, size);
            let d = layout(den, size);
            let pad = 0.15 * size;
            let width = n.width.max(d.width) + 2.0 * pad;
            let (thick, gap) = (0.06 * size, 0.18 * size);
            let bar = -AXIS * size; // the bar's centre
            let num_base = bar - thick / 2.0 - gap - n.descent;
            let den_base = bar + thick / 2.0 + gap + d.ascent;
            let (ascent, descent) = (-(num_base - n.ascent), den_base + d.descent);
            let mut items = vec![Item::Rule { x: 0.0, y: bar - thick / 2.0, width, height: thick }];
            let (nw, dw) = (n.width, d.width);
            items.extend(n.shifted((width - nw) / 2.0, num_base));
            items.extend(d.shifted((width - dw) / 2.0, den_base));
            Laid { items, width: width + 0.1 * size, ascent, descent }
        }
        Math::Op { symbol, big, under, over } => {
            let op_size = if *big { size * 1.6 } else { size };
            let op_w = text_width(symbol, op_size);
            // a big operator is centred on the math axis
            let op_base = if *big { -AXIS * size + (ASCENT - DESCENT) / 2.0 * op_size } else { 0.0 };
            let (op_top, op_bottom) = (op_base - ASCENT * op_size, op_base + DESCENT * op_size);
            let u = layout(under, size * SCRIPT);
            let o = over.as_ref().map(|o| layout(o, size * SCRIPT));
            let width = op_w.max(u.width).max(o.as_ref().map_or(0.0, |o| o.width));
            let gap = 0.1 * size;
            let mut items = vec![Item::Glyphs { text: symbol.to_string(), x: (width - op_w) / 2.0, y: op_base, size: op_size, slanted: false }];
            let under_base = op_bottom + gap + u.ascent;
            let descent = under_base + u.descent;
            let uw = u.width;
            items.extend(u.shifted((width - uw) / 2.0, under_base));
            let mut ascent = -op_top;
            if let Some(o) = o {
                let over_base = op_top - gap - o.descent;
                ascent = -(over_base - o.ascent);
                let ow = o.width;
                items.extend(o.shifted((width - ow) / 2.0, over_base));
            }
            Laid { items, width: width + 0.15 * size, ascent, descent }
        }
        Math::Paren(inner) => {
            let l = layout(inner, size);
            // parentheses as tall as the content, centred on the axis
            let half = (l.ascent - AXIS * size).max(l.descent + AXIS * size);
            let p_size = (2.0 * half / (ASCENT + DESCENT)).max(size);
            let p_base = -AXIS * size + (ASCENT - DESCENT) / 2.0 * p_size;
            let pw = text_width("(", p_size);
            let (w, a, d) = (l.width, l.ascent, l.descent);
            let mut items = vec![Item::Glyphs { text: "(".into(), x: 0.0, y: p_base, size: p_size, slanted: false }];
            items.extend(l.shifted(pw, 0.0));
            items.push(Item::Glyphs { text: ")".into(), x: pw + w, y: p_base, size: p_size, slanted: false });
            Laid { items, width: 2.0 * pw + w, ascent: a.max(ASCENT * p_size - p_base), descent: d.max(p_base + DESCENT * p_size) }
        }
    }
}

fn sub(base: Math, s: Math) -> Math {
    Math::Sub(Box::new(base), Box::new(s))
}

fn row(parts: Vec<Math>) -> Math {
    Math::Row(parts)
}

fn frac(n: Math, d: Math) -> Math {
    Math::Frac(Box::new(n), Box::new(d))
}

fn sum(under: Math, over: Math) -> Math {
    Math::Op { symbol: "∑", big: true, under: Box::new(under), over: Some(Box::new(over)) }
}

use Math::{Space, Text, Var};

/// `P_mn = 1/E ∑_{e=1}^{E} R_e`: the cell of the matrix.
pub(crate) fn pmn() -> Math {
    row(vec![
        sub(Var("P"), row(vec![Var("m"), Var("n")])),
        Text(" = "),
        frac(Text("1"), Var("E")),
        sum(row(vec![Var("e"), Text("=1")]), Var("E")),
        sub(Var("R"), Var("e")),
        Text("(m, n)"),
    ])
}

/// `P = 1/N ∑_{m=1}^{N} P_mN`: final performance.
pub(crate) fn final_performance() -> Math {
    row(vec![
        Var("P"),
        Text(" = "),
        frac(Text("1"), Var("N")),
        sum(row(vec![Var("m"), Text("=1")]), Var("N")),
        sub(Var("P"), row(vec![Var("m"), Var("N")])),
    ])
}

/// `F = 1/(N−1) ∑_{m=1}^{N−1} (max_{m≤n<N} P_mn − P_mN)`: forgetting.
pub(crate) fn forgetting() -> Math {
    row(vec![
        Var("F"),
        Text(" = "),
        frac(Text("1"), row(vec![Var("N"), Text(" − 1")])),
        sum(row(vec![Var("m"), Text("=1")]), row(vec![Var("N"), Text("−1")])),
        Math::Paren(Box::new(row(vec![
            Math::Op { symbol: "max", big: false, under: Box::new(row(vec![Var("m"), Text(" ≤ "), Var("n"), Text(" < "), Var("N")])), over: None },
            sub(Var("P"), row(vec![Var("m"), Var("n")])),
            Text(" − "),
            sub(Var("P"), row(vec![Var("m"), Var("N")])),
        ]))),
        Space(0.1),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glyphs(l: &Laid) -> Vec<(String, f32, f32, f32)> {
        l.items
            .iter()
            .filter_map(|i| match i {
                Item::Glyphs { text, x, y, size, .. } => Some((text.clone(), *x, *y, *size)),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn a_sum_has_its_limits_centred_below_and_above_a_larger_sigma() {
        let l = layout(&final_performance(), 12.0);
        let g = glyphs(&l);
        let sigma = g.iter().find(|t| t.0 == "∑").expect("a ∑ glyph");
        assert!(sigma.3 > 12.0, "the sum sign is larger than the text: {}", sigma.3);
        let m = g.iter().find(|t| t.0 == "m" && t.3 < 12.0).expect("the lower limit's m");
        assert!(m.2 > sigma.2, "lower limit below the ∑'s baseline: {m:?} vs {sigma:?}");
        let n_over = g.iter().filter(|t| t.0 == "N" && t.3 < 12.0).map(|t| t.2).fold(f32::INFINITY, f32::min);
        assert!(n_over < sigma.2 - 0.76 * sigma.3 + 1.0, "upper limit above the ∑: {n_over} vs {sigma:?}");
    }

    #[test]
    fn a_fraction_puts_the_numerator_over_a_bar_over_the_denominator() {
        let l = layout(&frac(Text("1"), Var("N")), 12.0);
        let bar = l.items.iter().find_map(|i| match i {
            Item::Rule { y, height, width, .. } => Some((*y, *height, *width)),
            _ => None,
        });
        let (bar_y, h, w) = bar.expect("a fraction bar");
        assert!(h > 0.0 && w > 0.0);
        let g = glyphs(&l);
        let one = g.iter().find(|t| t.0 == "1").unwrap();
        let n = g.iter().find(|t| t.0 == "N").unwrap();
        assert!(one.2 < bar_y && n.2 - 0.76 * n.3 > bar_y + h, "1 above, N below the bar: {one:?} {n:?} bar {bar_y}");
        assert!(l.ascent > 12.0 * 0.76 && l.descent > 12.0 * 0.24, "a fraction is taller than a line");
    }

    #[test]
    fn subscripts_are_smaller_and_lower_and_forgetting_has_every_piece() {
        let l = layout(&forgetting(), 12.0);
        let g = glyphs(&l);
        let texts: Vec<&str> = g.iter().map(|t| t.0.as_str()).collect();
        for piece in ["F", "∑", "max", "(", ")", " − "] {
            assert!(texts.contains(&piece), "{piece} missing from {texts:?}");
        }
        let p = g.iter().find(|t| t.0 == "P").unwrap();
        let sub_m = g.iter().find(|t| t.0 == "m" && t.1 > p.1 && (t.1 - p.1) < 12.0).expect("P's subscript m");
        assert!(sub_m.3 < p.3 && sub_m.2 > p.2, "subscript smaller and lower: {sub_m:?} vs {p:?}");
        assert!(l.width > 150.0, "the forgetting formula is {} pt wide", l.width);
    }
}
