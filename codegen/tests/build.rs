//! `codegen::build::compile_models` on temporary folders: a new model file becomes a
//! generated module and a registry entry; a model error fails with the rendered diagnostic.

use std::fs;
use std::path::PathBuf;

use codegen::build::{BuildError, compile_models};

/// A fresh, empty folder under cargo's temporary folder for integration tests.
fn fresh_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(dir.join("models")).expect("the temporary folder can be made");
    dir
}

const PENDULUM: &str = r#"model pendulum "a damped pendulum"

param m = 0.5 [kg] "bob mass"
param l = 0.3 [m] "length"
param g = 9.81 [m/s^2] "gravity"
param d = 0.01 [N*m*s/rad] "pivot friction"

coord phi [rad] = 0.2 "angle from the downward vertical"

kinetic = 1/2*m*l^2*der(phi)^2
potential = -m*g*l*cos(phi)
dissipation = 1/2*d*der(phi)^2
"#;

#[test]
fn a_new_model_file_becomes_a_module_and_a_registry_entry() {
    let dir = fresh_dir("new_model");
    let models = dir.join("models");
    let out = dir.join("out");
    fs::write(models.join("rlc.lm"), include_str!("../../models/rlc.lm")).expect("write");
    let before = compile_models(&models, &out).expect("rlc compiles");
    assert_eq!(before.models.len(), 1);
    assert!(
        !fs::read_to_string(&before.registry)
            .expect("registry")
            .contains("pendulum")
    );

    fs::write(models.join("pendulum.lm"), PENDULUM).expect("write");
    fs::write(models.join("notes.txt"), "not a model").expect("write");
    let after = compile_models(&models, &out).expect("both compile");
    let names: Vec<&str> = after.models.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["pendulum", "rlc"]);
    let pendulum = &after.models[0];
    assert_eq!(pendulum.display_path, "models/pendulum.lm");
    assert_eq!(pendulum.description, "a damped pendulum");
    assert_eq!(pendulum.generated, out.join("pendulum.rs"));
    let code = fs::read_to_string(&pendulum.generated).expect("generated file");
    assert!(code.starts_with("// The model `pendulum`, compiled from `models/pendulum.lm`."));
    assert!(code.contains("pub mod pendulum {"));
    let registry = fs::read_to_string(&after.registry).expect("registry");
    assert!(registry.contains("name: \"pendulum\","), "{registry}");
    assert!(registry.contains("::std::boxed::Box::new(pendulum::Model::new())"));
    assert!(
        registry.contains("\"pendulum\",\n    \"rlc\",\n];"),
        "{registry}"
    );
    // No temporary file is left behind by the atomic writes.
    let leftovers: Vec<_> = fs::read_dir(&out)
        .expect("out")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn a_model_error_fails_with_the_rendered_diagnostic() {
    let dir = fresh_dir("bad_model");
    let models = dir.join("models");
    fs::write(models.join("pendulum.lm"), PENDULUM).expect("write");
    let bad = PENDULUM.replace("m*g*l*cos(phi)", "m*gg*l*cos(phi)");
    fs::write(models.join("wrong.lm"), bad).expect("write");
    let error = compile_models(&models, &dir.join("out")).expect_err("the bad file fails");
    let BuildError::Models(failures) = &error else {
        panic!("expected a model error, got {error:?}");
    };
    assert_eq!(failures.len(), 1);
    assert_eq!(failures[0].path, models.join("wrong.lm"));
    let expected = "\
Error: unknown name `gg`
    ╭─[ models/wrong.lm:11:16 ]
    │
 11 │ potential = -m*gg*l*cos(phi)
    │                ─┬  
    │                 ╰── not defined
    │ 
    │ Help: did you mean `g`?
────╯
";
    assert_eq!(error.to_string(), expected);
    // Nothing was written for the good file either: a failed build leaves no half registry.
    assert!(!dir.join("out").exists());
}

#[test]
fn the_dump_folder_gets_a_copy_of_every_generated_file() {
    let dir = fresh_dir("dump");
    let models = dir.join("models");
    fs::write(models.join("pendulum.lm"), PENDULUM).expect("write");
    let options = codegen::build::BuildOptions {
        dump_dir: Some(dir.join("dump")),
    };
    let report =
        codegen::build::compile_models_with(&models, &dir.join("out"), &options).expect("compiles");
    for file in ["pendulum.rs", "registry.rs"] {
        let built = fs::read_to_string(dir.join("out").join(file)).expect("built file");
        let dumped = fs::read_to_string(dir.join("dump").join(file)).expect("dumped file");
        assert_eq!(built, dumped, "{file}");
    }
    assert_eq!(report.inputs, [models.join("pendulum.lm")]);
}

