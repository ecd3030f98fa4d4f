//! The forward-model interface the estimator consumes.

use crate::CoreError;

/// A differentiable forward model s = g(x) from a body configuration to a sensation
/// (g_v in the paper: joint angles → image location of the end-effector).
///
/// Implementations must not allocate in [`ForwardModel::value_and_jacobian`]: it runs in the
/// estimator's inner loop, once per step.
pub trait ForwardModel: Send + Sync {
    /// Dimension D of the input x (the number of estimated joints).
    fn input_dim(&self) -> usize;
    /// Dimension O of the output g(x).
    fn output_dim(&self) -> usize;
    /// Writes g(x) into `value` (length O).
    fn value(&self, x: &[f64], value: &mut [f64]) -> Result<(), CoreError>;
    /// Writes g(x) into `value` (length O) and the Jacobian ∂g/∂x into `jacobian`,
    /// row-major O×D: `jacobian[o * D + d]` = ∂g_o/∂x_d.
    fn value_and_jacobian(
        &self,
        x: &[f64],
        value: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), CoreError>;
}

/// A model shared by many estimators (the trials of a study, each with its own state):
/// cloning the estimator clones the pointer, not the model.
impl<T: ForwardModel + ?Sized> ForwardModel for std::sync::Arc<T> {
    fn input_dim(&self) -> usize {
        (**self).input_dim()
    }
    fn output_dim(&self) -> usize {
        (**self).output_dim()
    }
    fn value(&self, x: &[f64], value: &mut [f64]) -> Result<(), CoreError> {
        (**self).value(x, value)
    }
    fn value_and_jacobian(
        &self,
        x: &[f64],
        value: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), CoreError> {
        (**self).value_and_jacobian(x, value, jacobian)
    }
}
