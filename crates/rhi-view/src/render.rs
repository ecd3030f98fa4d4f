//! A software rasteriser of the head camera's view of a [`Scene`] (SPEC.md §3, "Rendered
//! head camera").
//!
//! Every primitive is triangulated (cylinders, capsules, boxes, spheres), its triangles are
//! moved to the camera frame, **clipped against the near plane** z = [`NEAR_M`] (a triangle
//! wholly behind it is dropped, one crossing it is cut to the part in front), projected
//! with the pinhole of [`Camera::project`] (`u = fx·x/z + cx`, `v = fy·y/z + cy`, the image
//! scaled by [`RenderOptions::scale`]) and rasterised at the pixel centres
//! (`(i + ½, j + ½)`, [`rhi_sim::camera`]'s convention) with a z-buffer on 1/z, which is
//! affine in screen space, so depth is perspective-correct. Shading is flat Lambert with
//! a fixed light in the camera frame (two-sided: a cut-open cylinder shows its inside).
//!
//! The opaque scene (table, board, real and fake arms, brushes, skin cells) is drawn
//! first; the arm at the estimated belief is then drawn into a layer of its own (with its
//! own z-buffer) and alpha-blended over the whole picture, so it stays visible as an
//! overlay even where the board hides the real arm.
//!
//! Written here rather than taken from a crate: the released software renderers (euc
//! 0.5) take clip-space `f32` positions from a projection matrix and leave near-plane
//! clipping and the pixel-centre convention to the caller, which is most of what this
//! module does; the rest is the ~100 lines of edge-function rasterisation below.

use nalgebra::{Isometry3, Point3, Vector3};
use rhi_core::faer::traits::pulp::{Simd, WithSimd};
use rhi_core::simd::arch;

use crate::ViewError;
use crate::scene::{Part, Primitive, Scene};
use rhi_sim::camera::Camera;
use rhi_sim::robot::Shape;

/// The near clipping plane, m in front of the optical centre: nothing nearer is drawn.
pub const NEAR_M: f64 = 0.01;
/// Largest image side the renderer accepts, px.
pub const MAX_SIDE_PX: u32 = 8192;

/// What a pixel shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Label {
    /// An object of the scene.
    Part(Part),
    /// The table top (z = 0).
    Table,
    /// A skin cell.
    Skin,
    /// A triangle drawn directly with [`Renderer::draw_triangle`].
    Triangle,
}

impl Label {
    fn code(self) -> u8 {
        match self {
            Label::Part(Part::Board) => 1,
            Label::Part(Part::RealArm) => 2,
            Label::Part(Part::FakeArm) => 3,
            Label::Part(Part::EstimatedArm) => 4,
            Label::Part(Part::RealBrush) => 5,
            Label::Part(Part::SeenBrush) => 6,
            Label::Table => 7,
            Label::Skin => 8,
            Label::Triangle => 9,
        }
    }

    fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            1 => Label::Part(Part::Board),
            2 => Label::Part(Part::RealArm),
            3 => Label::Part(Part::FakeArm),
            4 => Label::Part(Part::EstimatedArm),
            5 => Label::Part(Part::RealBrush),
            6 => Label::Part(Part::SeenBrush),
            7 => Label::Table,
            8 => Label::Skin,
            9 => Label::Triangle,
            _ => return None,
        })
    }
}

/// The colours of the picture, RGB8.
#[derive(Debug, Clone, PartialEq)]
pub struct Palette {
    /// Behind everything. Default light grey-blue.
    pub background: [u8; 3],
    /// The table top. Default pale wood.
    pub table: [u8; 3],
    /// The board hiding the real arm. Default dark wood.
    pub board: [u8; 3],
    /// The real arm. Default steel blue.
    pub real_arm: [u8; 3],
    /// The fake arm. Default orange.
    pub fake_arm: [u8; 3],
    /// The arm at the estimated belief (blended with [`RenderOptions::estimate_alpha`]).
    /// Default green.
    pub estimated_arm: [u8; 3],
    /// The brushes' handles. Default brown.
    pub brush_handle: [u8; 3],
    /// The brushes' bristles. Default off-white.
    pub brush_bristles: [u8; 3],
    /// A skin cell at proximity 0. Default dark blue.
    pub skin_idle: [u8; 3],
    /// A skin cell at proximity 1 (linear in between). Default red.
    pub skin_active: [u8; 3],
}

impl Default for Palette {
    fn default() -> Self {
        Self {
            background: [232, 238, 244],
            table: [214, 200, 176],
            board: [112, 84, 58],
            real_arm: [84, 120, 180],
            fake_arm: [238, 150, 64],
            estimated_arm: [40, 200, 90],
            brush_handle: [140, 90, 40],
            brush_bristles: [245, 240, 225],
            skin_idle: [40, 60, 140],
            skin_active: [230, 40, 40],
        }
    }
}

/// How to render. Every field says its default.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    /// Image size relative to the camera's (intrinsics scaled alike). Default 1.
    pub scale: f64,
    /// Draw the table top, the plane z = 0 (a 3 × 3 m square around the arm). Default true.
    pub table: bool,
    /// Draw the skin cells as small spheres coloured by proximity. Default true.
    pub skin: bool,
    /// Opacity of the estimated arm over the picture, ∈ [0, 1]. Default 0.5.
    pub estimate_alpha: f64,
    /// Flat Lambert shading; `false` paints every pixel its object's exact palette colour
    /// (colour-coded pictures). Default true.
    pub shading: bool,
    /// Segments around a cylinder, capsule or sphere (≥ 3). Default 20.
    pub segments: usize,
    /// The colours. Default [`Palette::default`].
    pub palette: Palette,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            scale: 1.0,
            table: true,
            skin: true,
            estimate_alpha: 0.5,
            shading: true,
            segments: 20,
            palette: Palette::default(),
        }
    }
}

/// A rendered picture: RGB8 rows top to bottom, and what every pixel shows.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// `width · height · 3` bytes, row-major from the top-left pixel, R G B.
    pub rgb: Vec<u8>,
    /// The opaque object at each pixel (0 = background), see [`Frame::label_at`].
    labels: Vec<u8>,
    /// Whether the estimated arm's overlay covers each pixel.
    overlay: Vec<bool>,
}

