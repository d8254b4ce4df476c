//! Fuzzing the whole front end (`compile`) with proptest: random token streams, random
//! well-formed models and token mutations of the shipped models, plus fixed pathological
//! inputs (deep nesting, huge sums, long chains) and the regression corpus of every input
//! that ever failed (`tests/data/fuzz-regressions/`).
//!
//! The default case counts keep `cargo test` fast; `LMC_FUZZ_CASES=N` runs N cases of each
//! property (see `docs/fuzzing.md`). A failing input is also written to
//! `target/tmp/fuzz-failures/` so that a long run's findings survive shrinking.

#[path = "fuzz/generator.rs"]
mod generator;
#[path = "fuzz/oracle.rs"]
mod oracle;
#[path = "fuzz/tokens.rs"]
mod tokens;

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicUsize, Ordering};

use oracle::{Outcome, cases, check_source, shipped_models};
use proptest::test_runner::{Config, TestCaseError, TestRunner};

/// Runs the oracle on `source`, turning a panic into a failure and saving failing inputs.
fn run_case(source: &str) -> Result<Outcome, String> {
    let result = catch_unwind(AssertUnwindSafe(|| check_source(source))).unwrap_or_else(|panic| {
        let message = panic
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "a panic".to_string());
        Err(format!("panic: {message}"))
    });
    if result.is_err() {
        save_failure(source);
    }
    result
}

fn save_failure(source: &str) {
    use std::hash::{Hash, Hasher};
    let mut hasher = std::collections::hash_map::DefaultHasher::new();
    source.hash(&mut hasher);
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-failures");
    let _ = std::fs::create_dir_all(&dir);
    let _ = std::fs::write(dir.join(format!("{:016x}.lm", hasher.finish())), source);
}

fn runner(default_cases: u32) -> TestRunner {
    TestRunner::new(Config {
        cases: cases(default_cases),
        failure_persistence: None,
        max_shrink_iters: 2000,
        ..Config::default()
    })
}

/// Counts of outcomes, printed at the end of a property for the fuzzing log.
struct Stats {
    compiled: AtomicUsize,
    rejected: AtomicUsize,
}

impl Stats {
    fn new() -> Stats {
        Stats {
            compiled: AtomicUsize::new(0),
            rejected: AtomicUsize::new(0),
        }
    }
    fn count(&self, outcome: Outcome) {
        match outcome {
            Outcome::Compiled => self.compiled.fetch_add(1, Ordering::Relaxed),
            Outcome::Rejected => self.rejected.fetch_add(1, Ordering::Relaxed),
        };
    }
    fn report(&self, what: &str) {
        eprintln!(
            "{what}: {} compiled, {} rejected",
            self.compiled.load(Ordering::Relaxed),
            self.rejected.load(Ordering::Relaxed)
        );
    }
}

fn finish(what: &str, stats: &Stats, result: Result<(), impl std::fmt::Display>) {
    stats.report(what);
    if let Err(e) = result {
        panic!("{what}: {e}");
    }
}

#[test]
fn random_token_streams() {
    let stats = Stats::new();
    let result = runner(200).run(&tokens::token_stream(120), |source| {
        let outcome = run_case(&source).map_err(TestCaseError::fail)?;
        stats.count(outcome);
        Ok(())
    });
    finish("random token streams", &stats, result);
}

#[test]
fn random_models() {
    use proptest::prelude::*;
    let stats = Stats::new();
    let tape = prop::collection::vec(any::<u32>(), 0..300);
    let result = runner(60).run(&tape, |tape| {
        let generated = generator::generate(&tape);
        let outcome = run_case(&generated.text).map_err(TestCaseError::fail)?;
        stats.count(outcome);
        match (generated.consistent, outcome) {
            (Some(true), Outcome::Rejected) => {
                let diagnostics = model_dsl::compile(&generated.text, &Default::default())
                    .err()
                    .unwrap_or_default();
                save_failure(&generated.text);
                Err(TestCaseError::fail(format!(
                    "a consistent model is rejected:\n{}\n{}",
                    generated.text,
                    model_dsl::diagnostics::render(&diagnostics, oracle::FILE, &generated.text)
                )))
            }
            (Some(false), Outcome::Compiled) => {
                save_failure(&generated.text);
                Err(TestCaseError::fail(format!(
                    "a model with a unit error compiles:\n{}",
                    generated.text
                )))
            }
            _ => Ok(()),
        }
    });
    finish("random models", &stats, result);
}

