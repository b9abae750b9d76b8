//! A small table model and its Markdown and LaTeX writers (the PDF typesets it in `pdf.rs`).
//!
//! The P[m][n] and summary tables are built as a [`Table`] once and written three ways, so
//! the formats cannot disagree. Values print as `mean ± std` (two decimals; no `±` for a
//! single seed) with `(n=k)` appended where fewer seeds than the series has contributed;
//! the best value of a comparison group is bold; a cell no seed has prints `missing`; a cell
//! outside the protocol's triangle (m > n) prints `-`.

use super::aggregate::Stat;
use super::interval::Interval;

/// One cell of a table.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Cell {
    /// A label.
    Text(String),
    /// A statistic over seeds; `of` is how many seeds a complete cell has.
    Value {
        /// The statistic.
        stat: Stat,
        /// Best of its comparison group.
        bold: bool,
        /// Seeds a complete cell would have.
        of: usize,
        /// Its interval over seeds (lower, upper), where the entry asks for one.
        interval: Option<Interval>,
    },
    /// Part of the protocol, but no seed has it.
    Missing,
    /// Not part of the protocol (m > n).
    Dash,
    /// Nothing to show.
    Empty,
}

/// A row of a table.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Row {
    /// A heading spanning the whole table (e.g. a benchmark).
    Section(String),
    /// Ordinary cells, one per column.
    Cells(Vec<Cell>),
    /// A horizontal rule between blocks.
    Rule,
}

/// A table with an optional row of column groups over its value columns.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Table {
    /// Caption.
    pub title: String,
    /// Headers of every column.
    pub columns: Vec<String>,
    /// Column groups over the columns after the label columns: (label, span).
    pub groups: Vec<(String, usize)>,
    /// How many leading columns are labels (left-aligned, not grouped).
    pub label_columns: usize,
    /// The body.
    pub rows: Vec<Row>,
}

impl Cell {
    /// The cell as plain text (no emphasis).
    pub fn plain(&self) -> String {
        match self {
            Cell::Text(s) => s.clone(),
            Cell::Value { stat, of, interval, .. } => {
                let mut s = format!("{:.2}", stat.mean);
                if let Some((lo, hi)) = interval {
                    s.push_str(&format!(" [{lo:.2}, {hi:.2}]"));
                } else if let Some(sd) = stat.std {
                    s.push_str(&format!(" ± {sd:.2}"));
                }
                if stat.n < *of {
                    s.push_str(&format!(" (n={})", stat.n));
                }
                s
            }
            Cell::Missing => "missing".into(),
            Cell::Dash => "-".into(),
            Cell::Empty => String::new(),
        }
    }

    fn markdown(&self) -> String {
        match self {
            Cell::Value { bold: true, .. } => format!("**{}**", self.plain()),
            Cell::Missing => "*missing*".into(),
            other => other.plain().replace('|', "\\|"),
        }
    }

    fn latex(&self) -> String {
        match self {
            Cell::Text(s) => latex_escape(s),
            Cell::Value { stat, bold, of, interval } => {
                let mut s = format!("{:.2}", stat.mean);
                if let Some((lo, hi)) = interval {
                    s.push_str(&format!(" [{lo:.2}, {hi:.2}]"));
                } else if let Some(sd) = stat.std {
                    s.push_str(&format!(" $\\pm$ {sd:.2}"));
                }
                if stat.n < *of {
                    s.push_str(&format!(" ($n={}$)", stat.n));
                }
                if *bold { format!("\\textbf{{{s}}}") } else { s }
            }
            Cell::Missing => "\\textit{missing}".into(),
            Cell::Dash => "-".into(),
            Cell::Empty => String::new(),
        }
    }
}

/// Whether two means print the same (two decimals, as every table prints them): bolding
/// compares what a reader sees, so two equal printed values are bold alike, and a column
/// whose values all print the same bolds nothing.
pub(crate) fn same(a: f64, b: f64) -> bool {
    let printed = |x: f64| {
        let s = format!("{x:.2}");
        if s == "-0.00" { "0.00".to_string() } else { s }
    };
    printed(a) == printed(b)
}

