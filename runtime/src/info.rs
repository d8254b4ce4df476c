//! What a model is, in its own terms: [`ModelInfo`].
//!
//! One value holds everything a tool needs to talk about a model without evaluating it: the
//! names, units and kinds of its states, the names of its equations, its parameters with their
//! units, defaults and descriptions, its inputs, its outputs and its switches. The counts the solver sizes
//! its storage by are the lengths of these lists, so a name can never be missing for an index
//! the solver uses. Generated models build it once (a `static`); the interpreter builds it from
//! the derived system; a hand-written model builds it with [`ModelInfo::new`] and the `with_`
//! methods.

use crate::model::StateKind;

/// Names, units and kinds of everything a model has (see the module documentation).
///
/// Units are written as the model file writes them (`rad/s`, `V`, `Hz`); an empty unit means
/// the model does not state one. Every list is in index order: `states[i]` describes yᵢ,
/// `equations[i]` the residual component Fᵢ, `parameters[k]` the parameter that
/// [`crate::DaeModel::param`] reads with index `k`, and so on.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelInfo {
    /// The model's name (`frms`, `frms_m3`).
    pub name: String,
    /// A one-line description (may be empty).
    pub description: String,
    /// The states, in the order of y.
    pub states: Vec<StateInfo>,
    /// The equations' names in the model's terms ("voltage equation of e_u"), one per residual
    /// component: as many as there are states.
    pub equations: Vec<String>,
    /// The parameters, in the order of [`crate::DaeModel::param`].
    pub parameters: Vec<ParameterInfo>,
    /// The inputs: the quantities the model file declares with `input`, through which a
    /// linearisation takes B and D (columns after the parameters' in
    /// [`crate::ParameterJacobian`]).
    pub inputs: Vec<InputInfo>,
    /// The outputs, in the order of [`crate::DaeModel::outputs`].
    pub outputs: Vec<OutputInfo>,
    /// What each switch is, in the model's terms ("sign(der(x)) in the equation of motion of
    /// x"), in the order of [`crate::DaeModel::switching_functions`].
    pub switches: Vec<String>,
}

/// One state yᵢ.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StateInfo {
    /// Its name (`theta`, `der(theta)`, `i_u`).
    pub name: String,
    /// Its unit (empty when not stated).
    pub unit: String,
    /// Whether y′ᵢ appears in F.
    pub kind: StateKind,
}

/// One parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterInfo {
    /// Its name as the model file writes it.
    pub name: String,
    /// Its unit (empty when not stated); values are always in SI units.
    pub unit: String,
    /// The value of the model file (SI units).
    pub default: f64,
    /// Its description (may be empty).
    pub description: String,
}

/// One input u: a quantity of the model (a source voltage, a load force) that the model file
/// gives a value, u = u₀(t, p), and that an analysis may perturb, u = u₀ + δu.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InputInfo {
    /// Its name.
    pub name: String,
    /// Its unit (empty when not stated).
    pub unit: String,
    /// Its description (may be empty).
    pub description: String,
}

/// One output.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutputInfo {
    /// Its name.
    pub name: String,
    /// Its unit (empty when not stated).
    pub unit: String,
    /// Its description (may be empty).
    pub description: String,
}

/// A [`ModelInfo`] that does not describe a system: a model's bug, reported when a solver is
/// set up.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum InfoError {
    /// The number of equation names differs from the number of states.
    #[error("model `{model}` names {equations} equations for {states} states")]
    EquationCount {
        /// The model's name.
        model: String,
        /// Its number of states.
        states: usize,
        /// Its number of equation names.
        equations: usize,
    },
}

