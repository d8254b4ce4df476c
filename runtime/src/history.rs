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
//!
//! With forward sensitivities on ([`History::enable_sensitivities`]) the history also keeps
//! φ^s₀ … φ^s₅, the differences of the k sensitivities s = ∂y/∂p (each block n·k long, the
//! sensitivities one after another), and s′(t₀) before the first step. They belong to the same
//! interpolating polynomials' step history ψ, so every rescaling, restore, update, prediction
//! and interpolation of φ does the same to φ^s, with the same coefficients: the sensitivities'
//! history is always that of the states (IDAS's `phiS`).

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
    /// The length n·k of one block of the sensitivities' differences (0 without them).
    sens_width: usize,
    /// The sensitivities' differences φ^s_j, j = 0..=5, each `sens_width` long (IDAS's
    /// `phiS`); φ^s₀ is s at t_n.
    phi_s: Vec<f64>,
    /// s′(t₀), until the first step turns it into φ^s₁ = h s′(t₀).
    sp_init: Vec<f64>,
}

/// The interpolation coefficients of `History::interpolate` at Δ = t − t_n over the ψ of the
/// last `order` steps: y(t) = φ₀ + Σ_{j≥1} c_j φ_j, y′(t) = Σ_{j≥1} d_j φ_j.
fn interpolation_coefficients(
    psi: &[f64; N_PHI],
    order: usize,
    delt: f64,
) -> ([f64; N_PHI], [f64; N_PHI]) {
    let (mut cs, mut ds) = ([0.0; N_PHI], [0.0; N_PHI]);
    let mut c = 1.0;
    let mut d = 0.0;
    let mut gam = delt / psi[0];
    for j in 1..=order {
        d = d * gam + c / psi[j - 1];
        c *= gam;
        gam = (delt + psi[j - 1]) / psi[j];
        cs[j] = c;
        ds[j] = d;
    }
    (cs, ds)
}

