//! One 20 Hz tick of the simulated world (SPEC.md §3): 10 physics steps of the UR5
//! multibody with its motors and the kinematic brush, 10 skin samples of 117 ray casts
//! each, the touch-event detectors, and the sensor read-out (joint noise, the camera's
//! projection of the own and the fake hand with pixel noise). Also the parts on their own:
//! one physics step, one skin sample (117 ray casts).
//!
//! And the head camera's rendered view of a scene (`cargo bench --bench world -- render`).
//!
//! Active inference: the tick with the action off, on and clamped (`bench_action`).
//!
//! `cargo bench --bench world`; results in benches/README.md ("World tick", "Active
//! inference").

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rhi_sim::experimenter::ExperimenterConfig;
use rhi_sim::robot::{FOREARM_LINK, PhysicsOptions};
use rhi_sim::world::{World, WorldConfig, to_pose};
use rhi_view::render::{RenderOptions, Renderer};
use rhi_view::scene::{BoardConfig, Scene};

/// A world that is stroking from t = 0, warmed up by one second.
fn stroking_world() -> World {
    stroking_world_holding(true)
}

/// [`stroking_world`] with `physics.holding` on or off.
fn stroking_world_holding(holding: bool) -> World {
    let mut world = World::new(WorldConfig {
        experimenter: ExperimenterConfig {
            start_s: 0.0,
            ..Default::default()
        },
        physics: PhysicsOptions {
            holding,
            ..Default::default()
        },
        ..Default::default()
    })
    .unwrap();
    world.run(20).unwrap();
    world
}

fn bench_world(c: &mut Criterion) {
    let mut world = stroking_world();
    c.bench_function(
        "world tick (20 Hz: 10 physics steps, 10 × 117 ray casts, camera)",
        |b| b.iter(|| black_box(world.tick().unwrap())),
    );

    // The same tick stepping rapier every time (physics.holding off): the cost before it.
    let mut stepped = stroking_world_holding(false);
    c.bench_function("world tick, rapier stepped (no holding)", |b| {
        b.iter(|| black_box(stepped.tick().unwrap()))
    });

    // The same tick casting every ray (the skin's culling off): the cost before it.
    let mut every = stroking_world();
    every.skin_mut().set_ray_culling(false);
    c.bench_function("world tick, every ray cast (no culling)", |b| {
        b.iter(|| black_box(every.tick().unwrap()))
    });

    let mut idle = World::new(WorldConfig {
        experimenter: ExperimenterConfig {
            stroking: false,
            ..Default::default()
        },
        ..Default::default()
    })
    .unwrap();
    idle.run(20).unwrap();
    c.bench_function("world tick, no stroking", |b| {
        b.iter(|| black_box(idle.tick().unwrap()))
    });

    // The same at 100 Hz physics (5 steps of 10 ms per tick).
    let mut coarse = World::new(WorldConfig {
        experimenter: ExperimenterConfig {
            start_s: 0.0,
            ..Default::default()
        },
        physics: PhysicsOptions {
            dt_s: 0.01,
            ..Default::default()
        },
        ..Default::default()
    })
    .unwrap();
    coarse.run(20).unwrap();
    c.bench_function(
        "world tick, 100 Hz physics (5 steps, 5 × 117 ray casts)",
        |b| b.iter(|| black_box(coarse.tick().unwrap())),
    );

    // The skin on its own: one sample of 117 ray casts with the brush on the forearm.
    let world = stroking_world();
    let mut skin = world.skin().clone();
    let forearm = to_pose(&world.physics().link_pose(FOREARM_LINK).unwrap());
    c.bench_function("skin sample (117 ray casts)", |b| {
        b.iter(|| {
            skin.sample(&world.physics().world().query_pipeline(), &forearm, 0.005)
                .unwrap();
            black_box(skin.proximity()[0])
        })
    });

    let mut every_skin = skin.clone();
    every_skin.set_ray_culling(false);
    c.bench_function("skin sample, every ray cast (no culling)", |b| {
        b.iter(|| {
            every_skin
                .sample(&world.physics().world().query_pipeline(), &forearm, 0.005)
                .unwrap();
            black_box(every_skin.proximity()[0])
        })
    });

    // Physics on its own: one 5 ms step of the arm (and the resting brush), rapier
    // stepped, and held (the arm still: integration skipped).
    let mut stepped = stroking_world_holding(false);
    let physics = stepped.physics_mut();
    c.bench_function("physics step (5 ms)", |b| b.iter(|| physics.step()));
    let mut held = stroking_world();
    let physics = held.physics_mut();
    c.bench_function("physics step (5 ms), held", |b| b.iter(|| physics.step()));
}

