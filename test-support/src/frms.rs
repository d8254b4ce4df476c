//! The hand-written baseline: the physical frms model of `docs/frms-model.md` with N
//! cantilever modes, written directly in Rust with its analytic iteration matrix.
//!
//! This module derives nothing symbolically and does not use the compiler: the equations below
//! were derived by hand from that model's Lagrangian, so that the compiler's output can be
//! checked against an independent implementation and timed against a lower bound. It must not
//! know how the compiler names or orders things beyond the state layout documented on
//! [`FrmsHand`], which the tests check against the compiled system.
//!
//! # The equations
//! With r = D/2, ω = θ̇_m, ξ = x/L, w = Σ φₖ(ξ) qₖ and the modal integrals of the clamped–free
//! eigenfunctions ∫₀¹ φⱼφₖ dξ = δⱼₖ, ∫₀¹ φⱼ″φₖ″ dξ = βₖ⁴ δⱼₖ, aₖ = ∫₀¹ φₖ dξ = 2σₖ/βₖ and the
//! tip values cₖ = φₖ(1) = 2(−1)^(k+1) (Blevins, *Formulas for Natural Frequency and Mode
//! Shape*, table 8-1), the kinetic energy is ½ [ω; q̇]ᵀ M [ω; q̇] with
//!
//! ```text
//! M_θθ = J_R + J_b + (m_s + ρAL + m_e) r²
//! M_θk = r (ρAL aₖ + m_e cₖ)
//! M_jk = ρAL δⱼₖ + m_e cⱼ cₖ          (dense: the tip mass couples every pair of modes)
//! ```
//!
//! and V = ½ Σ Kₖ qₖ², Kₖ = EI βₖ⁴ / L³; the beam's Kelvin–Voigt dissipation
//! ½ η ∫ EI (∂²ẇ/∂x²)² dx is ½ η Σ Kₖ q̇ₖ² (zero by default, as the reference). With the flux linkages
//! λₘ = L_s iₘ + M Σ_{l≠m} i_l + ψ_f cos(pθ − φₘ) (φ = 0, 2π/3, −2π/3) the Lagrange–Maxwell
//! equations are
//!
//! ```text
//! M_θθ ω̇ + Σ M_θk q̈ₖ + B ω + p ψ_f Σ iₘ sin(pθ − φₘ) + r μ m_s g tanh(r ω / v_s) = 0
//! M_θj ω̇ + ρAL q̈ⱼ + m_e cⱼ Σ cₖ q̈ₖ + η Kⱼ q̇ⱼ + Kⱼ qⱼ = 0
//! L_s i̇ₘ + M Σ_{l≠m} i̇_l + R iₘ − p ψ_f ω sin(pθ − φₘ) − U sin(2πft − 2πm/3) = 0
//! ```
//!
//! plus the supplied-work integral of the compiler's energy audit,
//! W′ + B ω² + η Σ Kₖ q̇ₖ² + R Σ iₘ² − Σ uₘ iₘ + r ω μ m_s g tanh(r ω / v_s) = 0. The sum Σ cₖ q̈ₖ is formed
//! once, so that a residual costs O(N); the iteration matrix has the dense N × N modal block.
//! That block is dense only through the tip mass, and the rest of the matrix only through the
//! rotor's row and column (and, with damping, the supplied work's row), so the model also
//! provides the split G = S + U Wᵀ with S sparse (a 2 × 2 block per mode and the motor's block)
//! and U, W of rank 3 (4 with damping), for the runtime's low-rank solver.

use std::f64::consts::PI;

use std::cell::RefCell;

use faer::{Mat, MatMut};
use runtime::{DaeModel, Jacobian, LowRank, LowRankJacobian, LowRankParts, ModelInfo, Pattern};

