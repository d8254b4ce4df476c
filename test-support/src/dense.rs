//! A test convenience for hand-written models that write their iteration matrix densely.
//!
//! The runtime's contract has no dense trait: a model states its Jacobian's `Pattern` once and
//! writes values in that pattern's order ([`runtime::Jacobian`]). A small hand-written test
//! model is easier to read with G written as a matrix, and for a dense pattern the two agree:
//! its values are G in column-major order. [`dense_jacobian!`](crate::dense_jacobian) spells
//! out that `Jacobian` implementation.

/// The paths the exported macro names, so that a user of the macro needs neither `runtime` nor
/// `faer` in scope.
#[doc(hidden)]
pub mod __private {
    pub use faer::MatMut;
    pub use runtime::{DaeModel, Jacobian, Pattern};
}

/// Implements [`runtime::Jacobian`] with every entry in the pattern (`Pattern::dense`) for a
/// hand-written test model whose inherent method
/// `dense_jacobian(&self, t, y, yp, c_j, jac: faer::MatMut<'_, f64>)` writes
/// G = ∂F/∂y + c_j ∂F/∂y′ into an n × n matrix, every entry, zeros included.
///
/// This is a test convenience, not part of the runtime's contract (which has no dense trait):
/// the values of a dense pattern are G in column-major order, so the matrix is a view of the
/// solver's value slice, and nothing is copied or allocated.
///
/// ```
/// use runtime::{DaeModel, ModelInfo};
///
/// /// y′ = −y.
/// struct Decay;
///
/// impl DaeModel for Decay {
///     fn info(&self) -> &ModelInfo {
///         static INFO: std::sync::LazyLock<ModelInfo> =
///             std::sync::LazyLock::new(|| ModelInfo::new("decay", 1));
///         &INFO
///     }
///     fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
///         out[0] = yp[0] + y[0];
///     }
///     fn jacobian(&self) -> Option<&dyn runtime::Jacobian> {
///         Some(self)
///     }
/// }
///
/// impl Decay {
///     fn dense_jacobian(&self, _t: f64, _y: &[f64], _yp: &[f64], c_j: f64, mut jac: faer::MatMut<'_, f64>) {
///         jac[(0, 0)] = 1.0 + c_j;
///     }
/// }
///
/// test_support::dense_jacobian!(Decay);
///
/// let mut values = [0.0];
/// runtime::Jacobian::values(&Decay, 0.0, &[1.0], &[0.0], 10.0, &mut values);
/// assert_eq!(values, [11.0]);
/// ```
#[macro_export]
macro_rules! dense_jacobian {
    ($model:ty) => {
        impl $crate::__private::Jacobian for $model {
            fn pattern(&self) -> $crate::__private::Pattern {
                $crate::__private::Pattern::dense(
                    $crate::__private::DaeModel::info(self).n_states(),
                )
            }
            fn values(&self, t: f64, y: &[f64], yp: &[f64], c_j: f64, values: &mut [f64]) {
                let n = $crate::__private::DaeModel::info(self).n_states();
                let jac = $crate::__private::MatMut::from_column_major_slice_mut(values, n, n);
                self.dense_jacobian(t, y, yp, c_j, jac);
            }
        }
    };
}
