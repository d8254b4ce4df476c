//! Repeats the frms N = 2 run (hand-written model, rtol 1e-6) for profiling the solver's
//! per-step overhead: `perf record -g target/release/examples/profile_m2`.
fn main() {
    let model = bench::frms::FrmsHand::with_modes(2);
    let config = bench::measure::frms_config(1e-6);
    let mut steps = 0;
    for _ in 0..400 {
        steps += bench::measure::run(&model, &config, model.omega_index())
            .stats
            .steps;
    }
    println!("{steps} steps");
}
