//! Diagnostic for BENCHMARKS.md: the frms step count against the mode count with the BDF order
//! capped (`cargo run --release -p bench --example order`).
fn main() {
    for n in [2, 8, 16, 32] {
        for max_order in [5, 2] {
            let model = bench::frms::FrmsHand::with_modes(n);
            let config = runtime::BdfConfig {
                max_order,
                max_steps: 50_000_000,
                ..bench::measure::frms_config(1e-6)
            };
            let start = std::time::Instant::now();
            let run = bench::measure::run(&model, &config, model.omega_index());
            let mp = bench::measure::overshoot_percent(run.peak_omega, model.synchronous_rpm());
            println!(
                "N={n} max_order={max_order} steps={} nje={} netf={} ncfn={} Mp={mp:.4} time={:?} hist={:?}",
                run.stats.steps,
                run.stats.jacobian_evals,
                run.stats.error_test_fails,
                run.stats.newton_conv_fails,
                start.elapsed(),
                run.stats.order_histogram
            );
        }
    }
}
