//! The proximity skin on the forearm (SPEC.md §3; the paper's "Extracting visuo-tactile data").
//!
//! The paper's robot carries 117 skin cells on its forearm whose infrared proximity sensors
//! output "a filtered signal ∈ (0,1)"; a cell is active when its proximity exceeds 0.7, and
//! the tactile sensation s_t is 1 while any cell is active. Here each cell is a position and
//! an outward normal on a cylindrical patch of the forearm's surface, in the link frame
//! (default 9 rings × 13 cells = 117, on the half of the surface that faces the brush).
//! Each sample:
//!
//! 1. casts a rapier ray from every cell along its normal against the world's colliders,
//!    except the arm's own (they carry [`ARM_COLLISION_GROUP`], which the skin's query
//!    filter excludes), up to [`SkinConfig::range_m`]; a ray whose segment misses the
//!    (slightly widened) bounding box of every collider it may hit is not cast, since it
//!    could hit nothing: with the brush away from the forearm no ray is cast at all, and
//!    the readings are exactly those of casting every ray. The test runs in the forearm's
//!    frame, first on groups of up to four neighbouring cells of a ring (the box around
//!    their segments), then ray by ray in the groups a box meets;
//! 2. maps the distance `d` to a raw proximity `exp(−d/d0)` ([`proximity_from_distance`]):
//!    1 at contact, 0.7 at `d0·ln(1/0.7)` ≈ 3.6 mm, 0.05 at 3 cm for the default
//!    d0 = 1 cm, and 0 beyond the range (nothing in sight);
//! 3. low-pass filters it to first order with time constant τ (default 20 ms), discretised
//!    exactly for a reading held over the sample interval:
//!    `p ← p + (1 − exp(−Δt/τ))·(raw − p)`.

use rapier3d::math::{Pose, Vector};
use rapier3d::prelude::{
    Group, InteractionGroups, InteractionTestMode, QueryFilter, QueryPipeline, Ray,
};

use crate::SimError;

/// Collision group of every collider of the real arm ([`crate::robot::ARM_GROUP`]). The
/// skin's rays do not see it (the cells sit on the arm's own surface); the brushes do not
/// collide with it either, so stroking does not push the arm.
pub const ARM_COLLISION_GROUP: Group = crate::robot::ARM_GROUP;
/// Collision group of the experimenter's brush.
pub const BRUSH_COLLISION_GROUP: Group = Group::GROUP_3;
/// Membership of the skin's ray queries.
pub const SKIN_QUERY_GROUP: Group = Group::GROUP_32;

/// The interaction groups of the skin's ray queries: everything but the arm.
pub fn skin_query_groups() -> InteractionGroups {
    InteractionGroups::new(
        SKIN_QUERY_GROUP,
        Group::ALL.difference(ARM_COLLISION_GROUP),
        InteractionTestMode::And,
    )
}

/// Options of the skin. Every field says its default.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SkinConfig {
    /// Rings of cells along the forearm. Default 9.
    pub rings: usize,
    /// Cells per ring, spread evenly over [`SkinConfig::arc_rad`]. Default 13 (9 × 13 = 117,
    /// the paper's cell count).
    pub cells_per_ring: usize,
    /// Angular extent of the patch around the forearm axis, centred on the side that faces
    /// the brush, rad. Default π (the upper half of the forearm).
    pub arc_rad: f64,
    /// Distance kept free of cells at each end of the forearm (the joint housings), m.
    /// Default 0.04.
    pub end_margin_m: f64,
    /// Range of a cell's ray: beyond it the cell sees nothing and its raw proximity is 0, m.
    /// Default 0.10.
    pub range_m: f64,
    /// Decay length d0 of the proximity `exp(−d/d0)`, m. Default 0.01.
    pub decay_length_m: f64,
    /// Time constant τ of the first-order low-pass filter, s. Default 0.02.
    pub time_constant_s: f64,
    /// Activation threshold on the filtered proximity (the paper's "prox > 0.7"). Default 0.7.
    pub threshold: f64,
}

