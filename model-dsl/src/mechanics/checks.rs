//! Physical consistency checks on a derived system.
//!
//! The mass/inductance matrix M (the coefficients of the second rates in the Lagrange–Maxwell
//! equations) must be symmetric, since M_rs = ∂²L/∂ṙ∂ṡ, and positive definite at the initial
//! state, or the equations cannot be solved for the rates. Symmetry is checked symbolically
//! (hash-consing makes it an id comparison), definiteness numerically with nalgebra's
//! symmetric eigen-decomposition at the parameters' default values.
//!
//! The natural frequencies of the mechanical subsystem, linearised at the initial state, come
//! from that mass block and the stiffness K = ∂²V/∂q∂q of the potential energy, by
//! `fields::modal` (the generalised eigenproblem K v = ω² M v).

use nalgebra::DMatrix;

use crate::diagnostics::{Diagnostic, Label};
use crate::expr::ExprId;
use crate::fields::modal;
use crate::mechanics::lagrange::coordinate_span;
use crate::mechanics::system::{EquationKind, StateRole, System};
use crate::resolve::ResolvedModel;

/// Fills `system.checks` with the symmetry and definiteness of M; a singular or indefinite M
/// at the initial state is an error naming the coordinates involved.
pub(crate) fn mass_matrix_checks(
    system: &mut System,
    model: &ResolvedModel,
) -> Result<(), Vec<Diagnostic>> {
    let rows = inertial_rows(
        system,
        &[
            EquationKind::Motion,
            EquationKind::Modal,
            EquationKind::Voltage,
        ],
    );
    let n = rows.len();
    let position: Vec<Option<usize>> = (0..system.states.len())
        .map(|s| rows.iter().position(|&r| r == s))
        .collect();
    let values = initial_values(system);
    let mut m = DMatrix::<f64>::zeros(n, n);
    let mut symbolic = vec![vec![None; n]; n];
    for (i, &r) in rows.iter().enumerate() {
        for &(state, coef) in &system.equations[r].rates {
            if let Some(j) = position[state] {
                symbolic[i][j] = Some(coef);
                m[(i, j)] = system.pool.eval(coef, &values);
            }
        }
    }
    let names: Vec<String> = rows
        .iter()
        .map(|&r| system.states[r].coordinate.clone())
        .collect();
    let mut asymmetric = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            if symbolic[i][j] != symbolic[j][i] {
                let difference = match (symbolic[i][j], symbolic[j][i]) {
                    (Some(a), Some(b)) => {
                        let d = system.pool.sub(a, b);
                        let d = system.pool.expand(d);
                        system.pool.is_zero(d)
                    }
                    _ => false,
                };
                if !difference {
                    asymmetric.push((names[i].clone(), names[j].clone()));
                }
            }
        }
    }
    system.checks.mass_coordinates = names.clone();
    system.checks.asymmetric_pairs = asymmetric;

    let mut diagnostics = Vec::new();
    let blocks: [(bool, &str); 2] = [(false, "mass"), (true, "inductance")];
    for (electrical, what) in blocks {
        let idx: Vec<usize> = (0..n)
            .filter(|&i| (system.equations[rows[i]].kind == EquationKind::Voltage) == electrical)
            .collect();
        if idx.is_empty() {
            continue;
        }
        let block = DMatrix::from_fn(idx.len(), idx.len(), |a, b| {
            0.5 * (m[(idx[a], idx[b])] + m[(idx[b], idx[a])])
        });
        if !block.iter().all(|v| v.is_finite()) {
            continue;
        }
        let eigen = block.clone().symmetric_eigen();
        let mut order: Vec<usize> = (0..idx.len()).collect();
        order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
        let eigenvalues: Vec<f64> = order.iter().map(|&k| eigen.eigenvalues[k]).collect();
        let largest = eigenvalues.iter().fold(0.0f64, |a, &v| a.max(v.abs()));
        let smallest = eigenvalues[0];
        // The verdict comes from the Jacobi-scaled matrix D^(-1/2)·M·D^(-1/2), D = diag(M),
        // whose eigenvalues do not depend on the units of the coordinates: compared unscaled,
        // a tiny beam (kg) next to a heavy rotor (kg·m²) looked singular. A coordinate with a
        // diagonal entry ≤ 0 is left unscaled (M is then not positive definite anyway).
        let scale: Vec<f64> = (0..idx.len())
            .map(|a| {
                let d = block[(a, a)];
                if d > 0.0 { 1.0 / d.sqrt() } else { 1.0 }
            })
            .collect();
        let scaled = DMatrix::from_fn(idx.len(), idx.len(), |a, b| {
            scale[a] * block[(a, b)] * scale[b]
        });
        let scaled_eigen = scaled.symmetric_eigen();
        let (lowest, scaled_smallest) = scaled_eigen
            .eigenvalues
            .iter()
            .copied()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("a block is not empty");
        let scaled_largest = scaled_eigen
            .eigenvalues
            .iter()
            .fold(0.0f64, |a, &v| a.max(v.abs()));
        if scaled_smallest <= 1e-12 * scaled_largest.max(f64::MIN_POSITIVE) {
            let vector = scaled_eigen.eigenvectors.column(lowest);
            let involved: Vec<String> = (0..idx.len())
                .filter(|&a| vector[a].abs() > 0.2)
                .map(|a| names[idx[a]].clone())
                .collect();
            let list = involved
                .iter()
                .map(|c| format!("`{c}`"))
                .collect::<Vec<_>>()
                .join(", ");
            let span = involved
                .first()
                .and_then(|c| coordinate_span(model, c))
                .unwrap_or(model.name_span);
            // One label per place: the modal coordinates of a field share its statement.
            let mut secondary: Vec<Label> = Vec::new();
            for c in involved.iter().skip(1) {
                if let Some(at) = coordinate_span(model, c)
                    && at != span
                    && secondary.iter().all(|l| l.span != at)
                {
                    secondary.push(Label {
                        span: at,
                        message: "also involved".to_string(),
                    });
                }
            }
            // Modal coordinates of a polynomial field only, with an eigenvalue that is zero to
            // rounding (of either sign):
            // the monomials ξ², ξ³, … are nearly dependent for many modes (their mass matrix is
            // as ill-conditioned as a Hilbert matrix), which no energy term can fix.
            let polynomial_fields: Vec<&str> = model
                .fields
                .iter()
                .filter(|f| f.basis == crate::fields::Basis::Polynomial)
                .map(|f| f.name.as_str())
                .collect();
            let ill_conditioned = smallest.abs() <= 1e-8 * largest
                && involved.iter().all(|c| {
                    c.rsplit_once('_').is_some_and(|(field, k)| {
                        polynomial_fields.contains(&field) && k.parse::<usize>().is_ok()
                    })
                });
            let help = if ill_conditioned {
                "the monomials ξ^(k+1) of `basis polynomial` are numerically ill-conditioned for \
                 this many modes: write `basis jacobi`, orthonormal polynomials with the same span \
                 (the same approximation), or `basis cantilever`"
                    .to_string()
            } else {
                format!("give {list} a kinetic (or magnetic) energy that is quadratic in its rate")
            };
            diagnostics.push(Diagnostic {
                message: format!(
                    "the {what} matrix is {} at the initial state",
                    if smallest < 0.0 { "not positive definite" } else { "singular" }
                ),
                primary: Label {
                    span,
                    message: format!("involves {list}"),
                },
                secondary,
                notes: vec![format!(
                    "its smallest eigenvalue is {smallest:e} (largest {largest:e}): the rates of {list} cannot be solved for"
                )],
                help: Some(help),
            });
        }
        if electrical {
            system.checks.electrical_eigenvalues = eigenvalues;
        } else {
            system.checks.mechanical_eigenvalues = eigenvalues;
        }
    }
    if diagnostics.is_empty() {
        Ok(())
    } else {
        Err(diagnostics)
    }
}

