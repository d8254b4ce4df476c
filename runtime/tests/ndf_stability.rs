//! The stability of the two formulas at constant and at changing steps, measured on the
//! solver's own coefficient code through the analysis hook `runtime::probe::FormulaProbe`
//! (docs/ndf.md derives what is measured and reports the numbers; `--ignored --nocapture`
//! prints the full tables).
//!
//! One accepted step of order k maps the history φ₀ … φ_k (φ_j the modified divided
//! differences, φ₀ = y_n) linearly to the next one for y′ = λ y; starting from φ = unit
//! vectors, one step of the probe gives that propagation matrix M column by column. For
//! y′ = 0 the constant history is kept (M e₀ = e₀), so the growth of the other components is
//! that of the block M̃ = M[1.., 1..]; products of M̃ over a step-ratio sequence bounded means
//! zero-stable for that sequence. The spectral radius of the product over one period of a
//! periodic ratio sequence is the growth per period of every sequence that repeats it, so the
//! largest such radius over all short words is a lower bound on the joint spectral radius (and
//! one above 1 is a proof of instability for that ratio set).

use runtime::Formula;
use runtime::probe::FormulaProbe;

/// φ₀ … φ₅.
const D: usize = 6;

#[derive(Clone, Copy, Debug, PartialEq)]
struct C(f64, f64);

impl C {
    const ZERO: C = C(0.0, 0.0);
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
    fn sub(self, o: C) -> C {
        C(self.0 - o.0, self.1 - o.1)
    }
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: C) -> C {
        let d = o.0 * o.0 + o.1 * o.1;
        C(
            (self.0 * o.0 + self.1 * o.1) / d,
            (self.1 * o.0 - self.0 * o.1) / d,
        )
    }
    fn abs(self) -> f64 {
        self.0.hypot(self.1)
    }
}

type Mat = [[C; D]; D];

fn identity() -> Mat {
    let mut m = [[C::ZERO; D]; D];
    for (i, row) in m.iter_mut().enumerate() {
        row[i] = C(1.0, 0.0);
    }
    m
}

fn matmul(a: &Mat, b: &Mat, dim: usize) -> Mat {
    let mut m = [[C::ZERO; D]; D];
    for i in 0..dim {
        for j in 0..dim {
            let mut s = C::ZERO;
            for l in 0..dim {
                s = s.add(a[i][l].mul(b[l][j]));
            }
            m[i][j] = s;
        }
    }
    m
}

