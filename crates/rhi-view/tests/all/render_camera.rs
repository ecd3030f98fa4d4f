//! The rasteriser against the pinhole it shares with `Camera::project` and against
//! geometry: where a small sphere and the fake hand land, what the board hides, the
//! image size of a box of known size and depth (f·w/z), and near-plane clipping checked by
//! casting the ray of every pixel at the triangle.

use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use rhi_sim::camera::Camera;
use rhi_sim::fake_arm::{FakeArmConfig, Side};
use rhi_sim::robot::Shape;
use rhi_sim::stream::LiveWorld;
use rhi_sim::world::{World, WorldConfig};
use rhi_view::render::{Label, RenderOptions, Renderer};
use rhi_view::scene::{BoardConfig, Part, Primitive, Scene};

fn flat() -> RenderOptions {
    RenderOptions {
        shading: false,
        table: false,
        skin: false,
        ..Default::default()
    }
}

fn world_scene(hide: bool) -> (LiveWorld, Scene) {
    let mut world = LiveWorld::new(WorldConfig::default()).unwrap();
    let tick = world.tick().unwrap();
    let scene = Scene::of_tick(
        world.world(),
        &tick,
        world.view(),
        None,
        hide,
        &BoardConfig::default(),
    )
    .unwrap();
    (world, scene)
}

fn empty(scene: &Scene) -> Scene {
    Scene {
        real_arm: Vec::new(),
        fake_arm: None,
        estimated_arm: None,
        real_brush: Vec::new(),
        seen_brush: None,
        board: None,
        skin: Vec::new(),
        ..scene.clone()
    }
}

/// The centroid of the pixel centres labelled `label`, and how many there are.
fn centroid(frame: &rhi_view::render::Frame, label: Label) -> ([f64; 2], usize) {
    let (mut su, mut sv, mut n) = (0.0, 0.0, 0);
    for (x, y) in frame.pixels_of(label) {
        su += f64::from(x) + 0.5;
        sv += f64::from(y) + 0.5;
        n += 1;
    }
    ([su / n as f64, sv / n as f64], n)
}

#[test]
fn a_small_sphere_at_the_fake_hand_lands_on_its_projection() {
    let (world, scene) = world_scene(false);
    let camera = world.world().camera();
    let ee = *world.view().arm().end_effector();
    let mut s = empty(&scene);
    s.fake_arm = Some(vec![Primitive {
        name: "marker".to_owned(),
        pose: Isometry3::translation(ee.x, ee.y, ee.z),
        shape: Shape::Sphere { radius_m: 0.005 },
    }]);
    let frame = Renderer::new(camera, flat()).unwrap().render(&s);
    let (c, n) = centroid(&frame, Label::Part(Part::FakeArm));
    let p = camera.project(&ee).pixel_uv;
    // A 5 mm sphere ~1 m away is a disc of ~2.5 px radius: its centroid is the projected
    // centre to well within a pixel.
    assert!(n > 5, "{n} pixels");
    assert!((c[0] - p[0]).hypot(c[1] - p[1]) < 1.0, "{c:?} vs {p:?}");
}

#[test]
fn the_rendered_fake_hand_covers_its_projected_end_effector() {
    let (world, scene) = world_scene(true);
    let camera = world.world().camera();
    let p = camera.project(world.view().arm().end_effector()).pixel_uv;
    // Only the last link (the tool flange, whose face centre is the end-effector).
    let mut s = empty(&scene);
    let flange: Vec<Primitive> = scene
        .fake_arm
        .clone()
        .unwrap()
        .into_iter()
        .filter(|q| q.name == "wrist_3_link")
        .collect();
    assert_eq!(flange.len(), 1);
    s.fake_arm = Some(flange);
    let frame = Renderer::new(camera, flat()).unwrap().render(&s);
    let nearest = frame
        .pixels_of(Label::Part(Part::FakeArm))
        .map(|(x, y)| (f64::from(x) + 0.5 - p[0]).hypot(f64::from(y) + 0.5 - p[1]))
        .fold(f64::INFINITY, f64::min);
    assert!(
        nearest <= 2.0,
        "nearest flange pixel {nearest} px from {p:?}"
    );
    // In the whole scene, with the board up, the fake hand is what the camera sees there.
    let frame = Renderer::new(camera, flat()).unwrap().render(&scene);
    let label = frame.label_at(p[0] as u32, p[1] as u32);
    assert_eq!(label, Some(Label::Part(Part::FakeArm)));
}