impl Default for SkinConfig {
    fn default() -> Self {
        Self {
            rings: 9,
            cells_per_ring: 13,
            arc_rad: std::f64::consts::PI,
            end_margin_m: 0.04,
            range_m: 0.10,
            decay_length_m: 0.01,
            time_constant_s: 0.02,
            threshold: 0.7,
        }
    }
}

/// The part of the forearm's collision surface that carries the skin: a cylinder, in the
/// forearm link frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderPatch {
    /// A point on the cylinder axis where the forearm starts (the elbow end), link frame, m.
    pub origin_m: [f64; 3],
    /// Unit direction of the axis, from the elbow towards the wrist, link frame.
    pub axis: [f64; 3],
    /// Unit direction, perpendicular to the axis, that the middle of the patch faces (towards
    /// the brush), link frame.
    pub facing: [f64; 3],
    /// Radius of the forearm surface, m.
    pub radius_m: f64,
    /// Length of the forearm along the axis from `origin_m`, m.
    pub length_m: f64,
}

impl CylinderPatch {
    /// The point at axial coordinate `u_m` (from `origin_m`) and height `height_m` above the
    /// surface along the patch's facing direction (the middle line of the patch), link frame.
    pub fn point_above(&self, u_m: f64, height_m: f64) -> [f64; 3] {
        let r = self.radius_m + height_m;
        std::array::from_fn(|i| self.origin_m[i] + u_m * self.axis[i] + r * self.facing[i])
    }
}

/// One skin cell, in the forearm link frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkinCell {
    /// Position on the forearm surface, m.
    pub position_m: [f64; 3],
    /// Outward unit normal (the direction the proximity sensor looks).
    pub normal: [f64; 3],
}

/// Raw proximity of an object at distance `distance_m` along a cell's normal:
/// `exp(−d/d0)`, and 0 for no object within `range_m` (`None` or beyond the range).
/// Monotone decreasing in `d`; 1 at contact (and for a cell inside an object, d = 0).
pub fn proximity_from_distance(distance_m: Option<f64>, config: &SkinConfig) -> f64 {
    match distance_m {
        Some(d) if d <= config.range_m => (-d.max(0.0) / config.decay_length_m).exp(),
        _ => 0.0,
    }
}

/// The 117-cell proximity skin and its filter state.
#[derive(Debug, Clone)]
pub struct Skin {
    config: SkinConfig,
    patch: CylinderPatch,
    cells: Vec<SkinCell>,
    raw: Vec<f64>,
    filtered: Vec<f64>,
    /// The boxes of the colliders the rays may hit, rebuilt at every sample (kept to reuse
    /// the allocation).
    candidates: Vec<CandidateBox>,
    /// The box around every cell's ray segment, link frame.
    reach: CandidateBox,
    /// Per cell, the inverse of its normal's components (infinite for a zero component),
    /// for the culling's slab test in the link frame.
    inverse_normals: Vec<[f64; 3]>,
    /// The candidates' boxes in the link frame, rebuilt at every sample.
    link_candidates: Vec<CandidateBox>,
    /// The cells in groups of neighbours on a ring, each with the link-frame box around its
    /// cells' ray segments widened by [`CULL_MARGIN_M`]: a candidate that misses the box is
    /// met by none of the group's rays.
    groups: Vec<CellGroup>,
    /// Whether rays that can hit nothing are skipped (default on; off casts every ray).
    culling: bool,
    /// Rays cast at the last sample.
    rays_cast: usize,
}

/// Neighbouring cells on a ring (`cells`, indices into [`Skin::cells`]) and the box around
/// their ray segments, link frame.
#[derive(Debug, Clone)]
struct CellGroup {
    reach: CandidateBox,
    cells: std::ops::Range<usize>,
}

/// The most cells in a [`CellGroup`]: small enough that a brush beside the forearm meets
/// few groups, large enough that the groups' own test stays cheap.
const GROUP_CELLS: usize = 4;

