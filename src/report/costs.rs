//! What a pipeline's stages cost: one row per stage class (kind × benchmark × method kind),
//! with the stages computed, their wall time, their time on a CPU, the learners' products'
//! FLOP rate on that CPU time and its share of the yardstick (`arlpipe calibrate`: the
//! single-thread f32 product of the host that computed the stage), from the manifests of
//! the cached stages. Every report ends with it, so a reader sees what a result took, where
//! the time of a run went (e.g. `train lf arl`) and how close it came to the machine's limit.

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

/// Sums of one stage class.
#[derive(Debug, Clone, Copy, Default)]
struct ClassSums {
    stages: usize,
    wall: f64,
    /// On-CPU seconds of the stages that recorded one, and their count.
    cpu: f64,
    with_cpu: usize,
    /// FLOPs and on-CPU seconds of the stages that recorded both, and that CPU time
    /// weighted by its host's yardstick (GFLOP) where calibrated.
    flops: f64,
    flops_cpu: f64,
    with_flops: usize,
    possible: f64,
    possible_cpu: f64,
    /// Roofline seconds (FLOPs at the yardstick + bytes at the bandwidth) of the stages
    /// with FLOPs, bytes and a calibrated bandwidth, and their on-CPU seconds.
    roofline: f64,
    roofline_cpu: f64,
}

impl ClassSums {
    fn add(&mut self, c: &StageCost) {
        self.stages += 1;
        self.wall += c.wall_seconds;
        if let Some(cpu) = c.cpu_seconds {
            self.cpu += cpu;
            self.with_cpu += 1;
            if let Some(f) = c.flops {
                self.flops += f as f64;
                self.flops_cpu += cpu;
                self.with_flops += 1;
                if let Some(y) = c.yardstick_gflops {
                    self.possible += cpu * y * 1e9;
                    self.possible_cpu += cpu;
                    if let Some(memory) = c.memory_seconds {
                        self.roofline += f as f64 / (y * 1e9) + memory;
                        self.roofline_cpu += cpu;
                    }
                }
            }
        }
    }

    /// GFLOP/s on a CPU, where any stage recorded its FLOPs.
    fn gflops(&self) -> Option<f64> {
        (self.with_flops > 0 && self.flops_cpu > 0.0).then(|| self.flops / self.flops_cpu / 1e9)
    }

    /// Share of the yardstick, where every stage with FLOPs had a calibrated host.
    fn share(&self) -> Option<f64> {
        (self.with_flops > 0 && self.possible > 0.0 && self.possible_cpu == self.flops_cpu).then(|| self.flops / self.possible)
    }

    /// The roofline's seconds over the CPU seconds, where every stage with FLOPs had bytes
    /// and a host with a measured bandwidth.
    fn roofline_share(&self) -> Option<f64> {
        (self.with_flops > 0 && self.roofline_cpu > 0.0 && self.roofline_cpu == self.flops_cpu).then(|| self.roofline / self.roofline_cpu)
    }

    fn cells(&self) -> [Cell; 5] {
        let cpu = match self.with_cpu {
            0 => "not recorded".to_string(),
            k if k == self.stages => duration(self.cpu),
            k => format!("{} ({k} of {})", duration(self.cpu), self.stages),
        };
        // Babbling and a DDQN's init do no products: a rate of 0.0 and a share of 0 % would
        // read as a stage that ran slowly.
        let no_products = self.with_flops > 0 && self.flops == 0.0;
        let rate = match self.gflops() {
            _ if no_products => "no products".into(),
            Some(g) => format!("{g:.1}"),
            None => "not recorded".into(),
        };
        let share = match (self.share(), self.gflops()) {
            _ if no_products => String::new(),
            (Some(s), _) => format!("{:.0} %", 100.0 * s),
            (None, Some(_)) => "not calibrated".into(),
            (None, None) => String::new(),
        };
        let roofline = match self.roofline_share() {
            Some(r) => format!("{:.0} %", 100.0 * r),
            None if self.with_flops > 0 => "not measured".into(),
            None => String::new(),
        };
        [Cell::Text(duration(self.wall)), Cell::Text(cpu), Cell::Text(rate), Cell::Text(share), Cell::Text(roofline)]
    }
}

