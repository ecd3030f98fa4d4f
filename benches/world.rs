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
//! The held tick's floor (`skin_floor`): the skin's work of one held tick written by hand
//! for its sizes, 10 samples of 117 rays cast against the brush capsule in the forearm's
//! frame, checked against the world's readings before it is timed.
//! `cargo bench -p rhi --bench world -- --paired [SECONDS]` times the held tick and the
//! floor in alternating batches ([`held_against_floor`]) and prints their ratio.
//!
//! `cargo bench --bench world`; results in benches/README.md ("World tick", "Active
//! inference", "The held tick against its skin-only floor").

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group};
use rhi_sim::experimenter::ExperimenterConfig;
use rhi_sim::robot::{FOREARM_LINK, PhysicsOptions};
use rhi_sim::world::{World, WorldConfig, to_pose};
use rhi_view::render::{RenderOptions, Renderer};
use rhi_view::scene::{BoardConfig, Scene};

#[path = "support/paired.rs"]
mod paired;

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

/// The floor of a held tick: what its skin must compute, written by hand for this case.
///
/// Each of a tick's 10 samples casts all 117 cells' rays (link frame, f64) against the brush
/// capsule placed at that sample's centre, maps the distances to proximities and advances
/// the first-order filter, as `rhi_sim::skin` defines them. Nothing else of the tick: no
/// rapier world, no culling, no brush path (the centres are recorded from the world
/// beforehand), no forward kinematics, camera or detectors. The arm is held, so the
/// forearm's frame is fixed and the rays never move in it.
mod skin_floor {
    pub const CELLS: usize = 117;
    pub const SAMPLES: usize = 10;

    pub struct Floor {
        /// Per cell: position, then unit normal, link frame.
        pub rays: [[f64; 6]; CELLS],
        pub brush: Brush,
        pub decay_m: f64,
        /// The filter's 1 − exp(−Δt/τ) for the sample interval.
        pub alpha: f64,
        pub threshold: f64,
        pub filtered: [f64; CELLS],
    }

    /// The brush capsule's unit axis (the forearm's), its half segment and its radius, and
    /// the rays' range, m.
    pub struct Brush {
        pub axis: [f64; 3],
        pub half_m: f64,
        pub radius_m: f64,
        pub range_m: f64,
    }

    fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }

    impl Brush {
        /// Distance along the ray from `o` (unit direction `d`) to the capsule of segment
        /// `a + s·axis`, s ∈ [0, 2·half], within the range; 0 from inside it.
        fn cast(&self, o: [f64; 3], d: [f64; 3], a: [f64; 3]) -> Option<f64> {
            let (r, len) = (self.radius_m, 2.0 * self.half_m);
            let oa = [o[0] - a[0], o[1] - a[1], o[2] - a[2]];
            let along = dot(oa, self.axis);
            let s = along.clamp(0.0, len);
            let q = [
                oa[0] - s * self.axis[0],
                oa[1] - s * self.axis[1],
                oa[2] - s * self.axis[2],
            ];
            if dot(q, q) <= r * r {
                return Some(0.0);
            }
            // The infinite cylinder around the segment, then the end spheres.
            let da = dot(d, self.axis);
            let k = 1.0 - da * da;
            let b = dot(d, oa) - da * along;
            let c = dot(oa, oa) - along * along - r * r;
            let h = b * b - k * c;
            let mut best = None;
            if h >= 0.0 && k > 0.0 {
                let t = (-b - h.sqrt()) / k;
                let y = along + t * da;
                if t >= 0.0 && (0.0..=len).contains(&y) {
                    best = Some(t);
                }
            }
            if best.is_none() {
                for end in [0.0, len] {
                    let oc = [
                        oa[0] - end * self.axis[0],
                        oa[1] - end * self.axis[1],
                        oa[2] - end * self.axis[2],
                    ];
                    let b = dot(d, oc);
                    let h = b * b - (dot(oc, oc) - r * r);
                    if h >= 0.0 {
                        let t = -b - h.sqrt();
                        if t >= 0.0 && best.is_none_or(|u| t < u) {
                            best = Some(t);
                        }
                    }
                }
            }
            best.filter(|&t| t <= self.range_m)
        }
    }

    impl Floor {
        /// One held tick: a sample at each of the `SAMPLES` brush centres (link frame).
        /// Returns whether a cell was active at the last sample.
        pub fn tick(&mut self, centres: &[[f64; 3]; SAMPLES]) -> bool {
            for c in centres {
                let (h, axis) = (self.brush.half_m, self.brush.axis);
                let a = [c[0] - h * axis[0], c[1] - h * axis[1], c[2] - h * axis[2]];
                for (ray, p) in self.rays.iter().zip(self.filtered.iter_mut()) {
                    let o = [ray[0], ray[1], ray[2]];
                    let d = [ray[3], ray[4], ray[5]];
                    let raw = self
                        .brush
                        .cast(o, d, a)
                        .map_or(0.0, |t| (-t / self.decay_m).exp());
                    *p += self.alpha * (raw - *p);
                }
            }
            self.filtered.iter().any(|&p| p > self.threshold)
        }
    }
}

