//! `lmc simulate` end to end: a built-in variant selected with `--modes`, parameters changed
//! with `--set`; the CSV's header and values must equal those of the library call
//! `models::run::simulate` on the same compiled model.

use std::process::Command;

use models::registry;
use models::run::{RunSettings, simulate};

#[test]
fn lmc_simulate_with_set_and_modes_matches_the_library() {
    let dir = std::env::temp_dir().join(format!("lmc-simulate-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temporary folder");
    let csv = dir.join("frms3.csv");
    let output = Command::new(env!("CARGO_BIN_EXE_lmc"))
        .args([
            "simulate", "frms", "--modes", "3", "--set", "f=30", "--set", "m_e=0.5",
        ])
        .args(["--t-end", "0.02", "--every", "1e-3", "--out"])
        .arg(&csv)
        .output()
        .expect("lmc runs");
    assert!(
        output.status.success(),
        "lmc failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );

    let mut model = registry::builtin("frms_m3").expect("the 3-mode variant is built");
    let settings = RunSettings {
        model_name: "frms_m3".to_string(),
        t_end: 0.02,
        every: 1e-3,
        sets: vec![("f".to_string(), 30.0), ("m_e".to_string(), 0.5)],
        ..RunSettings::default()
    };
    let expected = simulate(model.as_mut(), &settings, None).expect("library run");

    let text = std::fs::read_to_string(&csv).expect("the CSV was written");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    assert_eq!(header, expected.header());
    assert_eq!(header[0], "t");
    assert!(
        header.contains(&"w_3"),
        "three modal coordinates: {header:?}"
    );
    assert!(header.contains(&"speed_rpm") && header.contains(&"energy_audit"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("a number")).collect())
        .collect();
    let expected_rows: Vec<Vec<f64>> = expected.rows().collect();
    assert_eq!(rows.len(), 21, "samples at 0, 1 ms, …, 20 ms");
    assert_eq!(
        rows, expected_rows,
        "the CLI writes exactly the library's values"
    );
    // The parameter change took effect: the supply frequency shows in the run's JSON.
    let json = std::fs::read_to_string(dir.join("frms3.json")).expect("the JSON beside the CSV");
    let value: serde_json::Value = serde_json::from_str(&json).expect("valid JSON");
    let f = find_number(&value, "f").expect("the parameter f is recorded");
    assert_eq!(f, 30.0);
    std::fs::remove_dir_all(&dir).ok();
}

/// The first number stored under `key` anywhere in a JSON value (objects and [name, value]
/// pairs).
fn find_number(value: &serde_json::Value, key: &str) -> Option<f64> {
    match value {
        serde_json::Value::Object(map) => map
            .get(key)
            .and_then(|v| v.as_f64())
            .or_else(|| map.values().find_map(|v| find_number(v, key))),
        serde_json::Value::Array(items) => {
            if items.len() == 2 && items[0].as_str() == Some(key) {
                return items[1].as_f64();
            }
            items.iter().find_map(|v| find_number(v, key))
        }
        _ => None,
    }
}
