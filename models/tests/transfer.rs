//! Inputs, outputs and frequency responses end to end (the `lmc` binary): B, C and D of
//! `lmc linearize` against hand-written state-space matrices, and `lmc bode` against transfer
//! functions written out here by hand from the circuit and the motor equations.

#[path = "harness/mod.rs"]
mod common;

use common::{TestDir, lmc, lmc_error, lmc_json, matrix};
use serde_json::Value;

fn names(value: &Value) -> Vec<String> {
    value
        .as_array()
        .expect("an array")
        .iter()
        .map(|v| {
            v.get("name")
                .unwrap_or(v)
                .as_str()
                .expect("a name")
                .to_owned()
        })
        .collect()
}

/// A complex number as (re, im), enough for the closed forms here.
#[derive(Clone, Copy, Debug)]
struct Cx(f64, f64);

impl Cx {
    fn add(self, o: Cx) -> Cx {
        Cx(self.0 + o.0, self.1 + o.1)
    }
    fn mul(self, o: Cx) -> Cx {
        Cx(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: Cx) -> Cx {
        let d = o.0 * o.0 + o.1 * o.1;
        Cx(
            (self.0 * o.0 + self.1 * o.1) / d,
            (self.1 * o.0 - self.0 * o.1) / d,
        )
    }
    fn norm(self) -> f64 {
        self.0.hypot(self.1)
    }
}

/// The rows of a Bode CSV: (f, |H|, dB, phase°, re, im).
fn bode_rows(path: &std::path::Path) -> Vec<[f64; 6]> {
    let mut reader = csv::Reader::from_path(path).expect("the CSV opens");
    let header: Vec<String> = reader
        .headers()
        .expect("a header")
        .iter()
        .map(str::to_owned)
        .collect();
    assert_eq!(
        header,
        [
            "frequency_hz",
            "magnitude",
            "magnitude_db",
            "phase_deg",
            "real",
            "imag"
        ]
    );
    reader
        .records()
        .map(|r| {
            let r = r.expect("a record");
            let v: Vec<f64> = r.iter().map(|x| x.parse().expect("a number")).collect();
            [v[0], v[1], v[2], v[3], v[4], v[5]]
        })
        .collect()
}

#[test]
fn the_rlc_source_voltage_enters_b_and_the_outputs_c_exactly() {
    // models/rlc.lm: states q, der(q) = i, W_supplied; the source u_s acts on the voltage
    // equation Lc i′ + R i + q/C − u_s = 0 only (the audit's −u_s i vanishes at rest).
    let json = lmc_json(&["linearize", "rlc", "--outputs", "i,u_C", "--json"]);
    assert_eq!(names(&json["inputs"]), ["u_s"]);
    assert_eq!(json["inputs"][0]["unit"], "V");
    assert_eq!(names(&json["outputs"]), ["i", "u_C"]);
    assert_eq!(matrix(&json["B"]), [[0.0], [1.0], [0.0]]);
    let c = matrix(&json["C"]);
    assert_eq!(c[0], [0.0, 1.0, 0.0]);
    assert!(
        (c[1][0] - 1e4).abs() < 1e-9 && c[1][1] == 0.0 && c[1][2] == 0.0,
        "{c:?}"
    );
    assert_eq!(matrix(&json["D"]), [[0.0], [0.0]]);
    // Every output by default.
    let all = lmc_json(&["linearize", "rlc", "--json"]);
    assert_eq!(
        names(&all["outputs"]),
        ["i", "u_C", "energy", "power", "energy_audit"]
    );
}

#[test]
fn the_dc_motor_inputs_are_the_hand_written_state_space_columns() {
    // models/dc_motor_arm.lm: J θ̈ + b θ̇ + (m g l/2) sin θ − K i − τ_load = 0 and
    // L_a i′ + K θ̇ + R_a i − u_a = 0, so −∂F/∂u is 1 in the equation each input drives.
    let json = lmc_json(&[
        "linearize",
        "dc_motor_arm",
        "--inputs",
        "u_a,tau_load",
        "--outputs",
        "speed,current",
        "--json",
    ]);
    let states = names(&json["states"]);
    assert_eq!(states, ["theta", "der(theta)", "der(q)", "W_supplied"]);
    let equations: Vec<String> = json["equations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_str().unwrap().to_owned())
        .collect();
    let row = |name: &str| equations.iter().position(|e| e == name).expect(name);
    let mut b = vec![vec![0.0; 2]; 4];
    b[row("voltage equation of q")][0] = 1.0;
    b[row("equation of motion of theta")][1] = 1.0;
    assert_eq!(matrix(&json["B"]), b);
    assert_eq!(
        matrix(&json["C"]),
        [[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]]
    );
    assert_eq!(matrix(&json["D"]), [[0.0, 0.0], [0.0, 0.0]]);
}

#[test]
fn the_rlc_bode_plot_is_the_series_admittance() {
    let dir = TestDir::new("bode-rlc");
    let (csv, svg) = (dir.path().join("rlc.csv"), dir.path().join("rlc.svg"));
    let (ok, text, stderr) = lmc(&[
        "bode",
        "rlc",
        "--input",
        "u_s",
        "--output",
        "i",
        "--from",
        "1",
        "--to",
        "1000",
        "--points",
        "61",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    assert!(
        text.contains("from input `u_s` [V] to output `i` [A]"),
        "{text}"
    );
    let rows = bode_rows(&csv);
    assert_eq!(rows.len(), 61);
    assert!((rows[0][0] - 1.0).abs() < 1e-12 && (rows[60][0] - 1000.0).abs() < 1e-9);
    let (r, l, c) = (10.0, 0.1, 1e-4);
    for [f, magnitude, db, phase, re, im] in rows {
        let omega = std::f64::consts::TAU * f;
        // I/U = 1 / (R + jωL + 1/(jωC)).
        let z = Cx(r, omega * l - 1.0 / (omega * c));
        let h = Cx(1.0, 0.0).div(z);
        assert!((re - h.0).abs() <= 1e-10 * h.norm(), "Re H at {f} Hz");
        assert!((im - h.1).abs() <= 1e-10 * h.norm(), "Im H at {f} Hz");
        assert!(
            (magnitude - h.norm()).abs() <= 1e-10 * h.norm(),
            "|H| at {f} Hz"
        );
        assert!((db - 20.0 * h.norm().log10()).abs() < 1e-8);
        assert!(
            (phase - h.1.atan2(h.0).to_degrees()).abs() < 1e-7,
            "phase at {f} Hz"
        );
    }
    // The plot: two panels with units on the axes.
    let text = std::fs::read_to_string(&svg).expect("the SVG is written");
    let doc = roxmltree::Document::parse(&text).expect("the SVG is XML");
    let labels: Vec<&str> = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text())
        .map(str::trim)
        .collect();
    for label in ["magnitude [dB re 1 A/V]", "phase [deg]", "frequency [Hz]"] {
        assert!(labels.contains(&label), "{label} in {labels:?}");
    }
}

#[test]
fn the_arm_motor_speed_response_at_its_steady_state_is_the_hand_derived_transfer_function() {
    // At the steady state θ* (sin θ* = K U/(R_a m g l/2)), with k = (m g l/2) cos θ*:
    // (J s² + b s + k) θ = K i and (L_a s + R_a) i + K s θ = u, so
    // ω/u = K s / ((J s² + b s + k)(L_a s + R_a) + K² s).
    let (j_m, m, l, g, b, l_a, r_a, k, u) = (2e-4, 0.3, 0.25, 9.81, 1e-3, 2e-3, 1.5, 0.05, 6.0_f64);
    let j = j_m + m * l * l / 3.0;
    let theta = (k * u / r_a / (m * g * l / 2.0)).asin();
    let stiffness = m * g * l / 2.0 * theta.cos();
    let dir = TestDir::new("bode-arm");
    let csv = dir.path().join("arm.csv");
    let (ok, _, stderr) = lmc(&[
        "bode",
        "dc_motor_arm",
        "--steady",
        "--input",
        "u_a",
        "--output",
        "speed",
        "--points",
        "40",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    for [f, _, _, _, re, im] in bode_rows(&csv) {
        let s = Cx(0.0, std::f64::consts::TAU * f);
        let mech = s
            .mul(s)
            .mul(Cx(j, 0.0))
            .add(s.mul(Cx(b, 0.0)))
            .add(Cx(stiffness, 0.0));
        let elec = s.mul(Cx(l_a, 0.0)).add(Cx(r_a, 0.0));
        let h = s
            .mul(Cx(k, 0.0))
            .div(mech.mul(elec).add(s.mul(Cx(k * k, 0.0))));
        let err = Cx(re - h.0, im - h.1).norm() / h.norm();
        assert!(
            err < 1e-8,
            "H at {f} Hz: ({re}, {im}) vs {h:?} (relative error {err:e})"
        );
    }
}

#[test]
fn unknown_inputs_and_outputs_and_bad_bode_options_are_refused_with_the_valid_choices() {
    let stderr = lmc_error(&["linearize", "rlc", "--inputs", "u"]);
    assert!(
        stderr.contains("--inputs u: model `rlc` has no input `u`; its inputs are: u_s"),
        "{stderr}"
    );
    let stderr = lmc_error(&["bode", "rlc", "--input", "u_s", "--output", "speed"]);
    assert!(
        stderr
            .contains("--output speed: model `rlc` has no output `speed`; its outputs are: i, u_C"),
        "{stderr}"
    );
    // A model without inputs says how to declare one.
    let stderr = lmc_error(&["bode", "cart_pendulum", "--input", "F", "--output", "x"]);
    assert!(stderr.contains("it declares no inputs"), "{stderr}");
    assert!(stderr.contains("input u [V] = "), "{stderr}");
    let stderr = lmc_error(&[
        "bode", "rlc", "--input", "u_s", "--output", "i", "--plot", "bode.png",
    ]);
    assert!(
        stderr.contains("give a file name ending in .svg"),
        "{stderr}"
    );
    let stderr = lmc_error(&[
        "bode", "rlc", "--input", "u_s", "--output", "i", "--from", "100", "--to", "10",
    ]);
    assert!(
        stderr.contains("from a lower to a higher frequency"),
        "{stderr}"
    );
    // No output overwrites the model file or another output.
    let dir = TestDir::new("bode-paths");
    let model = dir.path().join("rlc.lm");
    std::fs::copy(format!("{}/rlc.lm", env!("CARGO_MANIFEST_DIR")), &model).unwrap();
    let model_s = model.to_str().unwrap();
    let (ok, _, stderr) = lmc(&[
        "bode", model_s, "--input", "u_s", "--output", "i", "--out", model_s,
    ]);
    assert!(!ok && stderr.contains("and the model file"), "{stderr}");
    assert!(
        std::fs::read_to_string(&model)
            .unwrap()
            .starts_with("model rlc")
    );
    let same = dir.path().join("same.svg");
    let same_s = same.to_str().unwrap();
    let stderr = lmc_error(&[
        "bode", "rlc", "--input", "u_s", "--output", "i", "--out", same_s, "--plot", same_s,
    ]);
    assert!(
        stderr.contains("--out") && stderr.contains("--plot"),
        "{stderr}"
    );
    assert!(!same.exists());
    let stderr = lmc_error(&[
        "bode", "rlc", "--input", "u_s", "--output", "i", "--points", "1",
    ]);
    assert!(stderr.contains("at least 2 frequencies"), "{stderr}");
}