/// The head camera's rendered view (rhi_view::render) of the default scene with the board,
/// the estimate overlay, the table and the skin: at the camera's 640×480 and at half size
/// (the video's frames), next to one world tick for scale.
fn bench_render(c: &mut Criterion) {
    let mut world = stroking_world();
    let view = rhi::sim::stream::FakeArmView::new(&world, &world.config().fake_arm).unwrap();
    let tick = world.tick().unwrap();
    let mut x = world.home_x();
    x[0] += 0.05;
    let scene = Scene::of_tick(
        &world,
        &tick,
        &view,
        Some(&x),
        true,
        &BoardConfig::default(),
    )
    .unwrap();
    let mut full = Renderer::new(world.camera(), RenderOptions::default()).unwrap();
    let mut half = Renderer::new(
        world.camera(),
        RenderOptions {
            scale: 0.5,
            ..Default::default()
        },
    )
    .unwrap();
    // A trial's frames in turn (what a log at 10 Hz renders): the brushes and the skin
    // change from frame to frame, the held arms, the board and the table do not.
    let mut frames = Vec::new();
    let mut moving = stroking_world();
    for k in 0..40 {
        let t = moving.tick().unwrap();
        if k % 2 == 1 {
            frames.push(
                Scene::of_tick(&moving, &t, &view, Some(&x), true, &BoardConfig::default())
                    .unwrap(),
            );
        }
    }
    let mut turn = Renderer::new(world.camera(), RenderOptions::default()).unwrap();
    // The same frames as the trial log draws them: 8 segments around a cylinder or sphere.
    let mut logged = Renderer::new(
        world.camera(),
        RenderOptions {
            segments: rhi::experiment::protocol::log::IMAGE_SEGMENTS,
            ..RenderOptions::default()
        },
    )
    .unwrap();
    let mut group = c.benchmark_group("render");
    group.bench_function("scene 640x480", |b| {
        b.iter(|| black_box(full.render(&scene)))
    });
    let mut k = 0;
    group.bench_function("a trial's frames in turn, 640x480", |b| {
        b.iter(|| {
            k = (k + 1) % frames.len();
            black_box(turn.render(&frames[k]))
        })
    });
    let mut k = 0;
    group.bench_function("a trial's frames in turn, 640x480, as logged", |b| {
        b.iter(|| {
            k = (k + 1) % frames.len();
            black_box(logged.render_rgb(&frames[k]))
        })
    });
    group.bench_function("scene 320x240", |b| {
        b.iter(|| black_box(half.render(&scene)))
    });
    group.bench_function("scene build (Scene::of_tick)", |b| {
        b.iter(|| {
            black_box(
                Scene::of_tick(
                    &world,
                    &tick,
                    &view,
                    Some(&x),
                    true,
                    &BoardConfig::default(),
                )
                .unwrap(),
            )
        })
    });
    group.bench_function("world tick", |b| {
        b.iter(|| black_box(world.tick().unwrap()))
    });
    group.finish();
}

/// Active inference in the world: the same stroking tick with the action off
/// (the arm held under position control: rapier's integration skipped), on (a velocity
/// command on the estimated joints, the arm moving: the holding cannot skip), and on and
/// clamped (the motors hold the arm, the requested torques read after every tick). The
/// command is the size the action reaches in a rubber-hand trial (≈ 0.005 rad/s), its sign
/// alternating every second so the arm stays near home. In one run, side by side.
fn bench_action(c: &mut Criterion) {
    let mut group = c.benchmark_group("world tick with the action");
    let mut off = stroking_world();
    group.bench_function("action off (held)", |b| {
        b.iter(|| black_box(off.tick().unwrap()))
    });
    let command = |world: &World, k: usize| {
        let arm = world.arm();
        let mut v = vec![0.0; arm.robot().dof()];
        let sign = if (k / 20).is_multiple_of(2) {
            1.0
        } else {
            -1.0
        };
        for &i in arm.estimated_indices() {
            v[i] = sign * 0.005;
        }
        v
    };
    let mut on = stroking_world();
    let mut k = 0;
    group.bench_function("action on (velocity command, arm moving)", |b| {
        b.iter(|| {
            let v = command(&on, k);
            on.physics_mut().set_velocity_command(&v).unwrap();
            k += 1;
            black_box(on.tick().unwrap())
        })
    });
    let mut clamped = stroking_world();
    clamped.physics_mut().set_clamped(true);
    let mut k = 0;
    group.bench_function("action on, clamped (torques read)", |b| {
        b.iter(|| {
            let v = command(&clamped, k);
            let physics = clamped.physics_mut();
            physics.set_velocity_command(&v).unwrap();
            black_box(physics.requested_torques().unwrap());
            k += 1;
            black_box(clamped.tick().unwrap())
        })
    });
    group.finish();
}

criterion_group! {
    name = benches;
    // No plots: criterion's plotters backend needs system fonts the CI machine lacks.
    config = Criterion::default().without_plots();
    targets = bench_world, bench_render, bench_action
}
criterion_main!(benches);