/// The parameters of the frms model, with the values of `docs/frms-model.md` as defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct FrmsParams {
    /// Beam length L \[m\].
    pub l: f64,
    /// Beam width b \[m\].
    pub b: f64,
    /// Beam thickness h \[m\].
    pub h: f64,
    /// Young's modulus E \[Pa\].
    pub e: f64,
    /// Beam density ρ \[kg/m³\].
    pub rho: f64,
    /// End mass m_e \[kg\].
    pub m_e: f64,
    /// Kelvin–Voigt damping time η \[s\] of the beam (0: undamped).
    pub eta: f64,
    /// Rotor inertia J_R \[kg·m²\].
    pub j_r: f64,
    /// Lead screw length L_b \[m\].
    pub l_b: f64,
    /// Lead screw diameter D \[m\].
    pub d: f64,
    /// Lead screw density ρ_b \[kg/m³\].
    pub rho_b: f64,
    /// Viscous damping B \[N·m·s/rad\].
    pub damping: f64,
    /// Gravity g \[m/s²\].
    pub g: f64,
    /// Base mass m_s \[kg\].
    pub m_s: f64,
    /// Rail friction coefficient μ.
    pub mu: f64,
    /// Friction regularisation speed v_s \[m/s\].
    pub v_s: f64,
    /// Pole pairs p.
    pub p: f64,
    /// Rotor flux linkage ψ_f \[Wb\].
    pub psi_f: f64,
    /// Phase resistance R \[Ω\].
    pub r: f64,
    /// Phase self-inductance L_s \[H\].
    pub l_s: f64,
    /// Mutual inductance M \[H\].
    pub m: f64,
    /// Supply amplitude at f_ref \[V\].
    pub u_ref: f64,
    /// Reference frequency f_ref \[Hz\].
    pub f_ref: f64,
    /// Exponent of the voltage law.
    pub alpha: f64,
    /// Supply frequency f \[Hz\].
    pub f: f64,
}

impl Default for FrmsParams {
    fn default() -> Self {
        Self {
            l: 0.400,
            b: 0.045,
            h: 0.003,
            e: 25.24e9,
            rho: 2030.0,
            m_e: 1.0,
            eta: 0.0,
            j_r: 0.005,
            l_b: 0.800,
            d: 0.010,
            rho_b: 7850.0,
            damping: 0.0005,
            g: 9.8,
            m_s: 2.0,
            mu: 0.1,
            v_s: 1e-3,
            p: 4.0,
            psi_f: 0.3,
            r: 3.201,
            l_s: 1.5455e-3,
            m: -0.6955e-3,
            u_ref: 133.91,
            f_ref: 50.0,
            alpha: 0.5,
            f: 50.0,
        }
    }
}

/// The `k`-th positive root of the clamped–free frequency equation cos β cosh β = −1, by
/// Newton's method on g(β) = cos β + sech β (same roots, bounded slope), started from the
/// asymptote (k − ½)π, which is within 0.3 of the root for k = 1 and exponentially close after.
pub fn cantilever_beta(k: usize) -> f64 {
    let mut beta = (k as f64 - 0.5) * PI;
    for _ in 0..50 {
        let sech = 1.0 / beta.cosh();
        let g = beta.cos() + sech;
        let slope = -beta.sin() - sech * beta.tanh();
        let step = g / slope;
        beta -= step;
        if step.abs() <= 1e-15 * beta {
            break;
        }
    }
    beta
}

/// σₖ = (cosh β + cos β)/(sinh β + sin β), written with ε = e^(−β) so that it does not overflow
/// for large β: σ = (1 + ε² + 2ε cos β)/(1 − ε² + 2ε sin β).
fn cantilever_sigma(beta: f64) -> f64 {
    let eps = (-beta).exp();
    (1.0 + eps * eps + 2.0 * eps * beta.cos()) / (1.0 - eps * eps + 2.0 * eps * beta.sin())
}

/// The physical frms model with `n` beam modes, hand-written.
///
/// State layout (the compiler's order, checked by the tests): `θ_m`, `q_1 … q_N`, `ω`,
/// `q̇_1 … q̇_N`, `i_u`, `i_v`, `i_w`, `W_supplied`; n_states = 2N + 6.
#[derive(Clone, Debug)]
pub struct FrmsHand {
    n: usize,
    params: FrmsParams,
    /// M_θθ.
    m_tt: f64,
    /// M_θk, k = 1..N.
    m_tk: Vec<f64>,
    /// ρAL, the diagonal of the beam's own modal mass.
    m_beam: f64,
    /// cₖ = φₖ(1).
    tip: Vec<f64>,
    /// Kₖ.
    stiffness: Vec<f64>,
    /// The supply amplitude U = U_ref (f/f_ref)^α.
    amplitude: f64,
    /// r μ m_s g, the friction torque's amplitude.
    friction: f64,
    /// Whether `sparsity` reports a pattern (so that the solver may choose the sparse LU).
    report_sparsity: bool,
    /// A dense n × n matrix that G or S is written into before its pattern's entries are
    /// gathered (the hand-written code writes densely; generated code writes the values in
    /// pattern order directly).
    scratch: RefCell<Mat<f64>>,
    /// The structural non-zeros of G.
    full_pattern: Pattern,
    /// The structural non-zeros of S in the split G = S + U Wᵀ.
    remainder_pattern: Pattern,
    /// The names of the states (those of the generated model).
    info: ModelInfo,
}