fn norm(a: &Mat, dim: usize) -> f64 {
    (0..dim)
        .map(|i| (0..dim).map(|j| a[i][j].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// The spectral radius of the leading `dim` × `dim` block by repeated squaring:
/// ‖P^(2^s)‖^(1/2^s), with the norm kept at one.
fn spectral_radius(p: &Mat, dim: usize) -> f64 {
    let mut q = *p;
    let mut log = 0.0;
    let mut power = 1.0;
    for _ in 0..48 {
        let nrm = norm(&q, dim);
        if nrm == 0.0 {
            return 0.0;
        }
        for row in q.iter_mut().take(dim) {
            for x in row.iter_mut().take(dim) {
                *x = C(x.0 / nrm, x.1 / nrm);
            }
        }
        log += nrm.ln() / power;
        q = matmul(&q, &q, dim);
        power *= 2.0;
    }
    (log + norm(&q, dim).ln() / power).exp()
}

/// The test equation of a step.
#[derive(Clone, Copy)]
enum Equation {
    /// y′ = 0 (zero-stability).
    Zero,
    /// y′ = λ y.
    Linear(C),
    /// The stiff limit λ → −∞: y_{n+1} = 0.
    Infinite,
}

/// The probe's history: D columns, each a complex number in two real components.
struct Run {
    probe: FormulaProbe,
    h: f64,
    order: usize,
}

impl Run {
    /// Started at order 1 and raised to `order` at constant steps h = 1 (y ≡ 0).
    fn new(formula: Formula, order: usize) -> Self {
        let mut run = Self {
            probe: FormulaProbe::new(formula, 2 * D, 1.0),
            h: 1.0,
            order: 1,
        };
        for k in 1..=order {
            run.order = k;
            run.advance(1.0, Equation::Zero);
        }
        run
    }

    /// One step at the current order of h ← ω h, returning its propagation matrix M (the
    /// columns beyond the order, which the step does not read, zeroed).
    fn advance(&mut self, ratio: f64, eq: Equation) -> Mat {
        for j in 0..D {
            let mut v = [0.0; 2 * D];
            v[2 * j] = 1.0;
            self.probe.set_phi(j, &v);
        }
        self.h *= ratio;
        self.probe.step(self.order, self.h, |y0, yp0, cj, e| {
            for c in 0..D {
                let (y, yp) = (C(y0[2 * c], y0[2 * c + 1]), C(yp0[2 * c], yp0[2 * c + 1]));
                let ec = match eq {
                    Equation::Zero => C(-yp.0 / cj, -yp.1 / cj),
                    Equation::Infinite => C(-y.0, -y.1),
                    // λ (y⁽⁰⁾ + e) = y′⁽⁰⁾ + c_j e.
                    Equation::Linear(l) => yp.sub(l.mul(y)).div(l.sub(C(cj, 0.0))),
                };
                e[2 * c] = ec.0;
                e[2 * c + 1] = ec.1;
            }
        });
        let mut m = [[C::ZERO; D]; D];
        for (r, row) in m.iter_mut().enumerate() {
            let phi = self.probe.phi(r);
            for (c, x) in row.iter_mut().enumerate().take(self.order + 1) {
                *x = C(phi[2 * c], phi[2 * c + 1]);
            }
        }
        m
    }
}

/// The block of M that the test equation's growth lives in: φ₁ … φ_k for y′ = 0 (the
/// constants are kept exactly), φ₀ … φ_k otherwise; returned as (offset, dim).
fn block(eq: Equation, order: usize) -> (usize, usize) {
    match eq {
        Equation::Zero => (1, order),
        _ => (0, order + 1),
    }
}

fn sub_block(m: &Mat, offset: usize, dim: usize) -> Mat {
    let mut s = [[C::ZERO; D]; D];
    for i in 0..dim {
        for j in 0..dim {
            s[i][j] = m[i + offset][j + offset];
        }
    }
    s
}

/// The growth per period, ρ(M̃_p ⋯ M̃_1)^(1/p), of the periodic ratio sequence `word` at fixed
/// order (after enough periods that the coefficients are the periodic ones).
fn periodic_radius(formula: Formula, order: usize, word: &[f64], eq: Equation) -> f64 {
    let mut run = Run::new(formula, order);
    let periods = (order + 2).div_ceil(word.len());
    for _ in 0..periods {
        for &w in word {
            run.advance(w, Equation::Zero);
        }
    }
    let (offset, dim) = block(eq, order);
    let mut product = identity();
    for &w in word {
        let m = sub_block(&run.advance(w, eq), offset, dim);
        product = matmul(&m, &product, dim);
    }
    spectral_radius(&product, dim).powf(1.0 / word.len() as f64)
}

/// The largest growth per step over every word of length 1 … `max_len` over `alphabet`, with
/// the word that attains it.
fn worst_word(
    formula: Formula,
    order: usize,
    alphabet: &[f64],
    max_len: usize,
    eq: Equation,
) -> (f64, Vec<f64>) {
    let mut worst = (0.0, Vec::new());
    for len in 1..=max_len {
        let count = alphabet.len().pow(len as u32);
        for mut index in 0..count {
            let mut word = Vec::with_capacity(len);
            for _ in 0..len {
                word.push(alphabet[index % alphabet.len()]);
                index /= alphabet.len();
            }
            let rho = periodic_radius(formula, order, &word, eq);
            if rho > worst.0 {
                worst = (rho, word);
            }
        }
    }
    worst
}

/// The constant-step formula in values, h y′_{n+1} = Σ_{j=0}^{k+1} a_j y_{n+1−j}, read from
/// the probe's predictor and c_j at constant steps (there φ_j = ∇ʲ y_n).
fn constant_step_coefficients(formula: Formula, order: usize) -> Vec<f64> {
    let mut run = Run::new(formula, order);
    for _ in 0..order + 2 {
        run.advance(1.0, Equation::Zero);
    }
    for j in 0..D {
        let mut v = [0.0; 2 * D];
        v[2 * j] = 1.0;
        run.probe.set_phi(j, &v);
    }
    let mut recorded = (vec![0.0; D], vec![0.0; D], 0.0);
    run.probe.step(order, 1.0, |y0, yp0, cj, e| {
        for c in 0..D {
            recorded.0[c] = y0[2 * c];
            recorded.1[c] = yp0[2 * c];
        }
        recorded.2 = cj;
        e.fill(0.0);
    });
    let (a, b, cj) = recorded;
    // h y′ = h y′⁽⁰⁾ + h c_j (y_{n+1} − y⁽⁰⁾) with y⁽⁰⁾ = Σ a_j φ_j, y′⁽⁰⁾ = Σ b_j φ_j.
    let mut coefficients = vec![0.0; order + 2];
    coefficients[0] = cj;
    for j in 0..=order {
        let w = b[j] - cj * a[j];
        for i in 0..=j {
            coefficients[i + 1] += w * binomial(j, i) * if i % 2 == 0 { 1.0 } else { -1.0 };
        }
    }
    coefficients
}

fn binomial(n: usize, k: usize) -> f64 {
    if k > n {
        return 0.0;
    }
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// Klopfenstein's NDF as Shampine & Reichelt write it: Σ_{m=1}^{k} ∇^m y_{n+1} / m −
/// κ γ_k ∇^{k+1} y_{n+1} = h f_{n+1}, in the coefficients of y_{n+1−j}.
fn published_coefficients(order: usize, kappa: f64) -> Vec<f64> {
    let gamma: f64 = (1..=order).map(|j| 1.0 / j as f64).sum();
    (0..=order + 1)
        .map(|j| {
            let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
            let bdf: f64 = (1..=order).map(|m| binomial(m, j) / m as f64).sum();
            sign * (bdf - kappa * gamma * binomial(order + 1, j))
        })
        .collect()
}

/// The A(α) angle in degrees from the boundary locus z(θ) = Σ a_j e^{−ijθ} (at most 90).
fn alpha_angle(coefficients: &[f64]) -> f64 {
    let mut alpha = 90.0_f64;
    for s in 1..=20_000 {
        let theta = std::f64::consts::PI * s as f64 / 20_000.0;
        let z = coefficients
            .iter()
            .enumerate()
            .fold(C::ZERO, |acc, (j, &a)| {
                let phase = -(j as f64) * theta;
                acc.add(C(a * phase.cos(), a * phase.sin()))
            });
        if z.0 < 0.0 {
            alpha = alpha.min(z.1.abs().atan2(-z.0).to_degrees());
        }
    }
    alpha
}

const KAPPA: [f64; 5] = [-0.1850, -1.0 / 9.0, -0.0823, -0.0415, 0.0];
const FORMULAS: [Formula; 2] = [Formula::Ndf, Formula::Bdf];

#[test]
fn constant_step_coefficients_are_klopfenstein_shampines_ndf_and_the_bdf() {
    for order in 1..=5 {
        for (formula, kappa) in [(Formula::Ndf, KAPPA[order - 1]), (Formula::Bdf, 0.0)] {
            let ours = constant_step_coefficients(formula, order);
            let published = published_coefficients(order, kappa);
            for (a, b) in ours.iter().zip(&published) {
                assert!(
                    (a - b).abs() < 1e-12,
                    "{formula:?} order {order}: {ours:?} against {published:?}"
                );
            }
            // The error constant's ratio to BDF's: C = −(κ γ_k + 1/(k + 1)).
            let gamma: f64 = (1..=order).map(|j| 1.0 / j as f64).sum();
            let probe = FormulaProbe::new(formula, 1, 1.0);
            let scale = (kappa * gamma + 1.0 / (order + 1) as f64) * (order + 1) as f64;
            assert!((probe.error_scale(order) - scale).abs() < 1e-14);
        }
    }
}

#[test]
fn a_alpha_angles_match_the_published_values_to_one_degree() {
    // Shampine & Reichelt 1997, Table 1 (the values are rounded down; NDF2's κ = −1/9 is the
    // end of A-stability, its locus touches the imaginary axis).
    let published = [
        (Formula::Ndf, [90.0, 90.0, 80.0, 66.0, 51.0]),
        (Formula::Bdf, [90.0, 90.0, 86.0, 73.0, 51.0]),
    ];
    for (formula, angles) in published {
        for order in 1..=5 {
            let alpha = alpha_angle(&constant_step_coefficients(formula, order));
            let expected = angles[order - 1];
            assert!(
                (-1e-3..1.0).contains(&(alpha - expected)),
                "{formula:?} order {order}: A({alpha:.2}°), published {expected}°"
            );
        }
    }
}

/// The step ratios the controller takes after an accepted step (`step.rs`: ×2, kept, or
/// [1/2, 0.9]) with their ends, and 1/4, which an error-test or Newton failure adds.
const CONTROLLER: [f64; 5] = [2.0, 1.0, 0.9, 0.5, 0.25];

/// The largest b in [1, 3] for which no word of length ≤ `max_len` over {b, 1, 1/2, 1/4}
/// grows for y′ = 0 (bisection to 0.01).
fn ratio_bound(formula: Formula, order: usize, max_len: usize) -> f64 {
    let grows = |b: f64| {
        worst_word(
            formula,
            order,
            &[b, 1.0, 0.5, 0.25],
            max_len,
            Equation::Zero,
        )
        .0 > 1.0 + 1e-9
    };
    let (mut lo, mut hi) = (1.0, 3.0);
    if !grows(hi) {
        return hi;
    }
    while hi - lo > 0.01 {
        let mid = 0.5 * (lo + hi);
        if grows(mid) { hi = mid } else { lo = mid }
    }
    lo
}

/// The largest angle θ (degrees, to 0.1°) such that the periodic ratio sequence `word` (whose
/// ratios multiply to 1) does not grow for any λ h₀ = r e^{i(π − θ)}, r ∈ [10⁻², 10³].
fn alpha_at_changing_steps(formula: Formula, order: usize, word: &[f64]) -> f64 {
    let stable = |theta: f64| {
        (0..=60).all(|i| {
            let r = 10f64.powf(-2.0 + 5.0 * i as f64 / 60.0);
            let phase = std::f64::consts::PI - theta.to_radians();
            let z = C(r * phase.cos(), r * phase.sin());
            periodic_radius(formula, order, word, Equation::Linear(z)) <= 1.0 + 1e-9
        })
    };
    let (mut lo, mut hi) = (0.0, 90.0);
    while hi - lo > 0.05 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) { lo = mid } else { hi = mid }
    }
    lo
}

#[test]
#[ignore = "the analysis's tables (docs/ndf.md): run with --ignored --nocapture"]
fn print_stability_tables() {
    println!("constant ratio ω: growth ρ(M̃(ω)) for y′ = 0");
    let ratios = [0.25, 0.5, 0.9, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0];
    for formula in FORMULAS {
        for order in 1..=5 {
            let row: Vec<String> = ratios
                .iter()
                .map(|&w| {
                    format!(
                        "{:.4}",
                        periodic_radius(formula, order, &[w], Equation::Zero)
                    )
                })
                .collect();
            println!("{formula:?} k={order}: {}", row.join(" "));
        }
    }
    println!("controller's ratios {CONTROLLER:?}, words of length ≤ 6: worst growth per step");
    for eq in [Equation::Zero, Equation::Infinite] {
        for formula in FORMULAS {
            for order in 1..=5 {
                let (rho, word) = worst_word(formula, order, &CONTROLLER, 6, eq);
                let kind = if matches!(eq, Equation::Zero) {
                    "y'=0"
                } else {
                    "stiff"
                };
                println!("{kind} {formula:?} k={order}: {rho:.4} at {word:?}");
            }
        }
    }
    println!("A(α) at constant steps from the implementation's coefficients");
    for formula in FORMULAS {
        let row: Vec<String> = (1..=5)
            .map(|k| {
                format!(
                    "{:.2}",
                    alpha_angle(&constant_step_coefficients(formula, k))
                )
            })
            .collect();
        println!("{formula:?}: {}", row.join(" "));
    }
    println!(
        "A(α) at changing steps: the largest θ with no growth for λ h₀ = r e^(i(π − θ)), r in [1e-2, 1e3], per periodic word"
    );
    for word in [
        vec![1.0],
        vec![1.25, 0.8],
        vec![1.5, 1.0 / 1.5],
        vec![2.0, 0.5],
        vec![2.0, 1.0, 0.5, 1.0],
    ] {
        for formula in FORMULAS {
            let row: Vec<String> = (3..=5)
                .map(|k| format!("{:.1}", alpha_at_changing_steps(formula, k, &word)))
                .collect();
            println!("{word:?} {formula:?} k=3..5: {}", row.join(" "));
        }
    }
    println!("largest b with no growing word (length ≤ 5) over {{b, 1, 1/2, 1/4}}, y′ = 0");
    for formula in FORMULAS {
        let row: Vec<String> = (1..=5)
            .map(|k| format!("{:.2}", ratio_bound(formula, k, 5)))
            .collect();
        println!("{formula:?}: {}", row.join(" "));
    }
}

/// A damped stiff oscillator driven slowly: u′ = −a u + w v + cos t, v′ = −w u − a v, u(0) =
/// v(0) = 0; its fast eigenvalues −a ± i w lie at atan(w/a) from the negative real axis.
struct Oscillator {
    info: runtime::ModelInfo,
    a: f64,
    w: f64,
}

impl runtime::DaeModel for Oscillator {
    fn info(&self) -> &runtime::ModelInfo {
        &self.info
    }
    fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        y0.fill(0.0);
        yp0.copy_from_slice(&[1.0, 0.0]);
    }
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        out[0] = yp[0] - (-self.a * y[0] + self.w * y[1] + t.cos());
        out[1] = yp[1] - (-self.w * y[0] - self.a * y[1]);
    }
}