impl Frame {
    /// The colour of pixel (x, y), `None` outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        self.index(x, y).map(|i| {
            let k = 3 * i;
            [self.rgb[k], self.rgb[k + 1], self.rgb[k + 2]]
        })
    }

    /// The opaque object seen at pixel (x, y) (under any overlay), `None` for the
    /// background or outside the image.
    pub fn label_at(&self, x: u32, y: u32) -> Option<Label> {
        self.index(x, y)
            .and_then(|i| Label::from_code(self.labels[i]))
    }

    /// Whether the estimated arm's overlay covers pixel (x, y).
    pub fn overlay_at(&self, x: u32, y: u32) -> bool {
        self.index(x, y).is_some_and(|i| self.overlay[i])
    }

    /// The pixels (x, y) whose opaque object is `label`.
    pub fn pixels_of(&self, label: Label) -> impl Iterator<Item = (u32, u32)> + '_ {
        let code = label.code();
        let w = self.width as usize;
        self.labels
            .iter()
            .enumerate()
            .filter(move |&(_, &c)| c == code)
            .map(move |(i, _)| ((i % w) as u32, (i / w) as u32))
    }

    fn index(&self, x: u32, y: u32) -> Option<usize> {
        (x < self.width && y < self.height).then(|| y as usize * self.width as usize + x as usize)
    }
}

/// One colour, depth and label buffer.
#[derive(Debug, Clone)]
struct Layer {
    rgb: Vec<[u8; 3]>,
    /// 1/z of the nearest surface so far (0 = nothing).
    inv_depth: Vec<f32>,
    labels: Vec<u8>,
    /// The rows and columns (inclusive) that a triangle may have written since the last
    /// clear; `None`: none.
    dirty: Option<Rect>,
}

/// Pixel rows `y0..=y1` and columns `x0..=x1`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rect {
    x0: usize,
    x1: usize,
    y0: usize,
    y1: usize,
}

impl Rect {
    fn union(self, other: Rect) -> Rect {
        Rect {
            x0: self.x0.min(other.x0),
            x1: self.x1.max(other.x1),
            y0: self.y0.min(other.y0),
            y1: self.y1.max(other.y1),
        }
    }
}

impl Layer {
    fn new(n: usize) -> Self {
        Self {
            rgb: vec![[0; 3]; n],
            inv_depth: vec![0.0; n],
            labels: vec![0; n],
            dirty: None,
        }
    }

    fn clear(&mut self, rgb: [u8; 3]) {
        self.rgb.fill(rgb);
        self.inv_depth.fill(0.0);
        self.labels.fill(0);
        self.dirty = None;
    }

    /// [`Layer::clear`] of the rows and columns written since the last clear (the rest is
    /// clear already), `width` pixels a row.
    fn clear_written(&mut self, rgb: [u8; 3], width: usize) {
        if let Some(r) = self.dirty.take() {
            for y in r.y0..=r.y1 {
                let row = y * width;
                self.rgb[row + r.x0..=row + r.x1].fill(rgb);
                self.inv_depth[row + r.x0..=row + r.x1].fill(0.0);
                self.labels[row + r.x0..=row + r.x1].fill(0);
            }
        }
    }

    /// The rows and columns `r` of this layer become `other`'s (of the same size, `width`
    /// pixels a row).
    fn restore(&mut self, other: &Layer, r: Rect, width: usize) {
        for y in r.y0..=r.y1 {
            let span = y * width + r.x0..=y * width + r.x1;
            self.rgb[span.clone()].copy_from_slice(&other.rgb[span.clone()]);
            self.inv_depth[span.clone()].copy_from_slice(&other.inv_depth[span.clone()]);
            self.labels[span.clone()].copy_from_slice(&other.labels[span]);
        }
    }

    /// This layer becomes `other` (of the same size), without allocating.
    fn copy_from(&mut self, other: &Layer) {
        self.rgb.copy_from_slice(&other.rgb);
        self.inv_depth.copy_from_slice(&other.inv_depth);
        self.labels.copy_from_slice(&other.labels);
        self.dirty = other.dirty;
    }
}

/// A unit mesh as its distinct vertices and its triangles' indices into them, so that a
/// primitive moves each vertex once, not once per triangle that has it.
#[derive(Debug, Clone, Default)]
struct Mesh {
    vertices: Vec<Point3<f64>>,
    triangles: Vec<[usize; 3]>,
}

impl Mesh {
    /// The mesh of `triangles`: vertices equal bit for bit are one vertex, so each
    /// triangle's corners are the same numbers as in `triangles`.
    fn indexed(triangles: &[[Point3<f64>; 3]]) -> Self {
        let mut vertices: Vec<Point3<f64>> = Vec::new();
        let mut index = std::collections::HashMap::new();
        let mut at = |p: &Point3<f64>| {
            let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
            *index.entry(key).or_insert_with(|| {
                vertices.push(*p);
                vertices.len() - 1
            })
        };
        let triangles = triangles
            .iter()
            .map(|t| t.each_ref().map(&mut at))
            .collect();
        Self {
            vertices,
            triangles,
        }
    }
}

/// Unit meshes (local coordinates) reused for every primitive.
#[derive(Debug, Clone, Default)]
struct Meshes {
    /// Cylinder of radius 1, z ∈ [−½, ½], with caps.
    cylinder: Mesh,
    /// Sphere of radius 1.
    sphere: Mesh,
    /// Cube of side 1 centred on the origin.
    cube: Mesh,
    /// A coarse sphere of radius 1 (the skin cells' dots).
    dot: Mesh,
}

/// The unit meshes as triangles, each triangle its three corners.
struct Soup {
    cylinder: Vec<[Point3<f64>; 3]>,
    sphere: Vec<[Point3<f64>; 3]>,
    cube: Vec<[Point3<f64>; 3]>,
}