#[test]
fn the_board_hides_the_real_hand_and_only_when_up() {
    for hide in [true, false] {
        let (world, scene) = world_scene(hide);
        let options = flat();
        let palette = options.palette.clone();
        let frame = Renderer::new(world.camera(), options)
            .unwrap()
            .render(&scene);
        let hand = world
            .camera()
            .project(&world.arm().end_effector(world.home_q()).unwrap())
            .pixel_uv;
        let (x, y) = (hand[0] as u32, hand[1] as u32);
        let (label, colour) = if hide {
            (Part::Board, palette.board)
        } else {
            (Part::RealArm, palette.real_arm)
        };
        assert_eq!(
            frame.label_at(x, y),
            Some(Label::Part(label)),
            "hide = {hide}"
        );
        assert_eq!(frame.pixel(x, y), Some(colour), "hide = {hide}");
        // The real forearm is hidden whole: none of its skin cells' pixels shows the arm.
        if hide {
            for cell in &scene.skin {
                let q = world
                    .camera()
                    .project(&Point3::from(cell.position_m))
                    .pixel_uv;
                assert_eq!(
                    frame.label_at(q[0] as u32, q[1] as u32),
                    Some(Label::Part(Part::Board))
                );
            }
        }
    }
}

/// Points of an arm the board must deal with: the skin's middle line on the forearm
/// (nine points), the end-effector and the three wrist links' origins.
fn arm_points(world: &World, arm: &rhi_sim::robot::Arm, q: &[f64]) -> Vec<Point3<f64>> {
    let forearm = arm.link_pose(rhi_sim::robot::FOREARM_LINK, q).unwrap();
    let patch = world.skin().patch();
    let mut points: Vec<Point3<f64>> = (1..10)
        .map(|k| {
            let u = patch.length_m * f64::from(k) / 10.0;
            forearm * Point3::from(patch.point_above(u, 0.0))
        })
        .collect();
    points.push(arm.end_effector(q).unwrap());
    for link in ["wrist_1_link", "wrist_2_link", "wrist_3_link"] {
        points.push(Point3::from(
            arm.link_pose(link, q).unwrap().translation.vector,
        ));
    }
    points
}

#[test]
fn each_side_s_board_hides_the_real_arm_and_nothing_of_the_fake_one() {
    for side in [Side::Medial, Side::Lateral] {
        for distance_cm in [15.0, 25.0] {
            let mut live = LiveWorld::new(WorldConfig {
                fake_arm: FakeArmConfig {
                    side,
                    distance_cm,
                    ..Default::default()
                },
                ..Default::default()
            })
            .unwrap();
            let tick = live.tick().unwrap();
            let (world, view) = (live.world(), live.view());
            let board = BoardConfig::for_side(side);
            let render = |hide: bool| {
                let scene = Scene::of_tick(world, &tick, view, None, hide, &board).unwrap();
                Renderer::new(world.camera(), flat())
                    .unwrap()
                    .render(&scene)
            };
            let (with, without) = (render(true), render(false));
            let at = |frame: &rhi_view::render::Frame, p: &Point3<f64>| {
                let q = world.camera().project(p).pixel_uv;
                frame.label_at(q[0] as u32, q[1] as u32)
            };
            let what = format!("{side:?} at {distance_cm} cm");
            for p in arm_points(world, world.arm(), world.home_q()) {
                assert_eq!(
                    at(&with, &p),
                    Some(Label::Part(Part::Board)),
                    "{what}: {p:?}"
                );
                // Without it, the real arm is seen there (or the brush hovering over it).
                let bare = at(&without, &p);
                assert!(
                    matches!(bare, Some(Label::Part(Part::RealArm | Part::RealBrush))),
                    "{what}: {p:?} shows {bare:?}"
                );
            }
            let fake = view.arm();
            let mut seen = 0;
            for p in arm_points(world, fake.arm(), fake.q()) {
                // The board changes nothing of what is seen of the fake arm.
                assert_eq!(at(&with, &p), at(&without, &p), "{what}: {p:?}");
                seen += usize::from(at(&with, &p) == Some(Label::Part(Part::FakeArm)));
            }
            // Most of it is the fake arm itself (the rest: its brush, or, on the lateral
            // side, the real arm in front of the fake hand).
            assert!(seen >= 9, "{what}: {seen} of 13 points show the fake arm");
        }
    }
}

