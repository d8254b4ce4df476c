//! Tests of the expression engine: unit identities, printing and property tests.

mod parse;
mod props;
mod tidy;
mod unit;
