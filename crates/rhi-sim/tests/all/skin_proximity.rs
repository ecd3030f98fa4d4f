//! The skin against geometry computed by hand: a brush at a known distance above a cell,
//! the arm's own collider ignored, and the filter's step response against the analytic
//! first-order response 1 − exp(−t/τ).

use rapier3d::prelude::*;
use rhi_sim::skin::{
    ARM_COLLISION_GROUP, BRUSH_COLLISION_GROUP, CylinderPatch, Skin, SkinConfig,
    proximity_from_distance,
};

const RADIUS: f64 = 0.06;
const LENGTH: f64 = 0.39;
const BRUSH_R: f64 = 0.01;

/// A fixed forearm (cylinder along y, centred at the origin) and a kinematic ball brush.
struct Scene {
    world: PhysicsWorld,
    brush: RigidBodyHandle,
}

fn patch() -> CylinderPatch {
    CylinderPatch {
        origin_m: [0.0, -LENGTH / 2.0, 0.0],
        axis: [0.0, 1.0, 0.0],
        facing: [0.0, 0.0, 1.0],
        radius_m: RADIUS,
        length_m: LENGTH,
    }
}

fn scene(brush_at: [f64; 3]) -> Scene {
    let mut world = PhysicsWorld {
        gravity: Vector::ZERO,
        ..Default::default()
    };
    let arm_groups =
        InteractionGroups::new(ARM_COLLISION_GROUP, Group::ALL, InteractionTestMode::And);
    world.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cylinder((LENGTH / 2.0) as f32, RADIUS as f32)
            .collision_groups(arm_groups),
    );
    let brush_groups = InteractionGroups::new(
        BRUSH_COLLISION_GROUP,
        Group::ALL.difference(ARM_COLLISION_GROUP),
        InteractionTestMode::And,
    );
    let (brush, _) = world.insert(
        RigidBodyBuilder::kinematic_position_based().translation(Vector::new(
            brush_at[0] as f32,
            brush_at[1] as f32,
            brush_at[2] as f32,
        )),
        ColliderBuilder::ball(BRUSH_R as f32).collision_groups(brush_groups),
    );
    world.step();
    Scene { world, brush }
}

impl Scene {
    fn move_brush(&mut self, to: [f64; 3]) {
        self.world.bodies[self.brush].set_next_kinematic_translation(Vector::new(
            to[0] as f32,
            to[1] as f32,
            to[2] as f32,
        ));
        self.world.step();
    }

    fn sample(&self, skin: &mut Skin, dt: f64) {
        skin.sample(&self.world.query_pipeline(), &Pose::IDENTITY, dt)
            .unwrap();
    }
}

/// Index of the middle cell (middle ring, middle of the arc: it faces +z at y = 0).
fn middle_cell(skin: &Skin) -> usize {
    let c = skin.config();
    (c.rings / 2) * c.cells_per_ring + c.cells_per_ring / 2
}

#[test]
fn layout_has_117_cells_on_the_surface_with_outward_normals() {
    let skin = Skin::new(SkinConfig::default(), patch()).unwrap();
    assert_eq!(skin.cells().len(), 117);
    for cell in skin.cells() {
        let [x, y, z] = cell.position_m;
        assert!(((x * x + z * z).sqrt() - RADIUS).abs() < 1e-12);
        assert!(y.abs() <= LENGTH / 2.0 - 0.04 + 1e-12);
        let n = cell.normal;
        assert!((n[0] * n[0] + n[1] * n[1] + n[2] * n[2] - 1.0).abs() < 1e-12);
        // Outward: the normal is the radial direction; the upper half faces +z.
        assert!(
            (n[0] - x / RADIUS).abs() < 1e-12
                && n[1].abs() < 1e-12
                && (n[2] - z / RADIUS).abs() < 1e-12
        );
        assert!(n[2] >= -1e-12);
    }
    let m = skin.cells()[middle_cell(&skin)];
    assert!(m.position_m[1].abs() < 1e-12 && (m.normal[2] - 1.0).abs() < 1e-12);
}

#[test]
fn reads_distance_through_exp_map_and_ignores_the_arm() {
    let config = SkinConfig::default();
    let mut skin = Skin::new(config.clone(), patch()).unwrap();
    let m = middle_cell(&skin);
    // Ball bottom at height h above the middle cell: the ray from the cell meets it at h.
    for h in [0.002, 0.005, 0.01, 0.03] {
        let s = scene([0.0, 0.0, RADIUS + h + BRUSH_R]);
        skin.reset();
        s.sample(&mut skin, 1.0);
        let expected = (-h / config.decay_length_m).exp();
        let got = skin.raw_proximity()[m];
        assert!(
            (got - expected).abs() < 1e-4,
            "h = {h}: raw {got} vs exp(-h/d0) = {expected}"
        );
        assert_eq!(proximity_from_distance(Some(h), &config), expected);
    }
}