#[test]
fn a_box_covers_the_area_the_pinhole_predicts() {
    let camera = Camera::new(WorldConfig::default().camera).unwrap();
    let (_, scene) = world_scene(false);
    let f = camera.focal_px()[0];
    for (scale, w, h, z) in [
        (1.0, 0.2, 0.1, 1.0),
        (1.0, 0.3, 0.3, 2.5),
        (0.5, 0.2, 0.1, 1.0),
    ] {
        let mut s = empty(&scene);
        // Facing the camera on its optical axis.
        let pose = camera.world_from_camera() * Translation3::new(0.0, 0.0, z);
        s.board = Some(Primitive {
            name: "box".to_owned(),
            pose,
            shape: Shape::Box {
                size_m: [w, h, 0.001],
            },
        });
        let options = RenderOptions { scale, ..flat() };
        let frame = Renderer::new(&camera, options).unwrap().render(&s);
        let (wp, hp) = (scale * f * w / z, scale * f * h / z);
        let n = frame.pixels_of(Label::Part(Part::Board)).count() as f64;
        // Pixel centres inside a wp × hp rectangle: within one pixel row and column.
        assert!((n - wp * hp).abs() <= wp + hp + 1.0, "{n} vs {}", wp * hp);
        let row = (0.5 * f64::from(frame.height)) as u32;
        let across = (0..frame.width)
            .filter(|&x| frame.label_at(x, row).is_some())
            .count() as f64;
        assert!((across - wp).abs() <= 1.0, "{across} vs {wp}");
    }
}

/// The camera-frame point where the ray through pixel centre (u, v) meets the plane of
/// triangle `t` (camera frame), and whether it lies inside the triangle.
fn ray_hit(
    renderer: &Renderer,
    camera: &Camera,
    t: &[Point3<f64>; 3],
    u: f64,
    v: f64,
) -> (Point3<f64>, bool) {
    let s = f64::from(renderer.width()) / f64::from(camera.image_width_px());
    let [fx, fy] = camera.focal_px();
    let [cx, cy] = camera.principal_point_px();
    let d = Vector3::new((u / s - cx) / fx, (v / s - cy) / fy, 1.0);
    let n = (t[1] - t[0]).cross(&(t[2] - t[0]));
    let k = n.dot(&t[0].coords) / n.dot(&d);
    let p = Point3::from(d * k);
    let inside = (0..3).all(|i| {
        let (a, b) = (t[i], t[(i + 1) % 3]);
        (b - a).cross(&(p - a)).dot(&n) >= -1e-9
    });
    (p, inside)
}

