//! Modes of a linearisation: the generalised eigenproblem A v = λ E v ([`pencil_modes`]).
//!
//! # Method
//!
//! 1. *Balancing* (unless [`ModeOptions::balance`] is off): rows and columns of the pencil are
//!    scaled by powers of two, Ã = D_r A D_c and Ẽ = D_r E D_c, so that the magnitudes of the
//!    non-zero entries of both matrices are as close to 1 as row and column scalings can make
//!    them (Ward's criterion, "Balancing the generalized eigenvalue problem", SIAM J. Sci.
//!    Stat. Comput. 2(2), 1981: the least-squares fit of log₂|entry| + r_i + c_j over every
//!    non-zero entry, solved here by alternating exact row and column updates). Powers of two
//!    make the scaling exact; the eigenvalues are unchanged and an eigenvector of the
//!    balanced pencil becomes one of (A, E) as v = D_c ṽ. An electromechanical model whose
//!    inductances are 10⁻³ and masses 10² would otherwise have its small entries drowned in
//!    the round-off of the large ones.
//! 2. *QZ*: faer's real generalised Schur decomposition and eigenvectors
//!    (`faer::linalg::gevd::gevd_real`, called with settings that avoid two defects of
//!    faer 0.24.4, see `real_gevd`), which gives every eigenvalue as a pair (α, β),
//!    λ = α / β, with |α| ≤ ‖Ã‖ and |β| ≤ ‖Ẽ‖ (α and β are diagonal entries of the
//!    orthogonally transformed pencil; conjugate pairs share one β). Where faer's
//!    back-substitution gives no eigenvector (NaN, for the second member of an exactly double
//!    defective eigenvalue such as a critically damped oscillator's), the eigenvector is the
//!    right singular vector of Ã − λẼ of its smallest singular value. Cost: O(n³), dominated by
//!    faer's eigenvector back-substitution: 0.3 s at n = 100 and 2.4 s at n = 200 in the test
//!    profile, of which the eigenvalues are 0.03 s and 0.2 s. (faer's eigenvalues-only mode
//!    is not used: in 0.24.4 it leaves most eigenvalues at zero.)
//! 3. *Classification* by the normalised pair a = |α| / ‖Ã‖_F, b = |β| / ‖Ẽ‖_F (each in
//!    [0, 1]; the backward error of QZ is a few ε in each):
//!    - a ≤ 100 n ε and b ≤ 100 n ε: the pencil is singular ([`AnalysisError::SingularPencil`];
//!      a zero row or column shared by A and E is reported before this test, by index);
//!    - b ≤ [`ModeOptions::infinite_tol`] · a: an infinite eigenvalue, dropped and counted
//!      ([`Modes::infinite`]). An algebraic state of an index-1 DAE gives b of order ε, so
//!      the default 10⁻¹⁰ drops them with a wide margin, while a finite eigenvalue is dropped
//!      only when |λ| exceeds 10¹⁰ times the pencil's scale ‖Ã‖_F / ‖Ẽ‖_F ([`Modes::scale`]);
//!    - a ≤ [`ModeOptions::zero_tol`] · b, that is |λ| ≤ zero_tol · scale: a zero eigenvalue
//!      ([`Modes::zero`]): a rigid-body motion or a cyclic coordinate. The default 10⁻⁶ is
//!      loose on purpose: a free body's double zero eigenvalue (a 2 × 2 Jordan block) is
//!      computed as a pair of about ±√ε · scale ≈ ±1.5·10⁻⁸ · scale;
//!    - otherwise λ = σ + iω is finite: ω > 0 an oscillatory mode (its conjugate, ω < 0, is
//!      the same mode and is skipped), ω = 0 a real mode. The real QZ returns a real
//!      eigenvalue with ω exactly 0, so no tolerance decides this: a nearly critically damped
//!      pair whose ω is tiny is reported as oscillatory with ζ close to 1.
//!
//! Mode shapes are the eigenvectors of (A, E), normalised so that their component of largest
//! magnitude is exactly 1 (the first of several equal within a relative 10⁻¹²): its phase is
//! then zero. With states of mixed units (positions, velocities, currents) the largest
//! component is that of the largest numbers; callers who want a shape in positions only may
//! renormalise.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::evd::ComputeEigenvectors;
use faer::linalg::gevd::{GevdParams, gevd_real};
use faer::{Col, Mat, MatRef, Par, c64};

