//! Hostile and mistaken inputs to the whole front end (`model_dsl::compile`), issue 18: each
//! is refused with one located diagnostic and a hint, or compiles to what it says; none is
//! silently wrong, cascades into unrelated errors, or takes more than linear time.

use model_dsl::diagnostics::{Diagnostic, render};
use model_dsl::{DeriveOptions, compile};

/// A small mechanical model that the statements under test are added to.
const HEAD: &str = "model m\nparam k = 1 [N/m]\nparam mass = 1 [kg]\ncoord x [m] = 0.1\n\
                    kinetic = 1/2*mass*der(x)^2\npotential = 1/2*k*x^2\n";

/// The diagnostics of `source`, which must not compile.
fn errors_with(source: &str, options: &DeriveOptions) -> Vec<Diagnostic> {
    match compile(source, options) {
        Ok(system) => panic!("should not compile: {} states", system.states.len()),
        Err(d) => d,
    }
}

fn errors(source: &str) -> Vec<Diagnostic> {
    errors_with(source, &DeriveOptions::default())
}

/// The one diagnostic of `source`, with its help line asserted; and its rendering.
fn only_error(source: &str) -> (Diagnostic, String) {
    let d = errors(source);
    let text = render(&d, "m.lm", source);
    assert_eq!(d.len(), 1, "exactly one error:\n{text}");
    assert!(d[0].help.is_some(), "a hint:\n{text}");
    (d[0].clone(), text)
}

#[test]
fn descriptions_with_hidden_characters_are_refused_at_check() {
    for c in [
        '\u{1b}', '\0', '\u{7}', '\u{202e}', '\u{2066}', '\u{200e}', '\u{2028}',
    ] {
        let source = HEAD.replace("model m", &format!("model m \"a{c}b\""));
        let (d, text) = only_error(&source);
        assert!(d.message.starts_with("a string cannot contain"), "{text}");
        assert!(text.contains("m.lm:1:"), "located: {text}");
        assert!(!text.contains(c), "the character is not echoed: {text:?}");
    }
}

#[test]
fn carriage_return_line_endings_compile_and_locate_errors() {
    let cr = HEAD.replace('\n', "\r");
    let system = compile(&cr, &DeriveOptions::default()).expect("an old Mac file compiles");
    assert_eq!(system.states.len(), 3);
    let bad = format!("{cr}let a = k +\r\rlet b = 1\r");
    let d = errors(&bad);
    let text = render(&d, "m.lm", &bad);
    assert!(text.contains("m.lm:7:12"), "line 7, after the `+`:\n{text}");
}

#[test]
fn literals_that_no_float_represents_are_errors() {
    for (value, message) in [
        (
            "1e-400",
            "number `1e-400` is too small: it would be read as 0",
        ),
        ("1e400", "number `1e400` is out of range"),
    ] {
        // In a parameter's value (evaluated at check) and in an expression.
        for statement in [
            format!("param p = {value}"),
            format!("output o = x*{value}"),
        ] {
            let source = format!("{HEAD}{statement}\n");
            let (d, text) = only_error(&source);
            assert_eq!(d.message, message, "{text}");
            assert!(text.contains("m.lm:7:"), "{text}");
        }
    }
    // Zero, subnormal numbers and huge exponents of zero are fine.
    for value in ["0e-400", "0.0e999999999", "1e-310", "0e2000000000"] {
        let source = format!("{HEAD}param p = {value}\noutput o = x*{value}\n");
        compile(&source, &DeriveOptions::default()).unwrap_or_else(|d| panic!("{value}: {d:?}"));
    }
}

#[test]
fn a_unit_typo_is_the_only_error() {
    for (from, to) in [("[kg]", "[kgg]"), ("[N/m]", "[N/mm]"), ("[m]", "[m/ss]")] {
        let source = HEAD.replacen(from, to, 1);
        let (d, text) = only_error(&source);
        assert!(d.message.starts_with("unknown unit"), "{text}");
    }
}

#[test]
fn a_duplicated_name_is_the_only_error_with_both_places() {
    for duplicate in ["coord x [m] = 0.2", "param x = 2 [kg]", "let x = k"] {
        let source = format!("{HEAD}{duplicate}\n");
        let (d, text) = only_error(&source);
        assert_eq!(d.message, "`x` is defined twice", "{text}");
        assert_eq!(d.secondary.len(), 1, "{text}");
        assert!(text.contains("first defined here") && text.contains("defined again here"));
    }
    // A parameter and a coordinate of one name, the parameter first.
    let source = HEAD.replace("coord x", "param x = 1 [kg]\ncoord x");
    let (d, text) = only_error(&source);
    assert_eq!(d.message, "`x` is defined twice", "{text}");
}

