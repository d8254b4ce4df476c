//! The energy audit: the energy function E = Σ ṙ·∂L/∂ṙ − L, the supplied power
//! P = Σ Q_r·ṙ − Σ ṙ·∂F/∂ṙ − ∂L/∂t (with dE/dt = P along solutions), and the supplied-work
//! state W (W′ = P) that the compiler adds so that E − E(0) − W = 0 can be checked along a
//! run; and the jump of W at the resets of events. This module only adds to a laid-out
//! system: it decides no other state.

use std::collections::BTreeMap;

use crate::expr::{ExprId, SymId};
use crate::mechanics::lagrange::Equations;
use crate::mechanics::layout::Layout;
use crate::mechanics::lower::Lowering;
use crate::mechanics::system::{
    Checks, EquationKind, StateRole, SysEquation, SysEvent, SysOutput, SysState,
};

/// The energy function and the supplied power of a model with a Lagrangian, and, unless
/// [`audit_obstacle`] finds a reason to leave it out (kept as the note of the checks), the
/// supplied-work state with its equation W′ − P = 0 appended to `layout` and the outputs
/// `energy`, `power` and `energy_audit` appended to `outputs`. The checks returned hold the
/// energy and the power (or the note) and nothing else.
pub(crate) fn energy_audit(
    low: &mut Lowering<'_>,
    eqs: &Equations,
    layout: &mut Layout,
    outputs: &mut Vec<SysOutput>,
) -> Checks {
    let mut checks = Checks::default();
    let (lagrangian, dissipation) = (eqs.lagrangian, eqs.energies.dissipation);
    let mut energy_terms = Vec::new();
    let mut power_terms = Vec::new();
    for (c, &source) in eqs.sources.iter().enumerate() {
        let vel = low.coords[c].vel;
        let v = low.pool.sym(vel);
        let momentum = low.pool.diff(lagrangian, vel);
        energy_terms.push(low.pool.mul(v, momentum));
        power_terms.push(low.pool.mul(source, v));
        let d_diss = low.pool.diff(dissipation, vel);
        let loss = low.pool.mul(v, d_diss);
        power_terms.push(low.pool.neg(loss));
    }
    let explicit_time = low.pool.diff(lagrangian, low.time);
    power_terms.push(low.pool.neg(explicit_time));
    // A user state inside an energy changes E along its own equation, as an input would:
    // dE/dt gains −∂L/∂s·s′, which the supplied power counts.
    for &(y, yp) in &low.extras {
        if low.pool.depends_on(lagrangian, y) {
            let d = low.pool.diff(lagrangian, y);
            let rate = low.pool.sym(yp);
            let term = low.pool.mul(d, rate);
            power_terms.push(low.pool.neg(term));
        }
    }
    let sum_vp = low.pool.sum(&energy_terms);
    let energy = low.pool.sub(sum_vp, lagrangian);
    let power = low.pool.sum(&power_terms);
    if let Some(note) = audit_obstacle(low, &layout.states, lagrangian, energy, power) {
        checks.audit_note = Some(note);
        return checks;
    }
    let energy0 = low.pool.subst(energy, &layout.init);

    let zero = low.pool.zero();
    let work = low.pool.new_symbol("W_supplied");
    let work_rate = low.pool.new_symbol("W_supplied'");
    let w = low.pool.sym(work);
    let wp = low.pool.sym(work_rate);
    let residual = low.pool.sub(wp, power);
    layout.states.push(SysState {
        name: "W_supplied".to_string(),
        coordinate: "energy audit".to_string(),
        role: StateRole::Work,
        unit: "J".to_string(),
        differential: true,
        y: work,
        yp: work_rate,
        init: zero,
    });
    let one = low.pool.one();
    layout.equations.push(SysEquation {
        name: "supplied work".to_string(),
        kind: EquationKind::Work,
        residual,
        rates: vec![(layout.states.len() - 1, one)],
        rest: low.pool.neg(power),
        source: zero,
    });
    let drift = {
        let p = &mut low.pool;
        let a = p.sub(energy, energy0);
        p.sub(a, w)
    };
    outputs.push(SysOutput {
        name: "energy".to_string(),
        unit: "J".to_string(),
        description: Some("E = Σ ṙ·∂L/∂ṙ − L".to_string()),
        expr: energy,
    });
    outputs.push(SysOutput {
        name: "power".to_string(),
        unit: "W".to_string(),
        description: Some("P = Σ Q·ṙ + Σ u·i − Σ ṙ·∂F/∂ṙ − ∂L/∂t, so that dE/dt = P".to_string()),
        expr: power,
    });
    outputs.push(SysOutput {
        name: "energy_audit".to_string(),
        unit: "J".to_string(),
        description: Some("E(t) − E(0) − ∫ P dt, zero along exact solutions".to_string()),
        expr: drift,
    });
    checks.energy = Some(energy);
    checks.power = Some(power);
    checks
}

