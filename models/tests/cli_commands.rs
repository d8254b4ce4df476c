//! The command-line layer of `simulate`, `sweep` and `paper`: argument parsing, help texts,
//! one-line errors, and a `simulate` run end to end through a resolver.

#[path = "harness/mod.rs"]
mod common;

use clap::{CommandFactory, Parser, Subcommand};
use common::{Lag, TestDir};
use models::cli::{
    ModelSource, PaperArgs, ResolvedModel, SimulateArgs, SweepArgs, run_simulate, run_sweep,
};

/// A stand-in for `lmc`'s subcommand enum.
#[derive(Parser, Debug)]
struct Lmc {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    Simulate(SimulateArgs),
    Sweep(SweepArgs),
    Paper(PaperArgs),
}

fn parse(args: &[&str]) -> Result<Command, clap::Error> {
    Lmc::try_parse_from(std::iter::once("lmc").chain(args.iter().copied())).map(|l| l.command)
}

fn resolve(name: &str, _modes: Option<usize>) -> anyhow::Result<ResolvedModel> {
    match name {
        "lag" => Ok(ResolvedModel {
            model: Box::new(Lag::default()),
            name: "lag".to_string(),
            interpreted: false,
            file: None,
            source: ModelSource {
                file_name: "lag".to_string(),
                text: "the lag test model".to_string(),
                modes: None,
            },
        }),
        other => anyhow::bail!("unknown model `{other}`"),
    }
}

/// The lag model has no model file whose checks could be run again.
fn no_checks(_: &ModelSource, _: &[(String, f64)]) -> anyhow::Result<()> {
    Ok(())
}

#[test]
fn simulate_writes_csv_json_and_plot() {
    let dir = TestDir::new("cli-simulate");
    let csv = dir.path().join("lag.csv");
    let svg = dir.path().join("lag.svg");
    let command = parse(&[
        "simulate",
        "lag",
        "--set",
        "tau=0.2",
        "--t-end",
        "0.3",
        "--every",
        "0.01",
        "--out",
        csv.to_str().expect("utf-8"),
        "--plot",
        svg.to_str().expect("utf-8"),
        "--plot-outputs",
        "y,twice",
    ])
    .expect("valid arguments");
    let Command::Simulate(args) = command else {
        panic!("parsed {command:?}");
    };
    assert_eq!(args.run.sets, vec![("tau".to_string(), 0.2)]);
    assert_eq!(args.plot_outputs, ["y", "twice"]);
    run_simulate(&args, &resolve, &no_checks).expect("the run succeeds");
    let text = std::fs::read_to_string(&csv).expect("the CSV exists");
    assert_eq!(text.lines().next(), Some("t,y,integral,twice,gap"));
    assert_eq!(text.lines().count(), 32);
    assert!(dir.path().join("lag.json").is_file());
    let svg_text = std::fs::read_to_string(&svg).expect("the plot exists");
    roxmltree::Document::parse(&svg_text).expect("the SVG parses");
}

#[test]
fn simulate_refuses_an_unknown_plot_output_before_running() {
    let dir = TestDir::new("cli-plot");
    let csv = dir.path().join("lag.csv");
    let command = parse(&[
        "simulate",
        "lag",
        "--out",
        csv.to_str().expect("utf-8"),
        "--plot",
        "x.svg",
        "--plot-outputs",
        "speed",
    ])
    .expect("valid arguments");
    let Command::Simulate(args) = command else {
        panic!("parsed {command:?}");
    };
    let err = run_simulate(&args, &resolve, &no_checks).expect_err("no output `speed`");
    assert_eq!(
        err.to_string(),
        "model `lag` has no state or output `speed` to plot; it has: y, integral, twice, gap"
    );
    assert!(!csv.exists());
}

#[test]
fn bad_arguments_give_one_line_errors() {
    let err = parse(&["simulate", "lag", "--set", "tau"]).expect_err("no value");
    assert!(
        err.to_string()
            .contains("invalid value 'tau' for '--set <NAME=VALUE>': `tau`: expected `name=value`"),
        "{err}"
    );
    let err = parse(&["sweep", "lag", "--vary", "tau=1:2"]).expect_err("bad range");
    assert!(
        err.to_string()
            .contains("`tau=1:2`: expected `name=v1,v2,...` or `name=start:stop:count`"),
        "{err}"
    );
    let err = parse(&["sweep", "lag"]).expect_err("--vary is required");
    assert!(err.to_string().contains("--vary <NAME=VALUES>"), "{err}");
    let err = parse(&["simulate", "lag", "--plot-outputs", "y"]).expect_err("needs --plot");
    assert!(err.to_string().contains("--plot <FILE.svg>"), "{err}");
    // Negative numbers are values, not flags.
    let Command::Simulate(args) = parse(&["simulate", "lag", "--rtol", "-1"]).expect("parses")
    else {
        panic!("not simulate");
    };
    let err = run_simulate(&args, &resolve, &no_checks).expect_err("negative rtol");
    assert_eq!(
        err.to_string(),
        "invalid rtol: -1.0 (must be positive and finite)"
    );
}

