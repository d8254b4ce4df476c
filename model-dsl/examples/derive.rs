//! Prints the derived equations of a model file: `cargo run -p model-dsl --example derive FILE`.

fn main() {
    let path = std::env::args().nth(1).expect("usage: derive FILE.lm");
    let source = std::fs::read_to_string(&path).expect("readable file");
    match model_dsl::compile(&source, &model_dsl::DeriveOptions::default()) {
        Ok(system) => {
            print!("{}", model_dsl::mechanics::equations_text(&system));
            println!("{:#?}", system.checks);
        }
        Err(d) => print!("{}", model_dsl::diagnostics::render(&d, &path, &source)),
    }
}