use super::{AnalysisError, Linearization};

/// Balancing sweeps at most (each is one pass over the non-zero entries).
const MAX_BALANCE_SWEEPS: usize = 50;
/// Balancing stops when no log₂ scale changes by more than this in a sweep.
const BALANCE_CHANGE: f64 = 0.01;
/// Two magnitudes within this relative distance count as equal when the largest component
/// of a mode shape is chosen.
const TIE: f64 = 1e-12;

/// The tolerances of [`pencil_modes`]; start from [`ModeOptions::default`]. The module
/// documentation explains what each decides.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeOptions {
    /// An eigenvalue with |β| / ‖Ẽ‖_F ≤ `infinite_tol` · |α| / ‖Ã‖_F is infinite (default
    /// 10⁻¹⁰, in [0, 1)).
    pub infinite_tol: f64,
    /// A finite eigenvalue with |λ| ≤ `zero_tol` · [`Modes::scale`] is zero (default 10⁻⁶, in
    /// [0, 1); 0 reports only exact zeros).
    pub zero_tol: f64,
    /// Whether the pencil is balanced before the QZ iteration (default `true`).
    pub balance: bool,
}

impl Default for ModeOptions {
    fn default() -> Self {
        Self {
            infinite_tol: 1e-10,
            zero_tol: 1e-6,
            balance: true,
        }
    }
}

/// A pair of complex conjugate eigenvalues λ = σ ± iω (ω > 0): a damped (or growing)
/// oscillation.
#[derive(Clone, Debug, PartialEq)]
pub struct OscillatoryMode {
    /// The eigenvalue σ + iω with ω > 0, in 1/s (its conjugate belongs to the same mode).
    pub eigenvalue: c64,
    /// The undamped natural frequency |λ| / 2π, in Hz.
    pub natural_frequency_hz: f64,
    /// The damped frequency ω / 2π, in Hz: that of the decaying oscillation.
    pub damped_frequency_hz: f64,
    /// The damping ratio ζ = −σ / |λ| (negative for a growing oscillation, in (−1, 1)).
    pub damping_ratio: f64,
    /// The eigenvector of λ (length n), largest component 1.
    pub shape: Vec<c64>,
}

/// A real, non-zero eigenvalue: an exponential decay (λ < 0) or growth (λ > 0).
#[derive(Clone, Debug, PartialEq)]
pub struct RealMode {
    /// The eigenvalue λ, in 1/s: the rate of the motion e^{λt}.
    pub eigenvalue: f64,
    /// The time constant 1 / |λ|, in s.
    pub time_constant: f64,
    /// The eigenvector (length n), largest component 1.
    pub shape: Vec<f64>,
}

impl RealMode {
    /// Whether the mode decays (λ < 0).
    pub fn is_stable(&self) -> bool {
        self.eigenvalue < 0.0
    }
}

/// An eigenvalue zero within [`ModeOptions::zero_tol`]: a rigid-body motion, a cyclic
/// coordinate, a conserved quantity. A free body's double zero (position and velocity) is
/// two of these with nearly the same shape.
#[derive(Clone, Debug, PartialEq)]
pub struct ZeroMode {
    /// The eigenvalue as computed (about 0; a pair ±δ or ±iδ for a Jordan block).
    pub eigenvalue: c64,
    /// The real part of the eigenvector (length n), largest component 1 (the eigenvector of
    /// an exactly zero eigenvalue of a real pencil is real; the imaginary part of the computed
    /// one is round-off of the order of |eigenvalue|).
    pub shape: Vec<f64>,
}

