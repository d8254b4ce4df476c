//! Diagnostic for BENCHMARKS.md: the frms step count with a looser absolute tolerance on the
//! modal states, and the modes' peak amplitudes (`cargo run --release -p bench --example modal_atol`).
use runtime::{Atol, BdfConfig, DaeModel, Solver, StepOutcome};
fn main() {
    for n in [8, 16, 32] {
        for modal_atol in [1e-9, 1e-7, 1e-5] {
            let model = bench::frms::FrmsHand::with_modes(n);
            let dim = model.info().n_states();
            let atol: Vec<f64> = (0..dim)
                .map(|i| {
                    if (1..=n).contains(&i) || (n + 2..=2 * n + 1).contains(&i) {
                        modal_atol
                    } else {
                        1e-9
                    }
                })
                .collect();
            let config = BdfConfig {
                atol: Atol::Vector(atol),
                max_steps: 50_000_000,
                ..bench::measure::frms_config(1e-6)
            };
            let mut solver = Solver::new(&model, 0.0, &config).expect("set up");
            let mut peak_q = vec![0.0_f64; n];
            let mut peak_v = vec![0.0_f64; n];
            let mut peak_w = 0.0_f64;
            let start = std::time::Instant::now();
            while !matches!(
                solver.step(0.5).expect("runs"),
                StepOutcome::StopTime { .. }
            ) {
                let y = solver.y();
                for k in 0..n {
                    peak_q[k] = peak_q[k].max(y[1 + k].abs());
                    peak_v[k] = peak_v[k].max(y[n + 2 + k].abs());
                }
                peak_w = peak_w.max(y[n + 1]);
            }
            let s = solver.statistics();
            println!(
                "N={n} modal atol={modal_atol:e} steps={} nje={} time={:?} peak omega={peak_w:.6} peak |q_N|={:.2e} |q_N/2|={:.2e} |v_N|={:.2e} |q_1|={:.2e}",
                s.steps,
                s.jacobian_evals,
                start.elapsed(),
                peak_q[n - 1],
                peak_q[n / 2],
                peak_v[n - 1],
                peak_q[0]
            );
            let _ = model.info().n_states();
        }
    }
}