impl Oscillator {
    /// The exact solution at t: the forced response Re(X e^{it}), X = (i − A)⁻¹ e₁, plus the
    /// free one e^{−at} R(wt)(−Re X).
    fn exact(&self, t: f64) -> [f64; 2] {
        let (a, w) = (self.a, self.w);
        let det = C(a, 1.0).mul(C(a, 1.0)).add(C(w * w, 0.0));
        let (x0, x1) = (C(a, 1.0).div(det), C(-w, 0.0).div(det));
        let e = C(t.cos(), t.sin());
        let forced = [x0.mul(e).0, x1.mul(e).0];
        let (c, s, d) = ((w * t).cos(), (w * t).sin(), (-a * t).exp());
        let free = [d * (-c * x0.0 - s * x1.0), d * (s * x0.0 - c * x1.0)];
        [forced[0] + free[0], forced[1] + free[1]]
    }

    /// The problem with its eigenvalues at `angle` degrees from the negative real axis.
    fn problem(angle: f64) -> test_support::Problem {
        let w = 1000.0;
        let model = Oscillator {
            info: runtime::ModelInfo::new("oscillator", 2),
            a: w / angle.to_radians().tan(),
            w,
        };
        let t_end = 10.0;
        let reference = model.exact(t_end).to_vec();
        test_support::Problem {
            name: if angle < 70.0 { "osc63" } else { "osc84" },
            model: Box::new(model),
            t_end,
            scale: vec![1e-3, 1e-3],
            reference,
            ida: None,
        }
    }
}