/// Whether value `best` (a mean and its interval, if any) stands clear of every one of
/// `others`: where intervals are shown, bold means "best, and its interval overlaps no other's"
/// (a value without an interval counts as the point of its mean). Without intervals it is
/// best alone, as before.
pub(crate) fn clear_of(best: (f64, Option<(f64, f64)>), others: &[(f64, Option<(f64, f64)>)]) -> bool {
    let Some((lo, hi)) = best.1 else { return true };
    others.iter().all(|&(mean, iv)| {
        let (olo, ohi) = iv.unwrap_or((mean, mean));
        ohi < lo || olo > hi
    })
}

/// Escapes LaTeX's special characters in text.
pub(crate) fn latex_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '\\' => out.push_str("\\textbackslash{}"),
            '&' | '%' | '$' | '#' | '_' | '{' | '}' => {
                out.push('\\');
                out.push(c);
            }
            '~' => out.push_str("\\textasciitilde{}"),
            '^' => out.push_str("\\textasciicircum{}"),
            '±' => out.push_str("$\\pm$"),
            '·' => out.push_str("$\\cdot$"),
            '≤' => out.push_str("$\\le$"),
            '|' => out.push_str("\\textbar{}"),
            _ => out.push(c),
        }
    }
    out
}

impl Table {
    /// Header text of column `c`, prefixed by its group where the format has no spans.
    fn flat_header(&self, c: usize) -> String {
        if c < self.label_columns || self.groups.is_empty() {
            return self.columns[c].clone();
        }
        let mut start = self.label_columns;
        for (label, span) in &self.groups {
            if c < start + span {
                return format!("{label} · {}", self.columns[c]);
            }
            start += span;
        }
        self.columns[c].clone()
    }

    /// GitHub-flavoured Markdown: a caption line, one header row (groups folded into it).
    pub fn to_markdown(&self) -> String {
        let w = self.columns.len();
        let mut s = format!("**{}**\n\n", self.title);
        let header: Vec<String> = (0..w).map(|c| self.flat_header(c).replace('|', "\\|")).collect();
        s.push_str(&format!("| {} |\n", header.join(" | ")));
        let align: Vec<&str> = (0..w).map(|c| if c < self.label_columns { ":--" } else { "--:" }).collect();
        s.push_str(&format!("|{}|\n", align.join("|")));
        for row in &self.rows {
            match row {
                Row::Section(t) => {
                    let mut cells = vec![format!("**{}**", t.replace('|', "\\|"))];
                    cells.resize(w, String::new());
                    s.push_str(&format!("| {} |\n", cells.join(" | ")));
                }
                Row::Cells(cells) => {
                    let cells: Vec<String> = cells.iter().map(Cell::markdown).collect();
                    s.push_str(&format!("| {} |\n", cells.join(" | ")));
                }
                Row::Rule => {}
            }
        }
        s
    }

