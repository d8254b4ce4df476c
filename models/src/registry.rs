//! The built-in models: every `models/*.lm` file compiled by `build.rs`, found by name.
//!
//! The generated `OUT_DIR/registry.rs` includes each generated module and lists them in
//! `BUILTIN_MODELS`; adding a model file to `models/` makes it available here after
//! `cargo build`, with no other change. Variants of a model with `variants modes = A .. B`
//! are named `<model>_m<N>`. This module knows nothing of how the code was generated.

include!(concat!(env!("OUT_DIR"), "/registry.rs"));

/// The names of the built-in models (each model, then its variants), in registry order.
pub fn builtin_names() -> &'static [&'static str] {
    BUILTIN_NAMES
}

/// Every built-in model with its metadata.
pub fn builtin_models() -> &'static [BuiltinModel] {
    BUILTIN_MODELS
}

/// The metadata of the built-in model `name`.
pub fn builtin_info(name: &str) -> Option<&'static BuiltinModel> {
    BUILTIN_MODELS.iter().find(|m| m.name == name)
}

/// A fresh instance of the built-in model `name`, with the parameter values of its file.
pub fn builtin(name: &str) -> Option<Box<dyn runtime::DaeModel + Send>> {
    builtin_info(name).map(|m| (m.make)())
}

/// The built-in model `name`, or its variant with `modes` modes (`<name>_m<modes>`).
///
/// The error lists the valid choices.
pub fn select(name: &str, modes: Option<usize>) -> Result<&'static BuiltinModel, SelectError> {
    let base = builtin_info(name).ok_or_else(|| SelectError::UnknownModel {
        name: name.to_owned(),
        choices: BUILTIN_MODELS
            .iter()
            .filter(|m| m.modes.is_none())
            .map(|m| m.name)
            .collect(),
    })?;
    let Some(n) = modes else {
        return Ok(base);
    };
    // A variant's name already says its mode count; another `--modes` contradicts it.
    if let Some(named) = base.modes
        && named != n
    {
        return Err(SelectError::ContradictoryModes {
            name: base.name.to_owned(),
            named,
            modes: n,
            model: base.model.to_owned(),
        });
    }
    let variants: Vec<&'static BuiltinModel> = BUILTIN_MODELS
        .iter()
        .filter(|m| m.model == base.model && m.modes.is_some())
        .collect();
    variants
        .iter()
        .copied()
        .find(|m| m.modes == Some(n))
        .ok_or_else(|| SelectError::UnknownModes {
            name: base.model.to_owned(),
            modes: n,
            choices: variants.iter().filter_map(|m| m.modes).collect(),
        })
}

/// A built-in model that does not exist, or a contradictory request.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SelectError {
    /// No model of this name.
    #[error("unknown model `{name}`; built-in models: {}", choices.join(", "))]
    UnknownModel {
        /// The name asked for.
        name: String,
        /// The built-in model names (without variants).
        choices: Vec<&'static str>,
    },
    /// A variant named together with another mode count (`frms_m3 --modes 2`).
    #[error(
        "`{name}` is the {named}-mode variant, but --modes {modes} asks for {modes}; use `{model} --modes {modes}` or leave out --modes"
    )]
    ContradictoryModes {
        /// The variant named.
        name: String,
        /// Its mode count.
        named: usize,
        /// The `--modes` given.
        modes: usize,
        /// The model it is a variant of.
        model: String,
    },
    /// The model has no variant with this mode count.
    #[error(
        "model `{name}` has no variant with {modes} modes; {}",
        describe_modes(choices)
    )]
    UnknownModes {
        /// The model.
        name: String,
        /// The mode count asked for.
        modes: usize,
        /// The mode counts it has variants for.
        choices: Vec<usize>,
    },
}

fn describe_modes(choices: &[usize]) -> String {
    if choices.is_empty() {
        "it has no `variants` (only a model with fields can vary its modes)".to_owned()
    } else {
        let list: Vec<String> = choices.iter().map(|n| n.to_string()).collect();
        format!("valid --modes: {}", list.join(", "))
    }
}