/// Fills `system.checks.natural_frequencies_hz`: the frequencies of M q̈ + K q = 0 over the
/// mechanical and modal coordinates, with M their block of the mass matrix and K = ∂²V/∂q∂q,
/// both at the initial state. Left empty when there is no potential energy or no such
/// coordinate, and when the pair has no real frequencies (M singular, which the mass-matrix
/// check reports, or the initial state an unstable equilibrium of V).
pub(crate) fn natural_frequencies(system: &mut System, potential: ExprId) {
    if system.pool.is_zero(potential) {
        return;
    }
    let rows = inertial_rows(system, &[EquationKind::Motion, EquationKind::Modal]);
    // A dynamic equation's index is the index of its velocity state; its coordinate's position
    // is the position state of the same coordinate.
    let positions: Vec<_> = rows
        .iter()
        .map(|&r| {
            system
                .states
                .iter()
                .find(|s| {
                    s.role == StateRole::Position && s.coordinate == system.states[r].coordinate
                })
                .map(|s| s.y)
                .expect("a mechanical coordinate has a position state")
        })
        .collect();
    if rows.is_empty() {
        return;
    }
    let values = initial_values(system);
    let n = rows.len();
    let mut mass = vec![vec![0.0; n]; n];
    for (i, &r) in rows.iter().enumerate() {
        for &(state, coef) in &system.equations[r].rates {
            if let Some(j) = rows.iter().position(|&c| c == state) {
                mass[i][j] = system.pool.eval(coef, &values);
            }
        }
    }
    let mut stiffness = vec![vec![0.0; n]; n];
    for (i, &qi) in positions.iter().enumerate() {
        let d = system.pool.diff(potential, qi);
        for (j, &qj) in positions.iter().enumerate() {
            let dd = system.pool.diff(d, qj);
            stiffness[i][j] = system.pool.eval(dd, &values);
        }
    }
    if let Ok(frequencies) = modal::natural_frequencies_hz(&mass, &stiffness) {
        system.checks.natural_frequencies_hz = frequencies;
    }
}