    /// A booktabs `table` environment (needs `\usepackage{booktabs,graphicx}`).
    pub fn to_latex(&self) -> String {
        let w = self.columns.len();
        let mut s = String::from("% Needs \\usepackage{booktabs} and \\usepackage{graphicx}.\n");
        s.push_str("\\begin{table}[ht]\n\\centering\n");
        s.push_str(&format!("\\caption{{{}}}\n", latex_escape(&self.title)));
        // Shrink to the line width only where the table is wider than that.
        s.push_str("\\setlength{\\tabcolsep}{4pt}\n");
        s.push_str("\\resizebox{\\ifdim\\width>\\linewidth\\linewidth\\else\\width\\fi}{!}{%\n");
        let spec: String = (0..w).map(|c| if c < self.label_columns { 'l' } else { 'r' }).collect();
        s.push_str(&format!("\\begin{{tabular}}{{{spec}}}\n\\toprule\n"));
        if !self.groups.is_empty() {
            let mut cells = vec![String::new(); self.label_columns];
            let mut rules = Vec::new();
            let mut start = self.label_columns + 1;
            for (label, span) in &self.groups {
                cells.push(format!("\\multicolumn{{{span}}}{{c}}{{{}}}", latex_escape(label)));
                rules.push(format!("\\cmidrule(lr){{{start}-{}}}", start + span - 1));
                start += span;
            }
            s.push_str(&format!("{} \\\\\n{}\n", cells.join(" & "), rules.join(" ")));
        }
        let header: Vec<String> = self.columns.iter().map(|c| latex_escape(c)).collect();
        s.push_str(&format!("{} \\\\\n\\midrule\n", header.join(" & ")));
        let mut first = true;
        for row in &self.rows {
            match row {
                Row::Section(t) => {
                    if !first {
                        s.push_str("\\midrule\n");
                    }
                    s.push_str(&format!("\\multicolumn{{{w}}}{{l}}{{\\textbf{{{}}}}} \\\\\n", latex_escape(t)));
                }
                Row::Cells(cells) => {
                    let cells: Vec<String> = cells.iter().map(Cell::latex).collect();
                    s.push_str(&format!("{} \\\\\n", cells.join(" & ")));
                }
                Row::Rule => s.push_str("\\addlinespace\n"),
            }
            first = false;
        }
        s.push_str("\\bottomrule\n\\end{tabular}\n}\n");
        s.push_str("\\end{table}\n");
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stat(mean: f64, std: Option<f64>, n: usize) -> Stat {
        Stat { mean, std, n }
    }

    #[test]
    fn means_are_the_same_when_they_print_the_same() {
        assert!(same(22.104, 22.096), "both print 22.10");
        assert!(!same(22.10, 22.12));
        assert!(same(-0.001, 0.001), "-0.00 and 0.00 are one value");
    }

    #[test]
    fn latex_escapes_every_special_character() {
        assert_eq!(latex_escape("ddqn_er 50% & #1 {x} $"), "ddqn\\_er 50\\% \\& \\#1 \\{x\\} \\$");
        assert_eq!(latex_escape("a~b^c\\"), "a\\textasciitilde{}b\\textasciicircum{}c\\textbackslash{}");
    }

    #[test]
    fn cells_print_mean_std_and_partial_seed_counts() {
        let full = Cell::Value { stat: stat(1.234, Some(0.5), 3), bold: false, of: 3, interval: None };
        assert_eq!(full.plain(), "1.23 ± 0.50");
        let single = Cell::Value { stat: stat(-2.0, None, 1), bold: true, of: 3, interval: None };
        assert_eq!(single.plain(), "-2.00 (n=1)");
        assert_eq!(single.markdown(), "**-2.00 (n=1)**");
        assert_eq!(single.latex(), "\\textbf{-2.00 ($n=1$)}");
        assert_eq!(Cell::Missing.plain(), "missing");
        assert_eq!(Cell::Dash.latex(), "-");
    }

    #[test]
    fn cells_with_an_interval_print_it_instead_of_the_std() {
        let c = Cell::Value { stat: stat(1.234, Some(0.5), 3), bold: false, of: 3, interval: Some((0.5, 1.96)) };
        assert_eq!(c.plain(), "1.23 [0.50, 1.96]");
        assert_eq!(c.latex(), "1.23 [0.50, 1.96]");
        let partial = Cell::Value { stat: stat(1.0, Some(0.1), 2), bold: true, of: 3, interval: Some((0.1, 1.9)) };
        assert_eq!(partial.markdown(), "**1.00 [0.10, 1.90] (n=2)**");
    }

    #[test]
    fn bold_with_intervals_means_clear_of_every_other_interval() {
        assert!(clear_of((10.0, Some((9.0, 11.0))), &[(5.0, Some((4.0, 6.0))), (8.5, None)]));
        assert!(!clear_of((10.0, Some((9.0, 11.0))), &[(8.0, Some((7.0, 9.5)))]), "overlapping intervals");
        assert!(!clear_of((10.0, Some((9.0, 11.0))), &[(9.5, None)]), "a point inside the interval");
        assert!(clear_of((10.0, None), &[(9.99, None)]), "no intervals: the best is bold");
    }

    #[test]
    fn latex_has_booktabs_rules_and_group_spans() {
        let t = Table {
            title: "T".into(),
            columns: vec!["method".into(), "P".into(), "F".into()],
            groups: vec![("lf".into(), 2)],
            label_columns: 1,
            rows: vec![Row::Cells(vec![Cell::Text("arl".into()), Cell::Missing, Cell::Dash])],
        };
        let tex = t.to_latex();
        for part in ["\\toprule", "\\midrule", "\\bottomrule", "\\multicolumn{2}{c}{lf}", "\\cmidrule(lr){2-3}", "{lrr}"] {
            assert!(tex.contains(part), "{part} missing from\n{tex}");
        }
        assert!(t.to_markdown().contains("| lf · P | lf · F |"));
    }
}
