//! The continual-RL measures of the paper (section 2.4, after Denker et al. 2024), exactly as
//! follows (docs/fidelity.md reports them per benchmark):
//!
//! - `P[m][n]`: mean undiscounted return of the greedy policy on task m, evaluated after
//!   training task n (m ≤ n; tasks indexed from 0 here, printed from 1).
//! - Final performance `P = (1/N) Σ_m P[m][N]` over the last column.
//! - Forgetting `F = 1/(N−1) Σ_{m<N} ( max_{m≤n<N} P[m][n] − P[m][N] )`: how much of its best
//!   earlier performance each task lost by the end.
//! - Backward transfer `BWT = 1/(N−1) Σ_{m<N} ( P[m][N] − P[m][m] )` (Lopez-Paz & Ranzato 2017,
//!   GEM's R[N][i] − R[i][i]): what training the later tasks did to each task against right
//!   after learning it; negative is forgetting, positive is backward transfer.
//!
//! Cells may be missing (an incomplete grid); a measure that needs a missing cell is `None`,
//! never a silent zero.

/// The matrix P[m][n] of an N-task run: `cells[m][n]`, `None` where m > n or not evaluated.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PerformanceMatrix {
    cells: Vec<Vec<Option<f64>>>,
}

impl PerformanceMatrix {
    /// An N×N matrix with every cell missing.
    pub fn new(n_tasks: usize) -> Self {
        PerformanceMatrix { cells: vec![vec![None; n_tasks]; n_tasks] }
    }

    /// Builds a matrix from rows `P[m][n]` (tests, reports); cells with m > n are ignored.
    pub fn from_rows(rows: &[Vec<Option<f64>>]) -> Self {
        let n = rows.len();
        let mut p = Self::new(n);
        for (m, row) in rows.iter().enumerate() {
            for (k, v) in row.iter().enumerate().take(n) {
                if m <= k {
                    p.cells[m][k] = *v;
                }
            }
        }
        p
    }

    /// Number of tasks N.
    pub fn n_tasks(&self) -> usize {
        self.cells.len()
    }

    /// Records P[m][n] (0-based). Cells with m > n are not part of the protocol.
    pub fn set(&mut self, m: usize, n: usize, value: f64) {
        assert!(m <= n && n < self.n_tasks(), "P[{m}][{n}] outside the protocol's triangle");
        self.cells[m][n] = Some(value);
    }

    /// P[m][n] (0-based), `None` where missing or m > n.
    pub fn get(&self, m: usize, n: usize) -> Option<f64> {
        self.cells.get(m).and_then(|row| row.get(n)).copied().flatten()
    }

    /// Final performance P: the mean of the last column, `None` if any of it is missing.
    pub fn final_performance(&self) -> Option<f64> {
        let n = self.n_tasks();
        if n == 0 {
            return None;
        }
        let last: Option<Vec<f64>> = (0..n).map(|m| self.get(m, n - 1)).collect();
        last.map(|v| v.iter().sum::<f64>() / n as f64)
    }

    /// Backward transfer BWT: the mean over tasks m < N of P[m][N] − P[m][m]; `None` for a
    /// single task or when a needed cell is missing.
    pub fn backward_transfer(&self) -> Option<f64> {
        self.mean_over_earlier_tasks(|m, last| Some(self.get(m, last)? - self.get(m, m)?))
    }

    /// Forgetting F: the mean over tasks m < N of (best earlier P[m][n], n < N) − P[m][N];
    /// `None` for a single task or when a needed cell is missing.
    pub fn forgetting(&self) -> Option<f64> {
        self.mean_over_earlier_tasks(|m, last| {
            let best = (m..last).map(|k| self.get(m, k)).collect::<Option<Vec<f64>>>()?.into_iter().fold(f64::NEG_INFINITY, f64::max);
            Some(best - self.get(m, last)?)
        })
    }

