//! What a pipeline's stages cost: one row per stage class (kind × benchmark × method kind),
//! with the stages computed, their wall time and their time on a CPU, from the manifests of
//! the cached stages. Every report ends with it, so a reader sees what a result took and
//! where the time of a run went (e.g. `train lf arl`).

use super::input::StageCost;
use super::table::{Cell, Row, Table};
use super::ReportError;
use polars::prelude::*;

/// A built costs table and its CSV frame.
pub(crate) struct CostsTable {
    /// Rows and columns as laid out.
    pub table: Table,
    /// One row per class.
    pub frame: DataFrame,
}

/// Seconds as a person reads them: `42.1 s`, `12.3 min`, `2.41 h`.
fn duration(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.1} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.2} h", s / 3600.0)
    }
}

/// The table of `costs`, classes in the order they first appear.
pub(crate) fn build(costs: &[StageCost]) -> Result<CostsTable, ReportError> {
    // (kind, benchmark, method) → (stages, wall, cpu, stages with a cpu time)
    let mut classes: Vec<((&str, &str, &str), (usize, f64, f64, usize))> = Vec::new();
    for c in costs {
        let key = (c.kind.as_str(), c.benchmark.as_str(), c.method_kind.as_str());
        let i = match classes.iter().position(|(k, _)| *k == key) {
            Some(i) => i,
            None => {
                classes.push((key, (0, 0.0, 0.0, 0)));
                classes.len() - 1
            }
        };
        let e = &mut classes[i].1;
        e.0 += 1;
        e.1 += c.wall_seconds;
        if let Some(cpu) = c.cpu_seconds {
            e.2 += cpu;
            e.3 += 1;
        }
    }
    let columns: Vec<String> =
        ["stage kind", "benchmark", "method kind", "stages", "wall, sum", "wall per stage", "on a CPU, sum"].iter().map(|s| s.to_string()).collect();
    let mut rows = Vec::new();
    let (mut total_wall, mut total_cpu, mut any_cpu) = (0.0, 0.0, false);
    for ((kind, bench, method), (n, wall, cpu, n_cpu)) in &classes {
        total_wall += wall;
        total_cpu += cpu;
        any_cpu |= *n_cpu > 0;
        let cpu_text = match *n_cpu {
            0 => "not recorded".to_string(),
            k if k == *n => duration(*cpu),
            k => format!("{} ({k} of {n})", duration(*cpu)),
        };
        rows.push(Row::Cells(vec![
            Cell::Text(kind.to_string()),
            Cell::Text(bench.to_string()),
            Cell::Text(method.to_string()),
            Cell::Text(n.to_string()),
            Cell::Text(duration(*wall)),
            Cell::Text(duration(wall / *n as f64)),
            Cell::Text(cpu_text),
        ]));
    }
    rows.push(Row::Rule);
    rows.push(Row::Cells(vec![
        Cell::Text("all".into()),
        Cell::Text(String::new()),
        Cell::Text(String::new()),
        Cell::Text(costs.len().to_string()),
        Cell::Text(duration(total_wall)),
        Cell::Text(String::new()),
        Cell::Text(if any_cpu { duration(total_cpu) } else { "not recorded".into() }),
    ]));
    let title = "What the cached stages took: per stage kind, benchmark and method, the stages computed, their wall time and their time on a CPU (one thread each)".to_string();
    let table = Table { title, columns, groups: Vec::new(), label_columns: 3, rows };
    let frame = df!(
        "kind" => classes.iter().map(|(k, _)| k.0).collect::<Vec<_>>(),
        "benchmark" => classes.iter().map(|(k, _)| k.1).collect::<Vec<_>>(),
        "method_kind" => classes.iter().map(|(k, _)| k.2).collect::<Vec<_>>(),
        "stages" => classes.iter().map(|(_, v)| v.0 as u64).collect::<Vec<_>>(),
        "wall_seconds" => classes.iter().map(|(_, v)| v.1).collect::<Vec<_>>(),
        "cpu_seconds" => classes.iter().map(|(_, v)| (v.3 > 0).then_some(v.2)).collect::<Vec<_>>(),
        "stages_with_cpu" => classes.iter().map(|(_, v)| v.3 as u64).collect::<Vec<_>>(),
    )?;
    Ok(CostsTable { table, frame })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cost(kind: &str, method: &str, wall: f64, cpu: Option<f64>) -> StageCost {
        StageCost { kind: kind.into(), benchmark: "po".into(), method_kind: method.into(), wall_seconds: wall, cpu_seconds: cpu }
    }

    #[test]
    fn classes_sum_their_stages_and_say_where_cpu_time_is_missing() {
        let t = build(&[cost("train", "arl", 130.0, Some(128.0)), cost("eval", "arl", 0.5, None), cost("train", "arl", 126.0, Some(125.0))]).unwrap();
        let md = t.table.to_markdown();
        assert!(md.contains("| train | po | arl | 2 | 4.3 min | 2.1 min | 4.2 min |"), "{md}");
        assert!(md.contains("| eval | po | arl | 1 | 0.5 s | 0.5 s | not recorded |"), "{md}");
        assert!(md.contains("| all |  |  | 3 | 4.3 min |  | 4.2 min |"), "{md}");
        assert_eq!(t.frame.height(), 2);
    }
}