/// The finite eigenvalues of a pencil (A, E), classified, with their mode shapes.
#[derive(Clone, Debug, PartialEq)]
pub struct Modes {
    /// The oscillatory modes, one per conjugate pair, ascending by natural frequency.
    pub oscillatory: Vec<OscillatoryMode>,
    /// The real non-zero eigenvalues, ascending by |λ| (slowest first).
    pub real: Vec<RealMode>,
    /// The zero eigenvalues, in the order QZ found them.
    pub zero: Vec<ZeroMode>,
    /// The number of infinite eigenvalues dropped (n − rank E for an index-1 DAE: one per
    /// algebraic state).
    pub infinite: usize,
    /// The pencil's scale ‖Ã‖_F / ‖Ẽ‖_F in 1/s (of the balanced pencil), which the
    /// tolerances are relative to; infinite when E = 0.
    pub scale: f64,
}

impl Modes {
    /// The number of finite eigenvalues: two per oscillatory mode, one per real or zero mode.
    pub fn finite(&self) -> usize {
        2 * self.oscillatory.len() + self.real.len() + self.zero.len()
    }
}

/// The modes of a linearisation: [`pencil_modes`] of its (A, E).
///
/// # Errors
/// As [`pencil_modes`].
pub fn modes(linearization: &Linearization, options: &ModeOptions) -> Result<Modes, AnalysisError> {
    pencil_modes(linearization.a.as_ref(), linearization.e.as_ref(), options)
}

/// The modes of E ẋ = A x: the finite eigenvalues λ of A v = λ E v classified into
/// oscillatory, real and zero modes, with the infinite ones (algebraic states, a singular E)
/// counted and dropped. The method and its tolerances are described in the module
/// documentation.
///
/// # Errors
/// Matrices that are not both n × n, non-finite entries or options out of range; a singular
/// pencil ([`AnalysisError::SingularPencil`]); a QZ iteration that does not converge.
pub fn pencil_modes(
    a: MatRef<'_, f64>,
    e: MatRef<'_, f64>,
    options: &ModeOptions,
) -> Result<Modes, AnalysisError> {
    let n = a.nrows();
    check_square("A", a, n)?;
    check_square("E", e, n)?;
    check_finite_matrix("A", a)?;
    check_finite_matrix("E", e)?;
    for (what, value) in [
        ("infinite_tol", options.infinite_tol),
        ("zero_tol", options.zero_tol),
    ] {
        if !(0.0..1.0).contains(&value) {
            return Err(AnalysisError::InvalidOption {
                what,
                value,
                requirement: "must lie in [0, 1)",
            });
        }
    }
    if let Some((state, equation)) = shared_zero_line(a, e) {
        return Err(AnalysisError::SingularPencil { state, equation });
    }
    let mut modes = Modes {
        oscillatory: Vec::new(),
        real: Vec::new(),
        zero: Vec::new(),
        infinite: 0,
        scale: f64::NAN,
    };
    if n == 0 {
        return Ok(modes);
    }

    let (row_scale, col_scale) = if options.balance {
        balance(a, e)
    } else {
        (vec![1.0; n], vec![1.0; n])
    };
    let ab = Mat::from_fn(n, n, |i, j| row_scale[i] * a[(i, j)] * col_scale[j]);
    let eb = Mat::from_fn(n, n, |i, j| row_scale[i] * e[(i, j)] * col_scale[j]);
    let norm_a = frobenius(ab.as_ref());
    let norm_e = frobenius(eb.as_ref());
    modes.scale = if norm_e > 0.0 {
        norm_a / norm_e
    } else {
        f64::INFINITY
    };
    let eig = real_gevd(ab.clone(), eb.clone()).ok_or(AnalysisError::EigenNoConvergence { n })?;
    let singular_tol = 100.0 * n as f64 * f64::EPSILON;
    for k in 0..n {
        let alpha = c64::new(eig.alpha_re[k], eig.alpha_im[k]);
        let beta = eig.beta[k];
        let na = if norm_a > 0.0 {
            alpha.norm() / norm_a
        } else {
            0.0
        };
        let nb = if norm_e > 0.0 {
            beta.abs() / norm_e
        } else {
            0.0
        };
        if !(na.is_finite() && nb.is_finite()) {
            return Err(AnalysisError::EigenNoConvergence { n });
        }
        if na <= singular_tol && nb <= singular_tol {
            return Err(AnalysisError::SingularPencil {
                state: None,
                equation: None,
            });
        }
        if nb <= options.infinite_tol * na {
            modes.infinite += 1;
            continue;
        }
        let lambda = c64::new(alpha.re / beta, alpha.im / beta);
        let is_zero = na <= options.zero_tol * nb;
        if !is_zero && lambda.im < 0.0 {
            continue; // the conjugate of an oscillatory mode taken at its partner
        }
        let mut vector: Vec<c64> = (0..n).map(|i| eig.eigenvector(k, i)).collect();
        if !vector.iter().all(|v| v.re.is_finite() && v.im.is_finite()) {
            vector =
                null_vector(&ab, &eb, lambda).ok_or(AnalysisError::EigenNoConvergence { n })?;
        }
        let shape = normalised_shape(vector.iter().zip(&col_scale).map(|(v, d)| *v * *d));
        if is_zero {
            modes.zero.push(ZeroMode {
                eigenvalue: lambda,
                shape: shape.iter().map(|v| v.re).collect(),
            });
        } else if lambda.im > 0.0 {
            let magnitude = lambda.norm();
            modes.oscillatory.push(OscillatoryMode {
                eigenvalue: lambda,
                natural_frequency_hz: magnitude / std::f64::consts::TAU,
                damped_frequency_hz: lambda.im / std::f64::consts::TAU,
                damping_ratio: -lambda.re / magnitude,
                shape,
            });
        } else {
            modes.real.push(RealMode {
                eigenvalue: lambda.re,
                time_constant: 1.0 / lambda.re.abs(),
                shape: shape.iter().map(|v| v.re).collect(),
            });
        }
    }
    modes.oscillatory.sort_by(|p, q| {
        p.natural_frequency_hz
            .total_cmp(&q.natural_frequency_hz)
            .then(p.damping_ratio.total_cmp(&q.damping_ratio))
    });
    modes
        .real
        .sort_by(|p, q| p.eigenvalue.abs().total_cmp(&q.eigenvalue.abs()));
    Ok(modes)
}