impl Meshes {
    fn new(segments: usize) -> Self {
        let soup = Self::sized(segments);
        Self {
            cylinder: Mesh::indexed(&soup.cylinder),
            sphere: Mesh::indexed(&soup.sphere),
            cube: Mesh::indexed(&soup.cube),
            dot: Mesh::indexed(&Self::sized(6).sphere),
        }
    }

    fn sized(segments: usize) -> Soup {
        let n = segments.max(3);
        let ring = |k: usize| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            (a.cos(), a.sin())
        };
        let mut cylinder = Vec::with_capacity(4 * n);
        for k in 0..n {
            let (c0, s0) = ring(k);
            let (c1, s1) = ring(k + 1);
            let b0 = Point3::new(c0, s0, -0.5);
            let b1 = Point3::new(c1, s1, -0.5);
            let t0 = Point3::new(c0, s0, 0.5);
            let t1 = Point3::new(c1, s1, 0.5);
            cylinder.push([b0, b1, t1]);
            cylinder.push([b0, t1, t0]);
            cylinder.push([Point3::new(0.0, 0.0, 0.5), t0, t1]);
            cylinder.push([Point3::new(0.0, 0.0, -0.5), b1, b0]);
        }
        let stacks = n.div_ceil(2).max(2);
        let point = |i: usize, k: usize| {
            let polar = std::f64::consts::PI * i as f64 / stacks as f64;
            let (c, s) = ring(k);
            Point3::new(polar.sin() * c, polar.sin() * s, polar.cos())
        };
        let mut sphere = Vec::with_capacity(2 * n * stacks);
        for i in 0..stacks {
            for k in 0..n {
                let (a, b, c, d) = (
                    point(i, k),
                    point(i, k + 1),
                    point(i + 1, k + 1),
                    point(i + 1, k),
                );
                if i > 0 {
                    sphere.push([a, b, c]);
                }
                if i + 1 < stacks {
                    sphere.push([a, c, d]);
                }
            }
        }
        let corner = |x: u8, y: u8, z: u8| {
            Point3::new(f64::from(x) - 0.5, f64::from(y) - 0.5, f64::from(z) - 0.5)
        };
        let quads = [
            [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)],
            [(0, 0, 1), (0, 1, 1), (1, 1, 1), (1, 0, 1)],
            [(0, 0, 0), (0, 0, 1), (1, 0, 1), (1, 0, 0)],
            [(0, 1, 0), (1, 1, 0), (1, 1, 1), (0, 1, 1)],
            [(0, 0, 0), (0, 1, 0), (0, 1, 1), (0, 0, 1)],
            [(1, 0, 0), (1, 0, 1), (1, 1, 1), (1, 1, 0)],
        ];
        let mut cube = Vec::with_capacity(12);
        for q in quads {
            let p = q.map(|(x, y, z)| corner(x, y, z));
            cube.push([p[0], p[1], p[2]]);
            cube.push([p[0], p[2], p[3]]);
        }
        // Every unit mesh is convex around the origin: wind each triangle so that its
        // normal points away from it (outward), which back-face culling relies on.
        let outward = |mut v: Vec<[Point3<f64>; 3]>| {
            for t in &mut v {
                let n = (t[1] - t[0]).cross(&(t[2] - t[0]));
                let centroid = (t[0].coords + t[1].coords + t[2].coords) / 3.0;
                if n.dot(&centroid) < 0.0 {
                    t.swap(1, 2);
                }
            }
            v
        };
        Soup {
            cylinder: outward(cylinder),
            sphere: outward(sphere),
            cube: outward(cube),
        }
    }
}

/// Renders scenes through one camera into reused buffers.
#[derive(Debug, Clone)]
pub struct Renderer {
    options: RenderOptions,
    width: u32,
    height: u32,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    camera_from_world: Isometry3<f64>,
    light: Vector3<f64>,
    opaque: Layer,
    overlay: Layer,
    meshes: Meshes,
    /// A primitive's mesh vertices in the camera frame (reused).
    placed: Vec<Point3<f64>>,
    /// The opaque layer after the leading opaque primitives the last two frames shared
    /// (the table, the board, a held arm, the fake arm: [`Renderer::render`]).
    prefix: Option<Prefix>,
    /// The opaque draws of the last frame, in order.
    previous: Vec<OpaqueDraw>,
    /// Whether the opaque layer is the prefix's layer but within its written rectangle
    /// (false once [`Renderer::clear`] filled it).
    opaque_over_prefix: bool,
    /// The overlay's blend of a channel, base·256 + top → round((1 − α)·base + α·top).
    blend: Box<[u8; BLEND_ENTRIES]>,
    /// Per pixel row, the first and the last column the overlay may have written since it
    /// was cleared (first > last: none), within its rectangle: the blend visits only these.
    overlay_rows: Vec<(usize, usize)>,
}

/// A row of [`Renderer::overlay_rows`] that the overlay has not written.
const NO_COLUMNS: (usize, usize) = (usize::MAX, 0);

/// One opaque primitive as drawn: the primitive, its colour and its label.
#[derive(Debug, Clone, PartialEq)]
struct OpaqueDraw {
    primitive: Primitive,
    rgb: [u8; 3],
    label: Label,
}

/// The opaque layer after `draws`, drawn from a cleared layer.
#[derive(Debug, Clone)]
struct Prefix {
    draws: Vec<OpaqueDraw>,
    layer: Layer,
}

