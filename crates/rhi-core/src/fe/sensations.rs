//! What the estimator receives at each step (SPEC.md §1, table of symbols).

use crate::CoreError;
use crate::simd::all_finite;

/// The sensations of one estimator step.
///
/// Image locations are in normalised image units: pixel coordinates divided by the image
/// width (640), both coordinates (SPEC.md §1).
#[derive(Debug, PartialEq, Default)]
pub struct Sensations {
    /// Proprioception s_p: the noisy measured angles of the n estimated joints, rad.
    pub joints_rad: Vec<f64>,
    /// Visual location s_v of the own end-effector, normalised image units; `None` when it
    /// is not seen (the illusion hides the arm). Used only with
    /// [`EstimatorConfig::own_arm_vision`](super::EstimatorConfig::own_arm_vision).
    pub own_hand: Option<[f64; 2]>,
    /// Tactile activation s_t ∈ {0, 1}: 1 while any skin cell reads proximity > 0.7.
    pub touch: f64,
    /// Image location o_v of the other agent's end-effector touching the fake arm,
    /// normalised image units; `None` when no fake arm is seen.
    pub seen_touch: Option<[f64; 2]>,
    /// Synchrony δ: the latest visual touch onset minus the latest tactile onset, s; `None`
    /// before the first pair of onsets.
    pub synchrony_s: Option<f64>,
}

impl Clone for Sensations {
    fn clone(&self) -> Self {
        Self {
            joints_rad: self.joints_rad.clone(),
            ..*self
        }
    }

    /// Field by field, the joint angles into the existing buffer: a trial copies each
    /// tick's sensations into one reused value without allocating.
    fn clone_from(&mut self, source: &Self) {
        self.joints_rad.clone_from(&source.joints_rad);
        self.own_hand = source.own_hand;
        self.touch = source.touch;
        self.seen_touch = source.seen_touch;
        self.synchrony_s = source.synchrony_s;
    }
}

impl Sensations {
    /// Sensations with only proprioception: no touch, nothing seen.
    #[must_use]
    pub fn proprioceptive(joints_rad: &[f64]) -> Self {
        Self {
            joints_rad: joints_rad.to_vec(),
            ..Self::default()
        }
    }

    /// Checks the shape (n joint angles) and that every value present is finite.
    ///
    /// # Errors
    /// [`CoreError::ShapeMismatch`] naming `joints_rad`, or [`CoreError::NonFinite`] naming
    /// the field (`joints_rad`, `own_hand`, `touch`, `seen_touch`, `synchrony_s`).
    pub fn validate(&self, n_joints: usize) -> Result<(), CoreError> {
        if self.joints_rad.len() != n_joints {
            return Err(CoreError::ShapeMismatch {
                what: "joints_rad",
                expected: n_joints.to_string(),
                got: self.joints_rad.len().to_string(),
            });
        }
        finite("joints_rad", &self.joints_rad)?;
        if let Some(own_hand) = &self.own_hand {
            finite("own_hand", own_hand)?;
        }
        finite("touch", &[self.touch])?;
        if let Some(seen_touch) = &self.seen_touch {
            finite("seen_touch", seen_touch)?;
        }
        if let Some(delta) = self.synchrony_s {
            finite("synchrony_s", &[delta])?;
        }
        Ok(())
    }
}

/// [`CoreError::NonFinite`] for the first non-finite value of `values`.
pub(crate) fn finite(what: &'static str, values: &[f64]) -> Result<(), CoreError> {
    if all_finite(values) {
        return Ok(());
    }
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(CoreError::NonFinite {
            what,
            index,
            value: values[index],
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::Sensations;

    #[test]
    fn clone_from_copies_every_field_into_the_existing_buffer() {
        let source = Sensations {
            joints_rad: vec![0.1, -0.2, 0.3],
            own_hand: Some([0.4, 0.5]),
            touch: 1.0,
            seen_touch: Some([0.6, 0.7]),
            synchrony_s: Some(-0.02),
        };
        let mut target = Sensations::proprioceptive(&[9.0, 9.0, 9.0, 9.0]);
        let buffer = target.joints_rad.as_ptr();
        target.clone_from(&source);
        assert_eq!(target, source);
        assert_eq!(
            target.joints_rad.as_ptr(),
            buffer,
            "the buffer was reallocated"
        );
        assert_eq!(source.clone(), source);
        // And back to fewer fields set.
        let plain = Sensations::proprioceptive(&[1.0]);
        target.clone_from(&plain);
        assert_eq!(target, plain);
    }
}
