//! The snapshot check of the Test Set problems (`test_support`), shared by `robertson.rs` and
//! `stiff.rs`. It stays here, not in `test-support`, because insta is a dev-dependency of the
//! runtime and the snapshots (`common/snapshots`) belong to its tests.

use test_support::{Problem, config_for, run, table};

/// Runs a problem at rtol 1e-4, 1e-6, 1e-8, asserts the accuracy and snapshots the table.
///
/// The accuracy criterion is the issue's: error ≤ 10 rtol in the Test Set's mixed measure, with
/// the default configuration (its `tolerance_fraction` 0.5 is what makes van der Pol and HIRES
/// pass; SUNDIALS IDA misses the bound there, see `tolerance_fraction.rs`).
pub(crate) fn check(problem: &Problem) {
    let mut rows = Vec::new();
    for rtol in [1e-4, 1e-6, 1e-8] {
        let (stats, error) = run(problem, &config_for(problem, rtol));
        assert!(
            error <= 10.0 * rtol,
            "{} at rtol {rtol:e}: error {error:e} > 10 rtol\n{stats}",
            problem.name
        );
        rows.push((rtol, stats, error));
    }
    insta::assert_snapshot!(problem.name, table(problem, &rows));
}
