//! Discontinuities as switches: the frozen form of a system that the solver integrates.
//!
//! `sign`, `step`, `abs`, `min` and `max` of an expression that can change during a run (one
//! that depends on time, a state or a rate) make the residual non-smooth where that expression
//! crosses zero. An error-controlled multistep method must not step across such a point: its
//! interpolating polynomial assumes smoothness, and near the point the step size collapses
//! (the "step size too small" of a limiter or a set-point step). The classical remedy, used by
//! Modelica tools and DASSL/IDA drivers alike (Cellier & Kofman, *Continuous System
//! Simulation*, ch. 9), is to evaluate the model on a *frozen branch* and let the solver find
//! the crossings:
//!
//! - every distinct switching function g_k (the argument of `sign`/`step`/`abs`, the
//!   difference a − b of `min(a, b)`/`max(a, b)`; g and −g are one switch) gets a mode symbol
//!   m_k ∈ {−1, 0, 1};
//! - the residual, outputs and switching functions are rewritten in the modes: `sign(g)` → m,
//!   `step(g)` → step(m), `abs(g)` → m·g, `min(a, b)` → s·b + (1 − s)·a and `max(a, b)` →
//!   s·a + (1 − s)·b with s = step(m); inner switches are frozen first, so g_k itself is
//!   smooth on the current branches;
//! - the runtime locates the zeros of g_k by root finding (or, for a g_k affine in time alone,
//!   stops at its crossing time exactly) and restarts on the new branch.
//!
//! Between events the frozen system is as smooth as its smooth parts, and its symbolic
//! Jacobian is that of the active branch (the modes are constants to differentiation).
//! Expressions of parameters alone stay as written: they cannot switch during a run.

use std::collections::HashMap;

use crate::expr::{ExprId, ExprPool, Func, Node, SymId};
use crate::mechanics::system::System;

/// One switch of a frozen system.
#[derive(Clone, Debug)]
pub struct Switch {
    /// The discontinuous call as written in the derived equations, and where it first
    /// occurs, e.g. "sign(der(x)) in the equation of motion of x".
    pub name: String,
    /// The switching function g_k, on the frozen branches of the switches inside it.
    pub function: ExprId,
    /// The mode symbol m_k: 1 on the branch g_k > 0, −1 on g_k < 0, 0 at g_k = 0 exactly.
    pub mode: SymId,
    /// For g_k = a·t + b with a and b expressions of the parameters alone: (a, b), so that the
    /// crossing time −b/a is known without root finding.
    pub time_affine: Option<(ExprId, ExprId)>,
    /// The `when` events on this switch.
    pub resets: Vec<SwitchReset>,
}

/// A `when` event as the reset of a switch.
#[derive(Clone, Debug)]
pub struct SwitchReset {
    /// The event as written, e.g. "when h < 0".
    pub name: String,
    /// The mode the switch takes when the event fires (its condition becomes true).
    pub on_mode: i8,
    /// (state index, new value), evaluated from the states before any is set.
    pub assignments: Vec<(usize, ExprId)>,
}

/// The most characters of a switch's name taken from the call's text.
const NAME_CHARS: usize = 72;

impl System {
    /// The frozen form of the system: residuals, outputs and every switching function
    /// rewritten in mode symbols (see the module documentation), with [`System::switches`]
    /// filled. A system without discontinuities is returned unchanged (and with no switches).
    /// Printing uses the system as derived; code generation and the interpreter use this.
    pub fn frozen(&self) -> System {
        let mut system = self.clone();
        if !system.switches.is_empty() {
            return system;
        }
        if system.events.is_empty() && !has_discontinuity(&system) {
            return system;
        }
        let mut freezer = Freezer {
            params: self.params.iter().map(|p| p.sym).collect(),
            map: HashMap::default(),
            index: HashMap::default(),
            switches: Vec::new(),
        };
        for k in 0..system.equations.len() {
            let place = format!("in the {}", system.equations[k].name);
            let residual = system.equations[k].residual;
            system.equations[k].residual = freezer.freeze(&mut system.pool, residual, &place);
        }
        for k in 0..system.outputs.len() {
            let place = format!("in output `{}`", system.outputs[k].name);
            let expr = system.outputs[k].expr;
            system.outputs[k].expr = freezer.freeze(&mut system.pool, expr, &place);
        }
        for k in 0..system.inputs.len() {
            let place = format!(
                "in the derivatives with respect to input `{}`",
                system.inputs[k].name
            );
            let mut input = system.inputs[k].clone();
            for d in input
                .residual_derivatives
                .iter_mut()
                .chain(input.output_derivatives.iter_mut())
            {
                *d = freezer.freeze(&mut system.pool, *d, &place);
            }
            system.inputs[k] = input;
        }
        for event in self.events.clone() {
            let function = freezer.freeze(&mut system.pool, event.function, &event.name);
            let assignments = event
                .resets
                .iter()
                .map(|&(state, value)| {
                    (state, freezer.freeze(&mut system.pool, value, &event.name))
                })
                .collect();
            let (k, orientation) = freezer.switch_of(&mut system.pool, function, &event.name);
            freezer.switches[k].resets.push(SwitchReset {
                name: event.name.clone(),
                on_mode: orientation,
                assignments,
            });
        }
        let time = system.time;
        let state_syms: Vec<SymId> = system.states.iter().flat_map(|s| [s.y, s.yp]).collect();
        let modes: Vec<SymId> = freezer.switches.iter().map(|s| s.mode).collect();
        for switch in &mut freezer.switches {
            switch.time_affine =
                time_affine(&mut system.pool, switch.function, time, &state_syms, &modes);
        }
        system.switches = freezer.switches;
        system
    }
}