/// The smallest singular value of a square matrix relative to its largest, after equilibrating
/// rows and then columns by their largest entries (so that units do not decide), with the right
/// singular vector of the smallest one. `None` for an empty or non-finite matrix.
fn relative_singularity(m: &DMatrix<f64>) -> Option<(f64, Vec<f64>)> {
    if m.nrows() == 0 || !m.iter().all(|v| v.is_finite()) {
        return None;
    }
    let mut scaled = m.clone();
    for mut row in scaled.row_iter_mut() {
        let largest = row.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if largest > 0.0 {
            row /= largest;
        }
    }
    for mut col in scaled.column_iter_mut() {
        let largest = col.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if largest > 0.0 {
            col /= largest;
        }
    }
    let svd = scaled.svd(false, true);
    let v_t = svd.v_t?;
    let (k, smallest) = svd
        .singular_values
        .iter()
        .copied()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let largest = svd.singular_values.iter().fold(0.0f64, |a, &v| a.max(v));
    let ratio = if largest > 0.0 {
        smallest / largest
    } else {
        0.0
    };
    Some((ratio, v_t.row(k).iter().copied().collect()))
}

/// Below this ratio of singular values a matrix counts as singular.
const SINGULAR: f64 = 1e-12;

/// The index-1 check of a model with coordinates without inertia or algebraic unknowns, at the
/// initial state (parameters at their defaults, rates zero): the first-order block
/// B = ∂F/∂ṙ over the first-order coordinates must be nonsingular (their rates must be
/// solvable), and so must the matrix [∂F/∂y′ of the differential states | ∂F/∂y of the
/// algebraic ones] of the whole system — the matrix of the consistent-initial-value
/// computation, whose nonsingularity makes the DAE index 1. Models without either have a
/// nonsingular matrix by construction (the mass matrix check covers them) and are left out.
pub(crate) fn index_one_checks(
    system: &mut System,
    model: &ResolvedModel,
) -> Result<(), Vec<Diagnostic>> {
    let first_order: Vec<usize> = (0..system.states.len())
        .filter(|&i| system.states[i].role == StateRole::FirstOrder)
        .collect();
    system.checks.first_order_coordinates = first_order
        .iter()
        .map(|&i| system.states[i].name.clone())
        .collect();
    system.checks.algebraic_coordinates = first_order
        .iter()
        .filter(|&&i| !system.states[i].differential)
        .map(|&i| system.states[i].name.clone())
        .collect();
    let has_algebraic = system.states.iter().any(|s| !s.differential);
    // A user `state` needs the test as much as an algebraic unknown: its equation may not
    // determine its rate (`der(s) - der(s) = 0` passed when only algebraics and coordinates
    // without inertia were tested). The mechanical equations alone are covered by the mass
    // matrix checks.
    let has_extra = system.states.iter().any(|s| s.role == StateRole::Extra);
    if first_order.is_empty() && !has_algebraic && !has_extra {
        return Ok(());
    }
    let values = initial_values(system);
    let mut diagnostics = Vec::new();
    // Derivatives in a copy of the pool, so that the system's own nodes stay as derived.
    let mut pool = system.pool.clone();

    // The first-order block.
    let differential_first: Vec<usize> = first_order
        .iter()
        .copied()
        .filter(|&i| system.states[i].differential)
        .collect();
    let k = differential_first.len();
    let mut block = DMatrix::<f64>::zeros(k, k);
    for (a, &i) in differential_first.iter().enumerate() {
        for (b, &j) in differential_first.iter().enumerate() {
            let d = system
                .pool
                .diff(system.equations[i].residual, system.states[j].yp);
            block[(a, b)] = system.pool.eval(d, &values);
        }
    }
    if let Some((ratio, vector)) = relative_singularity(&block) {
        system.checks.first_order_block = Some(ratio);
        if ratio <= SINGULAR {
            let involved: Vec<String> = differential_first
                .iter()
                .zip(&vector)
                .filter(|(_, v)| v.abs() > 0.2)
                .map(|(&i, _)| system.states[i].name.clone())
                .collect();
            diagnostics.push(singular_diagnostic(
                model,
                &involved,
                "the first-order block ∂F/∂ṙ of the coordinates without inertia is singular at the initial state",
                "these coordinates have no kinetic or magnetic energy, so their equations are first order; their rates must appear in them (through the dissipation function: a resistor, a damper) to be solved for".to_string(),
                "give them a dissipation quadratic in their rates (½·R·der(q)^2), or an inertia",
            ));
        }
    }

    // The whole system.
    let n = system.states.len();
    let mut whole = DMatrix::<f64>::zeros(n, n);
    for i in 0..n {
        let residual = system.equations[i].residual;
        for j in 0..n {
            let state = &system.states[j];
            let sym = if state.differential {
                state.yp
            } else {
                state.y
            };
            if pool.depends_on(residual, sym) {
                let d = pool.diff(residual, sym);
                whole[(i, j)] = pool.eval(d, &values);
            }
        }
    }
    if diagnostics.is_empty()
        && let Some((ratio, vector)) = relative_singularity(&whole)
    {
        system.checks.index_one = Some(ratio);
        if ratio <= SINGULAR {
            let involved: Vec<String> = (0..n)
                .filter(|&j| vector[j].abs() > 0.2)
                .map(|j| system.states[j].name.clone())
                .collect();
            diagnostics.push(singular_diagnostic(
                model,
                &involved,
                "the model is not index 1 at the initial state",
                "the matrix [∂F/∂y′ of the differential states | ∂F/∂y of the algebraic ones] is singular: the rates and algebraic unknowns of these states cannot be solved for from the equations (an algebraic unknown that appears in no equation, or a constraint between coordinates that has to be differentiated first)".to_string(),
                "make every algebraic unknown appear in its equation, and give a coordinate without inertia a rate term (a dissipation) or an energy that depends on it",
            ));
        }
    }
    if diagnostics.is_empty() {
        Ok(())
    } else {
        Err(diagnostics)
    }
}

