//! rhi-sim's integration tests (the robot, its skin and camera, the experimenter, the
//! world's streams), in one binary: the dependencies are linked once instead of once per
//! file. Each file is a module, so a test's name starts with its file's: `cargo test -p
//! rhi-sim --test all camera_projection::` runs one file's tests.

mod camera_projection;
mod experimenter_onsets;
mod learn_gv;
mod perception_detectors;
mod perception_schedule;
mod robot_kinematics;
mod robot_physics;
mod robot_urdf;
mod skin_culling;
mod skin_proximity;
mod stream_stops;
mod velocity_control;
mod world_stream;