/// The real generalised eigendecomposition of (A, E): eigenvalues (α_re + i α_im) / β and the
/// right eigenvectors in LAPACK's real storage.
struct RealGevd {
    /// Re α.
    alpha_re: Col<f64>,
    /// Im α: 0 for a real eigenvalue; ±w for the two members of a conjugate pair, which are
    /// adjacent.
    alpha_im: Col<f64>,
    /// β (real).
    beta: Col<f64>,
    /// The eigenvectors: column k for a real eigenvalue k; for a pair (k, k + 1), columns k
    /// and k + 1 hold the real and imaginary parts of the eigenvector of the first member,
    /// whose conjugate is that of the second.
    vectors: Mat<f64>,
    /// For every eigenvalue, the first column of its eigenvector's storage and the sign of
    /// its imaginary part (0 real, 1 the first member of a pair, −1 the second).
    storage: Vec<(usize, f64)>,
}

impl RealGevd {
    /// Component i of the eigenvector of eigenvalue k.
    fn eigenvector(&self, k: usize, i: usize) -> c64 {
        let (col, sign) = self.storage[k];
        if sign == 0.0 {
            c64::new(self.vectors[(i, col)], 0.0)
        } else {
            c64::new(self.vectors[(i, col)], sign * self.vectors[(i, col + 1)])
        }
    }
}

