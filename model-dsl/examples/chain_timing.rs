//! Times the front end on a chain of N masses and springs written with an indexed family and
//! sums (`examples/chain.lm` at other sizes): resolution, derivation and what `lmc check`
//! prints (the equations, the frozen form, the energy and power of the audit), each the
//! fastest of three runs. `cargo run --release -p model-dsl --example chain_timing
//! [N ...]`; without arguments N = 400, 1600 and 6400.

use std::time::Instant;

use model_dsl::DeriveOptions;

/// The chain of `n` masses between two walls, as `examples/chain.lm` writes it.
fn chain(n: usize) -> String {
    format!(
        "model chain \"a chain of masses and springs between two walls\"\n\
         let N = {n}\n\
         param m = 0.1 [kg]\nparam k = 1000 [N/m]\nparam c = 0.05 [N*s/m]\n\
         coord x[i in 1 .. N] [m] = 0 \"displacement of mass i\"\n\
         initial der(x[1]) = 1\n\
         kinetic = sum(i in 1 .. N, m/2*der(x[i])^2)\n\
         potential = k/2*x[1]^2 + sum(i in 1 .. N-1, k/2*(x[i+1] - x[i])^2) + k/2*x[N]^2\n\
         dissipation = sum(i in 1 .. N-1, c/2*(der(x[i+1]) - der(x[i]))^2)\n\
         output tip = x[N]\n"
    )
}

/// The fastest of three runs of `f`, in seconds, with its last result.
fn best<T>(mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..3 {
        let start = Instant::now();
        let value = f();
        best = best.min(start.elapsed().as_secs_f64());
        out = Some(value);
    }
    (best, out.expect("three runs"))
}

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("a size"))
        .collect();
    let sizes = if sizes.is_empty() {
        vec![400, 1600, 6400]
    } else {
        sizes
    };
    println!("| N | resolve | derive | printed | states | pool nodes |");
    println!("|---:|---:|---:|---:|---:|---:|");
    for n in sizes {
        let text = chain(n);
        let (resolve, model) = best(|| model_dsl::resolve::check(&text).expect("checks"));
        let (derive, system) = best(|| {
            model_dsl::mechanics::derive(&model, &DeriveOptions::default()).expect("derives")
        });
        // What `lmc check` prints: the equations, the frozen form's switches and the energy
        // and power of the audit.
        let (print, _) = best(|| {
            let text = model_dsl::mechanics::equations_text(&system);
            let switches = system.frozen().switches.len();
            let audit: Vec<String> = [system.checks.energy, system.checks.power]
                .into_iter()
                .flatten()
                .map(|e| model_dsl::mechanics::expr_text(&system, e, 20, 6))
                .collect();
            (text, switches, audit)
        });
        println!(
            "| {n} | {:.3} s | {:.3} s | {:.3} s | {} | {} |",
            resolve,
            derive,
            print,
            system.states.len(),
            system.pool.len()
        );
    }
}