/// What one run did: its accepted (h, order) sequence, error and counts.
struct Trace {
    steps: Vec<(f64, usize)>,
    error: f64,
    error_test_fails: usize,
}

fn trace(problem: &test_support::Problem, config: &runtime::BdfConfig) -> Trace {
    let mut solver = runtime::Solver::new(problem.model.as_ref(), 0.0, config).expect("start");
    let mut steps = Vec::new();
    while solver.t_internal() < problem.t_end {
        solver.step(problem.t_end).expect("step");
        let stats = solver.statistics();
        steps.push((stats.last_step, stats.last_order));
    }
    let n = problem.reference.len();
    let (mut y, mut yp) = (vec![0.0; n], vec![0.0; n]);
    solver
        .interpolate(problem.t_end, &mut y, &mut yp)
        .expect("interpolate");
    Trace {
        steps,
        error: test_support::mixed_error(&y, &problem.reference, &problem.scale),
        error_test_fails: solver.statistics().error_test_fails,
    }
}

/// The solve of a small dense system by elimination with partial pivoting (the inverse of
/// `value_map`).
fn invert(a: &Mat, dim: usize) -> Mat {
    let mut m = *a;
    let mut inv = identity();
    for col in 0..dim {
        let pivot = (col..dim)
            .max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))
            .expect("rows");
        m.swap(col, pivot);
        inv.swap(col, pivot);
        let p = m[col][col];
        for j in 0..dim {
            m[col][j] = m[col][j].div(p);
            inv[col][j] = inv[col][j].div(p);
        }
        for i in 0..dim {
            if i != col {
                let f = m[i][col];
                for j in 0..dim {
                    m[i][j] = m[i][j].sub(f.mul(m[col][j]));
                    inv[i][j] = inv[i][j].sub(f.mul(inv[col][j]));
                }
            }
        }
    }
    inv
}

