//! The solution history of the BDF method in fixed-leading-coefficient form: the modified
//! divided differences φ₀ … φ_k of the polynomial interpolating the last k + 1 solution values,
//! the step-history arrays ψ, α, β, σ, γ that go with them (IDA's `phi`, `psi`, `alpha`, `beta`,
//! `sigma`, `gamma`), the order and step of the next and of the last step (`kk`, `kused`, `hh`,
//! `hused`) and the count `ns` of steps taken at constant order and step (IDA's `ns`).
//!
//! [`History`] keeps φ and ψ consistent: the rescaling φ_j ← β_j φ_j of a new step
//! ([`History::set_coefficients`], the core of `IDASetCoeffs`), its undoing after a failed
//! attempt ([`History::restore`], `IDARestore`) and the update of the differences after an
//! accepted step ([`History::update_differences`], the end of `IDACompleteStep`) are its
//! methods, as are the predictor ([`History::predict`], `IDAPredict`) and the interpolant
//! ([`History::interpolate`], `IDAGetSolution`). Which order and step to take next is decided in
//! `step` and only written here. Before the first step the history also keeps y′(t₀), from which
//! φ₁ = h y′(t₀) is formed. This module must not know about models, Newton or tolerances.

/// The highest BDF order.
pub(crate) const MAX_ORDER: usize = 5;
/// The number of history vectors φ₀ … φ₅.
pub(crate) const N_PHI: usize = MAX_ORDER + 1;

/// The divided-difference history φ with its step-history arrays, order and step (IDA's
/// `phi`, `psi`, `alpha`, `beta`, `sigma`, `gamma`, `kk`, `kused`, `hh`, `hused`, `ns`).
pub(crate) struct History {
    n: usize,
    /// The modified divided differences φ_j, j = 0..=5, each of length n, one after another;
    /// φ₀ is the solution at t_n.
    phi: Vec<f64>,
    /// ψ_j = t_n − t_{n−j−1} after `set_coefficients` (ψ₀ = h).
    psi: [f64; N_PHI],
    alpha: [f64; N_PHI],
    beta: [f64; N_PHI],
    sigma: [f64; N_PHI],
    gamma: [f64; N_PHI],
    /// The order of the next (or current) step attempt (IDA's `kk`).
    kk: usize,
    /// The order of the last accepted step, 0 before the first (IDA's `kused`).
    kused: usize,
    /// The number of steps taken at the current order and step, capped at `kused + 2` (IDA's
    /// `ns`): once it exceeds k + 1 the coefficients no longer change.
    ns: usize,
    /// The step size of the next (or current) attempt (IDA's `hh`).
    hh: f64,
    /// The step size of the last accepted step, 0 before the first (IDA's `hused`).
    hused: f64,
    /// y′(t₀), until the first step turns it into φ₁ = h y′(t₀).
    yp_init: Vec<f64>,
}

impl History {
    /// An empty history for n components.
    pub(crate) fn new(n: usize) -> Self {
        Self {
            n,
            phi: vec![0.0; N_PHI * n],
            psi: [0.0; N_PHI],
            alpha: [0.0; N_PHI],
            beta: [0.0; N_PHI],
            sigma: [0.0; N_PHI],
            gamma: [0.0; N_PHI],
            kk: 1,
            kused: 0,
            ns: 0,
            hh: 0.0,
            hused: 0.0,
            yp_init: vec![0.0; n],
        }
    }

    /// Restarts from the initial values (y(t₀), y′(t₀)) before any step: φ₀ = y(t₀), the other
    /// differences zero, order 1 (the part of `IDAInit`/`IDAReInit` that touches `phi`).
    pub(crate) fn reset(&mut self, y0: &[f64], yp0: &[f64]) {
        let n = self.n;
        self.hused = 0.0;
        self.kused = 0;
        self.kk = 1;
        self.phi.fill(0.0);
        self.phi[..n].copy_from_slice(y0);
        self.yp_init.copy_from_slice(yp0);
    }

    /// The initial values (y(t₀), y′(t₀)) before the first step.
    pub(crate) fn initial_values(&self) -> (&[f64], &[f64]) {
        (&self.phi[..self.n], &self.yp_init)
    }