/// A located error about a singular matrix over the named states.
fn singular_diagnostic(
    model: &ResolvedModel,
    involved: &[String],
    message: &str,
    note: String,
    help: &str,
) -> Diagnostic {
    let list = involved
        .iter()
        .map(|c| format!("`{c}`"))
        .collect::<Vec<_>>()
        .join(", ");
    let span_of = |name: &str| {
        coordinate_span(model, name).or_else(|| {
            model
                .algebraics
                .iter()
                .find(|a| a.name == name)
                .map(|a| a.span)
                .or_else(|| model.states.iter().find(|s| s.name == name).map(|s| s.span))
        })
    };
    let span = involved
        .first()
        .and_then(|c| span_of(c))
        .unwrap_or(model.name_span);
    let secondary = involved
        .iter()
        .skip(1)
        .filter_map(|c| span_of(c))
        .map(|span| Label {
            span,
            message: "also involved".to_string(),
        })
        .collect();
    Diagnostic {
        message: message.to_string(),
        primary: Label {
            span,
            message: if involved.is_empty() {
                "in this model".to_string()
            } else {
                format!("involves {list}")
            },
        },
        secondary,
        notes: vec![note],
        help: Some(help.to_string()),
    }
}

/// The Lagrange–Maxwell equations of the given kinds of the coordinates with inertia: a row of
/// the mass matrix each, whose index is that of the coordinate's velocity (or current) state.
fn inertial_rows(system: &System, kinds: &[EquationKind]) -> Vec<usize> {
    system
        .equations
        .iter()
        .enumerate()
        .filter(|(i, e)| {
            kinds.contains(&e.kind)
                && matches!(
                    system.states[*i].role,
                    StateRole::Velocity | StateRole::Current
                )
        })
        .map(|(i, _)| i)
        .collect()
}

/// Symbol values at the initial state: parameters at their defaults, states at their initial
/// values, rates and time zero.
pub(crate) fn initial_values(system: &System) -> Vec<f64> {
    let mut values = vec![0.0; system.pool.n_symbols()];
    for p in &system.params {
        values[p.sym.index()] = p.value;
    }
    let inits: Vec<f64> = system
        .states
        .iter()
        .map(|s| system.pool.eval(s.init, &values))
        .collect();
    for (s, v) in system.states.iter().zip(inits) {
        values[s.y.index()] = v;
    }
    values
}