#[test]
fn mutated_shipped_models() {
    use proptest::prelude::*;
    let models = shipped_models();
    assert!(models.len() >= 5, "the shipped models are found");
    let stats = Stats::new();
    let strategy = (0..models.len(), tokens::edits(8));
    let result = runner(60).run(&strategy, |(which, edits)| {
        let source = tokens::mutate(&models[which].1, &edits);
        let outcome = run_case(&source).map_err(TestCaseError::fail)?;
        stats.count(outcome);
        Ok(())
    });
    finish("mutated shipped models", &stats, result);
}

/// The token splitter used by the mutations loses nothing.
#[test]
fn split_tokens_joins_back() {
    for (name, text) in shipped_models() {
        let tokens = tokens::split_tokens(&text);
        assert!(tokens.len() > 100, "{name} has many tokens");
        assert_eq!(tokens.concat(), text, "{name}");
    }
}

/// A small mechanical model to embed pathological expressions in.
fn embed(statement: &str) -> String {
    format!(
        "model deep\nparam m = 1 [kg]\nparam r = 1 [m]\nparam k = 1 [N/m]\ncoord x [m]\nkinetic = 1/2*m*der(x)^2\n\
         potential = 1/2*k*x^2\n{statement}\n"
    )
}

fn assert_ok_or_diagnosed(source: &str) -> Outcome {
    match run_case(source) {
        Ok(outcome) => outcome,
        Err(e) => panic!("{e}"),
    }
}

/// The first diagnostic's message, asserting that there is one.
fn first_error(source: &str) -> String {
    match model_dsl::compile(source, &Default::default()) {
        Ok(_) => panic!("should not compile"),
        Err(d) => d[0].message.clone(),
    }
}

#[test]
fn deeply_nested_parentheses() {
    let statement = format!(
        "potential = {}x{}*k*x",
        "(".repeat(10_000),
        ")".repeat(10_000)
    );
    let source = embed(&statement);
    assert_ok_or_diagnosed(&source);
    assert_eq!(first_error(&source), "expression nested too deeply");
}

#[test]
fn a_sum_of_fifty_thousand_terms() {
    // Long chains are balanced trees: a 50 000-term energy compiles (it was refused beyond
    // 1000 operators before the chains were balanced).
    let sum = vec!["k*x^2"; 50_000].join(" + ");
    let source = embed(&format!("potential = {sum}"));
    assert_eq!(assert_ok_or_diagnosed(&source), Outcome::Compiled);
    // 100 000 distinct terms, alternating signs, in an output.
    let sum: String = (0..100_000)
        .map(|i| format!("{} {}*x", if i % 2 == 0 { "+" } else { "-" }, i % 97 + 1))
        .collect();
    let source = embed(&format!("output o = 0 {sum}"));
    assert_eq!(assert_ok_or_diagnosed(&source), Outcome::Compiled);
    // The same energy as 50 000 statements, which add up: legal, and must not be quadratic.
    let statements = vec!["potential = k*x^2"; 50_000].join("\n");
    let source = embed(&statements);
    assert_eq!(assert_ok_or_diagnosed(&source), Outcome::Compiled);
}

/// Nesting up to the parser's limit compiles (on the caller's ordinary stack: the passes run
/// on a thread of their own), and one level more is a located error.
#[test]
fn nesting_at_the_depth_limit() {
    let n = 2_000;
    let nested = |n: usize| {
        format!(
            "output o = {}x/r{}\npotential = k*x^2*({}1{})",
            "sin(".repeat(n),
            ")".repeat(n),
            "(".repeat(n),
            ")".repeat(n)
        )
    };
    assert_eq!(
        assert_ok_or_diagnosed(&embed(&nested(n))),
        Outcome::Compiled
    );
    let n = model_dsl::syntax::MAX_DEPTH;
    let source = embed(&format!(
        "potential = k*x^2*{}1{}",
        "(".repeat(n + 1),
        ")".repeat(n + 1)
    ));
    assert_ok_or_diagnosed(&source);
    assert_eq!(first_error(&source), "expression nested too deeply");
}

#[test]
fn ten_thousand_minus_signs() {
    let source = embed(&format!("potential = {}k*x^2", "-".repeat(10_000)));
    assert_ok_or_diagnosed(&source);
    assert_eq!(first_error(&source), "expression nested too deeply");
    // An even count within the depth bound is a legal positive energy.
    let source = embed(&format!("potential = {}k*x^2", "-".repeat(100)));
    assert_eq!(assert_ok_or_diagnosed(&source), Outcome::Compiled);
}

#[test]
fn a_thousand_nested_derivatives() {
    let source = embed(&format!(
        "output o = {}x{}",
        "der(".repeat(1000),
        ")".repeat(1000)
    ));
    assert_ok_or_diagnosed(&source);
    // Within the depth limit since it was raised: the error is about the meaning.
    assert_eq!(
        first_error(&source),
        "second time derivatives are not supported"
    );
}