/// Margin added on every side of a collider's bounding box before the rays are tested
/// against it, m: far above the rounding of the f32 ray cast (≈ 1e-7 m at 1 m), far below
/// the skin's range, so that the test never culls a ray that hits the collider.
pub const CULL_MARGIN_M: f64 = 1e-3;

/// A collider's world-space bounding box widened by [`CULL_MARGIN_M`], in f64.
///
/// A ray that hits a shape within its range hits it at a point of the shape, which lies in
/// the shape's bounding box; a ray whose segment `[0, range]` misses the widened box can
/// therefore hit nothing, and its cast is skipped. The test is conservative (a segment that
/// only grazes the margin is still cast), so the skin's readings are exactly those of
/// casting every ray.
#[derive(Debug, Clone, Copy)]
struct CandidateBox {
    lo: [f64; 3],
    hi: [f64; 3],
}

impl CandidateBox {
    fn new(aabb: &rapier3d::parry::bounding_volume::Aabb) -> Self {
        let (a, b) = (aabb.mins, aabb.maxs);
        Self {
            lo: [a.x, a.y, a.z].map(|v| f64::from(v) - CULL_MARGIN_M),
            hi: [b.x, b.y, b.z].map(|v| f64::from(v) + CULL_MARGIN_M),
        }
    }

    /// The box grown by `margin` on every side.
    fn widened(&self, margin: f64) -> Self {
        Self {
            lo: self.lo.map(|v| v - margin),
            hi: self.hi.map(|v| v + margin),
        }
    }

    /// Whether the two boxes overlap (anything not finite counts as an overlap).
    fn overlaps(&self, other: &CandidateBox) -> bool {
        (0..3).all(|k| !(self.lo[k] > other.hi[k] || other.lo[k] > self.hi[k]))
    }

    /// The box, widened by [`CULL_MARGIN_M`], of this box's eight corners placed by `pose`
    /// (f32, as rapier places): it holds the placed box and the rounding of the placement.
    fn placed(&self, pose: &Pose) -> Self {
        let mut out = Self {
            lo: [f64::INFINITY; 3],
            hi: [f64::NEG_INFINITY; 3],
        };
        for corner in 0..8 {
            let c: [f64; 3] = std::array::from_fn(|k| {
                if corner >> k & 1 == 0 {
                    self.lo[k]
                } else {
                    self.hi[k]
                }
            });
            let w = pose.transform_point(Vector::new(c[0] as f32, c[1] as f32, c[2] as f32));
            for (k, v) in [w.x, w.y, w.z].into_iter().enumerate() {
                out.lo[k] = out.lo[k].min(f64::from(v) - CULL_MARGIN_M);
                out.hi[k] = out.hi[k].max(f64::from(v) + CULL_MARGIN_M);
            }
        }
        out
    }

    /// Whether the segment `origin + t·dir`, t ∈ [0, t_max], meets the box (slab test),
    /// given `inverse` = 1 / dir per component (infinite where dir is 0). Anything not
    /// finite counts as a meeting, so the ray is cast.
    fn meets_link_segment(&self, o: [f64; 3], inverse: &[f64; 3], t_max: f64) -> bool {
        let (mut t0, mut t1) = (0.0_f64, t_max);
        for k in 0..3 {
            if inverse[k].is_infinite() {
                if o[k] < self.lo[k] || o[k] > self.hi[k] {
                    return false;
                }
                continue;
            }
            let (a, b) = (
                (self.lo[k] - o[k]) * inverse[k],
                (self.hi[k] - o[k]) * inverse[k],
            );
            let (near, far) = if a <= b { (a, b) } else { (b, a) };
            if !(near.is_finite() && far.is_finite()) {
                return true;
            }
            // Both finite here: plain comparisons, not the NaN-aware `max` and `min`.
            if near > t0 {
                t0 = near;
            }
            if far < t1 {
                t1 = far;
            }
            if t0 > t1 {
                return false;
            }
        }
        true
    }
}