/// The electrical phase offsets φₘ of the magnetic coupling: u, v, w at 0, −2π/3 and +2π/3
/// relative to pθ (cos(pθ − 2π/3) for v, cos(pθ + 2π/3) for w).
const PHASE: [f64; 3] = [0.0, 2.0 * PI / 3.0, -2.0 * PI / 3.0];
/// The supply offsets 2πm/3 of u_m = U sin(2πft − 2πm/3).
const SUPPLY: [f64; 3] = [0.0, 2.0 * PI / 3.0, 4.0 * PI / 3.0];

impl FrmsHand {
    /// The model with `n_modes` beam modes and the given parameters.
    pub fn new(n_modes: usize, params: FrmsParams) -> Self {
        let p = &params;
        let rr = p.d / 2.0;
        let area = p.b * p.h;
        let inertia = p.b * p.h.powi(3) / 12.0;
        let j_b = PI * p.rho_b * p.d.powi(4) * p.l_b / 32.0;
        let m_beam = p.rho * area * p.l;
        let mut m_tk = Vec::with_capacity(n_modes);
        let mut tip = Vec::with_capacity(n_modes);
        let mut stiffness = Vec::with_capacity(n_modes);
        for k in 1..=n_modes {
            let beta = cantilever_beta(k);
            let a_k = 2.0 * cantilever_sigma(beta) / beta;
            let c_k = if k % 2 == 1 { 2.0 } else { -2.0 };
            m_tk.push(rr * (m_beam * a_k + p.m_e * c_k));
            tip.push(c_k);
            stiffness.push(p.e * inertia * beta.powi(4) / p.l.powi(3));
        }
        let dim = 2 * n_modes + 6;
        let mut model = Self {
            n: n_modes,
            m_tt: p.j_r + j_b + (p.m_s + m_beam + p.m_e) * rr * rr,
            m_tk,
            m_beam,
            tip,
            stiffness,
            amplitude: p.u_ref * (p.f / p.f_ref).powf(p.alpha),
            friction: rr * p.mu * p.m_s * p.g,
            params,
            report_sparsity: true,
            scratch: RefCell::new(Mat::zeros(dim, dim)),
            full_pattern: Pattern::dense(0),
            remainder_pattern: Pattern::dense(0),
            info: frms_info(n_modes),
        };
        model.full_pattern = Pattern::from_entries(dim, model.full_entries()).expect("in range");
        model.remainder_pattern =
            Pattern::from_entries(dim, model.remainder_entries()).expect("in range");
        model
    }

    /// The model with the parameters of `docs/frms-model.md`.
    pub fn with_modes(n_modes: usize) -> Self {
        Self::new(n_modes, FrmsParams::default())
    }

    /// Whether to report the sparsity pattern (default true); `false` forces the dense LU.
    pub fn set_report_sparsity(&mut self, report: bool) {
        self.report_sparsity = report;
    }

    /// The number of beam modes N.
    pub fn n_modes(&self) -> usize {
        self.n
    }

    /// The parameters.
    pub fn params(&self) -> &FrmsParams {
        &self.params
    }

    /// The natural frequency \[Hz\] of the highest beam mode on its own, sqrt(K_N / ρAL)/2π
    /// (without the tip mass and the coupling to θ, which change the high modes little): the
    /// time scale the integrator has to resolve or damp.
    pub fn highest_mode_hz(&self) -> f64 {
        self.stiffness
            .last()
            .map_or(0.0, |k| (k / self.m_beam).sqrt() / (2.0 * PI))
    }

    /// The synchronous speed 60 f / p \[r/min\].
    pub fn synchronous_rpm(&self) -> f64 {
        60.0 * self.params.f / self.params.p
    }

    /// Index of ω.
    fn omega(&self) -> usize {
        self.n + 1
    }

    /// Index of i_u.
    fn current(&self) -> usize {
        2 * self.n + 2
    }

    /// Index of the supplied work.
    fn work(&self) -> usize {
        2 * self.n + 5
    }

    /// The supply voltages u_m(t).
    fn supply(&self, t: f64) -> [f64; 3] {
        let phase = 2.0 * PI * self.params.f * t;
        SUPPLY.map(|s| self.amplitude * (phase - s).sin())
    }