/// The rewriting state: the memo of frozen nodes and the switches found so far.
struct Freezer {
    params: Vec<SymId>,
    map: HashMap<ExprId, ExprId>,
    /// Switching function (in its canonical orientation) → switch index.
    index: HashMap<ExprId, usize>,
    switches: Vec<Switch>,
}

impl Freezer {
    fn freeze(&mut self, pool: &mut ExprPool, root: ExprId, place: &str) -> ExprId {
        for n in pool.postorder(&[root]) {
            if self.map.contains_key(&n) {
                continue;
            }
            let node = pool.node(n).clone();
            let children: Vec<ExprId> = node.children().map(|c| self.map[&c]).collect();
            let frozen = match &node {
                Node::Call(f @ (Func::Sign | Func::Step | Func::Abs), _) => {
                    self.switch(pool, n, *f, children[0], None, place)
                }
                Node::Call(f @ (Func::Min | Func::Max), _) => {
                    let g = pool.sub(children[0], children[1]);
                    self.switch(pool, n, *f, g, Some((children[0], children[1])), place)
                }
                _ => None,
            };
            let result = match frozen {
                Some(e) => e,
                None if node.children().next().is_none() => n,
                None => pool.with_children(&node, &children),
            };
            self.map.insert(n, result);
        }
        self.map[&root]
    }

    /// The switch of the switching function `g` (frozen), made on first use with the name
    /// `name`, and the orientation of g relative to the switch's function (g and −g share
    /// one switch).
    fn switch_of(&mut self, pool: &mut ExprPool, g: ExprId, name: &str) -> (usize, i8) {
        let minus_g = pool.neg(g);
        let (canonical, orientation) = if g.index() <= minus_g.index() {
            (g, 1)
        } else {
            (minus_g, -1)
        };
        let k = match self.index.get(&canonical) {
            Some(&k) => k,
            None => {
                let k = self.switches.len();
                let mode = pool.new_symbol(&format!("mode_{}", k + 1));
                self.switches.push(Switch {
                    name: name.to_string(),
                    function: canonical,
                    mode,
                    time_affine: None,
                    resets: Vec::new(),
                });
                self.index.insert(canonical, k);
                k
            }
        };
        (k, orientation)
    }

    /// The frozen form of a discontinuous call `original` of `f` with switching function `g`
    /// (frozen already), or `None` when g is fixed by the parameters.
    fn switch(
        &mut self,
        pool: &mut ExprPool,
        original: ExprId,
        f: Func,
        g: ExprId,
        operands: Option<(ExprId, ExprId)>,
        place: &str,
    ) -> Option<ExprId> {
        if pool.free_symbols(g).iter().all(|s| self.params.contains(s)) {
            return None;
        }
        let mut text = pool.display(original).to_string();
        if text.chars().count() > NAME_CHARS {
            text = text.chars().take(NAME_CHARS).collect::<String>() + "…";
        }
        let (k, orientation) = self.switch_of(pool, g, &format!("{text} {place}"));
        let m = pool.sym(self.switches[k].mode);
        let sign = if orientation == 1 { m } else { pool.neg(m) };
        let step = pool.call(Func::Step, &[sign]);
        Some(match f {
            Func::Sign => sign,
            Func::Step => step,
            Func::Abs => pool.mul(sign, g),
            Func::Min | Func::Max => {
                let (a, b) = operands.expect("min and max have two operands");
                // s = 1 on the branch a > b.
                let one = pool.one();
                let not_step = pool.sub(one, step);
                let (when_greater, otherwise) = if f == Func::Min { (b, a) } else { (a, b) };
                let x = pool.mul(step, when_greater);
                let y = pool.mul(not_step, otherwise);
                pool.add(x, y)
            }
            _ => unreachable!("only discontinuous functions are switches"),
        })
    }
}

/// Whether any residual or output contains a discontinuous function.
fn has_discontinuity(system: &System) -> bool {
    let roots: Vec<ExprId> = system
        .equations
        .iter()
        .map(|e| e.residual)
        .chain(system.outputs.iter().map(|o| o.expr))
        .collect();
    system.pool.postorder(&roots).into_iter().any(|n| {
        matches!(
            system.pool.node(n),
            Node::Call(
                Func::Sign | Func::Step | Func::Abs | Func::Min | Func::Max,
                _
            )
        )
    })
}

/// (a, b) with g = a·t + b, when g depends on time and parameters only, affinely.
fn time_affine(
    pool: &mut ExprPool,
    g: ExprId,
    time: SymId,
    states: &[SymId],
    modes: &[SymId],
) -> Option<(ExprId, ExprId)> {
    let free = pool.free_symbols(g);
    if !free.contains(&time) || free.iter().any(|s| states.contains(s) || modes.contains(s)) {
        return None;
    }
    let a = pool.diff(g, time);
    if pool.depends_on(a, time) {
        return None;
    }
    let zero = pool.zero();
    let map = std::iter::once((time, zero)).collect();
    let b = pool.subst(g, &map);
    Some((a, b))
}
