//! Shifted angles from one sine–cosine pair.
//!
//! This module owns one rewrite of the evaluation plan: where the hot functions take the sine
//! or cosine of several angles that differ from one *base* angle only by parameter-only shifts
//! — a three-phase machine's sin(pθ), sin(pθ − 2π/3) and sin(pθ + 2π/3), and their cosines in
//! the Jacobian — every shifted call is written through the addition theorems,
//!
//!   sin(b + s) = sin b · cos s + cos b · sin s,   cos(b + s) = cos b · cos s − sin b · sin s,
//!
//! so that one evaluation computes sin b and cos b once and the shifts' sines and cosines are
//! parameter-only (cached, or exact numbers such as √3/2). The rewrite is exact in real
//! arithmetic and needs no assumption on the angles; in floating point it moves a value by a
//! few ulps, as reassociating b + s would. It applies to any model, not to a pattern of the
//! paper's: a base is the part of an angle that depends on states, rates or time, a shift the
//! sum of its terms that depend on parameters alone.
//!
//! A base's calls are rewritten only when its angles have at least two distinct shifts
//! (counting a zero shift, the base itself): a single shifted angle costs as much either way.
//! The rewrite runs before the Jacobians are taken, so their derivatives are in sin b and
//! cos b as well. This module knows nothing of either backend.

use std::collections::{BTreeMap, BTreeSet};

use model_dsl::expr::{ExprId, ExprPool, Func, Node, SymId};
use model_dsl::mechanics::System;

/// One sine or cosine of a hot function, with its angle split into base + shift.
struct Call {
    node: ExprId,
    func: Func,
    base: ExprId,
    /// `None` for a zero shift.
    shift: Option<ExprId>,
}

/// Rewrites the residuals and outputs of `system` so that angles sharing a base are
/// evaluated from the base's sine and cosine (see the module documentation).
pub(crate) fn share_shifted_angles(system: &mut System) {
    let params: BTreeSet<SymId> = system.params.iter().map(|p| p.sym).collect();
    let mut roots: Vec<ExprId> = system.equations.iter().map(|e| e.residual).collect();
    roots.extend(system.outputs.iter().map(|o| o.expr));
    let pool = &mut system.pool;
    let calls: Vec<Call> = pool
        .postorder(&roots)
        .into_iter()
        .filter_map(|n| call_of(pool, &params, n))
        .collect();
    let mut shifts: BTreeMap<ExprId, BTreeSet<Option<ExprId>>> = BTreeMap::new();
    for call in &calls {
        shifts.entry(call.base).or_default().insert(call.shift);
    }
    let mut map = BTreeMap::new();
    for call in &calls {
        let Some(shift) = call.shift else {
            continue;
        };
        if shifts[&call.base].len() < 2 {
            continue;
        }
        let (sin_b, cos_b) = (pool.sin(call.base), pool.cos(call.base));
        let (sin_s, cos_s) = (pool.sin(shift), pool.cos(shift));
        let rewritten = if call.func == Func::Sin {
            let a = pool.mul(sin_b, cos_s);
            let b = pool.mul(cos_b, sin_s);
            pool.add(a, b)
        } else {
            let a = pool.mul(cos_b, cos_s);
            let b = pool.mul(sin_b, sin_s);
            pool.sub(a, b)
        };
        map.insert(call.node, rewritten);
    }
    let rewritten = pool.replace_all(&roots, &map);
    let (residuals, outputs) = rewritten.split_at(system.equations.len());
    for (equation, &residual) in system.equations.iter_mut().zip(residuals) {
        equation.residual = residual;
    }
    for (output, &expr) in system.outputs.iter_mut().zip(outputs) {
        output.expr = expr;
    }
}