#[test]
fn every_command_has_an_example_in_its_help() {
    let mut command = Lmc::command();
    for name in ["simulate", "sweep", "paper"] {
        let sub = command.find_subcommand_mut(name).expect(name);
        let help = sub.render_long_help().to_string();
        assert!(
            help.contains(&format!("Example:\n  lmc {name}")),
            "{name}:\n{help}"
        );
    }
    let Command::Paper(paper) = parse(&["paper"]).expect("defaults") else {
        panic!("not paper");
    };
    assert_eq!(paper.out, std::path::PathBuf::from("out/paper"));
    assert_eq!(paper.model, "frms");
}

#[test]
fn sweep_runs_through_the_command_line() {
    let dir = TestDir::new("cli-sweep");
    let out = dir.path().join("s.csv");
    let command = parse(&[
        "sweep",
        "lag",
        "--vary",
        "tau=0.05,0.1",
        "--vary",
        "K=1:3:3",
        "--metric",
        "twice",
        "--target",
        "4",
        "--t-end",
        "0.5",
        "--out",
        out.to_str().expect("utf-8"),
    ])
    .expect("valid arguments");
    let Command::Sweep(args) = command else {
        panic!("parsed {command:?}");
    };
    assert_eq!(args.vary[1].values, [1.0, 2.0, 3.0]);
    run_sweep(&args, &resolve, &no_checks).expect("the sweep runs");
    let table = std::fs::read_to_string(&out).expect("the table exists");
    assert_eq!(table.lines().count(), 7);
    assert!(models::sweep::journal_path(&out).is_file());
}

/// `--max-order`, `--tolerance-fraction` and `--formula` reach the solver and the JSON: with
/// order 2 no step is taken at a higher order, IDA's fraction 1 takes fewer steps than the
/// default 0.5 on the same run, and the two formulas take different steps.
#[test]
fn solver_options_reach_the_solver() {
    let dir = TestDir::new("cli-solver-options");
    let run = |extra: &[&str]| {
        let csv = dir.path().join("lag.csv");
        let mut argv = vec![
            "simulate",
            "lag",
            "--t-end",
            "2",
            "--out",
            csv.to_str().expect("utf-8"),
        ];
        argv.extend_from_slice(extra);
        let Command::Simulate(args) = parse(&argv).expect("valid arguments") else {
            panic!("not simulate");
        };
        run_simulate(&args, &resolve, &no_checks).expect("the run succeeds");
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join("lag.json")).expect("the JSON exists"),
        )
        .expect("the JSON parses");
        json["statistics"].clone()
    };
    let capped = run(&["--max-order", "2"]);
    let histogram: Vec<u64> = capped["order_histogram"]
        .as_array()
        .expect("a histogram")
        .iter()
        .map(|v| v.as_u64().expect("a count"))
        .collect();
    assert!(histogram[1] > 0, "order 2 is used: {histogram:?}");
    assert_eq!(histogram[2..], [0, 0, 0], "{histogram:?}");
    let steps = |stats: &serde_json::Value| stats["steps"].as_u64().expect("steps");
    let default = run(&[]);
    let ida = run(&["--tolerance-fraction", "1"]);
    assert!(steps(&ida) < steps(&default), "{ida} against {default}");
    // The JSON records every solver setting; the two formulas take different steps.
    let recorded = |extra: &[&str]| {
        run(extra);
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join("lag.json")).expect("the JSON exists"),
        )
        .expect("the JSON parses");
        (
            json["formula"].clone(),
            json["max_order"].clone(),
            json["tolerance_fraction"].clone(),
        )
    };
    assert_eq!(recorded(&[]), ("ndf".into(), 5.into(), 0.5.into()));
    // The effective per-step tolerances are recorded beside the requested ones.
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("lag.json")).expect("the JSON exists"),
    )
    .expect("the JSON parses");
    let number = |key: &str| json[key].as_f64().unwrap_or_else(|| panic!("{key}"));
    assert_eq!(number("step_rtol"), 0.5 * number("rtol"));
    assert_eq!(number("step_atol"), 0.5 * number("atol"));
    assert_eq!(
        recorded(&[
            "--formula",
            "bdf",
            "--max-order",
            "3",
            "--tolerance-fraction",
            "1"
        ]),
        ("bdf".into(), 3.into(), 1.0.into())
    );
    assert_ne!(steps(&run(&["--formula", "bdf"])), steps(&default));
}

#[test]
fn an_unknown_formula_lists_the_choices() {
    let error = parse(&["simulate", "lag", "--formula", "radau"])
        .expect_err("not a formula")
        .to_string();
    assert!(
        error.contains("invalid value 'radau' for '--formula <FORMULA>'")
            && error.contains("[possible values: ndf, bdf]"),
        "{error}"
    );
}