/// A reset changes the energy at an instant (an impact with restitution e keeps e² of the
/// kinetic energy): the supplied-work state takes the jump, W ↦ W + E(after) − E(before), as
/// one more reset of every event, so that the audit E − E(0) − W stays zero across events.
/// Nothing happens without an audited energy (`energy` `None`, or no work state).
pub(crate) fn work_jumps(
    low: &mut Lowering<'_>,
    energy: Option<ExprId>,
    states: &[SysState],
    events: &mut [SysEvent],
) {
    let (Some(energy), Some(work)) = (
        energy,
        states.iter().position(|s| s.role == StateRole::Work),
    ) else {
        return;
    };
    for event in events {
        let map: BTreeMap<SymId, ExprId> = event
            .resets
            .iter()
            .map(|&(state, value)| (states[state].y, value))
            .collect();
        let after = low.pool.subst(energy, &map);
        let jump = low.pool.sub(after, energy);
        let w = low.pool.sym(states[work].y);
        let value = low.pool.add(w, jump);
        event.resets.push((work, value));
    }
}

/// Why the energy audit E(t) − E(0) − ∫P dt cannot be formed for this model, if it cannot:
/// E or P would need a rate the system does not have (that of an algebraic unknown, of an
/// algebraic coordinate, or the second rate of a user state). The audit is then left out, with
/// the reason, rather than silently wrong.
fn audit_obstacle(
    low: &Lowering<'_>,
    states: &[SysState],
    lagrangian: ExprId,
    energy: ExprId,
    power: ExprId,
) -> Option<String> {
    for a in states.iter().filter(|s| s.role == StateRole::Algebraic) {
        if low.pool.depends_on(lagrangian, a.y) {
            return Some(format!(
                "an energy depends on the algebraic unknown `{}`, whose rate the system does not have, so dE/dt cannot be formed; the energy audit is left out",
                a.name
            ));
        }
    }
    for s in states.iter().filter(|s| s.role == StateRole::Extra) {
        if low.pool.depends_on(lagrangian, s.yp) {
            return Some(format!(
                "an energy depends on der({}) of a user state, so dE/dt would need its second rate; the energy audit is left out",
                s.name
            ));
        }
    }
    let mut allowed = vec![false; low.pool.n_symbols()];
    allowed[low.time.index()] = true;
    // The inputs' perturbations are constants here (set to zero once the inputs' derivatives
    // are taken, `inputs::separate`).
    for sym in low
        .params
        .iter()
        .chain(&low.input_deltas)
        .copied()
        .chain(states.iter().flat_map(|s| [s.y, s.yp]))
    {
        allowed[sym.index()] = true;
    }
    for e in [energy, power] {
        if let Some(stray) = low.pool.symbols_in(e).find(|s| !allowed[s.index()]) {
            let name = low.pool.symbol_name(stray);
            return Some(format!(
                "the energy balance needs {name}, the rate of a coordinate whose rate appears in no equation (an algebraic coordinate); the energy audit is left out"
            ));
        }
    }
    if states
        .iter()
        .filter(|s| s.role == StateRole::FirstOrder)
        .any(|s| low.pool.depends_on(energy, s.yp))
    {
        return Some(
            "the energy function depends on the rate of a coordinate without inertia, whose initial value is known only once the run starts; the energy audit is left out"
                .to_string(),
        );
    }
    None
}