#[test]
fn empty_and_reversed_field_domains_are_located() {
    let beam = |domain: &str| {
        format!(
            "model beam\nparam L = 1 [m]\nparam EI = 2 [N*m^2]\nparam rho_A = 1 [kg/m]\n\
             field w(x in {domain}) [m] basis cantilever modes 3\n\
             kinetic = 1/2*integral(rho_A*der(w)^2, x)\n\
             potential = 1/2*integral(EI*dx(w, 2)^2, x)\n"
        )
    };
    for (domain, what) in [
        ("0 .. 0", "empty"),
        ("L .. 0", "reversed"),
        ("L .. L/2", "reversed"),
    ] {
        let (d, text) = only_error(&beam(domain));
        assert_eq!(
            d.message,
            format!("the domain of field `w` is {what}"),
            "{text}"
        );
        assert!(text.contains("m.lm:5:14"), "{text}");
    }
    compile(&beam("0 .. L"), &DeriveOptions::default()).expect("a proper domain compiles");
}

#[test]
fn mode_counts_outside_one_to_the_maximum_are_refused() {
    let beam = "model beam\nparam L = 1 [m]\nparam EI = 2 [N*m^2]\nparam rho_A = 1 [kg/m]\n\
                field w(x in 0 .. L) [m] basis cantilever modes 3\n\
                kinetic = 1/2*integral(rho_A*der(w)^2, x)\n\
                potential = 1/2*integral(EI*dx(w, 2)^2, x)\n";
    let max = model_dsl::fields::MAX_MODES;
    for n in [0, max + 1, usize::MAX] {
        let options = DeriveOptions {
            modes: Some(n),
            ..DeriveOptions::default()
        };
        let d = errors_with(beam, &options);
        assert_eq!(d.len(), 1);
        assert_eq!(
            d[0].message,
            format!("cannot derive the model with {n} modes: a field has 1 to {max} modes")
        );
        assert!(render(&d, "m.lm", beam).contains("m.lm:5:1"));
    }
    let options = DeriveOptions {
        modes: Some(2),
        ..DeriveOptions::default()
    };
    assert_eq!(compile(beam, &options).expect("2 modes").states.len(), 5);
}

#[test]
fn ill_posed_algebraic_loops_are_refused() {
    for statements in [
        // The unknown cancels out of its own equation.
        "param u = 1\nalgebraic z = 0\nequation z = z + u",
        // Two unknowns, two equations that say the same thing.
        "param u = 1\nalgebraic z1 = 0\nalgebraic z2 = 0\nequation z1 + z2 = u\n\
         equation 2*z1 + 2*z2 = 2*u",
        // A user state whose rate the equations do not determine.
        "state s = 0\nequation der(s) - der(s) = 0",
    ] {
        let source = format!("{HEAD}{statements}\n");
        let d = errors(&source);
        let text = render(&d, "m.lm", &source);
        assert_eq!(d.len(), 1, "{text}");
        assert!(
            d[0].message.contains("not index 1") || d[0].message.contains("der(s)"),
            "{text}"
        );
        assert!(text.contains("m.lm:"), "{text}");
    }
}

#[test]
fn outputs_and_states_have_distinct_names() {
    for name in ["energy", "power", "energy_audit"] {
        let source = format!("{HEAD}output {name} = x\n");
        let (d, text) = only_error(&source);
        assert_eq!(
            d.message,
            format!("the output name `{name}` is reserved"),
            "{text}"
        );
    }
    let source = format!("{HEAD}output x = 2*x\n");
    let (d, text) = only_error(&source);
    assert_eq!(
        d.message, "the output `x` has the name of a state",
        "{text}"
    );
    let source = format!("{HEAD}state W_supplied = 0\nequation der(W_supplied) = x\n");
    let d = errors(&source);
    assert_eq!(d[0].message, "the name `W_supplied` is reserved");
    // Every compiled system has distinct state and output names.
    let system =
        compile(&format!("{HEAD}output o = x\n"), &DeriveOptions::default()).expect("compiles");
    system.verify().expect("distinct names");
}

#[test]
fn overrides_replace_parameter_values_and_get_every_check() {
    let options = |overrides: &[(&str, f64)]| DeriveOptions {
        overrides: overrides.iter().map(|&(n, v)| (n.to_string(), v)).collect(),
        ..DeriveOptions::default()
    };
    let system = compile(HEAD, &options(&[("mass", 2.0), ("k", 3.0)])).expect("compiles");
    let values: Vec<f64> = system.params.iter().map(|p| p.value).collect();
    assert_eq!(values, [3.0, 2.0]);
    // A negative mass written in the file and given as an override fail the same check; the
    // override says where the value came from.
    let in_file = errors(&HEAD.replace("mass = 1", "mass = -1"));
    let overridden = errors_with(HEAD, &options(&[("mass", -1.0)]));
    assert_eq!(in_file.len(), 1);
    assert_eq!(overridden.len(), 1);
    assert_eq!(
        overridden[0].message,
        format!(
            "with mass = -1 (overriding the model file): {}",
            in_file[0].message
        )
    );
    let text = render(&overridden, "m.lm", HEAD);
    assert!(text.contains("`mass` = 1 in the model file"), "{text}");
    // Unknown names and non-finite values.
    let d = errors_with(HEAD, &options(&[("mas", 1.0)]));
    assert_eq!(
        d[0].message,
        "cannot set `mas`: the model has no parameter of that name"
    );
    assert_eq!(d[0].notes, ["its parameters are `k`, `mass`"]);
    assert_eq!(d[0].help.as_deref(), Some("did you mean `mass`?"));
    let d = errors_with(HEAD, &options(&[("k", f64::NAN)]));
    assert!(d[0].message.contains("must be finite"), "{:?}", d[0]);
}