    /// The mean over tasks m < N of `term(m, N − 1)` (0-based), summed in task order; `None`
    /// for a single task or where a term is missing (a cell it needs is).
    fn mean_over_earlier_tasks(&self, term: impl Fn(usize, usize) -> Option<f64>) -> Option<f64> {
        let n = self.n_tasks();
        if n < 2 {
            return None;
        }
        let mut sum = 0.0;
        for m in 0..n - 1 {
            sum += term(m, n - 1)?;
        }
        Some(sum / (n - 1) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn matrix(rows: &[&[f64]]) -> PerformanceMatrix {
        // rows[m][n] for n ≥ m, written out as a full square for readability.
        let rows: Vec<Vec<Option<f64>>> =
            rows.iter().map(|r| r.iter().map(|v| Some(*v)).collect()).collect();
        PerformanceMatrix::from_rows(&rows)
    }

    #[test]
    fn final_performance_is_mean_of_last_column() {
        let p = matrix(&[&[1.0, 2.0, 3.0], &[0.0, 4.0, 5.0], &[0.0, 0.0, 7.0]]);
        assert_eq!(p.final_performance(), Some((3.0 + 5.0 + 7.0) / 3.0));
    }

    #[test]
    fn forgetting_uses_best_earlier_value_per_task() {
        // Task 0: best before the end is max(10, 6) = 10, ends at 2 → 8.
        // Task 1: best before the end is 4, ends at 5 → −1 (it improved).
        // F = (8 − 1) / 2 = 3.5
        let p = matrix(&[&[10.0, 6.0, 2.0], &[0.0, 4.0, 5.0], &[0.0, 0.0, 7.0]]);
        assert_eq!(p.forgetting(), Some(3.5));
    }

    #[test]
    fn no_forgetting_when_nothing_is_lost() {
        let p = matrix(&[&[1.0, 1.0, 1.0, 1.0], &[0.0, 2.0, 2.0, 2.0], &[0.0, 0.0, 3.0, 3.0], &[0.0; 4]]);
        assert_eq!(p.forgetting(), Some(0.0));
        assert_eq!(p.final_performance(), Some(6.0 / 4.0));
    }

    #[test]
    fn cells_below_the_diagonal_are_not_part_of_the_matrix() {
        let p = matrix(&[&[1.0, 2.0], &[99.0, 3.0]]);
        assert_eq!(p.get(1, 0), None);
        assert_eq!(p.get(0, 1), Some(2.0));
    }

    #[test]
    fn missing_cells_make_measures_missing_not_zero() {
        let mut p = PerformanceMatrix::new(3);
        p.set(0, 0, 1.0);
        p.set(0, 2, 1.0);
        p.set(1, 2, 1.0);
        p.set(2, 2, 1.0);
        assert_eq!(p.final_performance(), Some(1.0));
        assert_eq!(p.forgetting(), None, "P[0][1] and P[1][1] are missing");
        assert_eq!(PerformanceMatrix::new(1).forgetting(), None);
    }

    /// GEM's backward transfer on a hand-computed matrix: tasks 1 and 2 end 1 below and 2
    /// above where they were right after learning them, so BWT = (−1 + 2) / 2.
    #[test]
    fn backward_transfer_is_gems_final_minus_just_learned() {
        let p = PerformanceMatrix::from_rows(&[
            vec![Some(10.0), Some(12.0), Some(9.0)],
            vec![None, Some(5.0), Some(7.0)],
            vec![None, None, Some(3.0)],
        ]);
        assert_eq!(p.backward_transfer(), Some(0.5));
        // Forgetting of the same run: task 1 lost 12 − 9 from its best, task 2 gained.
        assert_eq!(p.forgetting(), Some((3.0 + -2.0) / 2.0));
        let gap = PerformanceMatrix::from_rows(&[vec![Some(1.0), None], vec![None, Some(2.0)]]);
        assert_eq!(gap.backward_transfer(), None, "a missing cell is no zero");
        assert_eq!(PerformanceMatrix::from_rows(&[vec![Some(1.0)]]).backward_transfer(), None);
    }
}