/// φ_j ← factor · φ_j for the blocks j in `range` of a history whose blocks are `width` long.
fn scale_blocks(
    phi: &mut [f64],
    width: usize,
    range: std::ops::RangeInclusive<usize>,
    factor: &[f64],
) {
    for j in range {
        let f = factor[j];
        for p in &mut phi[j * width..(j + 1) * width] {
            *p *= f;
        }
    }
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
            sens_width: 0,
            phi_s: Vec::new(),
            sp_init: Vec::new(),
        }
    }

    /// Sizes the sensitivities' differences for `k` sensitivities (all zero until
    /// [`History::reset_sensitivities`]).
    pub(crate) fn enable_sensitivities(&mut self, k: usize) {
        self.sens_width = self.n * k;
        self.phi_s = vec![0.0; N_PHI * self.sens_width];
        self.sp_init = vec![0.0; self.sens_width];
    }

    /// Restarts the sensitivities' differences from (s(t₀), s′(t₀)) before any step, as
    /// [`History::reset`] does for y: φ^s₀ = s(t₀), the other differences zero.
    pub(crate) fn reset_sensitivities(&mut self, s0: &[f64], sp0: &[f64]) {
        let w = self.sens_width;
        self.phi_s.fill(0.0);
        self.phi_s[..w].copy_from_slice(s0);
        self.sp_init.copy_from_slice(sp0);
    }

    /// The initial sensitivities (s(t₀), s′(t₀)) before the first step.
    pub(crate) fn initial_sensitivities(&self) -> (&[f64], &[f64]) {
        (&self.phi_s[..self.sens_width], &self.sp_init)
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
        let w = self.sens_width;
        for (p, sp) in self.phi_s[w..2 * w].iter_mut().zip(&self.sp_init) {
            *p = h * sp;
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
        let w = self.sens_width;
        for (p, sp) in self.phi_s[w..2 * w].iter_mut().zip(&self.sp_init) {
            *p = self.hh * sp;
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
        if self.ns <= kk {
            scale_blocks(&mut self.phi, self.n, self.ns..=kk, &self.beta);
            scale_blocks(&mut self.phi_s, self.sens_width, self.ns..=kk, &self.beta);
        }
        (alphas, ck)
    }

    /// IDA's `IDARestore`: undoes the ψ and φ updates of a failed attempt.
    pub(crate) fn restore(&mut self) {
        for j in 1..=self.kk {
            self.psi[j - 1] = self.psi[j] - self.hh;
        }
        if self.ns <= self.kk {
            let mut inv = [1.0; N_PHI];
            for (v, beta) in inv
                .iter_mut()
                .zip(&self.beta)
                .take(self.kk + 1)
                .skip(self.ns)
            {
                *v = 1.0 / beta;
            }
            scale_blocks(&mut self.phi, self.n, self.ns..=self.kk, &inv);
            scale_blocks(&mut self.phi_s, self.sens_width, self.ns..=self.kk, &inv);
        }
    }

    /// IDA's `IDAPredict`: y⁽⁰⁾ = Σ_{j=0}^{k} φ_j, y′⁽⁰⁾ = Σ_{j=1}^{k} γ_j φ_j.
    pub(crate) fn predict(&self, yy_pred: &mut [f64], yp_pred: &mut [f64]) {
        self.predict_blocks(&self.phi, self.n, yy_pred, yp_pred);
    }

    /// The sensitivities' predictor s⁽⁰⁾ = Σ_{j=0}^{k} φ^s_j, s′⁽⁰⁾ = Σ_{j=1}^{k} γ_j φ^s_j
    /// (IDAS's `IDASensPredict`).
    pub(crate) fn predict_sensitivities(&self, s_pred: &mut [f64], sp_pred: &mut [f64]) {
        self.predict_blocks(&self.phi_s, self.sens_width, s_pred, sp_pred);
    }

    fn predict_blocks(&self, phi: &[f64], n: usize, yy_pred: &mut [f64], yp_pred: &mut [f64]) {
        yy_pred.copy_from_slice(&phi[..n]);
        yp_pred.fill(0.0);
        for j in 1..=self.kk {
            let gamma = self.gamma[j];
            let phi_j = &phi[j * n..(j + 1) * n];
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
        update_blocks(&mut self.phi, self.n, self.kused, ee);
    }

    /// [`History::update_differences`] for the sensitivities, with their correction
    /// e^s = s_n − s⁽⁰⁾ (after `update_differences`, whose `accept` set the order used).
    pub(crate) fn update_sensitivity_differences(&mut self, ee_s: &[f64]) {
        update_blocks(&mut self.phi_s, self.sens_width, self.kused, ee_s);
    }

    /// Evaluates the interpolating polynomial of the history at t (IDA's `IDAGetSolution`),
    /// with t_n = `tn` the time φ₀ belongs to: with Δ = t − t_n, y(t) = Σ_j c_j φ_j and
    /// y′(t) = Σ_j d_j φ_j, where c and d follow the product recurrence over the ψ of the last
    /// `kused` steps.
    pub(crate) fn interpolate(&self, tn: f64, t: f64, y: &mut [f64], yp: &mut [f64]) {
        self.interpolate_blocks(&self.phi, self.n, tn, t, y, yp);
    }

    /// [`History::interpolate`] for the sensitivities: s(t) and s′(t), each n·k long.
    pub(crate) fn interpolate_sensitivities(&self, tn: f64, t: f64, s: &mut [f64], sp: &mut [f64]) {
        self.interpolate_blocks(&self.phi_s, self.sens_width, tn, t, s, sp);
    }

    /// The interpolation coefficients at t of the history whose φ₀ belongs to t_n = `tn`:
    /// the number of differences used, and c_j, d_j with y(t) = φ₀ + Σ_{j≥1} c_j φ_j,
    /// y′(t) = Σ_{j≥1} d_j φ_j (what [`History::interpolate`] applies).
    pub(crate) fn interpolation(&self, tn: f64, t: f64) -> (usize, [f64; N_PHI], [f64; N_PHI]) {
        let order = self.kused.max(1);
        let (cs, ds) = interpolation_coefficients(&self.psi, order, t - tn);
        (order, cs, ds)
    }

    fn interpolate_blocks(
        &self,
        phi: &[f64],
        n: usize,
        tn: f64,
        t: f64,
        y: &mut [f64],
        yp: &mut [f64],
    ) {
        let order = self.kused.max(1);
        let (cs, ds) = interpolation_coefficients(&self.psi, order, t - tn);
        y.copy_from_slice(&phi[..n]);
        yp.fill(0.0);
        for j in 1..=order {
            let (c, d) = (cs[j], ds[j]);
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

    /// φ^s_j, the sensitivities' differences (φ^s₀ is s at t_n); empty without sensitivities.
    pub(crate) fn phi_s(&self, j: usize) -> &[f64] {
        &self.phi_s[j * self.sens_width..(j + 1) * self.sens_width]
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

/// The update of [`History::update_differences`] on a history whose blocks are `n` long.
fn update_blocks(phi: &mut [f64], n: usize, kused: usize, ee: &[f64]) {
    if kused < MAX_ORDER {
        phi[(kused + 1) * n..(kused + 2) * n].copy_from_slice(ee);
    }
    for (p, e) in phi[kused * n..(kused + 1) * n].iter_mut().zip(ee) {
        *p += e;
    }
    for j in (0..kused).rev() {
        let (lo, hi) = phi.split_at_mut((j + 1) * n);
        for (p, q) in lo[j * n..].iter_mut().zip(&hi[..n]) {
            *p += q;
        }
    }
}
