//! One point of a method's grid, as the spec expands it and a profile lays its parameters
//! over it.

use super::position::Loc;
use crate::protocol::ParamMap;
use std::collections::BTreeMap;

/// One point of a method's grid: a method name, its kind and its (unresolved) parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodPoint {
    /// The method's name in the pipeline (`arl`).
    pub method: String,
    /// The name with the grid values of this point (`arl[chi=0.2]`), for run ids.
    pub label: String,
    /// The method kind the runner knows (`arl`, `ddqn`, `toy_sum`, `python`).
    pub kind: String,
    /// A Python method's agent (`agents/linear_q.py:Agent`) and where it is written.
    pub entry: Option<(String, Loc)>,
    /// `params` merged with this point's grid values.
    pub params: ParamMap,
    /// This point's grid values alone.
    pub grid: ParamMap,
    /// Parameters set on this point only where it runs on a benchmark (a profile's
    /// `methods_on`), laid over `params` there.
    pub on_bench: BTreeMap<String, ParamMap>,
    /// Where the method is defined.
    pub at: Loc,
    /// Where each parameter's value is written (a grid value: its axis), for a runner's
    /// complaint about one of them.
    pub param_at: BTreeMap<String, Loc>,
}

impl MethodPoint {
    /// The parameters of this point on benchmark `bench`: `params` with `on_bench[bench]`
    /// laid over them.
    pub fn params_on(&self, bench: &str) -> ParamMap {
        let mut p = self.params.clone();
        if let Some(over) = self.on_bench.get(bench) {
            p.extend(over.iter().map(|(k, v)| (k.clone(), v.clone())));
        }
        p
    }
}
