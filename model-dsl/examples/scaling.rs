//! Measures how the derivation of `models/frms.lm` grows with the mode count N: derive time,
//! pool nodes, residual tape length and residual operations (as the bench report counts them).
//! `cargo run --release -p model-dsl --example scaling [N ...]`.

use std::time::Instant;

use model_dsl::expr::Tape;
use model_dsl::mechanics::{DeriveOptions, derive};

fn main() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/frms.lm");
    let source = std::fs::read_to_string(path).expect("models/frms.lm is readable");
    let model = model_dsl::resolve::check(&source).expect("models/frms.lm checks");
    let modes: Vec<usize> = match std::env::args().skip(1).map(|a| a.parse()).collect() {
        Ok(list) if !Vec::<usize>::is_empty(&list) => list,
        _ => vec![1, 2, 8, 16, 32, 64],
    };
    println!("| N | derive | pool nodes | residual tape | residual ops |");
    println!("|---:|---:|---:|---:|---:|");
    for n in modes {
        let options = DeriveOptions {
            modes: Some(n),
            ..DeriveOptions::default()
        };
        // The fastest of five runs, to damp the noise of a shared machine.
        let reps = 5;
        let mut best = f64::INFINITY;
        let mut system = None;
        for _ in 0..reps {
            let start = Instant::now();
            let s = derive(&model, &options).expect("models/frms.lm derives");
            best = best.min(start.elapsed().as_secs_f64());
            system = Some(s);
        }
        let system = system.expect("at least one run");
        let residuals: Vec<_> = system.equations.iter().map(|e| e.residual).collect();
        let tape = Tape::new(&system.pool, &residuals);
        let ops: usize = system
            .pool
            .postorder(&residuals)
            .into_iter()
            .map(|e| system.pool.node(e).children().count().saturating_sub(1))
            .sum();
        println!(
            "| {n} | {:.2} ms | {} | {} | {ops} |",
            best * 1e3,
            system.pool.len(),
            tape.n_slots()
        );
    }
}
