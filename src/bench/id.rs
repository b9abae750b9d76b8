//! The names of the paper's three benchmarks.

use super::BenchError;
use std::fmt;
use std::str::FromStr;

/// One of the paper's benchmarks (section 2.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BenchmarkId {
    /// Line following: follow a black circle line on four coloured grounds.
    Lf,
    /// Pushing objects: push light cubes, stop in front of heavy ones.
    Po,
    /// Robot pursuit: catch a moving runner without leaving the arena.
    Rp,
}

impl BenchmarkId {
    /// Every benchmark, in the paper's order of presentation in this crate (lf, po, rp).
    pub const ALL: [BenchmarkId; 3] = [BenchmarkId::Lf, BenchmarkId::Po, BenchmarkId::Rp];

    /// The short lowercase name (`lf`, `po`, `rp`).
    pub fn name(&self) -> &'static str {
        match self {
            BenchmarkId::Lf => "lf",
            BenchmarkId::Po => "po",
            BenchmarkId::Rp => "rp",
        }
    }

    /// Step cap of an evaluation episode (docs/simulator.md): 30 for LF and PO, 80 for RP.
    /// For PO and RP it is also the task's own action limit (a terminal state).
    pub fn eval_max_steps(&self) -> usize {
        match self {
            BenchmarkId::Lf | BenchmarkId::Po => 30,
            BenchmarkId::Rp => 80,
        }
    }

    /// The paper's number of tasks (4 for every benchmark); PO's grows with its
    /// `cube_colors` (`BenchConfig::n_tasks`, `Env::n_tasks` of its env).
    pub fn n_tasks(&self) -> usize {
        match self {
            BenchmarkId::Lf | BenchmarkId::Po | BenchmarkId::Rp => 4,
        }
    }

    /// Number of discrete actions (LF 5, PO and RP 4).
    pub fn n_actions(&self) -> usize {
        match self {
            BenchmarkId::Lf => 5,
            BenchmarkId::Po | BenchmarkId::Rp => 4,
        }
    }
}

impl fmt::Display for BenchmarkId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for BenchmarkId {
    type Err = BenchError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "lf" => Ok(BenchmarkId::Lf),
            "po" => Ok(BenchmarkId::Po),
            "rp" => Ok(BenchmarkId::Rp),
            _ => Err(BenchError::UnknownBenchmark(s.to_string())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_list_the_choices() {
        for id in BenchmarkId::ALL {
            assert_eq!(id.to_string().parse::<BenchmarkId>().unwrap(), id);
            assert_eq!(serde_json::to_string(&id).unwrap(), format!("\"{id}\""));
        }
        let e = "xy".parse::<BenchmarkId>().unwrap_err().to_string();
        assert!(e.contains("xy") && e.contains("lf, po, rp"), "{e}");
        assert_eq!(BenchmarkId::Rp.eval_max_steps(), 80);
    }
}