impl Renderer {
    /// A renderer of `camera`'s view (its intrinsics, pose and image size, all scaled by
    /// `options.scale`).
    ///
    /// # Errors
    /// [`ViewError::Config`] naming `render.scale` (not finite and > 0, or an image side
    /// of 0 or above [`MAX_SIDE_PX`]), `render.estimate_alpha` (outside [0, 1]) or
    /// `render.segments` (< 3).
    pub fn new(camera: &Camera, options: RenderOptions) -> Result<Self, ViewError> {
        let bad = |key: &str, value: String, reason: &str| ViewError::Config {
            key: key.to_owned(),
            value,
            reason: reason.to_owned(),
        };
        let s = options.scale;
        let side = |n: u32| (f64::from(n) * s).round();
        let (w, h) = (
            side(camera.image_width_px()),
            side(camera.image_height_px()),
        );
        let max = f64::from(MAX_SIDE_PX);
        if !(s.is_finite() && s > 0.0 && (1.0..=max).contains(&w) && (1.0..=max).contains(&h)) {
            return Err(bad(
                "render.scale",
                s.to_string(),
                &format!("must be finite and > 0, giving an image of 1 to {MAX_SIDE_PX} px a side"),
            ));
        }
        if !(0.0..=1.0).contains(&options.estimate_alpha) {
            return Err(bad(
                "render.estimate_alpha",
                options.estimate_alpha.to_string(),
                "must be in [0, 1]",
            ));
        }
        if options.segments < 3 {
            return Err(bad(
                "render.segments",
                options.segments.to_string(),
                "must be ≥ 3",
            ));
        }
        let (width, height) = (w as u32, h as u32);
        // The pixel scale of the image: both axes by the same factor as its size.
        let (sx, sy) = (
            f64::from(width) / f64::from(camera.image_width_px()),
            f64::from(height) / f64::from(camera.image_height_px()),
        );
        let [fx, fy] = camera.focal_px();
        let [cx, cy] = camera.principal_point_px();
        let n = width as usize * height as usize;
        let options_alpha = options.estimate_alpha;
        Ok(Self {
            meshes: Meshes::new(options.segments),
            placed: Vec::new(),
            options,
            width,
            height,
            fx: fx * sx,
            fy: fy * sy,
            cx: cx * sx,
            cy: cy * sy,
            camera_from_world: *camera.camera_from_world(),
            // From above the camera's left shoulder, in the camera frame (y down).
            light: Vector3::new(-0.4, -0.7, -0.6).normalize(),
            opaque: Layer::new(n),
            overlay: Layer::new(n),
            prefix: None,
            previous: Vec::new(),
            opaque_over_prefix: false,
            blend: blend_table(options_alpha),
            overlay_rows: vec![NO_COLUMNS; height as usize],
        })
    }

    /// Image width, px.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height, px.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The options.
    pub fn options(&self) -> &RenderOptions {
        &self.options
    }

    /// The scaled pinhole projection of a world point, px (the renderer's image).
    pub fn project(&self, p_world: &Point3<f64>) -> [f64; 2] {
        let p = self.camera_from_world * p_world;
        [self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy]
    }

    /// Clears both layers to the background.
    pub fn clear(&mut self) {
        let bg = self.options.palette.background;
        self.opaque.clear(bg);
        self.opaque_over_prefix = false;
        self.overlay.clear([0; 3]);
        self.overlay_rows.fill(NO_COLUMNS);
    }

    /// Renders `scene`: the table, the opaque objects, the skin, then the estimated arm
    /// as an overlay.
    ///
    /// The leading opaque primitives that the last two frames shared (the table, the
    /// board and, while they do not move, the arms) are drawn once: the opaque layer after
    /// them is kept, and a later frame that starts with the same primitives (equal poses,
    /// shapes, colours) starts from that layer and draws only the rest. The same
    /// operations on the same buffer in the same order: the frame is the one drawn from
    /// scratch, bit for bit.
    pub fn render(&mut self, scene: &Scene) -> Frame {
        self.draw_scene(scene);
        self.finish()
    }

    /// The picture of `scene` as [`Renderer::render`] draws it, only its RGB8 bytes
    /// ([`Frame::rgb`], the same bytes): what an image message needs, without the frame's
    /// per-pixel labels and overlay mask.
    pub fn render_rgb(&mut self, scene: &Scene) -> Vec<u8> {
        self.draw_scene(scene);
        self.compose(None)
    }

    /// Draws `scene` into the layers: the opaque primitives (from the kept prefix where
    /// it applies), then the estimated arm into the overlay.
    fn draw_scene(&mut self, scene: &Scene) {
        let draws = self.opaque_draws(scene);
        let cached = self.prefix.as_ref().is_some_and(|p| {
            p.draws.len() <= draws.len() && p.draws.iter().zip(&draws).all(|(a, b)| a == b)
        });
        let start = match (&self.prefix, cached) {
            (Some(prefix), true) => {
                // The layer is the prefix's but where the last frame drew after it.
                match (self.opaque_over_prefix, self.opaque.dirty) {
                    (true, Some(r)) => self.opaque.restore(&prefix.layer, r, self.width as usize),
                    (true, None) => {}
                    (false, _) => self.opaque.copy_from(&prefix.layer),
                }
                self.opaque.dirty = None;
                self.opaque_over_prefix = true;
                prefix.draws.len()
            }
            _ => {
                self.opaque.clear(self.options.palette.background);
                let shared = self
                    .previous
                    .iter()
                    .zip(&draws)
                    .take_while(|(a, b)| a == b)
                    .count();
                for d in &draws[..shared] {
                    self.draw_primitive(&d.primitive, d.rgb, d.label, false);
                }
                self.prefix = (shared > 0).then(|| Prefix {
                    draws: draws[..shared].to_vec(),
                    layer: self.opaque.clone(),
                });
                self.opaque.dirty = None;
                self.opaque_over_prefix = self.prefix.is_some();
                shared
            }
        };
        for d in &draws[start..] {
            self.draw_primitive(&d.primitive, d.rgb, d.label, false);
        }
        self.overlay.clear_written([0; 3], self.width as usize);
        self.overlay_rows.fill(NO_COLUMNS);
        let colour = self.options.palette.estimated_arm;
        for (part, primitive) in scene.primitives() {
            if part == Part::EstimatedArm {
                self.draw_primitive(primitive, colour, Label::Part(part), true);
            }
        }
        self.previous = draws;
    }