/// faer's QZ and the eigenvectors of the real pencil (A, E), `None` when faer reports a
/// failure.
///
/// This calls `faer::linalg::gevd::gevd_real` with its own settings rather than
/// `GeneralizedEigen::new_from_real`, for two defects of faer 0.24.4:
///
/// - `gevd_scratch` leaves out the workspace of the eigenvector back-substitution (two columns
///   of norms and a few n × 2 blocks), which the other phases' workspace covers only from
///   n = 3 on, so that a 2 × 2 pencil panics; the extra request below is a generous bound on
///   that part (n × 16 values);
/// - the blocked QZ with aggressive early deflation, used from n = 75 on by default, can
///   underflow an index in its deflation window (`nd = ihi − kwbot`; a chain of 100 unit
///   masses does it), a panic in debug builds and a wrong index in release builds. The
///   blocking threshold is therefore set beyond every n, which selects the classic
///   double-shift QZ (LAPACK's `DHGEQZ`) at every size: O(n³) all the same, with a larger
///   constant.
fn real_gevd(mut a: Mat<f64>, mut e: Mat<f64>) -> Option<RealGevd> {
    let n = a.nrows();
    let par = Par::Seq;
    let mut params: GevdParams = faer::Auto::<f64>::auto();
    params.schur.blocking_threshold = usize::MAX;
    let mut alpha_re = Col::<f64>::zeros(n);
    let mut alpha_im = Col::<f64>::zeros(n);
    let mut beta = Col::<f64>::zeros(n);
    let mut vectors = Mat::<f64>::zeros(n, n);
    let req = StackReq::any_of(&[
        faer::linalg::gevd::gevd_scratch::<f64>(
            n,
            ComputeEigenvectors::No,
            ComputeEigenvectors::Yes,
            par,
            params.into(),
        ),
        faer::linalg::temp_mat_scratch::<f64>(n.max(8), 16),
    ]);
    let mut buffer = MemBuffer::new(req);
    gevd_real(
        a.as_mut(),
        e.as_mut(),
        alpha_re.as_diagonal_mut(),
        alpha_im.as_diagonal_mut(),
        beta.as_diagonal_mut(),
        None,
        Some(vectors.as_mut()),
        par,
        MemStack::new(&mut buffer),
        params.into(),
    )
    .ok()?;
    // Pairs are adjacent (as faer's own conversion reads them): walk them from the start.
    let mut storage = Vec::with_capacity(n);
    let mut k = 0;
    while k < n {
        if alpha_im[k] == 0.0 || k + 1 == n {
            storage.push((k, 0.0));
            k += 1;
        } else {
            storage.push((k, 1.0));
            storage.push((k, -1.0));
            k += 2;
        }
    }
    Some(RealGevd {
        alpha_re,
        alpha_im,
        beta,
        vectors,
        storage,
    })
}

/// The right singular vector of A − λE of the smallest singular value: the eigenvector of λ
/// where faer's back-substitution gives none (it returns NaN for the second member of an exactly
/// double, defective eigenvalue, as a critically damped oscillator has). `None` when the SVD
/// fails.
fn null_vector(a: &Mat<f64>, e: &Mat<f64>, lambda: c64) -> Option<Vec<c64>> {
    let n = a.nrows();
    let shifted = Mat::<c64>::from_fn(n, n, |i, j| c64::new(a[(i, j)], 0.0) - lambda * e[(i, j)]);
    let svd = shifted.svd().ok()?;
    let sigma = svd.S().column_vector();
    let smallest = (0..n).min_by(|&p, &q| sigma[p].re.total_cmp(&sigma[q].re))?;
    Some((0..n).map(|i| svd.V()[(i, smallest)]).collect())
}

/// Checks that `m` is n × n.
fn check_square(what: &'static str, m: MatRef<'_, f64>, n: usize) -> Result<(), AnalysisError> {
    for found in [m.nrows(), m.ncols()] {
        if found != n {
            return Err(AnalysisError::LengthMismatch {
                what,
                expected: n,
                found,
            });
        }
    }
    Ok(())
}

/// Checks that every entry of `m` is finite (the index reported is column-major).
fn check_finite_matrix(what: &'static str, m: MatRef<'_, f64>) -> Result<(), AnalysisError> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            let value = m[(i, j)];
            if !value.is_finite() {
                return Err(AnalysisError::NonFiniteInput {
                    what,
                    index: j * m.nrows() + i,
                    value,
                });
            }
        }
    }
    Ok(())
}