#[test]
fn one_model_file_compiles_at_a_list_of_mode_counts() {
    let dir = fresh_dir("at_modes");
    let out = dir.join("out");
    let frms = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/frms.lm");
    let options = codegen::build::BuildOptions::default();
    let report = codegen::build::compile_model_at_modes(&frms, &[3, 1], &out, &options)
        .expect("frms compiles");
    let built: Vec<(&str, Option<usize>, usize)> = report
        .models
        .iter()
        .map(|m| (m.name.as_str(), m.modes, m.n_states))
        .collect();
    // The order asked for, 2N + 6 states each, and neither the model's own system nor the
    // variants it declares (1 .. 6).
    assert_eq!(built, [("frms_m3", Some(3), 12), ("frms_m1", Some(1), 8)]);
    assert_eq!(report.inputs, std::slice::from_ref(&frms));
    assert_eq!(report.models[0].display_path, "models/frms.lm");
    assert_eq!(report.models[0].generated, out.join("frms_m3.rs"));
    let code = fs::read_to_string(out.join("frms_m3.rs")).expect("generated file");
    assert!(code.contains("pub mod frms_m3 {"));
    let registry = fs::read_to_string(&report.registry).expect("registry");
    assert!(
        registry.contains("\"frms_m3\",\n    \"frms_m1\",\n];"),
        "{registry}"
    );
    assert!(!out.join("frms.rs").exists());
    assert!(!out.join("frms_m2.rs").exists());
}

#[test]
fn a_model_without_a_field_cannot_vary_its_mode_count() {
    let dir = fresh_dir("at_modes_no_field");
    let path = dir.join("models").join("pendulum.lm");
    fs::write(&path, PENDULUM).expect("write");
    let options = codegen::build::BuildOptions::default();
    let error = codegen::build::compile_model_at_modes(&path, &[1, 2], &dir.join("out"), &options)
        .expect_err("two systems named pendulum");
    assert_eq!(
        error.to_string(),
        format!(
            "the model name `pendulum` is used by both `{0}` and `{0}`",
            path.display()
        )
    );
}

/// A model file name with a line break was copied into the first comment line of the
/// generated code, where the rest of the name became code (issue 18): such names are refused
/// with a message naming the file, and nothing is generated.
#[test]
fn a_model_file_name_that_is_not_plain_is_refused() {
    for name in [
        "hostile\nimpl Drop for Model { fn drop(&mut self) { std::process::exit(97); } }\n.lm",
        "back\rslash.lm",
        "rtl\u{202e}ml.lm",
        "two words.lm",
    ] {
        let dir = fresh_dir("hostile_name");
        let models = dir.join("models");
        fs::write(models.join(name), PENDULUM).expect("write");
        let error = compile_models(&models, &dir.join("out")).expect_err("refused");
        assert!(
            matches!(error, BuildError::FileName { .. }),
            "{name:?}: {error:?}"
        );
        let message = error.to_string();
        assert_eq!(message.lines().count(), 1, "one line: {message}");
        assert!(message.contains("rename the file"), "{message}");
        assert!(!dir.join("out").join("pendulum.rs").exists());
    }
    // Letters of any script, digits, `_`, `-` and `.` are plain.
    let dir = fresh_dir("plain_name");
    let models = dir.join("models");
    fs::write(models.join("pendule_θ-2.v1.lm"), PENDULUM).expect("write");
    compile_models(&models, &dir.join("out")).expect("a plain name compiles");
}

/// A `.lm` entry that is not a regular file, or a model file that is not UTF-8, fails the
/// build with a message naming it, instead of being skipped or read forever.
#[test]
fn unreadable_model_files_fail_with_their_names() {
    let dir = fresh_dir("not_a_file");
    let models = dir.join("models");
    fs::create_dir_all(models.join("folder.lm")).expect("a folder named like a model");
    let error = compile_models(&models, &dir.join("out")).expect_err("refused");
    let message = error.to_string();
    assert!(
        message.contains("folder.lm` is a directory, not a model file"),
        "{message}"
    );

    let dir = fresh_dir("latin1");
    let models = dir.join("models");
    let mut bytes = PENDULUM.as_bytes().to_vec();
    bytes.extend_from_slice(b"# caf\xe9\n");
    fs::write(models.join("latin1.lm"), bytes).expect("write");
    let error = compile_models(&models, &dir.join("out")).expect_err("refused");
    let message = error.to_string();
    assert!(
        message.contains("latin1.lm` is not UTF-8 text"),
        "{message}"
    );
    assert!(message.contains("at line 13, column 6"), "{message}");
}