fn unit(v: [f64; 3], key: &str) -> Result<[f64; 3], SimError> {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if !(n.is_finite() && n > 1e-9) {
        return Err(SimError::Config {
            key: key.to_owned(),
            value: format!("{v:?}"),
            reason: "must be a finite non-zero vector".to_owned(),
        });
    }
    Ok([v[0] / n, v[1] / n, v[2] / n])
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn check_positive(key: &str, value: f64) -> Result<(), SimError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SimError::Config {
            key: key.to_owned(),
            value: value.to_string(),
            reason: "must be finite and > 0".to_owned(),
        })
    }
}

impl SkinConfig {
    /// Checks what the configuration alone determines (the counts, lengths, the arc and
    /// the threshold); [`Skin::new`] also checks it against the forearm's patch.
    ///
    /// # Errors
    /// [`SimError::Config`] naming the key (`skin.…`).
    pub fn validate(&self) -> Result<(), SimError> {
        for (key, n) in [
            ("skin.rings", self.rings),
            ("skin.cells_per_ring", self.cells_per_ring),
        ] {
            if n < 2 {
                return Err(SimError::Config {
                    key: key.to_owned(),
                    value: n.to_string(),
                    reason: "must be at least 2".to_owned(),
                });
            }
        }
        check_positive("skin.range_m", self.range_m)?;
        check_positive("skin.decay_length_m", self.decay_length_m)?;
        check_positive("skin.time_constant_s", self.time_constant_s)?;
        if !(self.arc_rad.is_finite()
            && self.arc_rad > 0.0
            && self.arc_rad <= std::f64::consts::TAU)
        {
            return Err(SimError::Config {
                key: "skin.arc_rad".to_owned(),
                value: self.arc_rad.to_string(),
                reason: "must be in (0, 2π]".to_owned(),
            });
        }
        if !(self.threshold > 0.0 && self.threshold < 1.0) {
            return Err(SimError::Config {
                key: "skin.threshold".to_owned(),
                value: self.threshold.to_string(),
                reason: "must be in (0, 1)".to_owned(),
            });
        }
        if !(self.end_margin_m.is_finite() && self.end_margin_m >= 0.0) {
            return Err(SimError::Config {
                key: "skin.end_margin_m".to_owned(),
                value: self.end_margin_m.to_string(),
                reason: "must be finite and ≥ 0".to_owned(),
            });
        }
        Ok(())
    }
}