/// The table of `costs`, classes in the order they first appear.
pub(crate) fn build(costs: &[StageCost]) -> Result<CostsTable, ReportError> {
    let mut classes: Vec<((&str, &str, &str), ClassSums)> = Vec::new();
    let mut all = ClassSums::default();
    for c in costs {
        let key = (c.kind.as_str(), c.benchmark.as_str(), c.method_kind.as_str());
        let i = match classes.iter().position(|(k, _)| *k == key) {
            Some(i) => i,
            None => {
                classes.push((key, ClassSums::default()));
                classes.len() - 1
            }
        };
        classes[i].1.add(c);
        all.add(c);
    }
    let columns: Vec<String> = ["stage kind", "benchmark", "method kind", "stages", "wall per stage", "wall, sum", "on a CPU, sum", "GFLOP/s on a CPU", "of the yardstick", "of the roofline"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut rows = Vec::new();
    for ((kind, bench, method), sums) in &classes {
        let mut cells = vec![
            Cell::Text(kind.to_string()),
            Cell::Text(bench.to_string()),
            Cell::Text(method.to_string()),
            Cell::Text(sums.stages.to_string()),
            Cell::Text(duration(sums.wall / sums.stages as f64)),
        ];
        cells.extend(sums.cells());
        rows.push(Row::Cells(cells));
    }
    rows.push(Row::Rule);
    let mut cells = vec![Cell::Text("all".into()), Cell::Text(String::new()), Cell::Text(String::new()), Cell::Text(costs.len().to_string()), Cell::Text(String::new())];
    cells.extend(all.cells());
    rows.push(Row::Cells(cells));
    let title = "What the cached stages took: per stage kind, benchmark and method, the stages computed, their wall time, their time on a CPU (one thread each), the FLOP rate of the learners' products on that time, its share of the host's yardstick (`arlpipe calibrate`), and the roofline's share of that time (the products' FLOPs at the yardstick plus the memory-bound passes' bytes at the host's one-thread bandwidth over their working set)".to_string();
    let table = Table { title, columns, groups: Vec::new(), label_columns: 3, rows };
    let frame = df!(
        "kind" => classes.iter().map(|(k, _)| k.0).collect::<Vec<_>>(),
        "benchmark" => classes.iter().map(|(k, _)| k.1).collect::<Vec<_>>(),
        "method_kind" => classes.iter().map(|(k, _)| k.2).collect::<Vec<_>>(),
        "stages" => classes.iter().map(|(_, v)| v.stages as u64).collect::<Vec<_>>(),
        "wall_seconds" => classes.iter().map(|(_, v)| v.wall).collect::<Vec<_>>(),
        "cpu_seconds" => classes.iter().map(|(_, v)| (v.with_cpu > 0).then_some(v.cpu)).collect::<Vec<_>>(),
        "stages_with_cpu" => classes.iter().map(|(_, v)| v.with_cpu as u64).collect::<Vec<_>>(),
        "flops" => classes.iter().map(|(_, v)| (v.with_flops > 0).then_some(v.flops)).collect::<Vec<_>>(),
        "gflops_on_cpu" => classes.iter().map(|(_, v)| v.gflops()).collect::<Vec<_>>(),
        "yardstick_share" => classes.iter().map(|(_, v)| v.share()).collect::<Vec<_>>(),
        "roofline_share" => classes.iter().map(|(_, v)| v.roofline_share()).collect::<Vec<_>>(),
    )?;
    Ok(CostsTable { table, frame })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cost(kind: &str, method: &str, wall: f64, cpu: Option<f64>, flops: Option<u64>, yardstick: Option<f64>) -> StageCost {
        StageCost {
            kind: kind.into(),
            benchmark: "po".into(),
            method_kind: method.into(),
            wall_seconds: wall,
            cpu_seconds: cpu,
            flops,
            yardstick_gflops: yardstick,
            bytes: None,
            memory_seconds: None,
        }
    }

    /// 100 GFLOP and 20 GB in 4 s of CPU on a 100 GFLOP/s, 10 GB/s host (the bytes take 2 s,
    /// `Yardstick::memory_seconds`): a roofline of 1 s + 2 s = 75 % of its time, against
    /// 25 % for the FLOPs alone.
    #[test]
    fn the_roofline_adds_the_bytes_at_the_bandwidth_to_the_flops_at_the_yardstick() {
        let with_bytes = StageCost { bytes: Some(20_000_000_000), memory_seconds: Some(2.0), ..cost("train", "arl", 4.0, Some(4.0), Some(100_000_000_000), Some(100.0)) };
        let t = build(std::slice::from_ref(&with_bytes)).unwrap();
        assert!(t.table.to_markdown().contains("| 25.0 | 25 % | 75 % |"), "{}", t.table.to_markdown());
        let old = cost("train", "arl", 4.0, Some(4.0), Some(100_000_000_000), Some(100.0));
        let t = build(&[with_bytes, old]).unwrap();
        assert!(t.table.to_markdown().contains("| 25 % | not measured |"), "{}", t.table.to_markdown());
    }

    #[test]
    fn classes_sum_their_stages_and_say_where_cpu_time_is_missing() {
        let t = build(&[
            cost("train", "arl", 130.0, Some(128.0), None, None),
            cost("eval", "arl", 0.5, None, None, None),
            cost("train", "arl", 126.0, Some(125.0), None, None),
        ])
        .unwrap();
        let md = t.table.to_markdown();
        assert!(md.contains("| train | po | arl | 2 | 2.1 min | 4.3 min | 4.2 min | not recorded |  |"), "{md}");
        assert!(md.contains("| eval | po | arl | 1 | 0.5 s | 0.5 s | not recorded | not recorded |  |"), "{md}");
        assert!(md.contains("| all |  |  | 3 |  | 4.3 min | 4.2 min (2 of 3) | not recorded |  |"), "{md}");
        assert_eq!(t.frame.height(), 2);
    }

    /// 100 GFLOP in 2 s on a 100 GFLOP/s host and 60 GFLOP in 1 s on a 120 GFLOP/s host:
    /// 53.3 GFLOP/s, 160 of the 320 GFLOP those CPU seconds could have done.
    #[test]
    fn the_rate_is_flops_over_cpu_time_and_the_share_weights_each_host_by_its_yardstick() {
        let t = build(&[
            cost("train", "ddqn", 2.5, Some(2.0), Some(100_000_000_000), Some(100.0)),
            cost("train", "ddqn", 1.5, Some(1.0), Some(60_000_000_000), Some(120.0)),
            cost("init", "arl", 1.0, Some(1.0), Some(50_000_000_000), None),
            cost("babble", "-", 0.5, Some(0.5), Some(0), Some(100.0)),
        ])
        .unwrap();
        let md = t.table.to_markdown();
        assert!(md.contains("| train | po | ddqn | 2 | 2.0 s | 4.0 s | 3.0 s | 53.3 | 50 % |"), "{md}");
        assert!(md.contains("| init | po | arl | 1 | 1.0 s | 1.0 s | 1.0 s | 50.0 | not calibrated |"), "{md}");
        assert!(md.contains("| babble | po | - | 1 | 0.5 s | 0.5 s | 0.5 s | no products |  |"), "{md}");
        assert!(md.contains("| all |  |  | 4 |  | 5.5 s | 4.5 s | 46.7 | not calibrated |"), "{md}");
    }
}
