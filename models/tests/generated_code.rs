//! Snapshots of the generated code, taken from the registry's `include_str!` of the very files
//! in `OUT_DIR` that are compiled into this crate, so the snapshot is exactly the built code.

#[test]
fn generated_code_of_frms_paper() {
    let entry = models::registry::builtin_info("frms_paper").expect("built in");
    insta::assert_snapshot!(entry.generated);
}

#[test]
fn generated_code_of_rlc() {
    let entry = models::registry::builtin_info("rlc").expect("built in");
    insta::assert_snapshot!(entry.generated);
}

#[test]
fn generated_code_is_what_codegen_produces_from_the_embedded_source() {
    for entry in models::registry::builtin_models() {
        let options = model_dsl::DeriveOptions {
            modes: entry.modes,
            ..Default::default()
        };
        let system = model_dsl::compile(entry.source, &options).expect("compiles");
        let code = codegen::generate(
            &system,
            &codegen::GenerateOptions {
                source_path: entry.source_path.to_owned(),
            },
        )
        .expect("generates");
        assert_eq!(code, entry.generated, "{}", entry.name);
    }
}