    /// The opaque primitives of `scene` in drawing order, with their colours and labels:
    /// the table, the scene's parts but the estimated arm (the overlay), the skin.
    fn opaque_draws(&self, scene: &Scene) -> Vec<OpaqueDraw> {
        let palette = &self.options.palette;
        let mut draws = Vec::with_capacity(self.previous.len());
        if self.options.table {
            draws.push(OpaqueDraw {
                primitive: Primitive {
                    name: "table".to_owned(),
                    pose: Isometry3::translation(0.5, 0.0, -0.005),
                    shape: Shape::Box {
                        size_m: [3.0, 3.0, 0.01],
                    },
                },
                rgb: palette.table,
                label: Label::Table,
            });
        }
        for (part, primitive) in scene.primitives() {
            let rgb = match (part, primitive.name.as_str()) {
                (Part::Board, _) => palette.board,
                (Part::RealArm, _) => palette.real_arm,
                (Part::FakeArm, _) => palette.fake_arm,
                (Part::EstimatedArm, _) => continue,
                (_, "brush_handle") => palette.brush_handle,
                _ => palette.brush_bristles,
            };
            draws.push(OpaqueDraw {
                primitive: primitive.clone(),
                rgb,
                label: Label::Part(part),
            });
        }
        if self.options.skin {
            for cell in &scene.skin {
                let p = cell.proximity.clamp(0.0, 1.0);
                let mix = |a: u8, b: u8| (f64::from(a) + p * (f64::from(b) - f64::from(a))) as u8;
                draws.push(OpaqueDraw {
                    primitive: Primitive {
                        name: "skin_cell".to_owned(),
                        pose: Isometry3::translation(
                            cell.position_m[0],
                            cell.position_m[1],
                            cell.position_m[2],
                        ),
                        shape: Shape::Sphere { radius_m: 0.006 },
                    },
                    rgb: std::array::from_fn(|i| mix(palette.skin_idle[i], palette.skin_active[i])),
                    label: Label::Skin,
                });
            }
        }
        draws
    }

    /// Composes the picture drawn since [`Renderer::clear`]: the overlay blended over the
    /// opaque layer.
    pub fn finish(&self) -> Frame {
        let mut overlay = vec![false; self.opaque.rgb.len()];
        let rgb = self.compose(Some(&mut overlay));
        Frame {
            width: self.width,
            height: self.height,
            rgb,
            labels: self.opaque.labels.clone(),
            overlay,
        }
    }

    /// The RGB8 bytes of the overlay blended over the opaque layer; with `mask`, marks
    /// the pixels the overlay covers in it.
    fn compose(&self, mut mask: Option<&mut [bool]>) -> Vec<u8> {
        let mut rgb = self.opaque.rgb.as_flattened().to_vec();
        let width = self.width as usize;
        let blend = &*self.blend;
        // The overlay covers nothing outside the rows and columns it wrote.
        if let Some(r) = self.overlay.dirty {
            for y in r.y0..=r.y1 {
                let (x0, x1) = self.overlay_rows[y];
                if x0 > x1 {
                    continue;
                }
                let span = y * width + x0..=y * width + x1;
                let pixels = self.overlay.labels[span.clone()]
                    .iter()
                    .zip(&self.opaque.rgb[span.clone()])
                    .zip(&self.overlay.rgb[span.clone()])
                    .zip(rgb[3 * span.start()..3 * (span.end() + 1)].chunks_exact_mut(3));
                for (((&label, base), top), out) in pixels {
                    if label == 0 {
                        continue;
                    }
                    for c in 0..3 {
                        out[c] = blend[usize::from(base[c]) << 8 | usize::from(top[c])];
                    }
                }
                if let Some(mask) = mask.as_deref_mut() {
                    for (m, &label) in mask[span.clone()]
                        .iter_mut()
                        .zip(&self.overlay.labels[span])
                    {
                        *m |= label != 0;
                    }
                }
            }
        }
        rgb
    }

    /// Draws one primitive (opaque, or into the overlay layer).
    pub fn draw_primitive(
        &mut self,
        primitive: &Primitive,
        rgb: [u8; 3],
        label: Label,
        overlay: bool,
    ) {
        let pose = self.camera_from_world * primitive.pose;
        // Local mesh points scaled per axis, then placed in the camera frame. The meshes
        // are moved out while the triangles are drawn (no copy of them per primitive).
        let meshes = std::mem::take(&mut self.meshes);
        let mut placed = std::mem::take(&mut self.placed);
        let mut emit =
            |this: &mut Self, mesh: MeshKind, scale: Vector3<f64>, offset: Vector3<f64>| {
                let mesh = match mesh {
                    MeshKind::Cylinder => &meshes.cylinder,
                    MeshKind::Sphere => &meshes.sphere,
                    MeshKind::Cube => &meshes.cube,
                    MeshKind::Dot => &meshes.dot,
                };
                placed.clear();
                placed.extend(
                    mesh.vertices
                        .iter()
                        .map(|p| pose * Point3::from(p.coords.component_mul(&scale) + offset)),
                );
                for t in &mesh.triangles {
                    let corners = t.map(|i| placed[i]);
                    this.draw_camera_triangle(&corners, rgb, label, overlay, true);
                }
            };
        match primitive.shape {
            Shape::Box { size_m } => {
                emit(
                    self,
                    MeshKind::Cube,
                    Vector3::from(size_m),
                    Vector3::zeros(),
                );
            }
            Shape::Cylinder { radius_m, length_m } => {
                let scale = Vector3::new(radius_m, radius_m, length_m);
                emit(self, MeshKind::Cylinder, scale, Vector3::zeros());
            }
            Shape::Capsule { radius_m, length_m } => {
                let scale = Vector3::new(radius_m, radius_m, length_m);
                emit(self, MeshKind::Cylinder, scale, Vector3::zeros());
                let ball = Vector3::repeat(radius_m);
                for end in [-0.5, 0.5] {
                    emit(
                        self,
                        MeshKind::Sphere,
                        ball,
                        Vector3::new(0.0, 0.0, end * length_m),
                    );
                }
            }
            Shape::Sphere { radius_m } => {
                let mesh = if label == Label::Skin {
                    MeshKind::Dot
                } else {
                    MeshKind::Sphere
                };
                emit(self, mesh, Vector3::repeat(radius_m), Vector3::zeros());
            }
        }
        self.meshes = meshes;
        self.placed = placed;
    }