/// T_n: the history's φ₁ … φ_k (φ₀ = 0) to the values y_{n−i} − y_n, i = 1 … k, through the
/// solver's own interpolant, with `times[i]` = t_n − t_{n−i}.
fn value_map(run: &mut Run, order: usize, back: &[f64]) -> Mat {
    for j in 0..D {
        let mut v = [0.0; 2 * D];
        v[2 * j] = 1.0;
        run.probe.set_phi(j, &v);
    }
    let mut t = [[C::ZERO; D]; D];
    let mut y = [0.0; 2 * D];
    for i in 1..=order {
        run.probe.interpolate(-back[i], &mut y);
        for j in 1..=order {
            t[i - 1][j - 1] = C(y[2 * j], 0.0);
        }
    }
    t
}

/// The largest amplification of a perturbation of the solution values for y′ = 0 (the
/// constants removed: max_i |y_{n−i} − y_n| at both ends) over the windows of at most 100
/// steps of an accepted (h, order) sequence that start and end at one order, with `formula`'s
/// coefficients: ‖T_m M̃_m ⋯ M̃_{l+1} T_l⁻¹‖.
fn trace_growth(formula: Formula, steps: &[(f64, usize)]) -> f64 {
    let mut run = Run {
        probe: FormulaProbe::new(formula, 2 * D, steps[0].0),
        h: steps[0].0,
        order: 1,
    };
    let (mut matrices, mut maps) = (Vec::new(), Vec::new());
    for (n, &(h, order)) in steps.iter().enumerate() {
        run.order = order;
        let ratio = h / run.h;
        matrices.push(sub_block(&run.advance(ratio, Equation::Zero), 1, D - 1));
        // t_n − t_{n−i} from the accepted steps.
        let mut back = [0.0; D];
        for i in 1..=order.min(n) {
            back[i] = back[i - 1] + steps[n + 1 - i].0;
        }
        maps.push((order <= n).then(|| value_map(&mut run, order, &back)));
    }
    let mut worst: f64 = 0.0;
    for start in (0..matrices.len()).step_by(5) {
        let Some(t_start) = &maps[start] else {
            continue;
        };
        let k = steps[start].1;
        let t_inv = invert(t_start, k);
        let mut product = identity();
        for (m, step) in (start + 1..matrices.len()).take(100).map(|m| (m, steps[m])) {
            product = matmul(&matrices[m], &product, D - 1);
            if let (Some(t_end), true) = (&maps[m], step.1 == k) {
                let g = matmul(t_end, &matmul(&product, &t_inv, k), k);
                worst = worst.max(norm(&g, k));
            }
        }
    }
    worst
}

