//! `models::paper::reproduce_paper` with the interpreted frms (`models/frms.lm` through
//! `models::interpreted::InterpretedModel`): synchronous steady speeds, Mp against the independent reference, the
//! energy audit, the figures and the files.

#[path = "harness/mod.rs"]
mod common;

use common::{TestDir, frms_source};
use models::interpreted::InterpretedModel;
use models::paper::{reproduce_paper, summary_text};
use models::report::PAPER_TABLE2;
use runtime::DaeModel;

fn svg_texts(document: &roxmltree::Document<'_>) -> Vec<String> {
    document
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").trim().to_string())
        .collect()
}

/// The number of polylines carrying at least `min_points` points: the data lines, not the
/// legend's two-point samples.
fn long_polylines(document: &roxmltree::Document<'_>, min_points: usize) -> usize {
    document
        .descendants()
        .filter(|n| n.has_tag_name("polyline"))
        .filter(|n| {
            n.attribute("points")
                .unwrap_or("")
                .split_whitespace()
                .count()
                >= min_points
        })
        .count()
}

#[test]
fn the_paper_is_reproduced() {
    let source = frms_source();
    let system = model_dsl::compile(&source, &model_dsl::DeriveOptions::default())
        .expect("models/frms.lm compiles");
    let make = || -> Box<dyn DaeModel + Send> { Box::new(InterpretedModel::new(&system)) };
    let dir = TestDir::new("paper");
    let result = reproduce_paper(&make, dir.path(), None).expect("the reproduction runs");
    eprintln!("{}", summary_text(&result));

    assert_eq!(result.pole_pairs, 4.0);
    assert_eq!(result.rows.len(), 4);
    for (row, reference) in result.rows.iter().zip(&PAPER_TABLE2) {
        let sync = 60.0 * reference.f_hz / 4.0;
        assert_eq!(row.sync_rpm, sync);
        let steady_error = (row.steady_rpm - sync).abs() / sync;
        assert!(
            steady_error < 5e-3,
            "f = {}: steady {} vs {sync}",
            row.f_hz,
            row.steady_rpm
        );
        // The brief's bound is ±1 pp; the same equations at rtol 1e-6 do far better, and the
        // default tolerance is chosen to hold Mp to ±0.01 pp of the reference (published to
        // three decimals).
        let mp_error = row.mp_percent - reference.reference_mp_percent;
        assert!(
            mp_error.abs() < 0.01,
            "f = {}: Mp {} vs reference {} beyond the tolerance claim",
            row.f_hz,
            row.mp_percent,
            reference.reference_mp_percent
        );
        assert!(
            mp_error.abs() < 1.0,
            "f = {}: Mp {} vs reference {}",
            row.f_hz,
            row.mp_percent,
            reference.reference_mp_percent
        );
    }
    for run in &result.runs {
        assert!(run.energy.supplied_j > 0.0, "{:?}", run.energy);
        assert!(
            run.energy.relative < 1e-4,
            "f = {}: {:?}",
            run.f_hz,
            run.energy
        );
        assert!(run.statistics.steps > 0);
    }

    let names = [
        "fig3-speed.svg",
        "fig4-fluctuation.svg",
        "table2.md",
        "table2.json",
        "runs.json",
        "f20.csv",
        "f20.json",
        "f30.csv",
        "f30.json",
        "f40.csv",
        "f40.json",
        "f50.csv",
        "f50.json",
    ];
    let listed: Vec<String> = result
        .files
        .iter()
        .map(|p| {
            p.file_name()
                .expect("a file")
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    let mut sorted_listed = listed.clone();
    sorted_listed.sort();
    let mut sorted_names = names.map(String::from).to_vec();
    sorted_names.sort();
    assert_eq!(sorted_listed, sorted_names);
    // The list a failed reproduction clears is exactly what a successful one writes.
    let mut clearable: Vec<std::path::PathBuf> = models::paper::output_files(dir.path());
    clearable.sort();
    let mut written = result.files.clone();
    written.sort();
    assert_eq!(clearable, written);
    for name in names {
        assert!(dir.path().join(name).is_file(), "{name} is missing");
    }

    for (file, y_label) in [
        ("fig3-speed.svg", "rotor speed [r/min]"),
        ("fig4-fluctuation.svg", "speed fluctuation [r/min]"),
    ] {
        let svg = std::fs::read_to_string(dir.path().join(file)).expect("the figure exists");
        let document = roxmltree::Document::parse(&svg).expect("the SVG parses");
        // Fig. 3 draws all 5001 samples, Fig. 4 the ~1850 between the rise and 0.2 s.
        let min_points = if file.starts_with("fig3") { 5001 } else { 1500 };
        assert_eq!(
            long_polylines(&document, min_points),
            4,
            "{file}: four long series"
        );
        let texts = svg_texts(&document);
        for label in [
            "time t [s]",
            y_label,
            "f = 20 Hz",
            "f = 30 Hz",
            "f = 40 Hz",
            "f = 50 Hz",
        ] {
            assert!(
                texts.iter().any(|t| t == label),
                "{file}: no `{label}` in {texts:?}"
            );
        }
    }
    let svg3 = std::fs::read_to_string(dir.path().join("fig3-speed.svg")).expect("fig 3");
    assert!(svg3.contains("60f/p = 750 r/min"));

    let table: Vec<models::report::PaperRow> = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("table2.json")).expect("table2.json"),
    )
    .expect("table2.json reads back");
    assert_eq!(table, result.rows);
    let csv = std::fs::read_to_string(dir.path().join("f20.csv")).expect("f20.csv");
    let header = csv.lines().next().expect("a header");
    assert!(header.starts_with("t,theta_m,"), "{header}");
    assert!(header.ends_with(",energy,power,energy_audit"), "{header}");
    assert_eq!(csv.lines().count(), 5002);
}