    /// Draws one opaque triangle given in the world frame, labelled [`Label::Triangle`].
    pub fn draw_triangle(&mut self, world: &[Point3<f64>; 3], rgb: [u8; 3]) {
        let t = world.map(|p| self.camera_from_world * p);
        self.draw_camera_triangle(&t, rgb, Label::Triangle, false, false);
    }

    /// Clips a camera-frame triangle at the near plane and rasterises what is in front;
    /// with `cull`, a triangle facing away from the camera (an outward-wound triangle of a
    /// closed mesh seen from behind) is skipped, as the front faces hide it.
    fn draw_camera_triangle(
        &mut self,
        t: &[Point3<f64>; 3],
        rgb: [u8; 3],
        label: Label,
        overlay: bool,
        cull: bool,
    ) {
        let normal = (t[1] - t[0]).cross(&(t[2] - t[0]));
        let norm = normal.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return;
        }
        if cull && normal.dot(&t[0].coords) >= 0.0 {
            return;
        }
        let colour = if self.options.shading {
            let lambert = (normal / norm).dot(&self.light).abs();
            let k = 0.35 + 0.65 * lambert;
            rgb.map(|c| (f64::from(c) * k).round().clamp(0.0, 255.0) as u8)
        } else {
            rgb
        };
        // Sutherland–Hodgman against z ≥ NEAR_M: at most 4 vertices.
        let mut poly = [Point3::origin(); 4];
        let mut n = 0;
        for i in 0..3 {
            let a = t[i];
            let b = t[(i + 1) % 3];
            let (a_in, b_in) = (a.z >= NEAR_M, b.z >= NEAR_M);
            if a_in {
                poly[n] = a;
                n += 1;
            }
            if a_in != b_in {
                let s = (NEAR_M - a.z) / (b.z - a.z);
                poly[n] = a + (b - a) * s;
                poly[n].z = NEAR_M;
                n += 1;
            }
        }
        if n < 3 {
            return;
        }
        let screen = |p: &Point3<f64>| {
            let w = 1.0 / p.z;
            [self.fx * p.x * w + self.cx, self.fy * p.y * w + self.cy, w]
        };
        let s = poly.map(|p| screen(&p));
        for k in 1..n - 1 {
            self.raster(s[0], s[k], s[k + 1], colour, label, overlay);
        }
    }

    /// Rasterises a screen-space triangle (u, v, 1/z) at the pixel centres.
    fn raster(
        &mut self,
        a: [f64; 3],
        b: [f64; 3],
        c: [f64; 3],
        rgb: [u8; 3],
        label: Label,
        overlay: bool,
    ) {
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if !(area.is_finite() && area != 0.0) {
            return;
        }
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let lo = |x: f64, y: f64, z: f64| x.min(y).min(z);
        let hi = |x: f64, y: f64, z: f64| x.max(y).max(z);
        // Pixel i covers [i, i+1); its centre i + ½ is inside [min, max] for
        // i ∈ [ceil(min − ½), floor(max − ½)].
        let x0 = ceil(lo(a[0], b[0], c[0]) - 0.5).max(0.0);
        let x1 = floor(hi(a[0], b[0], c[0]) - 0.5).min(w - 1.0);
        let y0 = ceil(lo(a[1], b[1], c[1]) - 0.5).max(0.0);
        let y1 = floor(hi(a[1], b[1], c[1]) - 0.5).min(h - 1.0);
        if x0 > x1 || y0 > y1 {
            return;
        }
        let weights = barycentric(a, b, c, 1.0 / area);
        let code = label.code();
        let layer = if overlay {
            &mut self.overlay
        } else {
            &mut self.opaque
        };
        let span = Rect {
            x0: x0 as usize,
            x1: x1 as usize,
            y0: y0 as usize,
            y1: y1 as usize,
        };
        layer.dirty = Some(layer.dirty.map_or(span, |d| d.union(span)));
        arch().dispatch(Rows {
            layer,
            overlay_rows: overlay.then_some(&mut self.overlay_rows[..]),
            stride: self.width as usize,
            x: (x0, x1),
            y: (y0 as usize, y1 as usize),
            weights: &weights,
            inv_z: [a[2], b[2], c[2]],
            rgb,
            code,
        });
    }
}

/// The rows of a triangle's bounding box, rasterised into `layer`, compiled for the
/// CPU's widest vector extension ([`Row::fill`]'s blocks of pixels in vector registers).
struct Rows<'a, 'w> {
    layer: &'a mut Layer,
    /// The overlay's columns written per row, when drawing into the overlay.
    overlay_rows: Option<&'a mut [(usize, usize)]>,
    /// Pixels per row of the layer.
    stride: usize,
    /// The bounding box's first and last column (pixel indices as f64) and rows.
    x: (f64, f64),
    y: (usize, usize),
    weights: &'w [(f64, f64, f64); 3],
    inv_z: [f64; 3],
    rgb: [u8; 3],
    code: u8,
}

impl WithSimd for Rows<'_, '_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        let Rows {
            layer,
            mut overlay_rows,
            stride,
            x: (x0, x1),
            y: (y0, y1),
            weights,
            inv_z,
            rgb,
            code,
        } = self;
        for y in y0..=y1 {
            let v = y as f64 + 0.5;
            // The span of u where all three weights are ≥ 0 on this row (one pixel of
            // margin for rounding; the exact test decides).
            let (mut u_lo, mut u_hi) = (x0, x1 + 1.0);
            for &(du, dv, d0) in weights {
                let c = d0 + dv * v;
                if du > 0.0 {
                    u_lo = u_lo.max(-c / du);
                } else if du < 0.0 {
                    u_hi = u_hi.min(-c / du);
                } else if c < 0.0 {
                    u_hi = f64::NEG_INFINITY;
                }
            }
            let xa = ceil(u_lo - 1.5).max(x0);
            let xb = floor(u_hi + 0.5).min(x1);
            if xa.is_nan() || xb.is_nan() || xa > xb {
                continue;
            }
            if let Some(columns) = overlay_rows.as_deref_mut().and_then(|r| r.get_mut(y)) {
                *columns = (columns.0.min(xa as usize), columns.1.max(xb as usize));
            }
            // The row's pixels xa..=xb of the three buffers as slices of their own, so
            // that a byte written to one does not make the compiler reload the others.
            let (from, to) = (y * stride + xa as usize, y * stride + xb as usize);
            let row = Row {
                depth: &mut layer.inv_depth[from..=to],
                rgb: &mut layer.rgb[from..=to],
                labels: &mut layer.labels[from..=to],
            };
            row.fill(xa as usize, v, weights, inv_z, rgb, code);
        }
    }
}