#[test]
fn touching_brush_reads_above_0_9_and_distant_brush_below_0_05() {
    let mut skin = Skin::new(SkinConfig::default(), patch()).unwrap();
    let m = middle_cell(&skin);
    let dt = 1.0 / 240.0;

    // Touching (0.5 mm gap, a brush resting on the skin), held for 10 τ.
    let mut s = scene([0.0, 0.0, RADIUS + 0.0005 + BRUSH_R]);
    for _ in 0..48 {
        s.sample(&mut skin, dt);
    }
    assert!(
        skin.proximity()[m] > 0.9,
        "touch reads {}",
        skin.proximity()[m]
    );
    assert!(skin.is_active() && skin.touch() == 1.0);

    // 20 cm away along the cell's normal: every cell below 0.05, no activation.
    s.move_brush([0.0, 0.0, RADIUS + 0.20 + BRUSH_R]);
    for _ in 0..96 {
        s.sample(&mut skin, dt);
    }
    let max = skin.proximity().iter().cloned().fold(0.0, f64::max);
    assert!(max < 0.05, "20 cm away reads {max}");
    assert!(!skin.is_active() && skin.touch() == 0.0);
    // Without the arm excluded the cells would see the arm's own cylinder at distance 0.
    assert!(skin.raw_proximity().iter().all(|&p| p < 1e-6));
}

#[test]
fn filter_step_response_is_first_order() {
    let config = SkinConfig::default();
    let tau = config.time_constant_s;
    let mut skin = Skin::new(config, patch()).unwrap();
    let m = middle_cell(&skin);
    let mut s = scene([0.0, 0.0, 1.0]);
    s.sample(&mut skin, 0.01);
    assert_eq!(skin.proximity()[m], 0.0);

    // Step: the brush lands at h = 2 mm at t = 0 and stays; irregular sample intervals.
    let h = 0.002;
    s.move_brush([0.0, 0.0, RADIUS + h + BRUSH_R]);
    let dts = [0.001, 0.004, 0.0025, 0.01, 0.0041, 0.02, 0.003, 0.05];
    let mut t = 0.0;
    let mut final_raw = 0.0;
    for dt in dts {
        s.sample(&mut skin, dt);
        t += dt;
        final_raw = skin.raw_proximity()[m];
        let analytic = final_raw * (1.0 - (-t / tau).exp());
        assert!(
            (skin.proximity()[m] - analytic).abs() < 1e-12,
            "t = {t}: {} vs {analytic}",
            skin.proximity()[m]
        );
    }
    assert!((final_raw - (-0.2f64).exp()).abs() < 1e-4);
    // Release: decays as exp(−t/τ) from where it was.
    let start = skin.proximity()[m];
    s.move_brush([0.0, 0.0, 1.0]);
    s.sample(&mut skin, 0.03);
    assert!((skin.proximity()[m] - start * (-0.03 / tau).exp()).abs() < 1e-12);
}

#[test]
fn rejects_bad_config() {
    for bad in [
        SkinConfig {
            rings: 1,
            ..Default::default()
        },
        SkinConfig {
            time_constant_s: 0.0,
            ..Default::default()
        },
        SkinConfig {
            threshold: 1.0,
            ..Default::default()
        },
        SkinConfig {
            end_margin_m: 0.2,
            ..Default::default()
        },
    ] {
        assert!(matches!(
            Skin::new(bad, patch()),
            Err(rhi_sim::SimError::Config { .. })
        ));
    }
    let mut p = patch();
    p.facing = [0.0, 1.0, 0.0]; // parallel to the axis
    assert!(Skin::new(SkinConfig::default(), p).is_err());
}

#[test]
fn activation_threshold_is_the_papers_0_7_at_its_distance() {
    // The paper: a cell is active when its filtered proximity exceeds 0.7. With the
    // exp(−d/d0) map that is the distance d* = d0·ln(1/0.7); a brush held 5 % nearer than
    // d* must activate the skin, one held 5 % farther must not.
    let config = SkinConfig::default();
    assert_eq!(config.threshold, 0.7, "the paper's activation threshold");
    let d_star = config.decay_length_m * (1.0f64 / 0.7).ln();
    let dt = 1.0 / 240.0;
    for (factor, active) in [(0.95, true), (1.05, false)] {
        let h = factor * d_star;
        let mut skin = Skin::new(config.clone(), patch()).unwrap();
        let m = middle_cell(&skin);
        let s = scene([0.0, 0.0, RADIUS + h + BRUSH_R]);
        // 20 τ: the filter has reached the raw reading to within exp(−20).
        for _ in 0..96 {
            s.sample(&mut skin, dt);
        }
        let expected = (-h / config.decay_length_m).exp();
        let got = skin.proximity()[m];
        assert!(
            (got - expected).abs() < 1e-3,
            "brush {factor}·d*: proximity {got}, exp(−h/d0) = {expected}"
        );
        assert_eq!(
            skin.is_active(),
            active,
            "brush at {factor}·d* ({h} m, proximity {got}): active must be {active}"
        );
        assert_eq!(skin.touch(), if active { 1.0 } else { 0.0 });
    }
}
