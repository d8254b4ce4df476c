//! The derivation: a resolved model becomes a first-order implicit system.
//!
//! `lower` turns resolved expressions into pool expressions and expands fields in assumed
//! modes; `lagrange` runs the derivation's phases and applies the Lagrange–Maxwell
//! equations; `layout` lays out the states; `audit` adds the energy audit; `events` lowers
//! the `when` events;
//! `checks` verifies the physical consistency of the result; `print` shows the equations
//! grouped the way papers write them. The output type is [`System`]. This module does no IO
//! and knows nothing of the concrete syntax.

mod audit;
mod checks;
mod events;
mod inputs;
mod lagrange;
mod layout;
mod lower;
mod print;
mod switches;
mod system;
mod text;

pub use checks::MAX_MODAL_BLOCK;
pub use lagrange::{DeriveOptions, derive};
pub use print::{Tidied, WIDTH, equations_latex, equations_text, expr_text, latex_name};
pub use system::{
    Checks, EquationKind, StateRole, Switch, SwitchReset, SysEquation, SysEvent, SysInput,
    SysOutput, SysParam, SysState, System, SystemBug,
};
pub use text::{expr_from_text, expr_from_text_with, lower_ast};