/// Block of pixels of a row that [`Row::fill`] tests together (the lanes of one AVX2
/// register of f64).
const PIXEL_BLOCK: usize = 4;

/// One row's pixels of a layer's three buffers.
struct Row<'a> {
    depth: &'a mut [f32],
    rgb: &'a mut [[u8; 3]],
    labels: &'a mut [u8],
}

impl Row<'_> {
    /// Writes `rgb` and `code` at every pixel of the row (its first at column `x0`, on
    /// pixel row centre `v`) inside the triangle whose barycentric weights are `weights`
    /// and nearer than what the depth buffer holds there (1/z interpolated from the
    /// corners' `inv_z`). Pixels are tested in blocks of [`PIXEL_BLOCK`], each lane with
    /// the operations of the one-pixel test below in the same order (the same bits, so
    /// the same pixels), which the compiler can do in vector registers; the writes
    /// follow per pixel.
    #[inline(always)]
    fn fill(
        self,
        x0: usize,
        v: f64,
        weights: &[(f64, f64, f64); 3],
        inv_z: [f64; 3],
        rgb: [u8; 3],
        code: u8,
    ) {
        let [(au, av, a0), (bu, bv, b0), (cu, cv, c0)] = *weights;
        let [za, zb, zc] = inv_z;
        let Row {
            depth,
            rgb: colours,
            labels,
        } = self;
        // The barycentric weights and the 1/z of pixel centre u: the operations that a
        // block's lanes and the tail's pixels both take, in this order.
        let at = |u: f64| {
            let la = a0 + au * u + av * v;
            let lb = b0 + bu * u + bv * v;
            let lc = c0 + cu * u + cv * v;
            ([la, lb, lc], (la * za + lb * zb + lc * zc) as f32)
        };
        let n = depth.len();
        let blocks = n / PIXEL_BLOCK * PIXEL_BLOCK;
        let depth_blocks = depth[..blocks].chunks_exact_mut(PIXEL_BLOCK);
        let colour_blocks = colours[..blocks].chunks_exact_mut(PIXEL_BLOCK);
        let label_blocks = labels[..blocks].chunks_exact_mut(PIXEL_BLOCK);
        let mut x = x0;
        for ((d, c), l) in depth_blocks.zip(colour_blocks).zip(label_blocks) {
            let lanes: [([f64; 3], f32); PIXEL_BLOCK] =
                std::array::from_fn(|k| at((x + k) as f64 + 0.5));
            x += PIXEL_BLOCK;
            let z: [f32; PIXEL_BLOCK] = std::array::from_fn(|k| lanes[k].1);
            // `&`, not `&&`: every lane's test without a branch. `≥ 0` where the one-pixel
            // test skips `< 0`: they differ only on a NaN weight, whose 1/z is NaN, which
            // is never nearer.
            let nearer: [bool; PIXEL_BLOCK] = std::array::from_fn(|k| {
                let [la, lb, lc] = lanes[k].0;
                (la >= 0.0) & (lb >= 0.0) & (lc >= 0.0) & (z[k] > d[k])
            });
            if nearer == [false; PIXEL_BLOCK] {
                continue;
            }
            for k in 0..PIXEL_BLOCK {
                if nearer[k] {
                    d[k] = z[k];
                    c[k] = rgb;
                    l[k] = code;
                }
            }
        }
        for j in blocks..n {
            let ([la, lb, lc], z) = at((x0 + j) as f64 + 0.5);
            if !(la < 0.0 || lb < 0.0 || lc < 0.0) && z > depth[j] {
                depth[j] = z;
                colours[j] = rgb;
                labels[j] = code;
            }
        }
    }
}

/// 2⁵²: every f64 of at least this magnitude is an integer.
const INTEGRAL_F64: f64 = 4_503_599_627_370_496.0;

/// `x.ceil()`, the same value for every f64 (the sign of a zero, NaN and the infinities
/// included), without the call into libm that the x86-64 baseline (no SSE4.1 rounding
/// instruction) makes of it: through the truncation to an integer.
#[inline]
fn ceil(x: f64) -> f64 {
    if x.abs() < INTEGRAL_F64 {
        let t = x as i64 as f64;
        (if t < x { t + 1.0 } else { t }).copysign(x)
    } else {
        x
    }
}

/// `x.floor()`, as [`ceil`].
#[inline]
fn floor(x: f64) -> f64 {
    if x.abs() < INTEGRAL_F64 {
        let t = x as i64 as f64;
        (if t > x { t - 1.0 } else { t }).copysign(x)
    } else {
        x
    }
}

/// The barycentric weights of the screen triangle (a, b, c) as affine functions of the
/// pixel centre (u, v): (∂/∂u, ∂/∂v, value at the origin) of the weight of a, b and c.
fn barycentric(a: [f64; 3], b: [f64; 3], c: [f64; 3], inv_area: f64) -> [(f64, f64, f64); 3] {
    let edge = |p: [f64; 3], q: [f64; 3]| {
        // Weight of the vertex opposite edge p→q: ((q−p) × (x−p)) / area.
        let du = -(q[1] - p[1]) * inv_area;
        let dv = (q[0] - p[0]) * inv_area;
        let c0 = ((q[0] - p[0]) * (-p[1]) - (q[1] - p[1]) * (-p[0])) * inv_area;
        (du, dv, c0)
    };
    [edge(b, c), edge(c, a), edge(a, b)]
}