impl Skin {
    /// Lays the cells on `patch`: ring `i` at axial coordinate
    /// `end_margin + i·(length − 2·end_margin)/(rings − 1)`, cell `j` at angle
    /// `−arc/2 + j·arc/(cells − 1)` around the axis from the facing direction.
    pub fn new(config: SkinConfig, patch: CylinderPatch) -> Result<Self, SimError> {
        config.validate()?;
        check_positive("skin.radius_m", patch.radius_m)?;
        let usable = patch.length_m - 2.0 * config.end_margin_m;
        if !(usable.is_finite() && usable > 0.0 && config.end_margin_m >= 0.0) {
            return Err(SimError::Config {
                key: "skin.end_margin_m".to_owned(),
                value: config.end_margin_m.to_string(),
                reason: format!(
                    "must be ≥ 0 and leave room on a forearm {} m long",
                    patch.length_m
                ),
            });
        }
        let axis = unit(patch.axis, "skin.axis")?;
        // Keep only the part of `facing` perpendicular to the axis.
        let f = patch.facing;
        let fa = f[0] * axis[0] + f[1] * axis[1] + f[2] * axis[2];
        let facing = unit(std::array::from_fn(|i| f[i] - fa * axis[i]), "skin.facing")?;
        let side = cross(axis, facing);
        let patch = CylinderPatch {
            axis,
            facing,
            ..patch
        };
        let mut cells = Vec::with_capacity(config.rings * config.cells_per_ring);
        for i in 0..config.rings {
            let u = config.end_margin_m + usable * i as f64 / (config.rings - 1) as f64;
            for j in 0..config.cells_per_ring {
                let theta = -0.5 * config.arc_rad
                    + config.arc_rad * j as f64 / (config.cells_per_ring - 1) as f64;
                let (s, c) = theta.sin_cos();
                let normal: [f64; 3] = std::array::from_fn(|k| c * facing[k] + s * side[k]);
                let position_m = std::array::from_fn(|k| {
                    patch.origin_m[k] + u * axis[k] + patch.radius_m * normal[k]
                });
                cells.push(SkinCell { position_m, normal });
            }
        }
        let n = cells.len();
        // The link-frame box around every cell's ray segment (position to position + range
        // along the normal).
        let segments_box = |cells: &[SkinCell]| {
            let mut b = CandidateBox {
                lo: [f64::INFINITY; 3],
                hi: [f64::NEG_INFINITY; 3],
            };
            for cell in cells {
                for t in [0.0, config.range_m] {
                    for k in 0..3 {
                        let v = cell.position_m[k] + t * cell.normal[k];
                        b.lo[k] = b.lo[k].min(v);
                        b.hi[k] = b.hi[k].max(v);
                    }
                }
            }
            b
        };
        let reach = segments_box(&cells);
        let per_ring = config.cells_per_ring;
        let groups = (0..config.rings)
            .flat_map(|ring| {
                (0..per_ring).step_by(GROUP_CELLS).map(move |j| {
                    let start = ring * per_ring + j;
                    start..(start + GROUP_CELLS).min((ring + 1) * per_ring)
                })
            })
            .map(|range| CellGroup {
                reach: segments_box(&cells[range.clone()]).widened(CULL_MARGIN_M),
                cells: range,
            })
            .collect();
        let inverse_normals = cells.iter().map(|c| c.normal.map(|v| 1.0 / v)).collect();
        Ok(Self {
            reach,
            inverse_normals,
            link_candidates: Vec::new(),
            groups,
            culling: true,
            rays_cast: 0,
            config,
            patch,
            cells,
            raw: vec![0.0; n],
            filtered: vec![0.0; n],
            candidates: Vec::new(),
        })
    }

    /// The options the skin was built with.
    pub fn config(&self) -> &SkinConfig {
        &self.config
    }

    /// The surface patch the cells lie on (axis and facing normalised), link frame.
    pub fn patch(&self) -> &CylinderPatch {
        &self.patch
    }

    /// The cells (positions and normals in the forearm link frame), ring by ring.
    pub fn cells(&self) -> &[SkinCell] {
        &self.cells
    }

    /// Whether [`Skin::sample`] skips the rays that can hit nothing (default true). With
    /// false it casts every ray: the same readings, more slowly (the reference the culling
    /// is tested and benchmarked against).
    pub fn set_ray_culling(&mut self, on: bool) {
        self.culling = on;
    }

    /// How many rays the last [`Skin::sample`] cast (the others could hit nothing).
    pub fn rays_cast(&self) -> usize {
        self.rays_cast
    }

    /// Clears the filter state (all proximities 0).
    pub fn reset(&mut self) {
        self.raw.iter_mut().for_each(|p| *p = 0.0);
        self.filtered.iter_mut().for_each(|p| *p = 0.0);
    }

