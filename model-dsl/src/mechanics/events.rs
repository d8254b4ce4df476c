//! The `when` events of a model: each condition as a function that becomes positive when it
//! fires, and the states it resets, found in the laid-out system. A reset of something that
//! is not a state (the rate of a coordinate without inertia, a cyclic charge), or a reset value
//! that uses a rate the system does not have before the event, is an error.

use crate::diagnostics::{Diagnostic, Label, Span};
use crate::expr::SymId;
use crate::mechanics::lower::Lowering;
use crate::mechanics::system::{SysEvent, SysState};
use crate::resolve::{ResetTarget, ResolvedModel};

/// The events of `model`, in the order written, each reset by its state's index in `states`
/// (the complete layout of the coordinates and user states); the errors go to `diagnostics`
/// and their resets are left out.
pub(crate) fn events(
    low: &mut Lowering<'_>,
    model: &ResolvedModel,
    states: &[SysState],
    diagnostics: &mut Vec<Diagnostic>,
) -> Vec<SysEvent> {
    let rates: Vec<SymId> = states.iter().map(|s| s.yp).collect();
    let mut events = Vec::new();
    for w in &model.events {
        let (l, r) = (low.lower(&w.lhs), low.lower(&w.rhs));
        let function = if w.greater {
            low.pool.sub(l, r)
        } else {
            low.pool.sub(r, l)
        };
        let mut resets = Vec::new();
        for reset in &w.resets {
            let (sym, what) = match reset.target {
                ResetTarget::Coord(i) => {
                    let c = low.coord_of_decl[i];
                    (low.coords[c].pos, low.coords[c].name.clone())
                }
                ResetTarget::Rate(i) => {
                    let c = low.coord_of_decl[i];
                    (low.coords[c].vel, format!("der({})", low.coords[c].name))
                }
                ResetTarget::State(i) => (low.extras[i].0, model.states[i].name.clone()),
            };
            let value = low.lower(&reset.value);
            match states.iter().position(|s| s.y == sym) {
                Some(state) => resets.push((state, value)),
                None => diagnostics.push(not_a_state(&what, reset.span)),
            }
            if rates.iter().any(|&yp| low.pool.depends_on(value, yp)) {
                diagnostics.push(reset_uses_a_rate(reset.span));
            }
        }
        let condition = format!(
            "when {} {} {}",
            low.pool.display(l),
            if w.greater { ">" } else { "<" },
            low.pool.display(r)
        );
        events.push(SysEvent {
            name: condition,
            function,
            resets,
        });
    }
    events
}

/// The error of a reset of `what`, which the equations decide.
fn not_a_state(what: &str, span: Span) -> Diagnostic {
    Diagnostic {
        message: format!("`{what}` is not a state of the derived system"),
        primary: Label {
            span,
            message: "cannot be reset".to_string(),
        },
        secondary: Vec::new(),
        notes: vec![format!(
            "the equations decide `{what}`: the rate of a coordinate without inertia, or a charge that appears only through its current"
        )],
        help: Some("reset a coordinate with inertia, its velocity, or a `state`".to_string()),
    }
}

/// The error of a reset value that uses the rate of a state.
fn reset_uses_a_rate(span: Span) -> Diagnostic {
    Diagnostic {
        message: "a reset value uses a rate that is not a state".to_string(),
        primary: Label {
            span,
            message: "uses the rate of a coordinate without inertia or of a `state`".to_string(),
        },
        secondary: Vec::new(),
        notes: vec!["a reset is evaluated from the states just before the event".to_string()],
        help: Some(
            "write the new value in terms of coordinates, velocities and states".to_string(),
        ),
    }
}
