//! Measures the front end (`model_dsl::compile`) on large generated inputs, to show that its
//! cost grows linearly with the input: blank lines, one long comment, many outputs, many
//! parameters, a long sum, deep nesting. Prints a Markdown table of input size and time.
//! `cargo run --release -p model-dsl --example frontend_timing [KIND SIZE ...]`, where KIND is
//! one of `blank comment comment_lines outputs params sum nesting`; without arguments every
//! kind runs at three sizes.

use std::time::Instant;

use model_dsl::DeriveOptions;

/// A small mechanical model that the generated parts are added to.
const HEAD: &str = "model m\nparam k = 1 [N/m]\nparam mass = 1 [kg]\ncoord x [m] = 0.1\n\
                    kinetic = 1/2*mass*der(x)^2\npotential = 1/2*k*x^2\n";

/// The model text of `kind` at `size`.
fn input(kind: &str, size: usize) -> String {
    let mut s = String::from(HEAD);
    match kind {
        "blank" => s.push_str(&"\n".repeat(size)),
        "comment" => {
            s.push_str("# ");
            s.push_str(&"c".repeat(size));
            s.push('\n');
        }
        "comment_lines" => s.push_str(&"# a comment line\n".repeat(size)),
        "outputs" => {
            for i in 0..size {
                s.push_str(&format!("output o{i} = x\n"));
            }
        }
        "params" => {
            for i in 0..size {
                s.push_str(&format!("param p{i} = {i} [kg] \"parameter {i}\"\n"));
            }
        }
        "sum" => {
            s.push_str("let a = ");
            s.push_str(&vec!["x"; size].join(" + "));
            s.push_str("\noutput a = a\n");
        }
        "nesting" => {
            s.push_str(&format!(
                "output a = {}x{}\n",
                "(".repeat(size),
                ")".repeat(size)
            ));
        }
        other => panic!("unknown input kind `{other}`"),
    }
    s
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let runs: Vec<(String, usize)> = if args.first().is_some_and(|a| a == "file") {
        Vec::new()
    } else if args.is_empty() {
        let sizes = |a: usize| [a, 2 * a, 4 * a];
        [
            ("blank", 50_000),
            ("comment", 1_000_000),
            ("comment_lines", 50_000),
            ("outputs", 10_000),
            ("params", 20_000),
            ("sum", 25_000),
            ("nesting", 500),
        ]
        .into_iter()
        .flat_map(|(k, a)| sizes(a).map(|n| (k.to_string(), n)))
        .collect()
    } else {
        args.chunks(2)
            .map(|c| {
                (
                    c[0].clone(),
                    c.get(1).and_then(|n| n.parse().ok()).unwrap_or(1000),
                )
            })
            .collect()
    };
    println!("| input | size | bytes | compile | result |");
    println!("|---|---:|---:|---:|---|");
    for (kind, size) in runs {
        let text = input(&kind, size);
        time(&kind, size, &text);
    }
    // `file PATH`: a model file of the caller's.
    if let [kind, path] = args.as_slice()
        && kind == "file"
    {
        let text = std::fs::read_to_string(path).expect("the file is readable");
        time(path, text.len(), &text);
    }
}

/// Compiles `text` once and prints a row of the table.
fn time(kind: &str, size: usize, text: &str) {
    {
        let start = Instant::now();
        let result = model_dsl::compile(text, &DeriveOptions::default());
        let seconds = start.elapsed().as_secs_f64();
        let outcome = match result {
            Ok(system) => format!(
                "{} states, {} outputs",
                system.states.len(),
                system.outputs.len()
            ),
            Err(d) => {
                // Rendering is part of what a user waits for.
                let start = Instant::now();
                let rendered = model_dsl::diagnostics::render(&d, "m.lm", text);
                format!(
                    "error: {} (rendered, {} bytes, in {:.3} s)",
                    d[0].message,
                    rendered.len(),
                    start.elapsed().as_secs_f64()
                )
            }
        };
        println!(
            "| {kind} | {size} | {} | {seconds:.3} s | {outcome} |",
            text.len()
        );
    }
}