    /// Takes one sample: casts every cell's ray with the forearm at `world_from_link`, maps
    /// the distances to raw proximities and advances the filter by `dt_s` (the time since
    /// the previous sample). `query` may carry any filter: the skin's own group filter
    /// (everything but [`ARM_COLLISION_GROUP`]) replaces it.
    pub fn sample(
        &mut self,
        query: &QueryPipeline<'_>,
        world_from_link: &Pose,
        dt_s: f64,
    ) -> Result<(), SimError> {
        check_positive("skin sample dt_s", dt_s)?;
        let query = query.with_filter(QueryFilter::default().groups(skin_query_groups()));
        let range = self.config.range_m as f32;
        // The boxes of every collider the rays may hit, to cast only the rays that can hit one.
        self.candidates.clear();
        // The box around every cell's ray segment, in the world: a collider whose box does
        // not overlap it can be hit by no ray.
        let reach = self.reach.placed(world_from_link);
        for (handle, collider) in query.colliders.iter() {
            if query.filter.test(query.bodies, handle, collider) {
                let b = CandidateBox::new(&collider.compute_aabb());
                if b.overlaps(&reach) {
                    self.candidates.push(b);
                }
            }
        }
        self.rays_cast = 0;
        if self.culling && self.candidates.is_empty() {
            self.raw.fill(0.0);
            self.filter(dt_s);
            return Ok(());
        }
        // The culling runs in the link frame, where the rays never move: each candidate's
        // box is carried there (the box of its placed corners, widened once more by the
        // margin, so it holds the preimage of the world box and the f32 rounding of the
        // placement), and each ray is tested against it with its normal's precomputed
        // inverse. The test stays conservative, so the readings are those of casting
        // every ray.
        self.link_candidates.clear();
        if self.culling {
            let link_from_world = world_from_link.inverse();
            for b in &self.candidates {
                self.link_candidates.push(b.placed(&link_from_world));
            }
        }
        let t_max = self.config.range_m;
        for group in &self.groups {
            let cells = group.cells.clone();
            // A group's rays lie in its box: a group that no candidate's box meets casts
            // nothing.
            if self.culling
                && !self
                    .link_candidates
                    .iter()
                    .any(|b| b.overlaps(&group.reach))
            {
                self.raw[cells].fill(0.0);
                continue;
            }
            for ((cell, inverse), raw) in self.cells[cells.clone()]
                .iter()
                .zip(&self.inverse_normals[cells.clone()])
                .zip(&mut self.raw[cells])
            {
                let p = cell.position_m;
                let seen = !self.culling
                    || self
                        .link_candidates
                        .iter()
                        .any(|b| b.meets_link_segment(p, inverse, t_max));
                let hit = if seen {
                    let n = cell.normal;
                    let origin = world_from_link.transform_point(Vector::new(
                        p[0] as f32,
                        p[1] as f32,
                        p[2] as f32,
                    ));
                    let dir = world_from_link.transform_vector(Vector::new(
                        n[0] as f32,
                        n[1] as f32,
                        n[2] as f32,
                    ));
                    self.rays_cast += 1;
                    query.cast_ray(&Ray::new(origin, dir), range, true)
                } else {
                    None
                };
                *raw = proximity_from_distance(hit.map(|(_, toi)| f64::from(toi)), &self.config);
            }
        }
        self.filter(dt_s);
        Ok(())
    }

    /// Advances the filter by `dt_s` towards the current raw readings, the exact solution of
    /// τ·ṗ = raw − p with raw held constant over the interval.
    fn filter(&mut self, dt_s: f64) {
        let alpha = 1.0 - (-dt_s / self.config.time_constant_s).exp();
        for (p, raw) in self.filtered.iter_mut().zip(&self.raw) {
            *p += alpha * (raw - *p);
        }
    }

    /// Filtered proximity of every cell, in (0,1) (0 = nothing in range), cell order.
    pub fn proximity(&self) -> &[f64] {
        &self.filtered
    }

    /// Unfiltered proximity of every cell at the last sample.
    pub fn raw_proximity(&self) -> &[f64] {
        &self.raw
    }

    /// Whether any cell is active (filtered proximity > threshold).
    pub fn is_active(&self) -> bool {
        self.filtered.iter().any(|&p| p > self.config.threshold)
    }

    /// The tactile sensation s_t: 1 while any cell is active, else 0.
    pub fn touch(&self) -> f64 {
        if self.is_active() { 1.0 } else { 0.0 }
    }
}