    /// The index of ω in the state vector.
    pub fn omega_index(&self) -> usize {
        self.omega()
    }
}

/// The description of the hand-written model with `n` modes: the generated model's state
/// names, no parameters (they are fixed at construction), no outputs.
fn frms_info(n: usize) -> ModelInfo {
    let mut names = vec!["theta_m".to_owned()];
    names.extend((1..=n).map(|k| format!("w_{k}")));
    names.push("der(theta_m)".to_owned());
    names.extend((1..=n).map(|k| format!("der(w_{k})")));
    names.extend(["der(e_u)", "der(e_v)", "der(e_w)", "W_supplied"].map(|s| s.to_owned()));
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    ModelInfo::new(format!("frms_hand_m{n}"), 2 * n + 6).with_state_names(&names)
}

impl DaeModel for FrmsHand {
    fn info(&self) -> &ModelInfo {
        &self.info
    }

    /// At rest with no current, and the exact consistent rates: no torque and no force act, so
    /// every mechanical rate is zero, and the currents' rates solve the inductance system
    /// (L_s − M) i̇ₘ + M Σ i̇ = uₘ(t₀), i.e. Σ i̇ = Σ u/(L_s + 2M), i̇ₘ = (uₘ − M Σ i̇)/(L_s − M).
    fn initial_state(&self, t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        y0.fill(0.0);
        yp0.fill(0.0);
        let p = &self.params;
        let u = self.supply(t0);
        let total = (u[0] + u[1] + u[2]) / (p.l_s + 2.0 * p.m);
        for m in 0..3 {
            yp0[self.current() + m] = (u[m] - p.m * total) / (p.l_s - p.m);
        }
    }

    fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        let n = self.n;
        let p = &self.params;
        let (om, cur, work) = (self.omega(), self.current(), self.work());
        let theta = y[0];
        let omega = y[om];
        let rr = p.d / 2.0;
        // Kinematic rows.
        out[0] = yp[0] - omega;
        for k in 1..=n {
            out[k] = yp[k] - y[om + k];
        }
        // Σ cₖ q̈ₖ and Σ M_θk q̈ₖ, shared by every modal row and the θ row.
        let mut tip_accel = 0.0;
        let mut coupling = 0.0;
        for k in 0..n {
            let qdd = yp[om + 1 + k];
            tip_accel += self.tip[k] * qdd;
            coupling += self.m_tk[k] * qdd;
        }
        let pth = p.p * theta;
        let sines = PHASE.map(|ph| (pth - ph).sin());
        let currents = [y[cur], y[cur + 1], y[cur + 2]];
        let torque_sum: f64 = (0..3).map(|m| currents[m] * sines[m]).sum();
        let friction = self.friction * (rr * omega / p.v_s).tanh();
        out[om] = self.m_tt * yp[om]
            + coupling
            + p.damping * omega
            + p.p * p.psi_f * torque_sum
            + friction;
        let mut beam_dissipation = 0.0;
        for j in 0..n {
            let qd = y[om + 1 + j];
            out[om + 1 + j] = self.m_tk[j] * yp[om]
                + self.m_beam * yp[om + 1 + j]
                + p.m_e * self.tip[j] * tip_accel
                + p.eta * self.stiffness[j] * qd
                + self.stiffness[j] * y[1 + j];
            beam_dissipation += p.eta * self.stiffness[j] * qd * qd;
        }
        let u = self.supply(t);
        let rate_sum = yp[cur] + yp[cur + 1] + yp[cur + 2];
        let mut power = 0.0;
        for m in 0..3 {
            out[cur + m] = (p.l_s - p.m) * yp[cur + m] + p.m * rate_sum + p.r * currents[m]
                - p.p * p.psi_f * omega * sines[m]
                - u[m];
            power += p.r * currents[m] * currents[m] - u[m] * currents[m];
        }
        out[work] =
            yp[work] + p.damping * omega * omega + beam_dissipation + power + omega * friction;
    }

    fn jacobian(&self) -> Option<&dyn Jacobian> {
        Some(self)
    }
}

impl Jacobian for FrmsHand {
    fn pattern(&self) -> Pattern {
        if !self.report_sparsity {
            return Pattern::dense(self.info.n_states());
        }
        self.full_pattern.clone()
    }