#[test]
fn deeply_nested_calls_and_units() {
    for statement in [
        format!(
            "output o = {}x{}",
            "sin(".repeat(10_000),
            ")".repeat(10_000)
        ),
        format!(
            "param p = 1 [{}kg{}]",
            "(".repeat(10_000),
            ")".repeat(10_000)
        ),
        format!("param p = 1 [{}]", vec!["kg"; 50_000].join("*")),
        format!("output o = {}", vec!["x"; 10_000].join("^")),
        format!(
            "potential = {}k*x^2{}",
            "integral(".repeat(5_000),
            ", x)".repeat(5_000)
        ),
        format!("output o = {}", "(".repeat(100_000)),
        format!("output o = x{}", ")".repeat(100_000)),
        format!("output o = {}", "[".repeat(100_000)),
    ] {
        assert_ok_or_diagnosed(&embed(&statement));
    }
}

/// Long chains of lets are inlined: depth and sharing must not blow up.
#[test]
fn long_let_chains() {
    let mut chain = String::from("let a0 = x\n");
    for i in 1..3000 {
        chain.push_str(&format!("let a{i} = a{} + x\n", i - 1));
    }
    chain.push_str("output o = a2999");
    assert_eq!(assert_ok_or_diagnosed(&embed(&chain)), Outcome::Compiled);
    // The same chain written backwards: the dependency order is the reverse of source order.
    let mut backwards = String::from("output o = a0\n");
    for i in 0..20_000 {
        backwards.push_str(&format!("let a{i} = a{} + x\n", i + 1));
    }
    backwards.push_str("let a20000 = x\n");
    assert_eq!(
        assert_ok_or_diagnosed(&embed(&backwards)),
        Outcome::Compiled
    );
    // A chain of functions nests as deep as it is long, in the pool too (printing recurses).
    let mut nested = String::from("let s0 = x/r\n");
    for i in 1..3000 {
        nested.push_str(&format!("let s{i} = sin(s{})\n", i - 1));
    }
    nested.push_str("potential = k*r^2*s2999^2");
    assert_eq!(assert_ok_or_diagnosed(&embed(&nested)), Outcome::Compiled);
    // Each let uses the previous one twice: a tree of 2^40 nodes if inlining copied trees.
    let mut doubling = String::from("let b0 = x/r\n");
    for i in 1..40 {
        doubling.push_str(&format!("let b{i} = b{0}*b{0}\n", i - 1));
    }
    doubling.push_str("output o = b39");
    assert_ok_or_diagnosed(&embed(&doubling));
    // A long chain written backwards that leads into a cycle: every let on it is cyclic, and
    // finding them must be linear (it took one pass over all lets per link).
    let mut into_cycle = String::from("output o = a0\n");
    for i in 0..20_000 {
        into_cycle.push_str(&format!("let a{i} = a{} + x\n", i + 1));
    }
    into_cycle.push_str("let a20000 = a20001\nlet a20001 = a20000\n");
    let source = embed(&into_cycle);
    assert_ok_or_diagnosed(&source);
    assert_eq!(
        first_error(&source),
        "cyclic definition: `a20000` → `a20001` → `a20000`"
    );
}

#[test]
fn many_statements_and_long_names() {
    let params: String = (0..20_000).map(|i| format!("param p{i} = 1\n")).collect();
    assert_eq!(assert_ok_or_diagnosed(&embed(&params)), Outcome::Compiled);
    let name = "a".repeat(1_000_000);
    assert_ok_or_diagnosed(&embed(&format!("param {name} = 1")));
    assert_ok_or_diagnosed(&embed(&format!("param p = {}", "9".repeat(100_000))));
}

/// Every input that ever failed a fuzz property: it must compile or be diagnosed without a
/// panic, and its outcome (the rendered diagnostics, or "compiles") is snapshotted.
#[test]
fn fuzz_regressions() {
    insta::glob!("data/fuzz-regressions/*.lm", |path| {
        let source = std::fs::read_to_string(path).expect("readable test file");
        let name = path
            .file_name()
            .expect("a file")
            .to_string_lossy()
            .into_owned();
        if let Err(e) = run_case(&source) {
            panic!("{name}: {e}");
        }
        let text = match model_dsl::compile(&source, &Default::default()) {
            Ok(system) => format!("compiles: {} states", system.states.len()),
            Err(d) => model_dsl::diagnostics::render(&d, &name, &source),
        };
        insta::assert_snapshot!(text);
    });
}