/// Node `n` as a sine or cosine whose angle varies (depends on something besides the
/// parameters), split into its varying base and its parameter-only shift.
fn call_of(pool: &mut ExprPool, params: &BTreeSet<SymId>, n: ExprId) -> Option<Call> {
    let Node::Call(func @ (Func::Sin | Func::Cos), args) = pool.node(n) else {
        return None;
    };
    let (func, angle) = (*func, args[0]);
    let fixed = |pool: &ExprPool, e: ExprId| pool.free_symbols(e).is_subset(params);
    if fixed(pool, angle) {
        return None;
    }
    let (base, shift) = match pool.node(angle) {
        Node::Add(terms) => {
            let (shift, base): (Vec<ExprId>, Vec<ExprId>) =
                terms.iter().partition(|&&t| fixed(pool, t));
            if shift.is_empty() {
                (angle, None)
            } else {
                (pool.sum(&base), Some(pool.sum(&shift)))
            }
        }
        _ => (angle, None),
    };
    Some(Call {
        node: n,
        func,
        base,
        shift,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The distinct sines and cosines of varying angles reachable from `roots`.
    fn trig_calls(pool: &mut ExprPool, params: &BTreeSet<SymId>, roots: &[ExprId]) -> usize {
        pool.postorder(roots)
            .into_iter()
            .filter(|&n| call_of(pool, params, n).is_some())
            .count()
    }

    /// Three shifted angles of one base leave only sin b and cos b; a lone shifted angle stays;
    /// every residual keeps its value (to round-off) at random points.
    #[test]
    fn shifted_angles_share_the_base_pair_and_keep_their_values() {
        let source = "model three
            param p = 4
            param phi = 0.3
            param J = 1 [kg*m^2]
            param kt = 1 [N*m]
            param T0 = 1 [N*m]
            param m = 1 [kg]
            param k = 1 [N/m]
            param F0 = 1 [N]
            param x0 = 1 [m]
            coord theta [rad] = 0
            coord x [m] = 0
            kinetic = J/2*der(theta)^2 + m/2*der(x)^2
            potential = kt/2*theta^2 + k/2*x^2
            force theta = T0*(sin(p*theta) + sin(p*theta - 2*pi/3) + cos(p*theta + 2*pi/3 + phi))
            force x = F0*sin(x/x0 + 1)
        ";
        let original =
            model_dsl::compile(source, &model_dsl::DeriveOptions::default()).expect("compiles");
        let mut system = original.clone();
        share_shifted_angles(&mut system);
        let params: BTreeSet<SymId> = system.params.iter().map(|p| p.sym).collect();
        let roots: Vec<ExprId> = system.equations.iter().map(|e| e.residual).collect();
        let theta_row = system
            .equations
            .iter()
            .position(|e| e.name == "equation of motion of theta")
            .expect("theta's equation");
        let x_row = system
            .equations
            .iter()
            .position(|e| e.name == "equation of motion of x")
            .expect("x's equation");
        // sin(4θ) and cos(4θ) for θ's equation, sin(x + 1) for x's.
        let pool = &mut system.pool;
        assert_eq!(trig_calls(pool, &params, &roots[theta_row..=theta_row]), 2);
        assert_eq!(trig_calls(pool, &params, &roots[x_row..=x_row]), 1);
        let mut rng = 0x2545_f491_4f6c_dd1d_u64;
        for _ in 0..20 {
            let values: Vec<f64> = (0..pool.n_symbols())
                .map(|_| {
                    rng ^= rng << 13;
                    rng ^= rng >> 7;
                    rng ^= rng << 17;
                    (rng % 10_000) as f64 / 1000.0 - 5.0
                })
                .collect();
            for (e, &after) in original.equations.iter().zip(&roots) {
                let (a, b) = (
                    original.pool.eval(e.residual, &values),
                    pool.eval(after, &values),
                );
                assert!(
                    (a - b).abs() <= 1e-13 * (1.0 + a.abs()),
                    "{}: {a} vs {b}",
                    e.name
                );
            }
        }
    }
}