    fn values(&self, t: f64, y: &[f64], _yp: &[f64], c_j: f64, values: &mut [f64]) {
        let dim = self.info.n_states();
        if !self.report_sparsity {
            self.write_jacobian(
                t,
                y,
                c_j,
                MatMut::from_column_major_slice_mut(values, dim, dim),
                false,
            );
            return;
        }
        let mut scratch = self.scratch.borrow_mut();
        self.write_jacobian(t, y, c_j, scratch.as_mut(), false);
        gather(&scratch, &self.full_pattern, values);
    }

    fn low_rank(&self) -> Option<&dyn LowRankJacobian> {
        Some(self)
    }
}

impl LowRankJacobian for FrmsHand {
    fn split(&self) -> LowRank {
        LowRank {
            pattern: self.remainder_pattern.clone(),
            rank: self.low_rank_rank(),
        }
    }

    /// S as `FrmsHand::write_jacobian` writes it without the couplings; U and W as listed
    /// on `FrmsHand::low_rank_rank`.
    fn split_values(&self, t: f64, y: &[f64], _yp: &[f64], c_j: f64, parts: LowRankParts<'_>) {
        let LowRankParts { s, mut u, mut w } = parts;
        {
            let mut scratch = self.scratch.borrow_mut();
            self.write_jacobian(t, y, c_j, scratch.as_mut(), true);
            gather(&scratch, &self.remainder_pattern, s);
        }
        let n = self.n;
        let (om, work) = (self.omega(), self.work());
        for k in 0..u.ncols() {
            for i in 0..u.nrows() {
                u[(i, k)] = 0.0;
                w[(i, k)] = 0.0;
            }
        }
        // The rotor row, e_ω (c_j M_θk)ᵀ; the rotor column, (c_j M_θk) e_ωᵀ; the tip mass,
        // (c_j m_e cⱼ) cₖ: the same products as the dense Jacobian's, so that S + U Wᵀ is G
        // to the last bit in these entries.
        u[(om, 0)] = 1.0;
        w[(om, 1)] = 1.0;
        for k in 0..n {
            let qd = om + 1 + k;
            w[(qd, 0)] = c_j * self.m_tk[k];
            u[(qd, 1)] = c_j * self.m_tk[k];
            u[(qd, 2)] = c_j * self.params.m_e * self.tip[k];
            w[(qd, 2)] = self.tip[k];
        }
        // The beam's dissipation in the supplied-work row, e_W (2 η Kₖ q̇ₖ)ᵀ.
        if self.low_rank_rank() == 4 {
            u[(work, 3)] = 1.0;
            for k in 0..n {
                w[(om + 1 + k, 3)] = 2.0 * self.params.eta * self.stiffness[k] * y[om + 1 + k];
            }
        }
    }
}

/// The entries of `pattern` from the dense `matrix`, in the pattern's order.
fn gather(matrix: &Mat<f64>, pattern: &Pattern, values: &mut [f64]) {
    for ((row, col), v) in pattern.entries().zip(values.iter_mut()) {
        *v = matrix[(row, col)];
    }
}

impl FrmsHand {
    /// The structural non-zeros of G.
    fn full_entries(&self) -> Vec<(usize, usize)> {
        let n = self.n;
        let (om, cur, work) = (self.omega(), self.current(), self.work());
        let mut entries = Vec::new();
        for k in 0..=n {
            entries.push((k, k));
            entries.push((k, om + k));
        }
        entries.push((om, 0));
        for col in om..cur + 3 {
            entries.push((om, col));
        }
        for j in 0..n {
            let row = om + 1 + j;
            entries.push((row, 1 + j));
            for col in om..=om + n {
                entries.push((row, col));
            }
        }
        for m in 0..3 {
            let row = cur + m;
            entries.push((row, 0));
            entries.push((row, om));
            for l in 0..3 {
                entries.push((row, cur + l));
            }
        }
        entries.push((work, work));
        for col in om..=om + n {
            entries.push((work, col));
        }
        for m in 0..3 {
            entries.push((work, cur + m));
        }
        entries
    }

    /// The rank r of the split G = S + U Wᵀ ([`DaeModel::low_rank`]): the rotor row
    /// (ω's equation reaches every q̇ₖ through c_j M_θk), the rotor column (every modal
    /// equation reaches ω̇ the same way) and the tip mass's c_j m_e c cᵀ, and with beam damping
    /// the supplied-work row, which reaches every q̇ₖ through 2 η Kₖ q̇ₖ. What remains in S is
    /// one 2 × 2 block (qₖ, q̇ₖ) per mode, the motor's (θ, ω, i_u, i_v, i_w) block and the
    /// supplied work's row into the motor.
    fn low_rank_rank(&self) -> usize {
        if self.params.eta != 0.0 { 4 } else { 3 }
    }