#[test]
fn near_plane_clipping_draws_only_what_is_in_front() {
    let camera = Camera::new(WorldConfig::default().camera).unwrap();
    let world_from_camera = *camera.world_from_camera();
    let cases: [[Point3<f64>; 3]; 3] = [
        // Wholly behind the camera.
        [
            Point3::new(-0.5, -0.5, -1.0),
            Point3::new(0.5, -0.5, -1.0),
            Point3::new(0.0, 0.5, -0.2),
        ],
        // One vertex behind, two in front.
        [
            Point3::new(-0.3, 0.1, 1.0),
            Point3::new(0.3, 0.2, 1.5),
            Point3::new(0.05, -0.4, -0.5),
        ],
        // Two behind, one in front.
        [
            Point3::new(-0.3, 0.1, -1.0),
            Point3::new(0.3, 0.2, -0.5),
            Point3::new(0.05, -0.1, 0.8),
        ],
    ];
    for (k, t) in cases.iter().enumerate() {
        let mut r = Renderer::new(
            &camera,
            RenderOptions {
                scale: 0.5,
                ..flat()
            },
        )
        .unwrap();
        r.clear();
        r.draw_triangle(&t.map(|p| world_from_camera * p), [255, 0, 0]);
        let frame = r.finish();
        let drawn: Vec<(u32, u32)> = frame.pixels_of(Label::Triangle).collect();
        if k == 0 {
            assert!(
                drawn.is_empty(),
                "a triangle behind the camera drew {} px",
                drawn.len()
            );
            continue;
        }
        assert!(!drawn.is_empty());
        // Every drawn pixel's ray meets the triangle in front of the near plane ...
        for &(x, y) in &drawn {
            let (p, inside) = ray_hit(&r, &camera, t, f64::from(x) + 0.5, f64::from(y) + 0.5);
            assert!(
                inside && p.z >= rhi_view::render::NEAR_M - 1e-9,
                "pixel ({x}, {y}) hits {p:?}"
            );
        }
        // ... and every pixel whose ray does is drawn (none missed, up to edge pixels).
        let mut expected = 0;
        for y in 0..frame.height {
            for x in 0..frame.width {
                let (p, inside) = ray_hit(&r, &camera, t, f64::from(x) + 0.5, f64::from(y) + 0.5);
                if inside && p.z >= rhi_view::render::NEAR_M {
                    expected += 1;
                }
            }
        }
        assert!(
            expected as f64 - drawn.len() as f64 <= 0.01 * expected as f64 + 2.0,
            "{} of {expected}",
            drawn.len()
        );
    }
}

#[test]
fn a_link_behind_the_camera_renders_without_panicking() {
    let (world, scene) = world_scene(false);
    let camera = world.camera();
    let mut s = scene.clone();
    // The forearm moved to straddle the camera's centre, half of it behind.
    let centre = camera.world_from_camera() * Point3::new(0.0, 0.0, 0.0);
    for p in s.real_arm.iter_mut() {
        p.pose.translation = Translation3::from(centre.coords);
    }
    let frame = Renderer::new(camera, RenderOptions::default())
        .unwrap()
        .render(&s);
    assert_eq!(frame.rgb.len(), 3 * 640 * 480);
}

#[test]
fn bad_options_are_typed_errors() {
    let camera = Camera::new(WorldConfig::default().camera).unwrap();
    for (options, key) in [
        (
            RenderOptions {
                scale: 0.0,
                ..Default::default()
            },
            "render.scale",
        ),
        (
            RenderOptions {
                scale: f64::NAN,
                ..Default::default()
            },
            "render.scale",
        ),
        (
            RenderOptions {
                scale: 100.0,
                ..Default::default()
            },
            "render.scale",
        ),
        (
            RenderOptions {
                estimate_alpha: 1.5,
                ..Default::default()
            },
            "render.estimate_alpha",
        ),
        (
            RenderOptions {
                segments: 2,
                ..Default::default()
            },
            "render.segments",
        ),
    ] {
        let e = Renderer::new(&camera, options).unwrap_err();
        assert!(e.to_string().contains(key), "{e}");
    }
}

