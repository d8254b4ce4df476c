//! Inputs: quantities whose value the model file gives (`input u_a [V] = U*sin(2*pi*f*t)`)
//! and an analysis may perturb.
//!
//! Lowering writes every use of an input as u₀ + δu, with δu a symbol of its own
//! (`Lowering::input_deltas`), so that the derivation carries the perturbation through the
//! Lagrange–Maxwell equations like any other quantity. [`separate`] then takes, for every
//! input, the derivatives of the residual and of the outputs with respect to δu, and sets δu
//! to zero everywhere: the system that leaves the derivation is the model as written, and the
//! derivatives are what a linearisation needs for B and D.
//!
//! An input must not appear in a momentum ∂L/∂ṙ (a kinetic energy or magnetic co-energy that
//! depends on it together with a rate): its equation would then contain the input's rate,
//! which a perturbation taken as a constant δu leaves out. [`check_momenta`] refuses that.

use std::collections::BTreeMap;

use crate::diagnostics::Diagnostic;
use crate::expr::{ExprId, ExprPool, SymId};
use crate::resolve::ResolvedModel;

use super::system::{SysInput, System};

/// Reports every input that a momentum ∂L/∂ṙ depends on; `momenta` are the coordinates'
/// names with their momenta.
pub(crate) fn check_momenta(
    pool: &ExprPool,
    model: &ResolvedModel,
    deltas: &[SymId],
    momenta: &[(&str, ExprId)],
    diagnostics: &mut Vec<Diagnostic>,
) {
    for (k, &delta) in deltas.iter().enumerate() {
        let Some(&(coord, _)) = momenta
            .iter()
            .find(|&&(_, p)| pool.free_symbols(p).contains(&delta))
        else {
            continue;
        };
        let decl = &model.lets[model.inputs[k]];
        diagnostics.push(
            Diagnostic::error(
                format!(
                    "the input `{}` appears in the momentum of `{coord}`: an input cannot be part of a kinetic energy or magnetic co-energy that depends on a rate",
                    decl.name
                ),
                decl.span,
                "this input",
            )
            .with_note(format!(
                "d/dt(∂L/∂der({coord})) would contain the input's rate, which a linearisation about a constant input leaves out"
            ))
            .with_help(format!(
                "let `{}` act through a `force`, a `voltage`, the potential or electric energy, or make it a `let`",
                decl.name
            )),
        );
    }
}

/// Moves the inputs out of `system`: records, per input, its value u₀ (`values`), the
/// derivatives of every residual and output with respect to its perturbation, and then sets
/// every perturbation to zero in every expression of the system.
pub(crate) fn separate(
    system: &mut System,
    model: &ResolvedModel,
    deltas: &[SymId],
    values: &[ExprId],
) {
    if deltas.is_empty() {
        return;
    }
    let pool = &mut system.pool;
    let mut inputs: Vec<SysInput> = Vec::new();
    for (k, &delta) in deltas.iter().enumerate() {
        let decl = &model.lets[model.inputs[k]];
        let residual_derivatives = system
            .equations
            .iter()
            .map(|e| pool.diff(e.residual, delta))
            .collect();
        let output_derivatives = system
            .outputs
            .iter()
            .map(|o| pool.diff(o.expr, delta))
            .collect();
        inputs.push(SysInput {
            name: decl.name.clone(),
            unit: decl.unit.to_string(),
            description: decl.description.clone(),
            value: values[k],
            residual_derivatives,
            output_derivatives,
        });
    }
    // Every expression of the system, in one substitution so that shared subexpressions are
    // rebuilt once; `slots` says where each goes back.
    let mut roots: Vec<ExprId> = Vec::new();
    for e in &system.equations {
        roots.extend([e.residual, e.rest, e.source]);
        roots.extend(e.rates.iter().map(|&(_, c)| c));
    }
    roots.extend(system.outputs.iter().map(|o| o.expr));
    roots.extend(system.states.iter().map(|s| s.init));
    for e in &system.events {
        roots.push(e.function);
        roots.extend(e.resets.iter().map(|&(_, v)| v));
    }
    roots.extend(system.checks.energy);
    roots.extend(system.checks.power);
    for u in &inputs {
        roots.push(u.value);
        roots.extend(&u.residual_derivatives);
        roots.extend(&u.output_derivatives);
    }
    let zero = pool.zero();
    let map: BTreeMap<SymId, ExprId> = deltas.iter().map(|&d| (d, zero)).collect();
    let new = pool.subst_all(&roots, &map);
    let mut next = new.into_iter();
    let mut take = || next.next().expect("one substituted root per root");
    for e in &mut system.equations {
        e.residual = take();
        e.rest = take();
        e.source = take();
        for (_, c) in &mut e.rates {
            *c = take();
        }
    }
    for o in &mut system.outputs {
        o.expr = take();
    }
    for s in &mut system.states {
        s.init = take();
    }
    for e in &mut system.events {
        e.function = take();
        for (_, v) in &mut e.resets {
            *v = take();
        }
    }
    if let Some(energy) = &mut system.checks.energy {
        *energy = take();
    }
    if let Some(power) = &mut system.checks.power {
        *power = take();
    }
    for u in &mut inputs {
        u.value = take();
        for d in &mut u.residual_derivatives {
            *d = take();
        }
        for d in &mut u.output_derivatives {
            *d = take();
        }
    }
    system.inputs = inputs;
}