/// Every blend of one channel at opacity `alpha`: entry base·256 + top is
/// round((1 − α)·base + α·top), clamped to a byte.
fn blend_table(alpha: f64) -> Box<[u8; BLEND_ENTRIES]> {
    let mut table = Box::new([0; BLEND_ENTRIES]);
    for (i, entry) in table.iter_mut().enumerate() {
        let (base, top) = ((i >> 8) as f64, (i & 0xff) as f64);
        let v = (1.0 - alpha) * base + alpha * top;
        *entry = v.round().clamp(0.0, 255.0) as u8;
    }
    table
}

/// Entries of the blend table: every pair of a base and a top byte.
const BLEND_ENTRIES: usize = 1 << 16;

#[derive(Debug, Clone, Copy)]
enum MeshKind {
    Cylinder,
    Sphere,
    Cube,
    Dot,
}

/// Renders `scene` through `camera` with `options` (a [`Renderer`] used once).
///
/// # Errors
/// As [`Renderer::new`].
pub fn render(camera: &Camera, scene: &Scene, options: RenderOptions) -> Result<Frame, ViewError> {
    Ok(Renderer::new(camera, options)?.render(scene))
}

#[cfg(test)]
mod tests {
    use super::{Label, Layer, RenderOptions, Renderer, barycentric, ceil, floor};
    use crate::scene::Part;
    use rand::{RngExt, SeedableRng};
    use rhi_sim::camera::{Camera, CameraConfig};

    /// The rasteriser's rounding is the standard library's, bit for bit: on the values a
    /// frame rounds (random pixel coordinates, around the integers and their halves) and
    /// on the edge cases (zeros of both signs, the largest non-integral magnitudes, 2⁵²
    /// and beyond, the infinities, NaN).
    #[test]
    fn ceil_and_floor_are_the_standard_librarys() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut values = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            4_503_599_627_370_495.5,
            -4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            9.1e18,
            -9.3e18,
            1e300,
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for _ in 0..100_000 {
            let k = f64::from(rng.random_range(-2000_i32..2000));
            let near = [0.0, 0.5, 1e-12, -1e-12, 0.5 + 1e-12, 0.5 - 1e-12];
            values.push(k + near[rng.random_range(0..near.len())]);
            values.push(rng.random_range(-1e6..1e6));
        }
        for x in values {
            assert_eq!(ceil(x).to_bits(), x.ceil().to_bits(), "ceil {x:e}");
            assert_eq!(floor(x).to_bits(), x.floor().to_bits(), "floor {x:e}");
        }
        assert!(ceil(f64::NAN).is_nan() && floor(f64::NAN).is_nan());
    }

    /// The rasteriser's rule, tested pixel by pixel over the whole image: a pixel whose
    /// centre has all three barycentric weights ≥ 0 takes the triangle where its 1/z is
    /// nearer; the same weights, without the bounding box and the row spans.
    fn reference(layer: &mut Layer, width: usize, height: usize, t: [[f64; 3]; 3], rgb: [u8; 3]) {
        let [a, b, c] = t;
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if !(area.is_finite() && area != 0.0) {
            return;
        }
        let [(au, av, a0), (bu, bv, b0), (cu, cv, c0)] = barycentric(a, b, c, 1.0 / area);
        for y in 0..height {
            let v = y as f64 + 0.5;
            for x in 0..width {
                let u = x as f64 + 0.5;
                let la = a0 + au * u + av * v;
                let lb = b0 + bu * u + bv * v;
                let lc = c0 + cu * u + cv * v;
                if la < 0.0 || lb < 0.0 || lc < 0.0 {
                    continue;
                }
                let inv_z = (la * a[2] + lb * b[2] + lc * c[2]) as f32;
                let i = y * width + x;
                if inv_z > layer.inv_depth[i] {
                    layer.inv_depth[i] = inv_z;
                    layer.rgb[i] = rgb;
                    layer.labels[i] = Label::Part(Part::RealArm).code();
                }
            }
        }
    }

    #[test]
    fn the_rasteriser_fills_exactly_the_pixels_the_per_pixel_rule_fills() {
        let camera = Camera::new(CameraConfig {
            width_px: 97,
            height_px: 61,
            ..CameraConfig::default()
        })
        .unwrap();
        let options = RenderOptions {
            scale: 1.0,
            ..RenderOptions::default()
        };
        let mut renderer = Renderer::new(&camera, options).unwrap();
        let (w, h) = (renderer.width as usize, renderer.height as usize);
        let mut expected = Layer::new(w * h);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut filled = 0;
        for k in 0..3000 {
            // Triangles of every size, partly off the image, some slivers (two vertices
            // nearly on one line), depths overlapping so the depth test decides.
            let spread = [2.0, 12.0, 60.0, 150.0][k % 4];
            let centre = [
                rng.random_range(-20.0..117.0),
                rng.random_range(-20.0..81.0),
            ];
            let mut t = [[0.0; 3]; 3];
            for p in &mut t {
                *p = [
                    centre[0] + rng.random_range(-spread..spread),
                    centre[1] + rng.random_range(-spread..spread),
                    rng.random_range(0.2..3.0),
                ];
            }
            if k % 7 == 0 {
                let s: f64 = rng.random_range(0.0..1.0);
                let [p, q] = [t[0], t[1]];
                for ((c, p), q) in t[2].iter_mut().zip(p).zip(q) {
                    *c = p + s * (q - p) + 1e-9 * f64::from(k as u32);
                }
            }
            let rgb = [(k % 251) as u8, (k / 251) as u8, 7];
            renderer.raster(t[0], t[1], t[2], rgb, Label::Part(Part::RealArm), false);
            reference(&mut expected, w, h, t, rgb);
            if k % 300 == 299 {
                // Compared every 300 triangles, then both cleared.
                assert_eq!(
                    renderer.opaque.inv_depth, expected.inv_depth,
                    "depths after {k}"
                );
                assert_eq!(renderer.opaque.rgb, expected.rgb, "colours after {k}");
                assert_eq!(renderer.opaque.labels, expected.labels, "labels after {k}");
                filled += expected.inv_depth.iter().filter(|&&d| d > 0.0).count();
                renderer.opaque.clear([0; 3]);
                expected.clear([0; 3]);
            }
        }
        assert!(
            filled > 10_000,
            "the triangles filled {filled} pixels: the check is empty"
        );
    }
}