/// A column (state) or row (equation) that is zero in both A and E, which makes the pencil
/// singular: `Some((Some(column), None))` or `Some((None, Some(row)))`.
fn shared_zero_line(
    a: MatRef<'_, f64>,
    e: MatRef<'_, f64>,
) -> Option<(Option<usize>, Option<usize>)> {
    let n = a.nrows();
    let zero = |i: usize, j: usize| a[(i, j)] == 0.0 && e[(i, j)] == 0.0;
    if let Some(col) = (0..n).find(|&j| (0..n).all(|i| zero(i, j))) {
        return Some((Some(col), None));
    }
    (0..n)
        .find(|&i| (0..n).all(|j| zero(i, j)))
        .map(|row| (None, Some(row)))
}

/// The Frobenius norm.
fn frobenius(m: MatRef<'_, f64>) -> f64 {
    let largest = (0..m.ncols())
        .flat_map(|j| (0..m.nrows()).map(move |i| m[(i, j)].abs()))
        .fold(0.0_f64, f64::max);
    if largest == 0.0 {
        return 0.0;
    }
    let sum: f64 = (0..m.ncols())
        .flat_map(|j| (0..m.nrows()).map(move |i| (m[(i, j)] / largest).powi(2)))
        .sum();
    largest * sum.sqrt()
}

/// The vector divided by its component of largest magnitude (the first of several within
/// [`TIE`]), so that this component is exactly 1.
fn normalised_shape(v: impl Iterator<Item = c64>) -> Vec<c64> {
    let mut v: Vec<c64> = v.collect();
    let largest = v.iter().map(|x| x.norm()).fold(0.0_f64, f64::max);
    if largest > 0.0 {
        let pivot = v
            .iter()
            .copied()
            .find(|x| x.norm() >= (1.0 - TIE) * largest)
            .unwrap_or(c64::new(1.0, 0.0));
        for x in &mut v {
            *x = if *x == pivot {
                c64::new(1.0, 0.0)
            } else {
                *x / pivot
            };
        }
    }
    v
}

