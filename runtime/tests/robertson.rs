//! Robertson's problem as an ODE and as an index-1 DAE, on [0, 1e5] and on the Test Set's
//! [0, 1e11], at three tolerances, against references and SUNDIALS IDA's work counts.

mod common;

use common::{check, robertson};

#[test]
fn robertson_ode_to_1e5() {
    check(&robertson(false, false));
}

#[test]
fn robertson_dae_to_1e5() {
    check(&robertson(true, false));
}

#[test]
fn robertson_ode_to_1e11() {
    check(&robertson(false, true));
}

#[test]
fn robertson_dae_to_1e11() {
    check(&robertson(true, true));
}
