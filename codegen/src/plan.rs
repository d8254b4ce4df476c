//! The evaluation plan of a system: everything both backends evaluate, computed once.
//!
//! This module owns [`Plan`]: from a `System` it takes the frozen form (discontinuities on
//! their modes' branches), the roots of every evaluation function, the symbolic Jacobians
//! (`jacobian`: G's pattern and the entries of G, ∂F/∂y and ∂F/∂y′), the optional split
//! G = S + U Wᵀ (`low_rank`), the derivatives with respect to parameters and inputs
//! (`parameter_derivatives`) and the cache of parameter-only values with its product split
//! (`derived`). The two backends are thin: `generate` names the plan's values and emits Rust,
//! `interpret` compiles the same expressions into tapes. A change to *what* is evaluated
//! (a new cached value, a different split, another Jacobian) goes here or in the modules
//! it calls, and reaches both backends at once; a change to *how* it is spelled goes in one
//! backend.
//!
//! Invariants: every expression of the plan lives in `jacobians.pool`, a copy of the frozen
//! system's pool extended with the derivatives, the split's and the cache's nodes, so the
//! frozen system's ids mean the same there; the cache's values are ascending (a value comes
//! after the values it contains) and every group of its product split is one of them; the
//! cache covers the hot roots (residuals, the three Jacobians, outputs and the split), and a
//! backend reads it in every evaluation with states, never in those without (initial values,
//! the crossing times of time switches), which compute everything inline.

use std::collections::BTreeSet;

use model_dsl::expr::{ExprId, SymId};
use model_dsl::mechanics::System;

use crate::derived::{self, Cache};
use crate::jacobian::Jacobians;
use crate::low_rank::{self, LowRankSplit};
use crate::parameter_derivatives::ParameterDerivatives;
use crate::trig;

/// One `when` reset of the frozen system: the switch it belongs to, the mode it fires on,
/// and the states it sets with their new values (evaluated from the states before any is set).
#[derive(Clone, Debug)]
pub(crate) struct Reset {
    /// Where the `when` clause is written, for comments and messages.
    pub(crate) name: String,
    pub(crate) switch: usize,
    pub(crate) on_mode: i8,
    pub(crate) targets: Vec<usize>,
    pub(crate) values: Vec<ExprId>,
}

/// The root expressions of every evaluation function but the Jacobians', in the order of
/// their outputs.
#[derive(Clone, Debug)]
pub(crate) struct Roots {
    /// The residual components, in equation order.
    pub(crate) residuals: Vec<ExprId>,
    /// The outputs.
    pub(crate) outputs: Vec<ExprId>,
    /// The initial values, in state order (functions of the parameters alone).
    pub(crate) inits: Vec<ExprId>,
    /// The switching functions, in switch order.
    pub(crate) switches: Vec<ExprId>,
    /// Per switch, the (slope, offset) of a switching function affine in time alone.
    pub(crate) time_switches: Vec<Option<(ExprId, ExprId)>>,
    /// The `when` resets, switch by switch.
    pub(crate) resets: Vec<Reset>,
}

impl Roots {
    fn new(system: &System) -> Roots {
        let resets = system
            .switches
            .iter()
            .enumerate()
            .flat_map(|(switch, s)| {
                s.resets.iter().map(move |r| Reset {
                    name: r.name.clone(),
                    switch,
                    on_mode: r.on_mode,
                    targets: r.assignments.iter().map(|&(state, _)| state).collect(),
                    values: r.assignments.iter().map(|&(_, v)| v).collect(),
                })
            })
            .collect();
        Roots {
            residuals: system.equations.iter().map(|e| e.residual).collect(),
            outputs: system.outputs.iter().map(|o| o.expr).collect(),
            inits: system.states.iter().map(|s| s.init).collect(),
            switches: system.switches.iter().map(|s| s.function).collect(),
            time_switches: system.switches.iter().map(|s| s.time_affine).collect(),
            resets,
        }
    }
}

/// What both backends evaluate for one system (see the module documentation).
pub(crate) struct Plan {
    /// The frozen system (`System::frozen`), whose names, layout and switches the backends
    /// describe.
    pub(crate) system: System,
    /// The roots of the evaluation functions.
    pub(crate) roots: Roots,
    /// G's pattern and the entries of G, ∂F/∂y and ∂F/∂y′, with the pool of every
    /// expression of the plan.
    pub(crate) jacobians: Jacobians,
    /// The split G = S + U Wᵀ, when the system has one.
    pub(crate) low_rank: Option<LowRankSplit>,
    /// The derivatives with respect to the parameters and inputs, and the outputs' with
    /// respect to the state.
    pub(crate) parameters: ParameterDerivatives,
    /// The parameter-only values computed once per parameter set, and the products
    /// evaluated as one of them times their other factors.
    pub(crate) cache: Cache,
}

impl Plan {
    /// The plan of `system`: frozen, differentiated, split and cached.
    pub(crate) fn new(system: &System) -> Plan {
        let mut system = system.frozen();
        trig::share_shifted_angles(&mut system);
        let mut jacobians = Jacobians::new(&system);
        let low_rank = low_rank::split(&system, &mut jacobians.pool, jacobians.c_j);
        let parameters = ParameterDerivatives::new(&system, &mut jacobians.pool);
        let mut extra = low_rank
            .as_ref()
            .map(LowRankSplit::roots)
            .unwrap_or_default();
        extra.extend(parameters.hot_roots());
        let roots = Roots::new(&system);
        let params: BTreeSet<SymId> = system.params.iter().map(|p| p.sym).collect();
        let cache = derived::parameter_only(&params, &roots, &mut jacobians, &extra);
        Plan {
            roots,
            system,
            jacobians,
            low_rank,
            parameters,
            cache,
        }
    }
}
