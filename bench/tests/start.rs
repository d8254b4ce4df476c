//! The consistent-initial-value computation from an already consistent start: every model the
//! benchmarks compare (interpreted, generated frms_m2 … m6, generated m8) sets up from the
//! hand-written model's exact y′(0) at the report's tolerances, and from its own zero guess.
//!
//! From the exact y′(0) the compiled residual is not exactly zero but a few units of round-off
//! (F = −2.2e-16 in a voltage row once the derivation factored the tip acceleration), where
//! the Newton step is already far below IDA's convergence limit and no line search can reduce
//! the merit further; the runtime once gave up there ("cannot make the initial values
//! consistent").

use bench::frms::FrmsHand;
use bench::measure::{Started, frms_config};
use runtime::Solver;

#[test]
fn every_compared_model_sets_up_from_the_exact_start_and_from_its_own_guess() {
    for n in [2, 6, 8] {
        let hand = FrmsHand::with_modes(n);
        let generated = bench::measure::generated_frms(n).expect("frms_mN is built");
        let system = bench::measure::compile_frms(&bench::measure::frms_source(), n);
        let interpreted = models::interpreted::InterpretedModel::new(&system);
        for rtol in [1e-6, 1e-8] {
            let config = frms_config(rtol);
            for (what, model) in [
                ("generated", generated.as_ref() as &dyn runtime::DaeModel),
                ("interpreted", &interpreted),
            ] {
                let started = Started::from(model, &hand);
                if let Err(e) = Solver::new(&started, 0.0, &config) {
                    panic!("{what} N = {n} from the exact y'(0) at rtol {rtol:e}: {e}");
                }
                if let Err(e) = Solver::new(model, 0.0, &config) {
                    panic!("{what} N = {n} from its own guess at rtol {rtol:e}: {e}");
                }
            }
        }
    }
}