#[test]
#[ignore = "the runs of docs/ndf.md: run with --ignored --nocapture"]
fn print_test_set_runs() {
    let mut problems = test_support::test_set();
    problems.push(Oscillator::problem(84.3));
    problems.push(Oscillator::problem(63.4));
    println!(
        "problem rtol | formula: error/rtol steps netf doublings(k≥3) longest-doubling-run(k≥3) growth (growth with the other formula's coefficients)"
    );
    for problem in &problems {
        for rtol in [1e-4, 1e-6, 1e-8] {
            let mut line = format!("{} {rtol:e}", problem.name);
            for formula in FORMULAS {
                let config = runtime::BdfConfig {
                    formula,
                    ..test_support::config_for(problem, rtol)
                };
                let run = trace(problem, &config);
                let (mut doublings, mut longest, mut current) = (0, 0, 0);
                for pair in run.steps.windows(2) {
                    if pair[1].0 == 2.0 * pair[0].0 && pair[1].1 >= 3 && pair[1].1 == pair[0].1 {
                        doublings += 1;
                        current += 1;
                        longest = longest.max(current);
                    } else {
                        current = 0;
                    }
                }
                let growth = trace_growth(formula, &run.steps);
                let other = if formula == Formula::Ndf {
                    Formula::Bdf
                } else {
                    Formula::Ndf
                };
                let cross = trace_growth(other, &run.steps);
                line += &format!(
                    " | {formula:?}: {:.3} {} {} {doublings} {longest} {growth:.2} ({cross:.2})",
                    run.error / rtol,
                    run.steps.len(),
                    run.error_test_fails,
                );
            }
            println!("{line}");
        }
    }
}

