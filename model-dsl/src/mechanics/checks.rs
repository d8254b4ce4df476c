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
    let rows: Vec<usize> = system
        .equations
        .iter()
        .enumerate()
        .filter(|(_, e)| {
            matches!(
                e.kind,
                EquationKind::Motion | EquationKind::Modal | EquationKind::Voltage
            )
        })
        .map(|(i, _)| i)
        .collect();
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
            let secondary = involved
                .iter()
                .skip(1)
                .filter_map(|c| coordinate_span(model, c))
                .map(|span| Label {
                    span,
                    message: "also involved".to_string(),
                })
                .collect();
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
                help: Some(format!(
                    "give {list} a kinetic (or magnetic) energy that is quadratic in its rate"
                )),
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
    let rows: Vec<usize> = system
        .equations
        .iter()
        .enumerate()
        .filter(|(_, e)| matches!(e.kind, EquationKind::Motion | EquationKind::Modal))
        .map(|(i, _)| i)
        .collect();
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