/// Inputs that took seconds to minutes while the front end was quadratic in them; each must
/// finish within the normal test run (no timing is asserted: a quadratic implementation
/// shows up as a test that takes minutes).
#[test]
fn large_inputs_are_linear() {
    let cases = [
        format!("{HEAD}{}", "\n".repeat(200_000)),
        format!("{HEAD}# {}\n", "c".repeat(4 << 20)),
        format!("{HEAD}{}", "# a comment line\n".repeat(100_000)),
        format!(
            "{HEAD}{}",
            (0..40_000)
                .map(|i| format!("output o{i} = x\n"))
                .collect::<String>()
        ),
        format!(
            "{HEAD}{}",
            (0..40_000)
                .map(|i| format!("param p{i} = {i} [kg] \"parameter {i}\"\n"))
                .collect::<String>()
        ),
        format!("{HEAD}output o = {}\n", vec!["x"; 100_000].join(" + ")),
    ];
    for source in &cases {
        let system = compile(source, &DeriveOptions::default()).expect("compiles");
        assert!(system.states.len() >= 2);
    }
    // Many errors: rendering shows the first hundred, quickly.
    let source = format!(
        "{HEAD}{}",
        (0..20_000)
            .map(|i| format!("output o{i} = nope{i}\n"))
            .collect::<String>()
    );
    let d = errors(&source);
    assert_eq!(d.len(), 20_000);
    assert!(render(&d, "m.lm", &source).ends_with("found 20000 errors\n"));
}

/// The polynomial basis is ill-conditioned from about 8 modes: the error says so, and labels
/// the field once, instead of asking for a kinetic energy that is already there.
#[test]
fn an_ill_conditioned_polynomial_basis_gets_the_right_advice() {
    let beam = |modes: usize| {
        format!(
            "model beam\nparam L = 1 [m]\nparam EI = 2 [N*m^2]\nparam rho_A = 1 [kg/m]\n\
             field w(x in 0 .. L) [m] basis polynomial modes {modes}\n\
             kinetic = 1/2*integral(rho_A*der(w)^2, x)\n\
             potential = 1/2*integral(EI*dx(w, 2)^2, x)\n"
        )
    };
    compile(&beam(6), &DeriveOptions::default()).expect("6 polynomial modes work");
    let d = errors(&beam(8));
    assert_eq!(d.len(), 1);
    let help = d[0].help.as_deref().unwrap_or_default();
    assert!(
        help.contains("ill-conditioned") && help.contains("write `basis jacobi`"),
        "{help}"
    );
    assert!(
        d[0].secondary.is_empty(),
        "one label for the field: {:?}",
        d[0].secondary
    );
}

/// The conditioned basis that advice names: `basis jacobi` spans the same polynomials, so with
/// as many modes it gives the same natural frequencies as `basis polynomial` where both work,
/// and it works with many more modes, its frequencies converging to the beam's exact ones.
#[test]
fn the_jacobi_basis_gives_the_polynomial_ritz_values_and_many_modes() {
    let beam = |basis: &str, modes: usize| {
        format!(
            "model beam\nparam L = 1 [m]\nparam EI = 2 [N*m^2]\nparam rho_A = 1 [kg/m]\n\
             field w(x in 0 .. L) [m] basis {basis} modes {modes}\n\
             kinetic = 1/2*integral(rho_A*der(w)^2, x)\n\
             potential = 1/2*integral(EI*dx(w, 2)^2, x)\n"
        )
    };
    let frequencies = |basis: &str, modes: usize| {
        let system = compile(&beam(basis, modes), &DeriveOptions::default())
            .unwrap_or_else(|d| panic!("{basis} {modes}: {d:?}"));
        system.checks.natural_frequencies_hz.clone()
    };
    let (polynomial, jacobi) = (frequencies("polynomial", 5), frequencies("jacobi", 5));
    assert_eq!(polynomial.len(), 5);
    for (p, j) in polynomial.iter().zip(&jacobi) {
        assert!(
            (p - j).abs() <= 1e-9 * p,
            "the same Ritz values: {p} vs {j}"
        );
    }
    // Twenty modes: f₁ = β₁²/(2π) √(EI/(ρA L⁴)) with β₁ = 1.8751040687…, to 1e-9.
    let many = frequencies("jacobi", 20);
    let beta = model_dsl::fields::cantilever_beta(1);
    let exact = beta * beta / (2.0 * std::f64::consts::PI) * 2f64.sqrt();
    assert!(
        (many[0] - exact).abs() <= 1e-9 * exact,
        "{} vs {exact}",
        many[0]
    );
}
