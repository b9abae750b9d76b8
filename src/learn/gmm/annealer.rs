//! The annealing of the generator's adaptation radius σ (Gepperth & Pfülb 2021): when the
//! loss has become stationary, σ and the learning rate shrink by a factor, down to a floor.

/// The annealing of the adaptation radius σ (Gepperth & Pfülb 2021): loop means of the loss
/// over `window` steps; within one σ level, with l0 the first, l1 the middle and l the latest
/// loop mean, the loss is stationary when (l1 − l)/(l0 − l1) < δ (or the loss did not fall
/// from l0 to l1), after at least 3 loops; then σ and the learning rate shrink by `factor`.
#[derive(Debug, Clone, PartialEq)]
pub struct Annealer {
    /// Current radius σ.
    pub sigma: f32,
    /// Current generator learning rate.
    pub lr: f32,
    /// Floor of σ.
    pub sigma_floor: f32,
    /// Floor of the learning rate.
    pub lr_floor: f32,
    /// Factor applied at each stationary point.
    pub factor: f32,
    /// Steps per loop.
    pub window: usize,
    /// Stationarity threshold δ.
    pub delta: f32,
    /// The loop that triggered a cut starts the next level (the authors' NewReg.py): a cut
    /// can follow two loops later. false: a level starts empty (three loops).
    pub carry_loop: bool,
    /// `start` keeps the loop record (the authors never reset it); false: clears it.
    pub keep_state: bool,
    /// Sum of the losses of the current loop.
    pub loop_sum: f64,
    /// Steps in the current loop.
    pub loop_n: usize,
    /// Loop means of the current σ level.
    pub level: Vec<f64>,
}

impl Annealer {
    /// Starts a schedule at radius `sigma` and learning rate `lr`; the loop record goes on
    /// from where it was when `keep_state` is set.
    pub fn start(&mut self, sigma: f32, lr: f32) {
        self.sigma = sigma.max(self.sigma_floor);
        self.lr = lr;
        if !self.keep_state {
            self.loop_sum = 0.0;
            self.loop_n = 0;
            self.level.clear();
        }
    }

    /// True once σ is at its floor.
    pub fn done(&self) -> bool {
        self.sigma <= self.sigma_floor
    }

    /// Records one step's loss; returns true when σ shrank.
    pub fn record(&mut self, loss: f32) -> bool {
        self.loop_sum += loss as f64;
        self.loop_n += 1;
        if self.loop_n < self.window {
            return false;
        }
        self.level.push(self.loop_sum / self.loop_n as f64);
        self.loop_sum = 0.0;
        self.loop_n = 0;
        let n = self.level.len();
        if n < 3 {
            return false;
        }
        let (l0, l1, l) = (self.level[0], self.level[n / 2], self.level[n - 1]);
        let stationary = l0 - l1 <= 0.0 || (l1 - l) / (l0 - l1) < self.delta as f64;
        if !stationary || self.done() {
            return false;
        }
        self.sigma = (self.sigma * self.factor).max(self.sigma_floor);
        self.lr = (self.lr * self.factor).max(self.lr_floor);
        self.level.clear();
        if self.carry_loop {
            self.level.push(l);
        }
        true
    }
}
