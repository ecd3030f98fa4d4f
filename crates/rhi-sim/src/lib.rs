//! rhi-sim: the simulated world of rhi (SPEC.md §3, §4), and nothing else: what is
//! rendered, logged or written to disk of it is `rhi-view`'s.
//!
//! - [`robot`]: the UR5 from URDF ([`robot::urdf`] is the only module touching urdf-rs),
//!   its kinematics and its rapier multibody.
//! - [`camera`]: the pinhole head camera.
//! - [`skin`]: the 117 proximity cells on the forearm.
//! - [`experimenter`]: the brushes stroking the real and the fake arm.
//! - [`perception`]: the touch-onset detectors, the synchrony δ and a stream's touch log.
//! - [`fake_arm`]: the visual-only fake arm, translated on the table.
//! - [`world`]: the world that steps physics and samples sensations at 20 Hz.
//! - [`stream`]: a world simulated once over a trial and viewed through any fake arm.
//! - [`learn`]: learning the visual forward model g_v from simulated data.
//! - [`cancel`]: the stop flag long loops poll (Ctrl-C, `KeyboardInterrupt`).

pub mod camera;
pub mod cancel;
pub mod error;
pub mod experimenter;
pub mod fake_arm;
pub mod learn;
pub mod perception;
pub mod robot;
pub mod skin;
pub mod stream;
pub mod world;

pub use error::SimError;