    /// The initial values (y(t₀), y′(t₀)) to be made consistent (by `ic`).
    pub(crate) fn initial_values_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        let n = self.n;
        (&mut self.phi[..n], &mut self.yp_init)
    }

    /// Initialises the history for a first step h at order 1 (as the first call of IDA's
    /// `IDASolve` does): φ₁ = h y′(t₀), ψ₀ = h.
    pub(crate) fn start(&mut self, h: f64) {
        self.hh = h;
        let n = self.n;
        for (p, yp) in self.phi[n..2 * n].iter_mut().zip(&self.yp_init) {
            *p = h * yp;
        }
        self.kk = 1;
        self.kused = 0;
        self.hused = 0.0;
        self.psi[0] = h;
        self.ns = 0;
    }

    /// Before the first step φ₁ = h y′(t₀): a new h rescales it (IDA does the same).
    pub(crate) fn rescale_first_step(&mut self) {
        let n = self.n;
        self.psi[0] = self.hh;
        for (p, yp) in self.phi[n..2 * n].iter_mut().zip(&self.yp_init) {
            *p = self.hh * yp;
        }
    }

    /// The history part of IDA's `IDASetCoeffs` for the step `hh` at order `kk`: updates `ns`,
    /// ψ, α, β, σ, γ, and rescales φ_j ← β_j φ_j where the step ratios changed. Returns the
    /// BDF's α_s = −Σ_{j=1}^{k} 1/j and the error constant C_k of the local error test.
    pub(crate) fn set_coefficients(&mut self) -> (f64, f64) {
        let kk = self.kk;
        let hh = self.hh;
        if hh != self.hused || kk != self.kused {
            self.ns = 0;
        }
        self.ns = (self.ns + 1).min(self.kused + 2);
        // With constant h and k for k + 1 steps the coefficients no longer change.
        if kk + 1 >= self.ns {
            self.beta[0] = 1.0;
            self.alpha[0] = 1.0;
            self.gamma[0] = 0.0;
            self.sigma[0] = 1.0;
            let mut temp1 = hh;
            for i in 1..=kk {
                let temp2 = self.psi[i - 1];
                self.psi[i - 1] = temp1;
                self.beta[i] = self.beta[i - 1] * self.psi[i - 1] / temp2;
                temp1 = temp2 + hh;
                self.alpha[i] = hh / temp1;
                self.sigma[i] = i as f64 * self.sigma[i - 1] * self.alpha[i];
                self.gamma[i] = self.gamma[i - 1] + self.alpha[i - 1] / hh;
            }
            self.psi[kk] = temp1;
        }
        let mut alphas = 0.0;
        let mut alpha0 = 0.0;
        for i in 0..kk {
            alphas -= 1.0 / (i + 1) as f64;
            alpha0 -= self.alpha[i];
        }
        let ck = (self.alpha[kk] + alphas - alpha0).abs().max(self.alpha[kk]);
        // Rescale the history to the new step (φ_j ← β_j φ_j) where the ratios changed.
        let n = self.n;
        if self.ns <= kk {
            for i in self.ns..=kk {
                let beta = self.beta[i];
                for p in &mut self.phi[i * n..(i + 1) * n] {
                    *p *= beta;
                }
            }
        }
        (alphas, ck)
    }

    /// IDA's `IDARestore`: undoes the ψ and φ updates of a failed attempt.
    pub(crate) fn restore(&mut self) {
        for j in 1..=self.kk {
            self.psi[j - 1] = self.psi[j] - self.hh;
        }
        let n = self.n;
        if self.ns <= self.kk {
            for j in self.ns..=self.kk {
                let inv = 1.0 / self.beta[j];
                for p in &mut self.phi[j * n..(j + 1) * n] {
                    *p *= inv;
                }
            }
        }
    }

    /// IDA's `IDAPredict`: y⁽⁰⁾ = Σ_{j=0}^{k} φ_j, y′⁽⁰⁾ = Σ_{j=1}^{k} γ_j φ_j.
    pub(crate) fn predict(&self, yy_pred: &mut [f64], yp_pred: &mut [f64]) {
        let n = self.n;
        yy_pred.copy_from_slice(&self.phi[..n]);
        yp_pred.fill(0.0);
        for j in 1..=self.kk {
            let gamma = self.gamma[j];
            let phi_j = &self.phi[j * n..(j + 1) * n];
            for ((y, yp), p) in yy_pred.iter_mut().zip(&mut *yp_pred).zip(phi_j) {
                *y += p;
                *yp += gamma * p;
            }
        }
    }

    /// Records the attempted step as accepted: `kused` and `hused` become `kk` and `hh` (the
    /// start of IDA's `IDACompleteStep`). Returns `kk − kused` before the update (IDA's
    /// `kdiff`).
    pub(crate) fn accept(&mut self) -> isize {
        let kdiff = self.kk as isize - self.kused as isize;
        self.kused = self.kk;
        self.hused = self.hh;
        kdiff
    }

    /// Updates the differences with the accepted step's correction e = y_n − y⁽⁰⁾ (the end of
    /// IDA's `IDACompleteStep`): φ_{k+1} = e for a later order increase, φ_k += e, and
    /// φ_j += φ_{j+1} for j < k, with k the order used.
    pub(crate) fn update_differences(&mut self, ee: &[f64]) {
        let n = self.n;
        let kused = self.kused;
        if kused < MAX_ORDER {
            self.phi[(kused + 1) * n..(kused + 2) * n].copy_from_slice(ee);
        }
        for (p, e) in self.phi[kused * n..(kused + 1) * n].iter_mut().zip(ee) {
            *p += e;
        }
        for j in (0..kused).rev() {
            let (lo, hi) = self.phi.split_at_mut((j + 1) * n);
            for (p, q) in lo[j * n..].iter_mut().zip(&hi[..n]) {
                *p += q;
            }
        }
    }

    /// Evaluates the interpolating polynomial of the history at t (IDA's `IDAGetSolution`),
    /// with t_n = `tn` the time φ₀ belongs to: with Δ = t − t_n, y(t) = Σ_j c_j φ_j and
    /// y′(t) = Σ_j d_j φ_j, where c and d follow the product recurrence over the ψ of the last
    /// `kused` steps.
    pub(crate) fn interpolate(&self, tn: f64, t: f64, y: &mut [f64], yp: &mut [f64]) {
        let (phi, psi, n) = (&self.phi, &self.psi, self.n);
        let order = self.kused.max(1);
        let delt = t - tn;
        let mut c = 1.0;
        let mut d = 0.0;
        let mut gam = delt / psi[0];
        y.copy_from_slice(&phi[..n]);
        yp.fill(0.0);
        for j in 1..=order {
            d = d * gam + c / psi[j - 1];
            c *= gam;
            gam = (delt + psi[j - 1]) / psi[j];
            let phi_j = &phi[j * n..(j + 1) * n];
            for ((yi, ypi), p) in y.iter_mut().zip(yp.iter_mut()).zip(phi_j) {
                *yi += c * p;
                *ypi += d * p;
            }
        }
    }

    /// φ_j (φ₀ is the solution at t_n).
    pub(crate) fn phi(&self, j: usize) -> &[f64] {
        &self.phi[j * self.n..(j + 1) * self.n]
    }

    /// φ_j to be overwritten (only the analysis probe, `crate::probe`, sets the history).
    pub(crate) fn phi_mut(&mut self, j: usize) -> &mut [f64] {
        &mut self.phi[j * self.n..(j + 1) * self.n]
    }

    /// σ_j, the factor of the error estimate at order j.
    pub(crate) fn sigma(&self, j: usize) -> f64 {
        self.sigma[j]
    }

    /// The order of the next (or current) step attempt (IDA's `kk`).
    pub(crate) fn order(&self) -> usize {
        self.kk
    }

    /// Sets the order of the next attempt.
    pub(crate) fn set_order(&mut self, k: usize) {
        self.kk = k;
    }

    /// The order of the last accepted step, 0 before the first (IDA's `kused`).
    pub(crate) fn order_used(&self) -> usize {
        self.kused
    }

    /// The step size of the next (or current) attempt (IDA's `hh`).
    pub(crate) fn step(&self) -> f64 {
        self.hh
    }

    /// Sets the step size of the next attempt.
    pub(crate) fn set_step(&mut self, h: f64) {
        self.hh = h;
    }

    /// The step size of the last accepted step, 0 before the first (IDA's `hused`).
    pub(crate) fn step_used(&self) -> f64 {
        self.hused
    }

    /// The number of steps at the current order and step (IDA's `ns`).
    pub(crate) fn steps_at_constant(&self) -> usize {
        self.ns
    }
}
