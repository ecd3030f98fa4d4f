//! The skin's ray culling (a ray whose segment misses every candidate collider's widened
//! box is not cast) against casting every ray: the same raw and filtered proximities, bit
//! for bit, for a ball brush at many positions around and inside the forearm's range
//! (grazing ones included) with a second obstacle in the scene, and over a stroking world
//! trial; and the culling really skips the rays (none when nothing is near).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;
use rhi_sim::experimenter::ExperimenterConfig;
use rhi_sim::skin::{ARM_COLLISION_GROUP, CylinderPatch, Skin, SkinConfig};
use rhi_sim::world::{World, WorldConfig};

const RADIUS: f64 = 0.06;
const LENGTH: f64 = 0.39;

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|f| f.to_bits()).collect()
}

#[test]
fn culled_samples_equal_casting_every_ray_around_the_forearm() {
    let patch = CylinderPatch {
        origin_m: [0.0, -LENGTH / 2.0, 0.0],
        axis: [0.0, 1.0, 0.0],
        facing: [0.0, 0.0, 1.0],
        radius_m: RADIUS,
        length_m: LENGTH,
    };
    let mut world = PhysicsWorld {
        gravity: Vector::ZERO,
        ..Default::default()
    };
    let arm = InteractionGroups::new(ARM_COLLISION_GROUP, Group::ALL, InteractionTestMode::And);
    world.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cylinder((LENGTH / 2.0) as f32, RADIUS as f32).collision_groups(arm),
    );
    // A fixed obstacle beside the forearm, partly within the skin's range.
    world.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.12, 0.2)),
        ColliderBuilder::cuboid(0.03, 0.03, 0.03),
    );
    let (brush, _) = world.insert(
        RigidBodyBuilder::kinematic_position_based(),
        ColliderBuilder::ball(0.03),
    );
    let mut culled = Skin::new(SkinConfig::default(), patch).unwrap();
    let mut every = culled.clone();
    every.set_ray_culling(false);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (mut hits, mut skipped, mut none_cast) = (0, 0, 0);
    let pose = Pose::IDENTITY;
    for i in 0..600 {
        // Over the skin's side of the forearm out to beyond the range (0.06 + 0.10 m),
        // along it and past its ends; one position in four anywhere around it.
        let p = if i % 4 == 0 {
            [
                0.4 * (rng.random::<f64>() - 0.5),
                0.6 * (rng.random::<f64>() - 0.5),
                0.4 * (rng.random::<f64>() - 0.5),
            ]
        } else {
            [
                0.16 * (rng.random::<f64>() - 0.5),
                0.5 * (rng.random::<f64>() - 0.5),
                0.05 + 0.15 * rng.random::<f64>(),
            ]
        };
        world.bodies[brush].set_position(
            Pose::from_translation(Vector::new(p[0] as f32, p[1] as f32, p[2] as f32)),
            true,
        );
        world.step();
        let dt = if i % 2 == 0 { 0.005 } else { 0.05 };
        let query = world.query_pipeline();
        culled.sample(&query, &pose, dt).unwrap();
        every.sample(&query, &pose, dt).unwrap();
        assert_eq!(
            bits(culled.raw_proximity()),
            bits(every.raw_proximity()),
            "raw at {p:?}"
        );
        assert_eq!(
            bits(culled.proximity()),
            bits(every.proximity()),
            "filtered at {p:?}"
        );
        assert_eq!(every.rays_cast(), 117);
        hits += every.raw_proximity().iter().filter(|&&r| r > 0.0).count();
        skipped += 117 - culled.rays_cast();
        none_cast += usize::from(culled.rays_cast() == 0);
    }
    assert!(
        hits > 300,
        "too few rays hit anything ({hits}): the test would be vacuous"
    );
    assert!(
        skipped > 117 * 300,
        "the culling skipped only {skipped} rays"
    );
    assert!(none_cast > 50, "no sample skipped every ray ({none_cast})");
}

#[test]
fn a_stroking_trial_reads_the_same_with_and_without_culling() {
    let config = WorldConfig {
        experimenter: ExperimenterConfig {
            start_s: 0.5,
            ..Default::default()
        },
        ..Default::default()
    };
    let mut culled = World::new(config.clone()).unwrap();
    let mut every = World::new(config).unwrap();
    every.skin_mut().set_ray_culling(false);
    let (mut touched, mut cast_culled, mut cast_every) = (0, 0, 0);
    for _ in 0..80 {
        let (a, b) = (culled.tick().unwrap(), every.tick().unwrap());
        assert_eq!(
            bits(&a.truth.proximity),
            bits(&b.truth.proximity),
            "t = {}",
            a.time_s
        );
        assert_eq!(a, b);
        touched += usize::from(a.sensations.touch == 1.0);
        cast_culled += culled.skin().rays_cast();
        cast_every += every.skin().rays_cast();
    }
    assert!(touched > 5, "the brush never touched ({touched} ticks)");
    assert_eq!(cast_every, 117 * 80);
    assert!(
        cast_culled < cast_every / 2,
        "the culling cast {cast_culled} of {cast_every} rays"
    );
}
