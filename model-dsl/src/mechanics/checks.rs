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

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::DMatrix;

use crate::diagnostics::{Diagnostic, Label};
use crate::expr::{ExprId, SymId};
use crate::fields::modal;
use crate::mechanics::lagrange::CoordinateSpans;
use crate::mechanics::system::{EquationKind, StateRole, System};
use crate::resolve::ResolvedModel;

/// The most coordinates of one coupled block of M and K (coordinates joined by entries of
/// either) whose natural frequencies are computed: the dense generalised eigenproblem costs
/// the cube of the block's size (a tenth of a second at this size), and the frequencies of a
/// larger block are left out, with a note.
pub const MAX_MODAL_BLOCK: usize = 500;

/// The groups of the indices `0..n` joined by `edges` (the connected components of that
/// graph), each ascending, ordered by their smallest index. They are the diagonal blocks of a
/// matrix whose nonzero pattern the edges are, after a symmetric permutation: its
/// eigenvalues are those of its blocks, so a sparse matrix (a chain's diagonal mass matrix)
/// costs the cube of its largest block, not of its size.
fn components(n: usize, edges: impl IntoIterator<Item = (usize, usize)>) -> Vec<Vec<usize>> {
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut parent: Vec<usize> = (0..n).collect();
    for (a, b) in edges {
        let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
        // The smaller index is the root, so that groups come out ordered by it.
        parent[ra.max(rb)] = ra.min(rb);
    }
    let mut group_of_root = vec![usize::MAX; n];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for i in 0..n {
        let r = root(&mut parent, i);
        if group_of_root[r] == usize::MAX {
            group_of_root[r] = groups.len();
            groups.push(Vec::new());
        }
        groups[group_of_root[r]].push(i);
    }
    groups
}

/// The rows of the mass matrix: the Lagrange–Maxwell equations of `rows`, each with its
/// entries (column, coefficient, value at the initial state), columns being positions in
/// `rows` (a rate of a state that is not a row is left out).
fn mass_entries(system: &System, rows: &[usize], values: &[f64]) -> Vec<Vec<(usize, ExprId, f64)>> {
    let mut position = vec![None; system.states.len()];
    for (i, &r) in rows.iter().enumerate() {
        position[r] = Some(i);
    }
    rows.iter()
        .map(|&r| {
            system.equations[r]
                .rates
                .iter()
                .filter_map(|&(state, coef)| {
                    position[state].map(|j| (j, coef, system.pool.eval(coef, values)))
                })
                .collect()
        })
        .collect()
}

