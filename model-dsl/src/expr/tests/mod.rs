//! Tests of the expression engine: unit identities, printing and property tests.

mod parse;
mod props;
mod soundness;
mod tidy;
mod unit;
