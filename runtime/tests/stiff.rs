//! Van der Pol (ε = 1e-6), HIRES and Chemical Akzo Nobel from the Bari Test Set, at three
//! tolerances, against the published final values and SUNDIALS IDA's work counts.

mod common;

use common::check;
use test_support::{chemakzo, hires, vdpol};

#[test]
fn van_der_pol() {
    check(&vdpol());
}

#[test]
fn hires_problem() {
    check(&hires());
}

#[test]
fn chemical_akzo_nobel() {
    check(&chemakzo());
}