    /// The structural non-zeros of S, the iteration matrix without the rank-r couplings (see
    /// [`FrmsHand::low_rank_rank`]).
    fn remainder_entries(&self) -> Vec<(usize, usize)> {
        let n = self.n;
        let (om, cur, work) = (self.omega(), self.current(), self.work());
        let mut entries = Vec::new();
        for k in 0..=n {
            entries.push((k, k));
            entries.push((k, om + k));
        }
        entries.push((om, 0));
        entries.push((om, om));
        for m in 0..3 {
            entries.push((om, cur + m));
        }
        for j in 0..n {
            let row = om + 1 + j;
            entries.push((row, 1 + j));
            entries.push((row, row));
        }
        for m in 0..3 {
            let row = cur + m;
            entries.push((row, 0));
            entries.push((row, om));
            for l in 0..3 {
                entries.push((row, cur + l));
            }
        }
        entries.push((work, work));
        entries.push((work, om));
        for m in 0..3 {
            entries.push((work, cur + m));
        }
        entries
    }

    /// Writes G (`remainder` false) or S = G − U Wᵀ (`remainder` true: the rotor row's and
    /// column's modal entries, the tip mass's and the beam dissipation's work entries left
    /// at zero) into `jac`.
    fn write_jacobian(
        &self,
        t: f64,
        y: &[f64],
        c_j: f64,
        mut jac: MatMut<'_, f64>,
        remainder: bool,
    ) {
        let n = self.n;
        let p = &self.params;
        let (om, cur, work) = (self.omega(), self.current(), self.work());
        let dim = self.info.n_states();
        for col in 0..dim {
            for row in 0..dim {
                jac[(row, col)] = 0.0;
            }
        }
        let theta = y[0];
        let omega = y[om];
        let rr = p.d / 2.0;
        for k in 0..=n {
            jac[(k, k)] = c_j;
            jac[(k, om + k)] = -1.0;
        }
        let pth = p.p * theta;
        let sines = PHASE.map(|ph| (pth - ph).sin());
        let cosines = PHASE.map(|ph| (pth - ph).cos());
        let currents = [y[cur], y[cur + 1], y[cur + 2]];
        let x = rr * omega / p.v_s;
        let tanh = x.tanh();
        let sech2 = 1.0 - tanh * tanh;
        let kp = p.p * p.psi_f;
        // The θ row.
        jac[(om, 0)] = kp * p.p * (0..3).map(|m| currents[m] * cosines[m]).sum::<f64>();
        jac[(om, om)] = c_j * self.m_tt + p.damping + self.friction * sech2 * rr / p.v_s;
        if !remainder {
            for k in 0..n {
                jac[(om, om + 1 + k)] = c_j * self.m_tk[k];
            }
        }
        for m in 0..3 {
            jac[(om, cur + m)] = kp * sines[m];
        }
        // The modal rows.
        for j in 0..n {
            let row = om + 1 + j;
            jac[(row, 1 + j)] = self.stiffness[j];
            if !remainder {
                jac[(row, om)] = c_j * self.m_tk[j];
                let scale = c_j * p.m_e * self.tip[j];
                for k in 0..n {
                    jac[(row, om + 1 + k)] = scale * self.tip[k];
                }
            }
            jac[(row, row)] += c_j * self.m_beam + p.eta * self.stiffness[j];
        }
        // The voltage rows.
        for m in 0..3 {
            let row = cur + m;
            jac[(row, 0)] = -kp * p.p * omega * cosines[m];
            jac[(row, om)] = -kp * sines[m];
            for l in 0..3 {
                jac[(row, cur + l)] = c_j * p.m;
            }
            jac[(row, row)] = c_j * p.l_s + p.r;
        }
        // The supplied work.
        let u = self.supply(t);
        jac[(work, work)] = c_j;
        jac[(work, om)] = 2.0 * p.damping * omega + self.friction * (tanh + x * sech2);
        for m in 0..3 {
            jac[(work, cur + m)] = 2.0 * p.r * currents[m] - u[m];
        }
        if !remainder {
            for j in 0..n {
                jac[(work, om + 1 + j)] = 2.0 * p.eta * self.stiffness[j] * y[om + 1 + j];
            }
        }
    }
}