#[test]
fn zero_stable_ranges_and_never_less_zero_stable_than_the_bdf() {
    // No word of length ≤ 4 over {b_k, 1, 1/2, 1/4} grows (the measured bounds, words ≤ 5,
    // are 3.00+, 2.25, 1.52, 1.24, 1.12; the BDF's 3.00+, 1.92, 1.41, 1.21, 1.12).
    let bounds = [3.0, 2.2, 1.5, 1.2, 1.1];
    for (order, b) in (1..=5).zip(bounds) {
        let (rho, word) = worst_word(Formula::Ndf, order, &[b, 1.0, 0.5, 0.25], 4, Equation::Zero);
        assert!(
            rho <= 1.0,
            "NDF order {order}: growth {rho} per step at {word:?}"
        );
    }
    // Over the controller's ratios the graft grows no faster than IDA's BDF at orders 2 … 5
    // (BDF1 has no parasitic root, NDF1 one of 0.16 ω); NDF1 and NDF2 do not grow at all,
    // while the BDF2 does under sustained doubling (1.06 per step).
    for order in 1..=5 {
        let (ndf, ndf_word) = worst_word(Formula::Ndf, order, &CONTROLLER, 4, Equation::Zero);
        let (bdf, _) = worst_word(Formula::Bdf, order, &CONTROLLER, 4, Equation::Zero);
        assert!(
            order == 1 || ndf <= bdf * (1.0 + 1e-12),
            "order {order}: NDF {ndf} at {ndf_word:?}, BDF {bdf}"
        );
        if order <= 2 {
            assert!(ndf < 1.0, "NDF order {order}: growth {ndf} at {ndf_word:?}");
        }
    }
    let bdf2 = periodic_radius(Formula::Bdf, 2, &[2.0], Equation::Zero);
    assert!(
        (bdf2 - 1.0604).abs() < 1e-4,
        "BDF2 at doubling steps: {bdf2}"
    );
}

#[test]
fn a_alpha_at_alternating_steps() {
    // NDF3 keeps its constant-step sector (80.4°) at alternating ratios; NDF4's shrinks more
    // than BDF4's (to 64.8° and 43.5° at (1.25, 0.8) and (2, 1/2) against BDF4's 73.7° and
    // 60.6°): the documented weakness, pinned here so that a change to it is seen.
    for word in [[1.25, 0.8], [2.0, 0.5]] {
        let ndf3 = alpha_at_changing_steps(Formula::Ndf, 3, &word);
        assert!(ndf3 >= 80.0, "NDF3 at {word:?}: A({ndf3}°)");
    }
    let ndf4 = alpha_at_changing_steps(Formula::Ndf, 4, &[2.0, 0.5]);
    let bdf4 = alpha_at_changing_steps(Formula::Bdf, 4, &[2.0, 0.5]);
    assert!(
        (ndf4 - 43.5).abs() < 0.5 && (bdf4 - 60.6).abs() < 0.5,
        "{ndf4} {bdf4}"
    );
}

#[test]
fn on_the_controllers_own_steps_the_ndf_amplifies_no_more_than_the_bdf() {
    // The accepted (h, order) sequences of real runs, each replayed with both formulas'
    // coefficients: the worst amplification of a value perturbation for y′ = 0.
    for problem in [test_support::hires(), test_support::robertson(false, false)] {
        for formula in FORMULAS {
            let config = runtime::BdfConfig {
                formula,
                ..test_support::config_for(&problem, 1e-6)
            };
            let run = trace(&problem, &config);
            let (ndf, bdf) = (
                trace_growth(Formula::Ndf, &run.steps),
                trace_growth(Formula::Bdf, &run.steps),
            );
            assert!(
                ndf <= bdf * (1.0 + 1e-9) && ndf < 200.0,
                "{} with the {formula:?}'s steps: NDF {ndf}, BDF {bdf}",
                problem.name
            );
        }
    }
}