/// Power-of-two row and column scalings (D_r, D_c) that bring the magnitudes of the non-zero
/// entries of A and E close to 1 (see the module documentation).
fn balance(a: MatRef<'_, f64>, e: MatRef<'_, f64>) -> (Vec<f64>, Vec<f64>) {
    let n = a.nrows();
    // log₂|m_ij| of every entry of both matrices that is not zero within the round-off of its
    // matrix (ε times its largest entry): an entry of 10⁻³⁶ left by a state that is zero up to
    // round-off would otherwise pull its row and column scales by 2¹⁰⁰ and spoil the pencil.
    let mut entries: Vec<(usize, usize, f64)> = Vec::new();
    for m in [a, e] {
        let largest = (0..n)
            .flat_map(|j| (0..n).map(move |i| m[(i, j)].abs()))
            .fold(0.0_f64, f64::max);
        let negligible = f64::EPSILON * largest;
        for j in 0..n {
            for i in 0..n {
                let v = m[(i, j)];
                if v.abs() > negligible {
                    entries.push((i, j, v.abs().log2()));
                }
            }
        }
    }
    let mut count_row = vec![0.0_f64; n];
    let mut count_col = vec![0.0_f64; n];
    for &(i, j, _) in &entries {
        count_row[i] += 1.0;
        count_col[j] += 1.0;
    }
    let mut r = vec![0.0_f64; n];
    let mut c = vec![0.0_f64; n];
    let mut sum = vec![0.0_f64; n];
    for _ in 0..MAX_BALANCE_SWEEPS {
        let mut change = 0.0_f64;
        // Rows: r_i = −mean over row i of (log₂|m_ij| + c_j), the exact minimiser in r_i.
        sum.fill(0.0);
        for &(i, j, l) in &entries {
            sum[i] += l + c[j];
        }
        for i in 0..n {
            if count_row[i] > 0.0 {
                let next = -sum[i] / count_row[i];
                change = change.max((next - r[i]).abs());
                r[i] = next;
            }
        }
        sum.fill(0.0);
        for &(i, j, l) in &entries {
            sum[j] += l + r[i];
        }
        for j in 0..n {
            if count_col[j] > 0.0 {
                let next = -sum[j] / count_col[j];
                change = change.max((next - c[j]).abs());
                c[j] = next;
            }
        }
        if change <= BALANCE_CHANGE {
            break;
        }
    }
    // Rounded to powers of two, clamped far from overflow.
    let power = |x: f64| 2.0_f64.powi(x.round().clamp(-500.0, 500.0) as i32);
    (
        r.iter().map(|&x| power(x)).collect(),
        c.iter().map(|&x| power(x)).collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Balancing a badly scaled diagonal pencil makes every entry about 1, exactly by powers
    /// of two, and leaves the eigenvalues A_ii / E_ii.
    #[test]
    fn balancing_is_exact_and_levels_the_entries() {
        let a = Mat::from_fn(2, 2, |i, j| [[1e6, 3e3], [2e-3, -4e-2]][i][j]);
        let e = Mat::from_fn(2, 2, |i, j| [[1e3, 0.0], [0.0, 1e-6]][i][j]);
        let (r, c) = balance(a.as_ref(), e.as_ref());
        for s in r.iter().chain(&c) {
            assert_eq!(s.log2().fract(), 0.0, "{s} is not a power of two");
        }
        for m in [&a, &e] {
            for i in 0..2 {
                for j in 0..2 {
                    let v = r[i] * m[(i, j)] * c[j];
                    assert!(v == 0.0 || (1e-4..1e4).contains(&v.abs()), "{v}");
                }
            }
        }
    }

    /// A round-off entry (10⁻³⁶, from a speed that is zero up to round-off at a steady state)
    /// does not change the modes: without the round-off floor in `balance` it scaled a row by
    /// 2⁵⁹ and every eigenvalue of this pencil came out as a zero mode.
    #[test]
    fn a_round_off_entry_does_not_spoil_the_balancing() {
        // The DC motor lifting an arm (models/dc_motor_arm.lm) at its steady state: θ, ω, i, W.
        let e = Mat::from_fn(4, 4, |i, j| {
            if i == j {
                [1.0, 0.00645, 0.002, 1.0][i]
            } else {
                0.0
            }
        });
        let rows = |tiny: f64| {
            [
                [0.0, 1.0, 0.0, 0.0],
                [-0.3087588308, -0.001, 0.05, 0.0],
                [0.0, -0.05, -1.5, 0.0],
                [0.0, tiny, -6.0, 0.0],
            ]
        };
        let options = ModeOptions::default();
        let exact = Mat::from_fn(4, 4, |i, j| rows(0.0)[i][j]);
        let noisy = Mat::from_fn(4, 4, |i, j| rows(-5.248194547e-36)[i][j]);
        let reference = pencil_modes(exact.as_ref(), e.as_ref(), &options).expect("modes");
        let modes = pencil_modes(noisy.as_ref(), e.as_ref(), &options).expect("modes");
        assert_eq!(
            (modes.oscillatory.len(), modes.real.len(), modes.zero.len()),
            (1, 1, 1)
        );
        let (f, f0) = (
            modes.oscillatory[0].natural_frequency_hz,
            reference.oscillatory[0].natural_frequency_hz,
        );
        assert!((f - f0).abs() <= 1e-12 * f0, "{f} vs {f0}");
        let (l, l0) = (modes.real[0].eigenvalue, reference.real[0].eigenvalue);
        assert!((l - l0).abs() <= 1e-12 * l0.abs(), "{l} vs {l0}");
    }

    /// The shape's largest component becomes exactly 1.
    #[test]
    fn shapes_are_normalised_on_their_largest_component() {
        let v = [c64::new(0.5, 0.5), c64::new(0.0, -2.0), c64::new(1.0, 0.0)];
        let s = normalised_shape(v.into_iter());
        assert_eq!(s[1], c64::new(1.0, 0.0));
        assert!((s[0] - c64::new(-0.25, 0.25)).norm() < 1e-15);
        assert!((s[2] - c64::new(0.0, 0.5)).norm() < 1e-15);
    }
}