/// A held stroking world and the floor of its ticks: the floor's brush centres recorded
/// from the world's experimenter over `ticks` ticks from the world's present, and the floor
/// checked against the world's filtered proximities over those ticks.
fn floor_pair(
    ticks: usize,
) -> (
    World,
    skin_floor::Floor,
    Vec<[[f64; 3]; skin_floor::SAMPLES]>,
) {
    use skin_floor::{Brush, CELLS, Floor, SAMPLES};
    let world = stroking_world();
    let skin = world.skin();
    let config = skin.config();
    assert_eq!(
        skin.cells().len(),
        CELLS,
        "the floor is written for 117 cells"
    );
    assert_eq!(
        world.substeps(),
        SAMPLES,
        "the floor is written for 10 samples a tick"
    );
    let stroke = &world.config().experimenter.stroke;
    let dt = world.config().physics.dt_s;
    let mut floor = Floor {
        rays: std::array::from_fn(|i| {
            let c = &skin.cells()[i];
            [
                c.position_m[0],
                c.position_m[1],
                c.position_m[2],
                c.normal[0],
                c.normal[1],
                c.normal[2],
            ]
        }),
        brush: Brush {
            axis: skin.patch().axis,
            half_m: stroke.brush_half_length_m,
            radius_m: stroke.brush_radius_m,
            range_m: config.range_m,
        },
        decay_m: config.decay_length_m,
        alpha: 1.0 - (-dt / config.time_constant_s).exp(),
        threshold: config.threshold,
        filtered: std::array::from_fn(|i| skin.proximity()[i]),
    };
    let mut experimenter = world.experimenter().clone();
    let step0 = (world.time_s() / dt).round() as u64;
    let centres: Vec<[[f64; 3]; SAMPLES]> = (0..ticks as u64)
        .map(|k| {
            std::array::from_fn(|j| {
                let t = (step0 + k * SAMPLES as u64 + j as u64 + 1) as f64 * dt;
                experimenter.real_centre_in_link(t)
            })
        })
        .collect();
    // The floor's readings against the world's over the recorded ticks: rapier casts in
    // f32, the floor in f64, so they agree to the f32 rounding, not bit for bit.
    let mut check = world.clone();
    let (mut worst, mut touched) = (0.0_f64, 0);
    for c in &centres {
        let tick = check.tick().unwrap();
        floor.tick(c);
        touched += usize::from(tick.sensations.touch == 1.0);
        for (a, b) in tick.truth.proximity.iter().zip(&floor.filtered) {
            worst = worst.max((a - b).abs());
        }
    }
    assert!(
        touched > ticks / 10,
        "the brush touched in only {touched} of {ticks} ticks: the floor would be untested"
    );
    assert!(
        worst < 1e-4,
        "the floor's proximities differ from the world's by up to {worst:e}"
    );
    println!(
        "skin floor: {ticks} ticks checked, {touched} touching, proximities within {worst:.1e} of the world's"
    );
    (world, floor, centres)
}

/// The held tick beside its skin-only floor.
fn bench_floor(c: &mut Criterion) {
    let (mut world, mut floor, centres) = floor_pair(200);
    let mut group = c.benchmark_group("held tick against its floor");
    group.bench_function("world tick, held (20 Hz, stroking)", |b| {
        b.iter(|| black_box(world.tick().unwrap()))
    });
    let mut k = 0;
    group.bench_function("skin floor (10 samples x 117 rays, by hand)", |b| {
        b.iter(|| {
            k = (k + 1) % centres.len();
            black_box(floor.tick(&centres[k]))
        })
    });
    group.finish();
}

/// Ticks per batch of [`held_against_floor`].
const PAIRED_BATCH: usize = 200;

/// The held tick and the floor in alternating batches of [`PAIRED_BATCH`] ticks
/// ([`paired::alternate`]) for about `seconds`. Prints the median time per tick of each,
/// and the median and quartiles of the rounds' ratios.
fn held_against_floor(seconds: f64) {
    let (mut world, mut floor, centres) = floor_pair(PAIRED_BATCH);
    let world_batch = || {
        let start = Instant::now();
        for _ in 0..PAIRED_BATCH {
            black_box(world.tick().unwrap());
        }
        start.elapsed().as_secs_f64() / PAIRED_BATCH as f64
    };
    let floor_batch = || {
        let start = Instant::now();
        for c in &centres {
            black_box(floor.tick(black_box(c)));
        }
        start.elapsed().as_secs_f64() / PAIRED_BATCH as f64
    };
    let r = paired::alternate(seconds, world_batch, floor_batch);
    println!(
        "held tick: {} rounds of {PAIRED_BATCH} ticks each; median per tick: world {:.2} µs, \
         floor {:.2} µs; world/floor per round: median {:.3}, quartiles {:.3}-{:.3}",
        r.rounds,
        1e6 * r.a_median,
        1e6 * r.b_median,
        r.ratio_median,
        r.ratio_quartiles[0],
        r.ratio_quartiles[1],
    );
}

criterion_group! {
    name = benches;
    // No plots: criterion's plotters backend needs system fonts the CI machine lacks.
    config = Criterion::default().without_plots();
    targets = bench_world, bench_floor, bench_render, bench_action
}

/// criterion's benches, or with `--paired [SECONDS]` (default 10) the held tick against
/// its floor in alternating batches ([`held_against_floor`]).
fn main() {
    if let Some(seconds) = paired::seconds_requested(10.0) {
        held_against_floor(seconds);
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