/// A [`ModelInfo`] as static tables, the form generated code writes it in (one row per state,
/// parameter and output); `ModelInfo::from` turns it into the value.
#[derive(Clone, Copy, Debug)]
pub struct InfoTables<'a> {
    /// The model's name.
    pub name: &'a str,
    /// Its description.
    pub description: &'a str,
    /// Per state: name, unit, kind.
    pub states: &'a [(&'a str, &'a str, StateKind)],
    /// Per equation: its name.
    pub equations: &'a [&'a str],
    /// Per parameter: name, unit, default (SI), description.
    pub parameters: &'a [(&'a str, &'a str, f64, &'a str)],
    /// Per input: name, unit, description.
    pub inputs: &'a [(&'a str, &'a str, &'a str)],
    /// Per output: name, unit, description.
    pub outputs: &'a [(&'a str, &'a str, &'a str)],
    /// Per switch: what it is.
    pub switches: &'a [&'a str],
}

impl From<InfoTables<'_>> for ModelInfo {
    fn from(tables: InfoTables<'_>) -> Self {
        Self {
            name: tables.name.to_owned(),
            description: tables.description.to_owned(),
            states: tables
                .states
                .iter()
                .map(|&(name, unit, kind)| StateInfo {
                    name: name.to_owned(),
                    unit: unit.to_owned(),
                    kind,
                })
                .collect(),
            equations: tables.equations.iter().map(|&e| e.to_owned()).collect(),
            parameters: tables
                .parameters
                .iter()
                .map(|&(name, unit, default, description)| ParameterInfo {
                    name: name.to_owned(),
                    unit: unit.to_owned(),
                    default,
                    description: description.to_owned(),
                })
                .collect(),
            inputs: tables
                .inputs
                .iter()
                .map(|&(name, unit, description)| InputInfo {
                    name: name.to_owned(),
                    unit: unit.to_owned(),
                    description: description.to_owned(),
                })
                .collect(),
            outputs: tables
                .outputs
                .iter()
                .map(|&(name, unit, description)| OutputInfo {
                    name: name.to_owned(),
                    unit: unit.to_owned(),
                    description: description.to_owned(),
                })
                .collect(),
            switches: tables.switches.iter().map(|&s| s.to_owned()).collect(),
        }
    }
}

impl ModelInfo {
    /// The description of a model called `name` with `n_states` differential states named
    /// `y[i]`, equations named `F[i]`, and nothing else.
    pub fn new(name: impl Into<String>, n_states: usize) -> Self {
        Self {
            name: name.into(),
            description: String::new(),
            states: (0..n_states)
                .map(|i| StateInfo {
                    name: format!("y[{i}]"),
                    unit: String::new(),
                    kind: StateKind::Differential,
                })
                .collect(),
            equations: (0..n_states).map(|i| format!("F[{i}]")).collect(),
            parameters: Vec::new(),
            inputs: Vec::new(),
            outputs: Vec::new(),
            switches: Vec::new(),
        }
    }

    /// The same description with the states named `names` (in order; states beyond the list
    /// keep their names).
    #[must_use]
    pub fn with_state_names(mut self, names: &[&str]) -> Self {
        for (state, name) in self.states.iter_mut().zip(names) {
            state.name = (*name).to_owned();
        }
        self
    }

    /// The same description with the equations named `names` (in order).
    #[must_use]
    pub fn with_equation_names(mut self, names: &[&str]) -> Self {
        for (equation, name) in self.equations.iter_mut().zip(names) {
            *equation = (*name).to_owned();
        }
        self
    }

    /// The same description with the states `indices` algebraic.
    ///
    /// # Panics
    /// When an index is not a state's: a bug of the model that calls it.
    #[must_use]
    pub fn with_algebraic(mut self, indices: &[usize]) -> Self {
        for &i in indices {
            self.states[i].kind = StateKind::Algebraic;
        }
        self
    }

    /// The same description with parameters of these names and defaults (no units, no
    /// descriptions).
    #[must_use]
    pub fn with_parameters(mut self, parameters: &[(&str, f64)]) -> Self {
        self.parameters = parameters
            .iter()
            .map(|&(name, default)| ParameterInfo {
                name: name.to_owned(),
                unit: String::new(),
                default,
                description: String::new(),
            })
            .collect();
        self
    }