/// Fills `system.checks` with the symmetry and definiteness of M; a singular or indefinite M
/// at the initial state is an error naming the coordinates involved.
///
/// M is sparse (a chain's is diagonal): symmetry is checked over its entries, and its
/// eigenvalues are those of its coupled blocks, each decomposed densely.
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
    let values = initial_values(system);
    let entries = mass_entries(system, &rows, &values);
    let names: Vec<String> = rows
        .iter()
        .map(|&r| system.states[r].coordinate.clone())
        .collect();
    // Symmetry: every pair (i, j), i < j, with an entry on either side, in ascending order.
    let symbolic: BTreeMap<(usize, usize), ExprId> = entries
        .iter()
        .enumerate()
        .flat_map(|(i, row)| row.iter().map(move |&(j, coef, _)| ((i, j), coef)))
        .collect();
    let pairs: BTreeSet<(usize, usize)> = symbolic
        .keys()
        .filter(|(i, j)| i != j)
        .map(|&(i, j)| (i.min(j), i.max(j)))
        .collect();
    let mut asymmetric = Vec::new();
    for (i, j) in pairs {
        let (upper, lower) = (symbolic.get(&(i, j)), symbolic.get(&(j, i)));
        if upper == lower {
            continue;
        }
        let same = match (upper, lower) {
            (Some(&a), Some(&b)) => {
                let d = system.pool.sub(a, b);
                let d = system.pool.expand(d);
                system.pool.is_zero(d)
            }
            _ => false,
        };
        if !same {
            asymmetric.push((names[i].clone(), names[j].clone()));
        }
    }
    system.checks.mass_coordinates = names.clone();
    system.checks.asymmetric_pairs = asymmetric;

    let mut diagnostics = Vec::new();
    let blocks: [(bool, &str); 2] = [(false, "mass"), (true, "inductance")];
    for (electrical, what) in blocks {
        let in_kind: Vec<bool> = (0..n)
            .map(|i| (system.equations[rows[i]].kind == EquationKind::Voltage) == electrical)
            .collect();
        if !in_kind.contains(&true) {
            continue;
        }
        let finite = entries
            .iter()
            .enumerate()
            .filter(|(i, _)| in_kind[*i])
            .flat_map(|(_, row)| row.iter())
            .filter(|(j, _, _)| in_kind[*j])
            .all(|(_, _, v)| v.is_finite());
        if !finite {
            continue;
        }
        let value = |i: usize, j: usize| {
            entries[i]
                .iter()
                .find(|(col, _, _)| *col == j)
                .map_or(0.0, |&(_, _, v)| v)
        };
        let in_kind = &in_kind;
        let groups = components(
            n,
            entries.iter().enumerate().flat_map(|(i, row)| {
                row.iter()
                    .filter(move |(j, _, _)| in_kind[i] && in_kind[*j])
                    .map(move |&(j, _, _)| (i, j))
            }),
        );
        let mut eigenvalues = Vec::new();
        let mut scaled_largest = 0.0f64;
        // The lowest scaled eigenvalue, with its block and eigenvector.
        let mut lowest: Option<(f64, Vec<usize>, Vec<f64>)> = None;
        for group in groups.into_iter().filter(|g| in_kind[g[0]]) {
            let b = group.len();
            let block = DMatrix::from_fn(b, b, |a, c| {
                0.5 * (value(group[a], group[c]) + value(group[c], group[a]))
            });
            eigenvalues.extend(block.clone().symmetric_eigen().eigenvalues.iter().copied());
            // The verdict comes from the Jacobi-scaled matrix D^(-1/2)·M·D^(-1/2), D = diag(M),
            // whose eigenvalues do not depend on the units of the coordinates: compared
            // unscaled, a tiny beam (kg) next to a heavy rotor (kg·m²) looked singular. A
            // coordinate with a diagonal entry ≤ 0 is left unscaled (M is then not positive
            // definite anyway).
            let scale: Vec<f64> = (0..b)
                .map(|a| {
                    let d = block[(a, a)];
                    if d > 0.0 { 1.0 / d.sqrt() } else { 1.0 }
                })
                .collect();
            let scaled = DMatrix::from_fn(b, b, |a, c| scale[a] * block[(a, c)] * scale[c]);
            let scaled_eigen = scaled.symmetric_eigen();
            scaled_largest = scaled_eigen
                .eigenvalues
                .iter()
                .fold(scaled_largest, |a, &v| a.max(v.abs()));
            let (k, smallest) = scaled_eigen
                .eigenvalues
                .iter()
                .copied()
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .expect("a block is not empty");
            if lowest.as_ref().is_none_or(|(l, _, _)| smallest < *l) {
                let vector = scaled_eigen
                    .eigenvectors
                    .column(k)
                    .iter()
                    .copied()
                    .collect();
                lowest = Some((smallest, group, vector));
            }
        }
        eigenvalues.sort_by(f64::total_cmp);
        let largest = eigenvalues.iter().fold(0.0f64, |a, &v| a.max(v.abs()));
        let smallest = eigenvalues[0];
        let (scaled_smallest, group, vector) = lowest.expect("a kind has a block");
        if scaled_smallest <= 1e-12 * scaled_largest.max(f64::MIN_POSITIVE) {
            let involved: Vec<String> = group
                .iter()
                .zip(&vector)
                .filter(|(_, v)| v.abs() > 0.2)
                .map(|(&i, _)| names[i].clone())
                .collect();
            diagnostics.push(singular_mass_diagnostic(
                model, what, &involved, smallest, largest,
            ));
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

/// The error of a singular or indefinite mass (or inductance) matrix: `involved` are the
/// coordinates of the eigenvector of its lowest eigenvalue.
fn singular_mass_diagnostic(
    model: &ResolvedModel,
    what: &str,
    involved: &[String],
    smallest: f64,
    largest: f64,
) -> Diagnostic {
    let list = involved
        .iter()
        .map(|c| format!("`{c}`"))
        .collect::<Vec<_>>()
        .join(", ");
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
    let message = format!(
        "the {what} matrix is {} at the initial state",
        if smallest < 0.0 {
            "not positive definite"
        } else {
            "singular"
        }
    );
    let note = format!(
        "its smallest eigenvalue is {smallest:e} (largest {largest:e}): the rates of {list} cannot be solved for"
    );
    singular_diagnostic(model, involved, &message, note, &help)
}

/// Fills `system.checks.natural_frequencies_hz`: the frequencies of M q̈ + K q = 0 over the
/// mechanical and modal coordinates, with M their block of the mass matrix and K = ∂²V/∂q∂q,
/// both at the initial state. Left empty when there is no potential energy or no such
/// coordinate, and when the pair has no real frequencies (M singular, which the mass-matrix
/// check reports, or the initial state an unstable equilibrium of V); also when a coupled
/// block of M and K has more than [`MAX_MODAL_BLOCK`] coordinates, with a note.
///
/// K is formed from the derivatives of V that exist (∂V/∂qᵢ mentions only the neighbours of
/// qᵢ in a chain), and the eigenproblem is solved block by block.
pub(crate) fn natural_frequencies(system: &mut System, potential: ExprId) {
    if system.pool.is_zero(potential) {
        return;
    }
    let rows = inertial_rows(system, &[EquationKind::Motion, EquationKind::Modal]);
    if rows.is_empty() {
        return;
    }
    // A dynamic equation's index is the index of its velocity state; its coordinate's position
    // is the position state of the same coordinate.
    let position_of: BTreeMap<&str, SymId> = system
        .states
        .iter()
        .filter(|s| s.role == StateRole::Position)
        .map(|s| (s.coordinate.as_str(), s.y))
        .collect();
    let positions: Vec<SymId> = rows
        .iter()
        .map(|&r| {
            *position_of
                .get(system.states[r].coordinate.as_str())
                .expect("a mechanical coordinate has a position state")
        })
        .collect();
    let mut row_of_symbol = vec![None; system.pool.n_symbols()];
    for (i, q) in positions.iter().enumerate() {
        row_of_symbol[q.index()] = Some(i);
    }
    let values = initial_values(system);
    let n = rows.len();
    let mass = mass_entries(system, &rows, &values);
    let mut stiffness: Vec<Vec<(usize, f64)>> = Vec::with_capacity(n);
    for &qi in &positions {
        let d = system.pool.diff(potential, qi);
        let mut columns: Vec<usize> = system
            .pool
            .symbols_in(d)
            .filter_map(|s| row_of_symbol[s.index()])
            .collect();
        columns.sort_unstable();
        let row = columns
            .into_iter()
            .map(|j| {
                let dd = system.pool.diff(d, positions[j]);
                (j, system.pool.eval(dd, &values))
            })
            .collect();
        stiffness.push(row);
    }
    let groups = components(
        n,
        mass.iter()
            .enumerate()
            .flat_map(|(i, row)| row.iter().map(move |&(j, _, _)| (i, j)))
            .chain(
                stiffness
                    .iter()
                    .enumerate()
                    .flat_map(|(i, row)| row.iter().map(move |&(j, _)| (i, j))),
            ),
    );
    if let Some(largest) = groups.iter().map(Vec::len).max()
        && largest > MAX_MODAL_BLOCK
    {
        system.checks.natural_frequencies_note = Some(format!(
            "not computed: {largest} coordinates are coupled (more than {MAX_MODAL_BLOCK})"
        ));
        return;
    }
    let mut omega_squared = Vec::with_capacity(n);
    let mut local = vec![usize::MAX; n];
    for group in groups {
        for (a, &i) in group.iter().enumerate() {
            local[i] = a;
        }
        let b = group.len();
        let dense = |entries: &mut dyn Iterator<Item = (usize, usize, f64)>| {
            let mut m = vec![vec![0.0; b]; b];
            for (i, j, v) in entries {
                m[local[i]][local[j]] = v;
            }
            m
        };
        let m = dense(
            &mut group
                .iter()
                .flat_map(|&i| mass[i].iter().map(move |&(j, _, v)| (i, j, v))),
        );
        let k = dense(
            &mut group
                .iter()
                .flat_map(|&i| stiffness[i].iter().map(move |&(j, v)| (i, j, v))),
        );
        match modal::omega_squared(&m, &k) {
            Ok(values) => omega_squared.extend(values),
            Err(_) => return,
        }
    }
    omega_squared.sort_by(f64::total_cmp);
    if let Ok(frequencies) = modal::frequencies_hz(omega_squared) {
        system.checks.natural_frequencies_hz = frequencies;
    }
}

/// The smallest singular value of a square matrix relative to its largest, after equilibrating
/// rows and then columns by their largest entries (so that units do not decide), with the right
/// singular vector of the smallest one. `None` for an empty or non-finite matrix.
///
/// The matrix is given by its `entries` (row, column, value) over `n` rows and columns: its
/// singular values are those of its blocks (the rows and columns joined by entries), each
/// decomposed densely (a block with more columns than rows is singular, with a null vector
/// in its columns).
fn relative_singularity(n: usize, entries: &[(usize, usize, f64)]) -> Option<(f64, Vec<f64>)> {
    if n == 0 || !entries.iter().all(|(_, _, v)| v.is_finite()) {
        return None;
    }
    // Rows are the nodes 0..n, columns n..2n.
    let groups = components(2 * n, entries.iter().map(|&(i, j, _)| (i, n + j)));
    let mut by_row: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for &(i, j, v) in entries {
        by_row[i].push((j, v));
    }
    let mut largest = 0.0f64;
    let mut lowest: Option<(f64, Vec<usize>, Vec<f64>)> = None;
    let mut local = vec![usize::MAX; 2 * n];
    for group in groups {
        let block_rows: Vec<usize> = group.iter().copied().filter(|&i| i < n).collect();
        let block_cols: Vec<usize> = group.iter().filter(|&&i| i >= n).map(|&i| i - n).collect();
        if block_cols.is_empty() {
            // A row without entries: its deficiency shows in a block with more columns.
            continue;
        }
        for (a, &i) in block_rows.iter().enumerate() {
            local[i] = a;
        }
        for (c, &j) in block_cols.iter().enumerate() {
            local[n + j] = c;
        }
        // At least as many rows as columns: a block with fewer rows gets zero rows, whose
        // zero singular values are the deficiency of the whole matrix.
        let (r, c) = (block_rows.len().max(block_cols.len()), block_cols.len());
        let mut m = DMatrix::<f64>::zeros(r, c);
        for &i in &block_rows {
            for &(j, v) in &by_row[i] {
                m[(local[i], local[n + j])] = v;
            }
        }
        for mut row in m.row_iter_mut() {
            let big = row.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if big > 0.0 {
                row /= big;
            }
        }
        for mut col in m.column_iter_mut() {
            let big = col.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if big > 0.0 {
                col /= big;
            }
        }
        let svd = m.svd(false, true);
        let v_t = svd.v_t?;
        let (k, smallest) = svd
            .singular_values
            .iter()
            .copied()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        largest = svd.singular_values.iter().fold(largest, |a, &v| a.max(v));
        if lowest.as_ref().is_none_or(|(l, _, _)| smallest < *l) {
            lowest = Some((smallest, block_cols, v_t.row(k).iter().copied().collect()));
        }
    }
    let (smallest, cols, vector) = lowest?;
    let ratio = if largest > 0.0 {
        smallest / largest
    } else {
        0.0
    };
    let mut full = vec![0.0; n];
    for (&j, v) in cols.iter().zip(vector) {
        full[j] = v;
    }
    Some((ratio, full))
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
///
/// Both matrices are formed from the derivatives that exist (the symbols each residual
/// mentions) and decomposed block by block.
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
    let mut column_of_symbol = vec![None; system.pool.n_symbols()];
    for (b, &j) in differential_first.iter().enumerate() {
        column_of_symbol[system.states[j].yp.index()] = Some(b);
    }
    let mut block = Vec::new();
    for (a, &i) in differential_first.iter().enumerate() {
        let residual = system.equations[i].residual;
        let columns: BTreeSet<usize> = system
            .pool
            .symbols_in(residual)
            .filter_map(|s| column_of_symbol[s.index()])
            .collect();
        for b in columns {
            let d = system
                .pool
                .diff(residual, system.states[differential_first[b]].yp);
            block.push((a, b, system.pool.eval(d, &values)));
        }
    }
    if let Some((ratio, vector)) = relative_singularity(k, &block) {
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
    let mut column_of_symbol = vec![None; system.pool.n_symbols()];
    for (j, state) in system.states.iter().enumerate() {
        let sym = if state.differential {
            state.yp
        } else {
            state.y
        };
        column_of_symbol[sym.index()] = Some(j);
    }
    let mut whole = Vec::new();
    for i in 0..n {
        let residual = system.equations[i].residual;
        let columns: BTreeSet<usize> = pool
            .symbols_in(residual)
            .filter_map(|s| column_of_symbol[s.index()])
            .collect();
        for j in columns {
            let state = &system.states[j];
            let sym = if state.differential {
                state.yp
            } else {
                state.y
            };
            let d = pool.diff(residual, sym);
            whole.push((i, j, pool.eval(d, &values)));
        }
    }
    if diagnostics.is_empty()
        && let Some((ratio, vector)) = relative_singularity(n, &whole)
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
    let spans = CoordinateSpans::new(model);
    let span = involved
        .first()
        .and_then(|c| spans.get(c))
        .unwrap_or(model.name_span);
    // One label per place: the modal coordinates of a field, and the members of a family,
    // share their statement.
    let mut secondary: Vec<Label> = Vec::new();
    for at in involved.iter().skip(1).filter_map(|c| spans.get(c)) {
        if at != span && secondary.iter().all(|l| l.span != at) {
            secondary.push(Label {
                span: at,
                message: "also involved".to_string(),
            });
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The dense computation that `relative_singularity` does block by block: equilibrate
    /// rows, then columns, and compare the extreme singular values.
    fn dense_ratio(n: usize, entries: &[(usize, usize, f64)]) -> f64 {
        let mut m = DMatrix::<f64>::zeros(n, n);
        for &(i, j, v) in entries {
            m[(i, j)] = v;
        }
        for mut row in m.row_iter_mut() {
            let big = row.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if big > 0.0 {
                row /= big;
            }
        }
        for mut col in m.column_iter_mut() {
            let big = col.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if big > 0.0 {
                col /= big;
            }
        }
        let values = m.singular_values();
        let largest = values.iter().fold(0.0f64, |a, &v| a.max(v));
        let smallest = values.iter().fold(f64::INFINITY, |a, &v| a.min(v));
        if largest > 0.0 {
            smallest / largest
        } else {
            0.0
        }
    }

    #[test]
    fn components_are_the_connected_groups_in_order() {
        let groups = components(7, [(5, 1), (2, 3), (3, 6)]);
        assert_eq!(groups, [vec![0], vec![1, 5], vec![2, 3, 6], vec![4]]);
        assert!(components(0, []).is_empty());
    }

    #[test]
    fn block_singular_values_are_those_of_the_whole_matrix() {
        // Pseudo-random sparse matrices, some structurally singular (an empty column, two
        // rows in one column), some numerically (two equal rows).
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for case in 0..200 {
            let n = 1 + (next() % 12) as usize;
            let mut entries: BTreeMap<(usize, usize), f64> = BTreeMap::new();
            let density = 1 + next() % 3;
            for i in 0..n {
                for j in 0..n {
                    if next() % (2 * density + 1) == 0 || (i == j && next() % 4 != 0) {
                        let v = (next() % 2000) as f64 / 100.0 - 10.0;
                        entries.insert((i, j), v);
                    }
                }
            }
            if case % 7 == 0 && n > 1 {
                // Row 1 a copy of row 0.
                entries.retain(|&(i, _), _| i != 1);
                let row0: Vec<(usize, f64)> = entries
                    .iter()
                    .filter(|((i, _), _)| *i == 0)
                    .map(|(&(_, j), &v)| (j, v))
                    .collect();
                for (j, v) in row0 {
                    entries.insert((1, j), v);
                }
            }
            let entries: Vec<(usize, usize, f64)> =
                entries.into_iter().map(|((i, j), v)| (i, j, v)).collect();
            let (ratio, vector) = relative_singularity(n, &entries).expect("finite");
            let expected = dense_ratio(n, &entries);
            assert!(
                (ratio - expected).abs() <= 1e-10 * expected.max(1e-3),
                "case {case}: {ratio} against {expected} for {entries:?}"
            );
            assert_eq!(vector.len(), n);
            let norm = vector.iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!((norm - 1.0).abs() < 1e-9, "a unit singular vector: {norm}");
        }
        assert_eq!(relative_singularity(0, &[]), None);
        assert_eq!(relative_singularity(1, &[(0, 0, f64::NAN)]), None);
    }
}
