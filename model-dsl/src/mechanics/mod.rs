//! The derivation: a resolved model becomes a first-order implicit system.
//!
//! `lower` turns resolved expressions into pool expressions and expands fields in assumed
//! modes; `lagrange` applies the Lagrange–Maxwell equations and lays out the states;
//! `checks` verifies the physical consistency of the result; `print` shows the equations
//! grouped the way papers write them. The output type is [`System`]. This module does no IO
//! and knows nothing of the concrete syntax.

mod checks;
mod lagrange;
mod lower;
mod print;
mod switches;
mod system;
mod text;

pub use checks::MAX_MODAL_BLOCK;
pub use lagrange::{DeriveOptions, derive};
pub use print::{Tidied, WIDTH, equations_latex, equations_text, expr_text, latex_name};
pub use system::{
    Checks, EquationKind, StateRole, Switch, SwitchReset, SysEquation, SysEvent, SysOutput,
    SysParam, SysState, System, SystemBug,
};
pub use text::{expr_from_text, expr_from_text_with, lower_ast};