#[test]
fn the_estimate_is_a_translucent_overlay() {
    let (world, mut scene) = world_scene(true);
    let x = world.home_x();
    scene.estimated_arm = Some(
        rhi_view::scene::arm_primitives(world.arm(), &world.arm().q_from_x(&x).unwrap()).unwrap(),
    );
    let options = RenderOptions {
        estimate_alpha: 0.5,
        ..flat()
    };
    let palette = options.palette.clone();
    let frame = Renderer::new(world.camera(), options)
        .unwrap()
        .render(&scene);
    let hand = world
        .camera()
        .project(&world.arm().end_effector(world.home_q()).unwrap())
        .pixel_uv;
    let (x, y) = (hand[0] as u32, hand[1] as u32);
    // Under the overlay the board is still the opaque object; the colour is the mean.
    assert!(frame.overlay_at(x, y));
    assert_eq!(frame.label_at(x, y), Some(Label::Part(Part::Board)));
    let mean: [u8; 3] = std::array::from_fn(|i| {
        ((f64::from(palette.board[i]) + f64::from(palette.estimated_arm[i])) / 2.0).round() as u8
    });
    assert_eq!(frame.pixel(x, y), Some(mean));
}

/// One renderer over a run of frames (the leading primitives the frames share drawn once
/// and kept) gives every frame bit for bit as a renderer used once for it: a stroking
/// world's ticks (the brushes and the skin change, the arms hold) with the board up, then
/// down (the kept layer no longer fits), the real arm moved, the first scene again, and
/// scenes with no board or nothing at all, triangles drawn by hand between frames (with
/// and without a clear); with the default options (shading, table, skin) and flat ones;
/// every fourth frame its pixels alone ([`Renderer::render_rgb`]).
#[test]
fn a_renderer_kept_over_frames_draws_each_as_from_scratch() {
    let mut world = LiveWorld::new(WorldConfig::default()).unwrap();
    let mut scenes = Vec::new();
    for k in 0..40 {
        let tick = world.tick().unwrap();
        if k % 4 != 3 {
            continue;
        }
        let x: Vec<f64> = world
            .world()
            .home_x()
            .iter()
            .map(|v| v + 0.01 * k as f64)
            .collect();
        scenes.push(
            Scene::of_tick(
                world.world(),
                &tick,
                world.view(),
                Some(&x),
                k < 20,
                &BoardConfig::default(),
            )
            .unwrap(),
        );
    }
    let mut moved = scenes[3].clone();
    for p in &mut moved.real_arm {
        p.pose = Isometry3::translation(0.0, 0.02, 0.0) * p.pose;
    }
    scenes.push(moved);
    scenes.push(scenes[0].clone());
    scenes.push(empty(&scenes[1]));
    scenes.push(Scene {
        board: None,
        ..scenes[2].clone()
    });
    scenes.push(scenes[2].clone());
    let camera = world.world().camera().clone();
    for options in [RenderOptions::default(), flat()] {
        let mut kept = Renderer::new(&camera, options.clone()).unwrap();
        for (i, scene) in scenes.iter().enumerate() {
            let fresh = rhi_view::render::render(&camera, scene, options.clone()).unwrap();
            // Drawing by hand between frames (with and without a clear) changes nothing of
            // the next frame.
            let by_hand = [
                Point3::new(0.3, -0.2, 0.05),
                Point3::new(0.6, 0.1, 0.05),
                Point3::new(0.4, 0.3, 0.05),
            ];
            match i % 3 {
                1 => kept.draw_triangle(&by_hand, [250, 0, 0]),
                2 => {
                    kept.clear();
                    kept.draw_triangle(&by_hand, [0, 250, 0]);
                }
                _ => {}
            }
            // Every fourth frame only its pixels, as the log draws them: the same bytes,
            // and the renderer kept as it is by a whole frame.
            if i % 4 == 3 {
                let rgb = kept.render_rgb(scene);
                assert!(
                    rgb == fresh.rgb,
                    "frame {i}'s pixels differ from the frame drawn from scratch"
                );
                continue;
            }
            let frame = kept.render(scene);
            assert!(
                frame == fresh,
                "frame {i} differs from the one drawn from scratch"
            );
        }
    }
}