    /// The same description with outputs of these names (no units, no descriptions).
    #[must_use]
    pub fn with_outputs(mut self, names: &[&str]) -> Self {
        self.outputs = names
            .iter()
            .map(|name| OutputInfo {
                name: (*name).to_owned(),
                unit: String::new(),
                description: String::new(),
            })
            .collect();
        self
    }

    /// The same description with inputs of these names (no units, no descriptions).
    #[must_use]
    pub fn with_inputs(mut self, names: &[&str]) -> Self {
        self.inputs = names
            .iter()
            .map(|name| InputInfo {
                name: (*name).to_owned(),
                unit: String::new(),
                description: String::new(),
            })
            .collect();
        self
    }

    /// The same description with switches of these names.
    #[must_use]
    pub fn with_switches(mut self, names: &[&str]) -> Self {
        self.switches = names.iter().map(|name| (*name).to_owned()).collect();
        self
    }

    /// The number of states, equations and residual components.
    pub fn n_states(&self) -> usize {
        self.states.len()
    }

    /// The number of parameters.
    pub fn n_params(&self) -> usize {
        self.parameters.len()
    }

    /// The number of inputs.
    pub fn n_inputs(&self) -> usize {
        self.inputs.len()
    }

    /// The number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }

    /// The number of switches.
    pub fn n_switches(&self) -> usize {
        self.switches.len()
    }

    /// The name of state `i`.
    pub fn state_name(&self, i: usize) -> &str {
        &self.states[i].name
    }

    /// The name of equation `i`.
    pub fn equation_name(&self, i: usize) -> &str {
        &self.equations[i]
    }

    /// The states' names, in order.
    pub fn state_names(&self) -> impl Iterator<Item = &str> {
        self.states.iter().map(|s| s.name.as_str())
    }

    /// The parameters' names, in order.
    pub fn param_names(&self) -> impl Iterator<Item = &str> {
        self.parameters.iter().map(|p| p.name.as_str())
    }

    /// The outputs' names, in order.
    pub fn output_names(&self) -> impl Iterator<Item = &str> {
        self.outputs.iter().map(|o| o.name.as_str())
    }

    /// The index of the state called `name`.
    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.states.iter().position(|s| s.name == name)
    }

    /// The index of the parameter called `name`.
    pub fn param_index(&self, name: &str) -> Option<usize> {
        self.parameters.iter().position(|p| p.name == name)
    }

    /// The index of the input called `name`.
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|u| u.name == name)
    }

    /// The index of the output called `name`.
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|o| o.name == name)
    }

    /// Whether the lists fit together (one equation name per state).
    pub fn check(&self) -> Result<(), InfoError> {
        if self.equations.len() != self.states.len() {
            return Err(InfoError::EquationCount {
                model: self.name.clone(),
                states: self.states.len(),
                equations: self.equations.len(),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builders_name_what_they_are_given_and_keep_the_rest() {
        let info = ModelInfo::new("m", 3)
            .with_state_names(&["x", "v"])
            .with_algebraic(&[2])
            .with_parameters(&[("k", 2.0)])
            .with_outputs(&["e"]);
        assert_eq!(info.state_name(0), "x");
        assert_eq!(info.state_name(2), "y[2]");
        assert_eq!(info.equation_name(1), "F[1]");
        assert_eq!(info.states[2].kind, StateKind::Algebraic);
        assert_eq!(info.param_index("k"), Some(0));
        assert_eq!(info.parameters[0].default, 2.0);
        assert_eq!(info.output_index("e"), Some(0));
        assert_eq!(info.state_index("w"), None);
        assert_eq!(
            (info.n_states(), info.n_params(), info.n_outputs()),
            (3, 1, 1)
        );
        assert!(info.check().is_ok());
    }

    #[test]
    fn a_missing_equation_name_is_reported() {
        let mut info = ModelInfo::new("m", 2);
        info.equations.pop();
        assert_eq!(
            info.check().unwrap_err().to_string(),
            "model `m` names 1 equations for 2 states"
        );
    }
}
