//! The free-energy body estimator: predictive coding with error units (SPEC.md §1).

use super::config::{EstimatorConfig, Modality, RubberHandConfig, VisuoTactile};
use super::sensations::{Sensations, finite};
use super::trace::Trace;
use crate::simd::all_finite;
use crate::{CoreError, ForwardModel};

/// Number of outputs of the visual forward model g_v: a location in the image.
const IMAGE_DIM: usize = 2;

/// The estimator's state, and the quantities derived from it.
///
/// After [`Estimator::step`] the belief, prior and error units are those after the Euler
/// update; g_v, its Jacobian, g_t, g_t' and the free energy are evaluated at that belief
/// with the sensations of the step.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    steps: usize,
    belief: Vec<f64>,
    prior: Vec<f64>,
    e_x: Vec<f64>,
    e_p: Vec<f64>,
    e_v: [f64; IMAGE_DIM],
    e_vt: Vec<f64>,
    offset: Vec<f64>,
    g_v: [f64; IMAGE_DIM],
    g_v_jacobian: Vec<f64>,
    g_t: f64,
    g_t_gradient: Vec<f64>,
    free_energy: f64,
    rubber_hand: Option<RubberHandState>,
}

/// The rubber hand's latent (SPEC.md §1, "The rubber hand's estimate"; on with
/// [`EstimatorConfig::rubber_hand`]), normalised image units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RubberHandState {
    /// Estimate r̂ of the seen (rubber) hand's image location.
    pub estimate: [f64; IMAGE_DIM],
    /// Its prior μ_r: the first o_v the estimator received (fixed).
    pub prior: [f64; IMAGE_DIM],
    /// Prior error unit e_r, equilibrium (r̂ − μ_r)/σ_r.
    pub e_r: [f64; IMAGE_DIM],
    /// Seen-hand error unit e_o, equilibrium (o_v − r̂)/σ_o; 0 while the fake arm is not
    /// seen (no o_v, or a modality without vision).
    pub e_o: [f64; IMAGE_DIM],
}

impl RubberHandState {
    /// r̂ = μ_r = `o_v`, error units at their equilibrium 0.
    fn at(o_v: [f64; IMAGE_DIM]) -> Self {
        Self {
            estimate: o_v,
            prior: o_v,
            e_r: [0.0; IMAGE_DIM],
            e_o: [0.0; IMAGE_DIM],
        }
    }
}

impl State {
    /// Copies `other` (of the same sizes) into `self` without allocating.
    fn copy_from(&mut self, other: &State) {
        self.steps = other.steps;
        self.belief.copy_from_slice(&other.belief);
        self.prior.copy_from_slice(&other.prior);
        self.e_x.copy_from_slice(&other.e_x);
        self.e_p.copy_from_slice(&other.e_p);
        self.e_v = other.e_v;
        self.e_vt.copy_from_slice(&other.e_vt);
        self.offset.copy_from_slice(&other.offset);
        self.g_v = other.g_v;
        self.g_v_jacobian.copy_from_slice(&other.g_v_jacobian);
        self.g_t = other.g_t;
        self.g_t_gradient.copy_from_slice(&other.g_t_gradient);
        self.free_energy = other.free_energy;
        self.rubber_hand = other.rubber_hand;
    }

    fn new(n: usize, n_vt: usize) -> Self {
        Self {
            steps: 0,
            belief: vec![0.0; n],
            prior: vec![0.0; n],
            e_x: vec![0.0; n],
            e_p: vec![0.0; n],
            e_v: [0.0; IMAGE_DIM],
            e_vt: vec![0.0; n_vt],
            offset: vec![0.0; n],
            g_v: [0.0; IMAGE_DIM],
            g_v_jacobian: vec![0.0; IMAGE_DIM * n],
            g_t: 0.0,
            g_t_gradient: vec![0.0; n],
            free_energy: 0.0,
            rubber_hand: None,
        }
    }

    /// Number of steps taken since the estimator was built or reset.
    #[must_use]
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Belief x̂ about the joint angles (the body configuration), rad, n values.
    #[must_use]
    pub fn belief(&self) -> &[f64] {
        &self.belief
    }

    /// Prior belief μ_x, rad, n values.
    #[must_use]
    pub fn prior(&self) -> &[f64] {
        &self.prior
    }

    /// Prior error unit e_x (equilibrium (x̂ − μ_x)/σ_x), n values.
    #[must_use]
    pub fn e_x(&self) -> &[f64] {
        &self.e_x
    }

    /// Proprioceptive error unit e_p (equilibrium (s_p − x̂ − b)/σ_p, b the
    /// [`State::proprioceptive_offset`]), n values; 0 while proprioception is off.
    #[must_use]
    pub fn e_p(&self) -> &[f64] {
        &self.e_p
    }

    /// Own-arm visual error unit e_v (equilibrium (s_v − g_v(x̂))/σ_v), 2 values; 0 while
    /// own-arm vision is off or the hand is not seen.
    #[must_use]
    pub fn e_v(&self) -> &[f64; 2] {
        &self.e_v
    }

    /// Visuo-tactile error unit e_vt; 0 while the modality excludes it.
    /// [`VisuoTactile::Likelihood`]: 1 value, equilibrium (s_t − g_t(x̂))/σ_vt.
    /// [`VisuoTactile::GatedFusion`]: 2 values, equilibrium g_t(x̂)·(o_v − g_v(x̂))/σ_vt.
    #[must_use]
    pub fn e_vt(&self) -> &[f64] {
        &self.e_vt
    }

    /// Proprioceptive offset b of the slow level, rad, n values: proprioception is
    /// predicted as g_p(x̂) = x̂ + b (SPEC.md §1, "The slow level"). Always 0 without a
    /// slow level (the paper's model).
    #[must_use]
    pub fn proprioceptive_offset(&self) -> &[f64] {
        &self.offset
    }

    /// Predicted own end-effector location g_v(x̂), normalised image units.
    #[must_use]
    pub fn g_v(&self) -> &[f64; 2] {
        &self.g_v
    }

    /// Jacobian g_v'(x̂), row-major 2×n: `[o * n + d]` = ∂g_v,o/∂x̂_d.
    #[must_use]
    pub fn g_v_jacobian(&self) -> &[f64] {
        &self.g_v_jacobian
    }

    /// Visuo-tactile likelihood g_t(x̂) = s_t·a1·exp(−b1·‖g_v(x̂) − o_v‖²)·a2·exp(−b2·δ²)
    /// (the paper's eq. "touch"); 0 when o_v or δ is missing.
    #[must_use]
    pub fn g_t(&self) -> f64 {
        self.g_t
    }

    /// Gradient g_t'(x̂) = g_t(x̂)·(−2·b1)·(g_v(x̂) − o_v)ᵀ·g_v'(x̂), n values.
    #[must_use]
    pub fn g_t_gradient(&self) -> &[f64] {
        &self.g_t_gradient
    }

    /// Free energy −F, with F the negative free energy as SPEC.md §1 (and the paper's
    /// appendix) write it, without its constant: the non-negative sum of the active terms
    /// (x̂ − μ_x)²/2σ_x + (s_p − x̂)²/2σ_p + (s_v − g_v)²/2σ_v + (visuo-tactile term),
    /// summed over components; with a slow level, (s_p − x̂ − b)²/2σ_p in place of the
    /// proprioceptive term, and b²/2σ_b. The dynamics descend it. The visuo-tactile term is
    /// (s_t − g_t)²/2σ_vt for [`VisuoTactile::Likelihood`] and
    /// g_t·Σ(o_v − g_v)²/2σ_vt for [`VisuoTactile::GatedFusion`], where the gate g_t acts as a
    /// precision: the belief update equals −∂(−F)/∂x̂ with the gate held at its current
    /// value (SPEC.md's ė_vt does not differentiate the gate). With the rubber hand's
    /// latent r̂ in place of o_v in the visuo-tactile term, plus (r̂ − μ_r)²/2σ_r and, while
    /// the fake arm is seen, (o_v − r̂)²/2σ_o (SPEC.md §1, "The rubber hand's estimate").
    #[must_use]
    pub fn free_energy(&self) -> f64 {
        self.free_energy
    }

    /// The rubber hand's latent r̂ and its error units; `None` while
    /// [`EstimatorConfig::rubber_hand`] is off or before the first o_v was received.
    #[must_use]
    pub fn rubber_hand(&self) -> Option<&RubberHandState> {
        self.rubber_hand.as_ref()
    }
}

/// Which terms are on in one step.
#[derive(Debug, Clone, Copy)]
struct Active {
    proprioception: bool,
    own_vision: bool,
    visuo_tactile: bool,
}

impl Active {
    fn of(config: &EstimatorConfig, modality: Modality, s: &Sensations) -> Self {
        Self {
            proprioception: modality.uses_proprioception(),
            own_vision: config.own_arm_vision && modality.uses_vision() && s.own_hand.is_some(),
            visuo_tactile: modality.uses_vision(),
        }
    }
}

/// The free-energy body estimator of SPEC.md §1, over any differentiable visual forward
/// model g_v (the GP of SPEC.md §2, or an analytic model).
///
/// Each [`Estimator::step`] is one explicit Euler step of Δt = `config.dt_s`. Δt is not an
/// argument of `step`: it is fixed at construction, where the stability of the Euler step
/// is checked ([`EstimatorConfig::validate`]), so that no step can be unstable by its
/// size. The one exception is the stiff visuo-tactile coupling of the rubber hand's latent,
/// whose stiffness depends on the state: where it is stiff, the step takes semi-implicit
/// sub-steps (SPEC.md §1, "Stability of the Euler step").
/// A term that is off (by the modality, by own-arm vision, or because the own hand is not
/// seen) has zero precision: its error unit is 0 and it does not move the belief.
#[derive(Debug, Clone)]
pub struct Estimator<M: ForwardModel> {
    config: EstimatorConfig,
    modality: Modality,
    model: M,
    state: Box<State>,
    // Scratch, reused every step: the candidate next state, and g_t' at the current belief
    // (written only for the likelihood reading, the one that reads it).
    next: Box<State>,
    g_t_gradient_now: Vec<f64>,
    // With the rubber hand's latent: the rates of (x̂, r̂, e_vt) and the matrix of their
    // semi-implicit step (empty without the latent).
    coupled: CoupledScratch,
    // Whether a step (or the equilibration) since the last reset has used vision or been
    // given a seen, synchronous touch: until then the state does not depend on the
    // parameters of vision's terms (`Estimator::reconfigured`).
    vision_read: bool,
}

impl<M: ForwardModel> Estimator<M> {
    /// An estimator with belief x̂ = `initial_belief`, prior μ_x = x̂ (so e_x starts at its
    /// equilibrium) and every error unit at 0.
    ///
    /// # Errors
    /// Any error of [`EstimatorConfig::validate`]; [`CoreError::ShapeMismatch`] if the model
    /// does not map n joint angles to 2 image coordinates or `initial_belief` does not have
    /// n values; [`CoreError::NonFinite`] for a non-finite initial belief; the model's error
    /// at the initial belief.
    pub fn new(
        config: EstimatorConfig,
        model: M,
        initial_belief: &[f64],
    ) -> Result<Self, CoreError> {
        config.validate()?;
        let n = config.n_joints;
        if model.input_dim() != n {
            return Err(CoreError::ShapeMismatch {
                what: "forward model input dimension",
                expected: n.to_string(),
                got: model.input_dim().to_string(),
            });
        }
        if model.output_dim() != IMAGE_DIM {
            return Err(CoreError::ShapeMismatch {
                what: "forward model output dimension",
                expected: IMAGE_DIM.to_string(),
                got: model.output_dim().to_string(),
            });
        }
        let n_vt = config.visuo_tactile.error_units();
        let config_has_latent = config.rubber_hand.is_some();
        let mut estimator = Self {
            modality: config.modality,
            config,
            model,
            state: Box::new(State::new(n, n_vt)),
            next: Box::new(State::new(n, n_vt)),
            g_t_gradient_now: vec![0.0; n],
            coupled: CoupledScratch::new(n, n_vt, config_has_latent),
            vision_read: false,
        };
        estimator.reset(initial_belief)?;
        Ok(estimator)
    }

    /// Restarts from belief x̂ = μ_x = `belief` with every error unit at 0, the
    /// proprioceptive offset of the slow level at 0 and the step count at 0 (e.g. for the
    /// next trial, keeping the forward model).
    ///
    /// # Errors
    /// [`CoreError::ShapeMismatch`], [`CoreError::NonFinite`] for a bad `belief`, or the
    /// model's error at it. The state is unchanged on error.
    pub fn reset(&mut self, belief: &[f64]) -> Result<(), CoreError> {
        let n = self.config.n_joints;
        if belief.len() != n {
            return Err(CoreError::ShapeMismatch {
                what: "initial_belief",
                expected: n.to_string(),
                got: belief.len().to_string(),
            });
        }
        finite("initial_belief", belief)?;
        let next = &mut self.next;
        self.model
            .value_and_jacobian(belief, &mut next.g_v, &mut next.g_v_jacobian)?;
        finite("g_v", &next.g_v)?;
        finite("g_v_jacobian", &next.g_v_jacobian)?;
        next.steps = 0;
        next.belief.copy_from_slice(belief);
        next.prior.copy_from_slice(belief);
        // The slow level starts calibrated: b = 0 (SPEC.md §1, "The slow level").
        next.offset.fill(0.0);
        next.e_x.fill(0.0);
        next.e_p.fill(0.0);
        next.e_v = [0.0; IMAGE_DIM];
        next.e_vt.fill(0.0);
        // No sensation yet: no touch, so g_t = 0, and only the prior term, which is 0.
        next.g_t = 0.0;
        next.g_t_gradient.fill(0.0);
        next.free_energy = 0.0;
        next.rubber_hand = None;
        std::mem::swap(&mut self.state, &mut self.next);
        self.vision_read = false;
        Ok(())
    }

    /// A copy of this estimator, its state and step count, under `config`, which may differ
    /// from the current configuration only in the parameters of vision's terms: σ_v, σ_vt,
    /// a1, b1, a2, b2 and own-arm vision. That is exact while no step since the last reset
    /// ([`Estimator::new`], [`Estimator::reset`]) has used vision or been given a touch
    /// that is seen and has a synchrony: until then no term of the state has read those
    /// parameters (g_t needs s_t·a1·a2 ≠ 0 with o_v and δ, e_v and e_vt a modality with
    /// vision), so the copy's next steps are those of an estimator built with `config`
    /// from the start, bit for bit. A family of trials that differ only there shares its
    /// first, proprioceptive steps this way (a fit's parameter points, their settle phase).
    /// The current modality is kept.
    ///
    /// # Errors
    /// Those of [`EstimatorConfig::validate`] for `config`; [`CoreError::Inconsistent`]
    /// if `config` differs in another parameter, or if a step has read vision or a touch.
    pub fn reconfigured(&self, config: EstimatorConfig) -> Result<Self, CoreError>
    where
        M: Clone,
    {
        if self.vision_read {
            return Err(CoreError::Inconsistent {
                what: "Estimator::reconfigured",
                reason: "a step has read vision or a seen touch, so the state depends on \
                         vision's parameters",
            });
        }
        let mut others = config.clone();
        others.sigma_v = self.config.sigma_v;
        others.sigma_vt = self.config.sigma_vt;
        others.a1 = self.config.a1;
        others.b1 = self.config.b1;
        others.a2 = self.config.a2;
        others.b2 = self.config.b2;
        others.own_arm_vision = self.config.own_arm_vision;
        if others != self.config {
            return Err(CoreError::Inconsistent {
                what: "Estimator::reconfigured",
                reason: "the configurations differ in a parameter other than vision's \
                         (sigma_v, sigma_vt, a1, b1, a2, b2, own_arm_vision)",
            });
        }
        config.validate()?;
        let mut copy = self.clone();
        copy.config = config;
        Ok(copy)
    }

    /// Whether `s` asks this step for vision or gives it a seen touch with a synchrony
    /// (what `vision_read` records).
    fn reads_vision(&self, s: &Sensations) -> bool {
        self.modality.uses_vision()
            || (s.touch != 0.0 && s.seen_touch.is_some() && s.synchrony_s.is_some())
    }

    /// The configuration (validated).
    #[must_use]
    pub fn config(&self) -> &EstimatorConfig {
        &self.config
    }

    /// The modality in use (initially `config.modality`).
    #[must_use]
    pub fn modality(&self) -> Modality {
        self.modality
    }

    /// Switches the modality from the next step on, e.g. from the settle phase
    /// (proprioception) to the stimulation phase (SPEC.md §4). Error units of terms that
    /// are switched off become 0 at the next step.
    pub fn set_modality(&mut self, modality: Modality) {
        self.modality = modality;
    }

    /// The forward model g_v.
    #[must_use]
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The current state.
    #[must_use]
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Sets every error unit to its equilibrium for these sensations at the current belief
    /// and prior, e = (s − g)/σ, as if the error units had settled before the belief moved
    /// (the fast-error-unit limit of predictive coding). Belief, prior and step count are
    /// unchanged; g_t, g_t' and the free energy are re-evaluated with `s`.
    ///
    /// This matters for SPEC.md §5.1 with the paper's values (σ = λ = 1, Δt = 0.05 s): from
    /// a 0.2 rad error the belief is 0.008 rad off after 5 s when the error units start
    /// here, but 0.014 rad off (0.01 only at 5.2 s) when they start at 0.
    ///
    /// # Errors
    /// The errors of [`Sensations::validate`]; [`CoreError::Diverged`] if a value becomes
    /// non-finite (the state is then unchanged).
    pub fn equilibrate_error_units(&mut self, s: &Sensations) -> Result<&State, CoreError> {
        let n = self.config.n_joints;
        s.validate(n)?;
        let vision_read = self.vision_read || self.reads_vision(s);
        let rubber = self.current_rubber_hand(s);
        let config = &self.config;
        let active = Active::of(config, self.modality, s);
        let cur = &self.state;
        let next = &mut self.next;
        next.steps = cur.steps;
        next.belief.copy_from_slice(&cur.belief);
        next.prior.copy_from_slice(&cur.prior);
        next.offset.copy_from_slice(&cur.offset);
        next.g_v = cur.g_v;
        next.g_v_jacobian.copy_from_slice(&cur.g_v_jacobian);
        for d in 0..n {
            next.e_x[d] = (cur.belief[d] - cur.prior[d]) / config.sigma_x[d];
            next.e_p[d] = if active.proprioception {
                (s.joints_rad[d] - cur.belief[d] - cur.offset[d]) / config.sigma_p[d]
            } else {
                0.0
            };
        }
        next.e_v = match (active.own_vision, s.own_hand) {
            (true, Some(s_v)) => std::array::from_fn(|o| (s_v[o] - cur.g_v[o]) / config.sigma_v[o]),
            _ => [0.0; IMAGE_DIM],
        };
        let touch = Touch::of(config, s).map(|t| t.coupled(rubber.as_ref()));
        let g_t = touch_likelihood(config, touch, &cur.g_v);
        if active.visuo_tactile {
            match config.visuo_tactile {
                VisuoTactile::Likelihood => {
                    next.e_vt[0] = (s.touch - g_t) / config.sigma_vt[0];
                }
                VisuoTactile::GatedFusion => {
                    let target = seen_target(s, rubber.as_ref());
                    for o in 0..IMAGE_DIM {
                        next.e_vt[o] = target
                            .map_or(0.0, |o_v| g_t * (o_v[o] - cur.g_v[o]) / config.sigma_vt[o]);
                    }
                }
            }
        } else {
            next.e_vt.fill(0.0);
        }
        next.rubber_hand = match (config.rubber_hand, rubber) {
            (Some(rc), Some(r)) => Some(rubber_hand_equilibrium(&rc, active, s, r)),
            _ => None,
        };
        finish_state(config, active, touch, s, next, cur.steps)?;
        std::mem::swap(&mut self.state, &mut self.next);
        self.vision_read = vision_read;
        Ok(&self.state)
    }

    /// Advances the estimator by one explicit Euler step of Δt = `config.dt_s` with the
    /// sensations `s`, and returns the new state. Every derivative is taken at the current
    /// state (SPEC.md §1):
    ///
    /// ```text
    /// ė_x  = x̂ − μ_x − σ_x e_x
    /// ė_p  = s_p − x̂ − σ_p e_p
    /// ė_v  = s_v − g_v(x̂) − σ_v e_v
    /// ė_vt = s_t − g_t(x̂) − σ_vt e_vt                 (likelihood)
    ///      = g_t(x̂)·(o_v − g_v(x̂)) − σ_vt e_vt         (gated fusion)
    /// x̂̇   = −e_x + e_p + g_v'ᵀ e_v + g_t' e_vt         (likelihood; gated: + g_v'ᵀ e_vt)
    /// μ̇_x  = λ e_x
    /// ```
    ///
    /// With a slow level ([`EstimatorConfig::slow`]) the proprioceptive error is
    /// ė_p = s_p − x̂ − b − σ_p e_p and the offset learns, ḃ = κ (e_p − b/σ_b) (e_p = 0 while
    /// proprioception is off); without one b stays 0.
    ///
    /// With the rubber hand's latent ([`EstimatorConfig::rubber_hand`]; SPEC.md §1, "The
    /// rubber hand's estimate") r̂ takes o_v's place in g_t, g_t' and the gated fusion's
    /// drive, and r̂ and its error units step as in `rubber_hand_step`: every update at
    /// the current state, the same Euler step; where the coupling of x̂, r̂ and e_vt is stiff
    /// at the current state, m sub-steps of Δt/m with that coupling linearly implicit
    /// (`Estimator::integration`, SPEC.md §1, "Stability of the Euler step"). Without the
    /// latent the step is always the explicit one.
    ///
    /// # Errors
    /// The errors of [`Sensations::validate`] (wrong number of joint angles, non-finite
    /// values); [`CoreError::Diverged`] naming the step index (steps taken before this one)
    /// and the first term that became non-finite; the forward model's error. On error the
    /// state is unchanged.
    pub fn step(&mut self, s: &Sensations) -> Result<&State, CoreError> {
        self.step_with(s, None)
    }

    /// [`Estimator::step`] with an external drive f added to the belief's rate,
    /// ẋ̂ = … + f: the goal's attractor of reaching ([`crate::fe::Goal::drive`], SPEC.md
    /// "Reaching"), computed by the caller at the current state. `step(s)` is
    /// `step_with(s, None)`, the same arithmetic.
    ///
    /// # Errors
    /// Those of [`Estimator::step`]; [`CoreError::ShapeMismatch`] naming `drive` if it does
    /// not have n values, [`CoreError::NonFinite`] naming it if a value is not finite.
    pub fn step_driven(&mut self, s: &Sensations, drive: &[f64]) -> Result<&State, CoreError> {
        let n = self.config.n_joints;
        if drive.len() != n {
            return Err(CoreError::ShapeMismatch {
                what: "drive",
                expected: n.to_string(),
                got: drive.len().to_string(),
            });
        }
        finite("drive", drive)?;
        self.step_with(s, Some(drive))
    }

    fn step_with(&mut self, s: &Sensations, drive: Option<&[f64]>) -> Result<&State, CoreError> {
        s.validate(self.config.n_joints)?;
        let step = self.state.steps;
        let vision_read = self.vision_read || self.reads_vision(s);
        match self.integration(s) {
            Integration::Explicit => self.substep(s, drive, self.config.dt_s, false)?,
            Integration::SemiImplicit { substeps } => {
                // Sensations and drive are held over the sub-steps (they arrive once per Δt).
                let h = self.config.dt_s / substeps as f64;
                self.coupled.backup.copy_from(&self.state);
                for _ in 0..substeps {
                    if let Err(e) = self.substep(s, drive, h, true) {
                        self.state.copy_from(&self.coupled.backup);
                        return Err(e);
                    }
                }
            }
        }
        self.state.steps = step + 1;
        self.vision_read = vision_read;
        Ok(&self.state)
    }

    /// How this step integrates (SPEC.md §1, "Stability of the Euler step"): the explicit
    /// Euler step of Δt, unless the rubber hand's latent is on, the visuo-tactile coupling
    /// acts and is stiff at the current state: Δt·ρ > θ, with ρ a bound on the spectral
    /// radius of its Jacobian ([`Coupling::stiffness`]) and θ = [`SUBSTEP_STIFFNESS`], or
    /// the explicit step of its linearisation unstable ([`Coupling::explicit_stable`]).
    /// Then m = ⌈Δt·ρ/θ⌉ semi-implicit sub-steps of Δt/m (at most [`MAX_SUBSTEPS`]).
    fn integration(&self, s: &Sensations) -> Integration {
        if !self.modality.uses_vision() {
            return Integration::Explicit;
        }
        let Some(rubber) = self.current_rubber_hand(s) else {
            return Integration::Explicit;
        };
        let Some(touch) = Touch::of(&self.config, s).map(|t| t.coupled(Some(&rubber))) else {
            return Integration::Explicit;
        };
        let cur = &self.state;
        let coupling = Coupling {
            reading: self.config.visuo_tactile,
            b1: self.config.b1,
            g_t: touch_likelihood(&self.config, Some(touch), &cur.g_v),
            d: std::array::from_fn(|o| cur.g_v[o] - touch.o_v[o]),
            e_vt: &cur.e_vt,
            jacobian: &cur.g_v_jacobian,
        };
        let m = (self.config.dt_s * coupling.stiffness(&self.config.sigma_vt) / SUBSTEP_STIFFNESS)
            .ceil();
        // One explicit step resolves a coupling this slow, if it is stable on it.
        if m <= 1.0 && coupling.explicit_stable(self.config.dt_s, &self.config.sigma_vt) {
            return Integration::Explicit;
        }
        // NaN (a non-finite state fails in the step itself) and m ≤ 1 give one sub-step.
        let substeps = if m > 1.0 {
            m.min(MAX_SUBSTEPS as f64) as usize
        } else {
            1
        };
        Integration::SemiImplicit { substeps }
    }

    /// One Euler step of `dt` from the current state, with the visuo-tactile coupling of
    /// the rubber hand's latent semi-implicit if `semi_implicit` (the step index stays;
    /// `step_with` counts the step once all its sub-steps are done).
    fn substep(
        &mut self,
        s: &Sensations,
        drive: Option<&[f64]>,
        dt: f64,
        semi_implicit: bool,
    ) -> Result<(), CoreError> {
        let n = self.config.n_joints;
        let rubber = self.current_rubber_hand(s);
        let config = &self.config;
        let active = Active::of(config, self.modality, s);
        let cur = &self.state;
        let next = &mut self.next;
        let step = cur.steps;
        let jac = &cur.g_v_jacobian;

        // The likelihood and its gradient at the current belief, with this step's touch.
        // With the rubber hand's latent on, the likelihood compares g_v(x̂) with r̂, not o_v.
        // Only the likelihood reading's belief rate reads the gradient.
        let touch = Touch::of(config, s).map(|t| t.coupled(rubber.as_ref()));
        let g_t = touch_likelihood(config, touch, &cur.g_v);
        if active.visuo_tactile && config.visuo_tactile == VisuoTactile::Likelihood {
            touch_likelihood_gradient(
                config,
                touch,
                g_t,
                &cur.g_v,
                jac,
                &mut self.g_t_gradient_now,
            );
        }

        // Every per-joint array cut to n values, so that the loop indexes without checks.
        let (belief, prior, e_x, e_p, offset) = (
            &cur.belief[..n],
            &cur.prior[..n],
            &cur.e_x[..n],
            &cur.e_p[..n],
            &cur.offset[..n],
        );
        let (joints, sigma_x, sigma_p) = (
            &s.joints_rad[..n],
            &config.sigma_x[..n],
            &config.sigma_p[..n],
        );
        let rows: [&[f64]; IMAGE_DIM] = [&jac[..n], &jac[n..2 * n]];
        let gradient_now = &self.g_t_gradient_now[..n];
        // The gated fusion's error units, one per image coordinate (the likelihood reading
        // has one unit and reads the gradient instead).
        let e_vt: [f64; IMAGE_DIM] = match config.visuo_tactile {
            VisuoTactile::GatedFusion => std::array::from_fn(|o| cur.e_vt[o]),
            VisuoTactile::Likelihood => [cur.e_vt[0], 0.0],
        };
        let mut coupled_rates = self.coupled.rates.get_mut(..n);
        let (next_belief, next_prior, next_e_x) = (
            &mut next.belief[..n],
            &mut next.prior[..n],
            &mut next.e_x[..n],
        );
        let (next_e_p, next_offset) = (&mut next.e_p[..n], &mut next.offset[..n]);
        for d in 0..n {
            let mut rate = -e_x[d];
            if active.proprioception {
                rate += e_p[d];
            }
            if active.own_vision {
                rate += (0..IMAGE_DIM).map(|o| rows[o][d] * cur.e_v[o]).sum::<f64>();
            }
            if active.visuo_tactile {
                rate += match config.visuo_tactile {
                    VisuoTactile::Likelihood => gradient_now[d] * e_vt[0],
                    VisuoTactile::GatedFusion => {
                        (0..IMAGE_DIM).map(|o| rows[o][d] * e_vt[o]).sum::<f64>()
                    }
                };
            }
            if let Some(f) = drive {
                rate += f[d];
            }
            next_belief[d] = belief[d] + dt * rate;
            if let Some(rates) = coupled_rates.as_deref_mut() {
                rates[d] = rate;
            }
            // SPEC.md §1 corrects the paper's μ̇_x = μ_x + λ·e_x, which diverges: the
            // gradient of F with respect to μ_x is e_x, so μ̇_x = λ·e_x.
            next_prior[d] = prior[d] + dt * config.lambda * e_x[d];
            // The paper prints ė_x = s_x − μ_x − σ_x·e_x; s_x is the belief x̂ (SPEC.md §1).
            next_e_x[d] = e_x[d] + dt * (belief[d] - prior[d] - sigma_x[d] * e_x[d]);
            next_e_p[d] = if active.proprioception {
                e_p[d] + dt * (joints[d] - belief[d] - offset[d] - sigma_p[d] * e_p[d])
            } else {
                0.0
            };
            // The slow level (SPEC.md §1): ḃ = κ·∂F/∂b = κ·(e_p − b/σ_b).
            next_offset[d] = match &config.slow {
                Some(slow) => {
                    let e_p = if active.proprioception { e_p[d] } else { 0.0 };
                    offset[d] + dt * slow.kappa * (e_p - offset[d] / slow.sigma_b)
                }
                None => offset[d],
            };
        }
        next.e_v = match (active.own_vision, s.own_hand) {
            (true, Some(s_v)) => std::array::from_fn(|o| {
                cur.e_v[o] + dt * (s_v[o] - cur.g_v[o] - config.sigma_v[o] * cur.e_v[o])
            }),
            _ => [0.0; IMAGE_DIM],
        };
        // The rates of e_vt go after those of x̂ and r̂ in the coupled scratch.
        let e_vt_rates = self
            .coupled
            .rates
            .get_mut(n + IMAGE_DIM..)
            .unwrap_or_default();
        if active.visuo_tactile {
            match config.visuo_tactile {
                VisuoTactile::Likelihood => {
                    let e = cur.e_vt[0];
                    let rate = s.touch - g_t - config.sigma_vt[0] * e;
                    next.e_vt[0] = e + dt * rate;
                    if let Some(r) = e_vt_rates.first_mut() {
                        *r = rate;
                    }
                }
                VisuoTactile::GatedFusion => {
                    let target = seen_target(s, rubber.as_ref());
                    for o in 0..IMAGE_DIM {
                        // Without a seen touch the gate is 0 (g_t = 0) and the unit decays.
                        let drive = target.map_or(0.0, |o_v| g_t * (o_v[o] - cur.g_v[o]));
                        let e = cur.e_vt[o];
                        let rate = drive - config.sigma_vt[o] * e;
                        next.e_vt[o] = e + dt * rate;
                        if let Some(r) = e_vt_rates.get_mut(o) {
                            *r = rate;
                        }
                    }
                }
            }
        } else {
            next.e_vt.fill(0.0);
        }

        next.rubber_hand = match (config.rubber_hand, rubber) {
            (Some(rc), Some(r)) => {
                let coupling = RubberCoupling {
                    active,
                    reading: config.visuo_tactile,
                    b1: config.b1,
                    g_t,
                    g_v: cur.g_v,
                    e_vt: &cur.e_vt,
                };
                let (stepped, rates) = rubber_hand_step(&rc, dt, s, r, &coupling);
                // The visuo-tactile coupling of x̂, r̂ and e_vt is stiff at the paper's
                // b1 and a1 (explicit Euler swings r̂ by tens of cm there): where its
                // explicit step is unstable, those three take the semi-implicit step
                // (SPEC.md §1, "Stability of the Euler step").
                match touch {
                    Some(t) if semi_implicit && active.visuo_tactile => {
                        self.coupled.rates[n..n + IMAGE_DIM].copy_from_slice(&rates);
                        let coupling = Coupling {
                            reading: config.visuo_tactile,
                            b1: config.b1,
                            g_t,
                            d: std::array::from_fn(|o| cur.g_v[o] - t.o_v[o]),
                            e_vt: &cur.e_vt,
                            jacobian: jac,
                        };
                        self.coupled
                            .semi_implicit(&coupling, dt)
                            .ok_or(CoreError::Diverged {
                                step,
                                term: "rubber_hand.coupling",
                            })?;
                        let rates = &self.coupled.rates;
                        let mut stepped = stepped;
                        for ((x, x0), rate) in next.belief.iter_mut().zip(&cur.belief).zip(rates) {
                            *x = x0 + dt * rate;
                        }
                        for o in 0..IMAGE_DIM {
                            stepped.estimate[o] = r.estimate[o] + dt * rates[n + o];
                        }
                        for (k, e) in next.e_vt.iter_mut().enumerate() {
                            *e = cur.e_vt[k] + dt * rates[n + IMAGE_DIM + k];
                        }
                        Some(stepped)
                    }
                    _ => Some(stepped),
                }
            }
            _ => None,
        };

        let divergence = |term| CoreError::Diverged { step, term };
        if let Some(r) = &next.rubber_hand {
            for (term, values) in [
                ("rubber_hand.estimate", &r.estimate),
                ("rubber_hand.e_r", &r.e_r),
                ("rubber_hand.e_o", &r.e_o),
            ] {
                if !all_finite(values) {
                    return Err(divergence(term));
                }
            }
        }
        let terms = [
            ("belief", next.belief.as_slice()),
            ("prior", &next.prior),
            ("e_x", &next.e_x),
            ("e_p", &next.e_p),
            ("e_v", &next.e_v),
            ("e_vt", &next.e_vt),
            ("proprioceptive_offset", &next.offset),
        ];
        // Each term tested without a branch per value; the first non-finite one is named.
        if let Some((term, _)) = terms.iter().find(|(_, values)| !all_finite(values)) {
            return Err(divergence(term));
        }
        self.model
            .value_and_jacobian(&next.belief, &mut next.g_v, &mut next.g_v_jacobian)?;
        finish_state(config, active, touch, s, next, step)?;
        next.steps = step;
        std::mem::swap(&mut self.state, &mut self.next);
        Ok(())
    }

    /// Runs [`Estimator::step`] over a series of sensations and records every step. The
    /// trace is allocated once, before the first step; the steps allocate nothing.
    ///
    /// # Errors
    /// The first error of a step (its index is in [`CoreError::Diverged`]); the state is
    /// then that before the failing step.
    pub fn run(&mut self, series: &[Sensations]) -> Result<Trace, CoreError> {
        let mut trace = self.empty_trace(series.len());
        for s in series {
            let state = self.step(s)?;
            trace.push(state);
        }
        Ok(trace)
    }

    /// [`Estimator::run`] over `rows` steps whose sensations `fill(k, sensations)` writes
    /// into the one reused `sensations` (e.g. from columns of arrays), so that no series of
    /// sensations needs to exist. Allocates as `run` does.
    ///
    /// # Errors
    /// As [`Estimator::run`].
    pub fn run_filled(
        &mut self,
        rows: usize,
        sensations: &mut Sensations,
        mut fill: impl FnMut(usize, &mut Sensations),
    ) -> Result<Trace, CoreError> {
        let mut trace = self.empty_trace(rows);
        for k in 0..rows {
            fill(k, sensations);
            let state = self.step(sensations)?;
            trace.push(state);
        }
        Ok(trace)
    }

    /// The rubber hand's latent this step starts from: the current one, or, with the
    /// latent on and not yet started, r̂ = μ_r = the first o_v received (whatever the
    /// modality: the seen hand's prior comes from its first sight). `None` while off or
    /// before any o_v. Computed, not stored, so that a failing step leaves the state
    /// unchanged.
    fn current_rubber_hand(&self, s: &Sensations) -> Option<RubberHandState> {
        self.config.rubber_hand?;
        self.state
            .rubber_hand
            .or_else(|| s.seen_touch.map(RubberHandState::at))
    }

    /// An empty trace with room for `rows` steps from the current state, for a caller's
    /// own loop over [`Estimator::step`] ([`Trace::push`] each returned state).
    #[must_use]
    pub fn empty_trace(&self, rows: usize) -> Trace {
        let trace = Trace::with_capacity(
            self.config.n_joints,
            self.config.visuo_tactile.error_units(),
            self.config.dt_s,
            self.state.steps,
            rows,
        );
        if self.config.rubber_hand.is_some() {
            trace.with_rubber_hand(rows)
        } else {
            trace
        }
    }
}

/// Fills g_t, g_t' and the free energy of `state` (whose belief, prior, error units, g_v
/// and Jacobian are set) for the sensations `s`, and checks that everything is finite;
/// `step` is the index a [`CoreError::Diverged`] reports.
fn finish_state(
    config: &EstimatorConfig,
    active: Active,
    touch: Option<Touch>,
    s: &Sensations,
    state: &mut State,
    step: usize,
) -> Result<(), CoreError> {
    let divergence = |term| CoreError::Diverged { step, term };
    if !all_finite(&state.g_v) {
        return Err(divergence("g_v"));
    }
    if !all_finite(&state.g_v_jacobian) {
        return Err(divergence("g_v_jacobian"));
    }
    let touch = touch.map(|t| t.coupled(state.rubber_hand.as_ref()));
    state.g_t = touch_likelihood(config, touch, &state.g_v);
    touch_likelihood_gradient(
        config,
        touch,
        state.g_t,
        &state.g_v,
        &state.g_v_jacobian,
        &mut state.g_t_gradient,
    );
    state.free_energy = free_energy(config, active, state, s);
    if !state.g_t.is_finite() {
        return Err(divergence("g_t"));
    }
    if !all_finite(&state.g_t_gradient) {
        return Err(divergence("g_t_gradient"));
    }
    if !state.free_energy.is_finite() {
        return Err(divergence("free_energy"));
    }
    Ok(())
}

/// The parts of the paper's visuo-tactile likelihood (eq. "touch") that are fixed within a
/// step: the seen touch o_v and the factor s_t·a1·a2·exp(−b2·δ²). `None` when g_t = 0
/// whatever the belief: no seen touch, no synchrony, or no touch (s_t = 0).
#[derive(Debug, Clone, Copy)]
struct Touch {
    o_v: [f64; IMAGE_DIM],
    scale: f64,
}

impl Touch {
    fn of(config: &EstimatorConfig, s: &Sensations) -> Option<Self> {
        let (Some(o_v), Some(delta)) = (s.seen_touch, s.synchrony_s) else {
            return None;
        };
        let scale = s.touch * config.a1 * config.a2 * (-config.b2 * delta * delta).exp();
        (scale != 0.0).then_some(Self { o_v, scale })
    }

    /// With the rubber hand's latent, the seen location compared with g_v(x̂) is r̂.
    fn coupled(self, rubber: Option<&RubberHandState>) -> Self {
        match rubber {
            Some(r) => Self {
                o_v: r.estimate,
                ..self
            },
            None => self,
        }
    }
}

/// The seen location the gated fusion compares with g_v(x̂): r̂ with the rubber hand's
/// latent on (while o_v is seen), else o_v.
fn seen_target(s: &Sensations, rubber: Option<&RubberHandState>) -> Option<[f64; IMAGE_DIM]> {
    s.seen_touch.map(|o_v| rubber.map_or(o_v, |r| r.estimate))
}

/// What the visuo-tactile term gives the rubber hand's update, at the current state.
struct RubberCoupling<'a> {
    active: Active,
    reading: VisuoTactile,
    b1: f64,
    g_t: f64,
    g_v: [f64; IMAGE_DIM],
    e_vt: &'a [f64],
}

/// One Euler step of the rubber hand's latent (SPEC.md §1, "The rubber hand's estimate"):
///
/// ```text
/// ė_r = r̂ − μ_r − σ_r e_r
/// ė_o = o_v − r̂ − σ_o e_o                               (while the fake arm is seen)
/// r̂̇  = −e_r + e_o + g_t·2·b1·(g_v(x̂) − r̂)·e_vt         (likelihood)
///                  − e_vt                               (gated fusion)
/// ```
///
/// Returns the stepped latent and the rate r̂̇ (for the semi-implicit step of the coupling).
fn rubber_hand_step(
    rc: &RubberHandConfig,
    dt: f64,
    s: &Sensations,
    r: RubberHandState,
    coupling: &RubberCoupling<'_>,
) -> (RubberHandState, [f64; IMAGE_DIM]) {
    let seen = s.seen_touch.filter(|_| coupling.active.visuo_tactile);
    let mut next = r;
    let mut rates = [0.0; IMAGE_DIM];
    for o in 0..IMAGE_DIM {
        let mut rate = -r.e_r[o];
        if seen.is_some() {
            rate += r.e_o[o];
        }
        if coupling.active.visuo_tactile {
            rate += match coupling.reading {
                VisuoTactile::Likelihood => {
                    coupling.g_t
                        * 2.0
                        * coupling.b1
                        * (coupling.g_v[o] - r.estimate[o])
                        * coupling.e_vt[0]
                }
                VisuoTactile::GatedFusion => -coupling.e_vt[o],
            };
        }
        next.estimate[o] = r.estimate[o] + dt * rate;
        rates[o] = rate;
        next.e_r[o] = r.e_r[o] + dt * (r.estimate[o] - r.prior[o] - rc.sigma_r * r.e_r[o]);
        next.e_o[o] = match seen {
            Some(o_v) => r.e_o[o] + dt * (o_v[o] - r.estimate[o] - rc.sigma_o * r.e_o[o]),
            None => 0.0,
        };
    }
    (next, rates)
}

/// What the semi-implicit step of the visuo-tactile coupling needs, at the current state:
/// d = g_v(x̂) − r̂, g_t, e_vt and g_v′(x̂) (row-major 2×n).
struct Coupling<'a> {
    reading: VisuoTactile,
    b1: f64,
    g_t: f64,
    d: [f64; IMAGE_DIM],
    e_vt: &'a [f64],
    jacobian: &'a [f64],
}

impl Coupling<'_> {
    /// The eigenvalues of the coupling's 2×2 curvature along d and across d:
    /// likelihood K = −e_vt·2·b1·g_t·(I − 2·b1·d·dᵀ), gated fusion H = g_t·(I − 2·b1·d·dᵀ).
    fn curvature(&self) -> (f64, f64) {
        let norm2 = self.d[0] * self.d[0] + self.d[1] * self.d[1];
        let across = match self.reading {
            VisuoTactile::Likelihood => -self.e_vt[0] * 2.0 * self.b1 * self.g_t,
            VisuoTactile::GatedFusion => self.g_t,
        };
        (across * (1.0 - 2.0 * self.b1 * norm2), across)
    }

    /// The coupling's metric G = D·Dᵀ = g_v′·g_v′ᵀ + I (2×2): x̂ and r̂ move d = g_v(x̂) − r̂
    /// through it.
    fn metric(&self) -> [[f64; IMAGE_DIM]; IMAGE_DIM] {
        let n = self.jacobian.len() / IMAGE_DIM;
        std::array::from_fn(|a| {
            std::array::from_fn(|b| {
                let pp: f64 = (0..n)
                    .map(|j| self.jacobian[a * n + j] * self.jacobian[b * n + j])
                    .sum();
                pp + if a == b { 1.0 } else { 0.0 }
            })
        })
    }

    /// The coupling's linearisation at the current state on d = g_v(x̂) − r̂ and e_vt, with
    /// each error unit's decay σ_vt (x̂ and r̂ directions that leave d unchanged are not
    /// moved by the coupling, eigenvalue 0, left out):
    ///
    /// ```text
    /// likelihood:   [[K·G, −f], [fᵀ·G, −σ_vt]]
    /// gated fusion: [[0, I], [−H·G, −σ_vt·I]]
    /// ```
    ///
    /// with K, H as in [`CoupledScratch::semi_implicit`]; `damped` replaces them by their
    /// parts K₋ and H₊ that the semi-implicit step takes implicitly.
    fn linearisation(
        &self,
        sigma_vt: &[f64; IMAGE_DIM],
        damped: bool,
    ) -> (super::stability::Matrix, usize) {
        let g = self.metric();
        let (along, across) = self.curvature();
        let mut a = [[0.0; super::stability::MAX_DIM]; super::stability::MAX_DIM];
        let dim = match self.reading {
            VisuoTactile::Likelihood => {
                let k = if damped {
                    symmetric_along(self.d, along.min(0.0), across.min(0.0))
                } else {
                    symmetric_along(self.d, along, across)
                };
                for i in 0..IMAGE_DIM {
                    let f = 2.0 * self.b1 * self.g_t * self.d[i];
                    for j in 0..IMAGE_DIM {
                        a[i][j] = (0..IMAGE_DIM).map(|l| k[i][l] * g[l][j]).sum();
                        a[IMAGE_DIM][j] += f * g[i][j];
                    }
                    a[i][IMAGE_DIM] = -f;
                }
                a[IMAGE_DIM][IMAGE_DIM] = -sigma_vt[0];
                IMAGE_DIM + 1
            }
            VisuoTactile::GatedFusion => {
                let h = if damped {
                    symmetric_along(self.d, along.max(0.0), across.max(0.0))
                } else {
                    symmetric_along(self.d, along, across)
                };
                for i in 0..IMAGE_DIM {
                    a[i][IMAGE_DIM + i] = 1.0;
                    for j in 0..IMAGE_DIM {
                        a[IMAGE_DIM + i][j] =
                            -(0..IMAGE_DIM).map(|l| h[i][l] * g[l][j]).sum::<f64>();
                    }
                    a[IMAGE_DIM + i][IMAGE_DIM + i] = -sigma_vt[i];
                }
                2 * IMAGE_DIM
            }
        };
        (a, dim)
    }

    /// Whether the explicit Euler step of `dt` is stable on the coupling's damped part
    /// ([`Coupling::linearisation`]): the spectral radius of its Euler map at most 1.
    fn explicit_stable(&self, dt: f64, sigma_vt: &[f64; IMAGE_DIM]) -> bool {
        let (a, dim) = self.linearisation(sigma_vt, true);
        // Directions of d the coupling does not move (K₋ = 0 where it only pushes apart,
        // or no touch) are eigenvalues 1 of the map: neutral, not unstable.
        super::stability::euler_within(&a, dim, dt, 1.0 + 1e-9)
    }

    /// The coupling's stiffness ρ (1/s): the spectral radius of its whole linearisation
    /// ([`Coupling::linearisation`], the locally unstable part included: its growth needs
    /// the sub-steps as much as the damped part does).
    fn stiffness(&self, sigma_vt: &[f64; IMAGE_DIM]) -> f64 {
        let (a, dim) = self.linearisation(sigma_vt, false);
        super::stability::spectral_radius(&a, dim)
    }
}

/// How one step of the estimator integrates ([`Estimator::integration`]).
#[derive(Debug, Clone, Copy)]
enum Integration {
    /// One explicit Euler step of Δt (the paper's model, and wherever it is stable).
    Explicit,
    /// `substeps` steps of Δt/`substeps`, the rubber hand's coupling semi-implicit.
    SemiImplicit { substeps: usize },
}

/// θ of [`Estimator::integration`]: the largest Δt·ρ of the coupling's linearisation in
/// one sub-step. The semi-implicit step is stable at any Δt·ρ; the sub-steps keep it
/// accurate where the coupling is fast (a capture of r̂ by the own hand takes about 0.1 s
/// at the paper's b1 and a1). Chosen by measurement: with θ = ¼ the paper's coupling in
/// the world follows a world sampled 10 times finer (SPEC.md §1, "Stability of the Euler
/// step").
const SUBSTEP_STIFFNESS: f64 = 0.25;

/// The most sub-steps one step takes (Δt·ρ ≤ 64 at θ = ¼; in the world at the paper's
/// values Δt·ρ reaches 12.4, 50 sub-steps). Beyond it the step stays stable (the stiff,
/// damped part is semi-implicit), only less accurate.
const MAX_SUBSTEPS: usize = 256;

/// The rates of y = (x̂, r̂, e_vt) and the matrix of their semi-implicit step, and the state
/// a failing sub-step restores, reused every step (allocated once with the rubber hand's
/// latent on; empty without it).
#[derive(Debug, Clone)]
struct CoupledScratch {
    n: usize,
    /// ẏ at the current state (n + 2 + error units values).
    rates: Vec<f64>,
    /// I − Δt·J, row-major, factorised in place.
    matrix: Vec<f64>,
    /// The state before the first sub-step.
    backup: State,
}

impl CoupledScratch {
    fn new(n: usize, n_vt: usize, latent: bool) -> Self {
        let size = if latent { n + IMAGE_DIM + n_vt } else { 0 };
        Self {
            n,
            rates: vec![0.0; size],
            matrix: vec![0.0; size * size],
            backup: State::new(n, n_vt),
        }
    }

    /// Replaces the rates ẏ by (I − ½Δt·J)⁻¹·ẏ, so that y + Δt·(new rates) is one
    /// linearly implicit step of the visuo-tactile coupling with the trapezoidal weight ½ (a
    /// Rosenbrock–W step: on the linearised coupling, ẏ = J·y, it is the trapezoidal rule
    /// (I − ½Δt·J)⁻¹·(I + ½Δt·J)). J is the coupling's Jacobian with respect to y at the
    /// current state, with g_v′ held and its locally unstable part left out (SPEC.md §1,
    /// "Stability of the Euler step"). With z = (x̂, r̂), d = g_v(x̂) − r̂ and
    /// D = ∂d/∂z = [g_v′, −I]:
    ///
    /// ```text
    /// likelihood:   ż ∋ −Dᵀ·f·e_vt,  ė_vt ∋ −g_t,  f = 2·b1·g_t·d = −∂g_t/∂d
    ///               J = [[Dᵀ·K₋·D, −Dᵀ·f], [fᵀ·D, 0]],  K = −e_vt·∂f/∂d, K₋ its part ≤ 0
    /// gated fusion: ż ∋ Dᵀ·e_vt,  ė_vt ∋ −g_t·d
    ///               J = [[0, Dᵀ], [−H₊·D, 0]],  H = ∂(g_t·d)/∂d, H₊ its part ≥ 0
    /// ```
    ///
    /// with ∂f/∂d = 2·b1·g_t·(I − 2·b1·d·dᵀ) and H = g_t·(I − 2·b1·d·dᵀ), whose eigenvalues
    /// along d are those times (1 − 2·b1·‖d‖²) and across d those times 1. The symmetric
    /// part of the likelihood's J is ≤ 0 (its coupling between z and e_vt is
    /// antisymmetric), and the gated J's eigenvalues are ±i·√η with η ≥ 0 the eigenvalues
    /// of H₊·D·Dᵀ, so every eigenvalue s of J has Re s ≤ 0: I − ½Δt·J is invertible and
    /// |1 + ½Δt·s| ≤ |1 − ½Δt·s|, the step does not amplify what the coupling damps, at any
    /// stiffness (A-stability). The weight ½ is second-order on the coupling; backward
    /// Euler's weight 1 damps its oscillation artificially (measured with the gated fit of
    /// preset `calibrated-localisation`: 24 % of r̂'s excursion off the RK4 truth against
    /// 14 %, `fe_rubber_hand_stiff.rs`). The part left out (beyond the likelihood's
    /// inflection, 2·b1·‖d‖² > 1, where the coupling itself pushes the estimates apart)
    /// stays explicit, as does each error unit's own decay (−σ_vt·e_vt; Δt·σ < 2 is
    /// checked).
    fn semi_implicit(&mut self, c: &Coupling<'_>, dt: f64) -> Option<()> {
        let h = 0.5 * dt;
        let n = self.n;
        let z = n + IMAGE_DIM;
        let size = self.rates.len();
        // D = [g_v′, −I], 2 × z.
        let big_d = |o: usize, j: usize| -> f64 {
            if j < n {
                c.jacobian[o * n + j]
            } else if j - n == o {
                -1.0
            } else {
                0.0
            }
        };
        let symmetric = |along, across| symmetric_along(c.d, along, across);
        let (along, across) = c.curvature();
        let m = &mut self.matrix;
        m.fill(0.0);
        match c.reading {
            VisuoTactile::Likelihood => {
                let k_minus = symmetric(along.min(0.0), across.min(0.0));
                let f: [f64; IMAGE_DIM] = std::array::from_fn(|o| 2.0 * c.b1 * c.g_t * c.d[o]);
                for i in 0..z {
                    for j in 0..z {
                        // (Dᵀ·K₋·D)_ij.
                        let jij: f64 = (0..IMAGE_DIM)
                            .map(|a| {
                                (0..IMAGE_DIM)
                                    .map(|b| big_d(a, i) * k_minus[a][b] * big_d(b, j))
                                    .sum::<f64>()
                            })
                            .sum();
                        m[i * size + j] = -h * jij;
                    }
                    let dtf: f64 = (0..IMAGE_DIM).map(|o| big_d(o, i) * f[o]).sum();
                    // J[i][e] = −(Dᵀf)_i, J[e][i] = (fᵀD)_i.
                    m[i * size + z] = h * dtf;
                    m[z * size + i] = -h * dtf;
                }
            }
            VisuoTactile::GatedFusion => {
                let h_plus = symmetric(along.max(0.0), across.max(0.0));
                for i in 0..z {
                    for o in 0..IMAGE_DIM {
                        // J[i][e_o] = D[o][i]; J[e_o][i] = −(H₊·D)[o][i].
                        m[i * size + z + o] = -h * big_d(o, i);
                        let hd: f64 = (0..IMAGE_DIM).map(|b| h_plus[o][b] * big_d(b, i)).sum();
                        m[(z + o) * size + i] = h * hd;
                    }
                }
            }
        }
        for i in 0..size {
            m[i * size + i] += 1.0;
        }
        solve_in_place(m, &mut self.rates)
    }
}

/// The symmetric 2×2 with eigenvalue `along` along d and `across` across d (`across`·I at
/// d = 0).
fn symmetric_along(d: [f64; IMAGE_DIM], along: f64, across: f64) -> [[f64; IMAGE_DIM]; IMAGE_DIM] {
    let norm2 = d[0] * d[0] + d[1] * d[1];
    std::array::from_fn(|a| {
        std::array::from_fn(|b| {
            let identity = if a == b { across } else { 0.0 };
            if norm2 > 0.0 {
                identity + (along - across) * d[a] * d[b] / norm2
            } else {
                identity
            }
        })
    })
}

/// Solves A·x = b for a small dense row-major A (destroyed) by Gaussian elimination with
/// partial pivoting; x replaces b. `None` if a pivot is zero or not finite.
fn solve_in_place(a: &mut [f64], b: &mut [f64]) -> Option<()> {
    let size = b.len();
    for col in 0..size {
        let pivot_row = (col..size)
            .max_by(|&i, &j| a[i * size + col].abs().total_cmp(&a[j * size + col].abs()))?;
        let pivot = a[pivot_row * size + col];
        if !(pivot.is_finite() && pivot != 0.0) {
            return None;
        }
        if pivot_row != col {
            for j in 0..size {
                a.swap(col * size + j, pivot_row * size + j);
            }
            b.swap(col, pivot_row);
        }
        for row in col + 1..size {
            let factor = a[row * size + col] / pivot;
            if factor != 0.0 {
                for j in col..size {
                    a[row * size + j] -= factor * a[col * size + j];
                }
                b[row] -= factor * b[col];
            }
        }
    }
    for col in (0..size).rev() {
        let sum: f64 = (col + 1..size).map(|j| a[col * size + j] * b[j]).sum();
        b[col] = (b[col] - sum) / a[col * size + col];
    }
    Some(())
}

/// The rubber hand's error units at their equilibrium for `s` at r̂ (see
/// [`Estimator::equilibrate_error_units`]).
fn rubber_hand_equilibrium(
    rc: &RubberHandConfig,
    active: Active,
    s: &Sensations,
    r: RubberHandState,
) -> RubberHandState {
    let seen = s.seen_touch.filter(|_| active.visuo_tactile);
    RubberHandState {
        e_r: std::array::from_fn(|o| (r.estimate[o] - r.prior[o]) / rc.sigma_r),
        e_o: std::array::from_fn(|o| seen.map_or(0.0, |o_v| (o_v[o] - r.estimate[o]) / rc.sigma_o)),
        ..r
    }
}

/// g_t = s_t·a1·exp(−b1·‖g_v − o_v‖²)·a2·exp(−b2·δ²); 0 without a touch.
fn touch_likelihood(config: &EstimatorConfig, touch: Option<Touch>, g_v: &[f64; IMAGE_DIM]) -> f64 {
    touch.map_or(0.0, |t| {
        let distance2: f64 = (0..IMAGE_DIM).map(|o| (g_v[o] - t.o_v[o]).powi(2)).sum();
        t.scale * (-config.b1 * distance2).exp()
    })
}

/// g_t'(x̂) = g_t·(−2·b1)·(g_v − o_v)ᵀ·g_v' into `out` (n values); 0 without a touch.
fn touch_likelihood_gradient(
    config: &EstimatorConfig,
    touch: Option<Touch>,
    g_t: f64,
    g_v: &[f64; IMAGE_DIM],
    jacobian: &[f64],
    out: &mut [f64],
) {
    let n = out.len();
    match touch {
        Some(t) => {
            let scale = -2.0 * config.b1 * g_t;
            let rows: [&[f64]; IMAGE_DIM] = [&jacobian[..n], &jacobian[n..2 * n]];
            for (d, out_d) in out.iter_mut().enumerate() {
                *out_d = scale
                    * (0..IMAGE_DIM)
                        .map(|o| (g_v[o] - t.o_v[o]) * rows[o][d])
                        .sum::<f64>();
            }
        }
        None => out.fill(0.0),
    }
}

/// −F (SPEC.md §1) of `state` for the sensations `s`, over the active terms.
fn free_energy(config: &EstimatorConfig, active: Active, state: &State, s: &Sensations) -> f64 {
    let n = config.n_joints;
    let (belief, prior, offset) = (&state.belief[..n], &state.prior[..n], &state.offset[..n]);
    let (joints, sigma_x, sigma_p) = (
        &s.joints_rad[..n],
        &config.sigma_x[..n],
        &config.sigma_p[..n],
    );
    let mut total = 0.0;
    for d in 0..n {
        total += (belief[d] - prior[d]).powi(2) / (2.0 * sigma_x[d]);
        if active.proprioception {
            total += (joints[d] - belief[d] - offset[d]).powi(2) / (2.0 * sigma_p[d]);
        }
        if let Some(slow) = &config.slow {
            total += offset[d].powi(2) / (2.0 * slow.sigma_b);
        }
    }
    if let (true, Some(s_v)) = (active.own_vision, s.own_hand) {
        total += squared_errors(&s_v, &state.g_v, &config.sigma_v);
    }
    if active.visuo_tactile {
        match config.visuo_tactile {
            VisuoTactile::Likelihood => {
                total += (s.touch - state.g_t).powi(2) / (2.0 * config.sigma_vt[0]);
            }
            VisuoTactile::GatedFusion => {
                // The gate g_t is the precision's weight (SPEC.md §1, GatedFusion).
                if let Some(o_v) = seen_target(s, state.rubber_hand.as_ref()) {
                    total += state.g_t * squared_errors(&o_v, &state.g_v, &config.sigma_vt);
                }
            }
        }
    }
    if let (Some(rc), Some(r)) = (&config.rubber_hand, &state.rubber_hand) {
        total += squared_errors(&r.estimate, &r.prior, &[rc.sigma_r; IMAGE_DIM]);
        if let (true, Some(o_v)) = (active.visuo_tactile, s.seen_touch) {
            total += squared_errors(&o_v, &r.estimate, &[rc.sigma_o; IMAGE_DIM]);
        }
    }
    total
}

/// Σ_o (s_o − g_o)²/2σ_o over the image coordinates.
fn squared_errors(s: &[f64; IMAGE_DIM], g: &[f64; IMAGE_DIM], sigma: &[f64; IMAGE_DIM]) -> f64 {
    s.iter()
        .zip(g)
        .zip(sigma)
        .map(|((s, g), sigma)| (s - g).powi(2) / (2.0 * sigma))
        .sum()
}

#[cfg(test)]
mod tests {
    //! The semi-implicit step of the rubber hand's coupling against its Jacobian taken by
    //! finite differences of the coupling's rates as SPEC.md §1 writes them, faer's
    //! eigenvalues and faer's LU: the stiffness (the sub-steps' count), the explicit step's
    //! stability test and the linearly implicit solve.

    use super::{CoupledScratch, Coupling, IMAGE_DIM, solve_in_place};
    use crate::fe::VisuoTactile;
    use faer::Mat;
    use faer::linalg::solvers::Solve;

    const N: usize = 3;
    const Z: usize = N + IMAGE_DIM;

    struct Case {
        reading: VisuoTactile,
        b1: f64,
        /// g_t = amplitude·exp(−b1·‖d‖²): the touch likelihood's dependence on d.
        amplitude: f64,
        d: [f64; IMAGE_DIM],
        e_vt: Vec<f64>,
        sigma_vt: [f64; IMAGE_DIM],
        /// g_v′, row-major 2 × N.
        jacobian: Vec<f64>,
    }

    impl Case {
        fn n_vt(&self) -> usize {
            self.e_vt.len()
        }
        fn g_t(&self, d: [f64; IMAGE_DIM]) -> f64 {
            self.amplitude * (-self.b1 * (d[0] * d[0] + d[1] * d[1])).exp()
        }
        /// D = ∂d/∂z = [g_v′, −I].
        fn big_d(&self, o: usize, j: usize) -> f64 {
            if j < N {
                self.jacobian[o * N + j]
            } else if j - N == o {
                -1.0
            } else {
                0.0
            }
        }
        fn coupling(&self) -> Coupling<'_> {
            Coupling {
                reading: self.reading,
                b1: self.b1,
                g_t: self.g_t(self.d),
                d: self.d,
                e_vt: &self.e_vt,
                jacobian: &self.jacobian,
            }
        }
        /// The coupling's rates at y = (δz, e_vt), δz a move of z = (x̂, r̂) that takes d to
        /// d + D·δz (g_v′ held); likelihood ż = −Dᵀ·f·e_vt, ė_vt = −g_t − σ·e_vt with f = 2·b1·g_t·d = −∂g_t/∂d;
        /// gated fusion ż = Dᵀ·e_vt, ė_vt = −g_t·d − σ·e_vt.
        fn rates(&self, y: &[f64]) -> Vec<f64> {
            let d: [f64; IMAGE_DIM] = std::array::from_fn(|o| {
                self.d[o] + (0..Z).map(|j| self.big_d(o, j) * y[j]).sum::<f64>()
            });
            let e = &y[Z..];
            let g = self.g_t(d);
            let mut out = vec![0.0; y.len()];
            match self.reading {
                VisuoTactile::Likelihood => {
                    let f: [f64; IMAGE_DIM] = std::array::from_fn(|o| 2.0 * self.b1 * g * d[o]);
                    for (j, r) in out.iter_mut().enumerate().take(Z) {
                        *r = -(0..IMAGE_DIM).map(|o| self.big_d(o, j) * f[o]).sum::<f64>() * e[0];
                    }
                    out[Z] = -g - self.sigma_vt[0] * e[0];
                }
                VisuoTactile::GatedFusion => {
                    for (j, r) in out.iter_mut().enumerate().take(Z) {
                        *r = (0..IMAGE_DIM).map(|o| self.big_d(o, j) * e[o]).sum();
                    }
                    for o in 0..IMAGE_DIM {
                        out[Z + o] = -g * d[o] - self.sigma_vt[o] * e[o];
                    }
                }
            }
            out
        }
        /// The Jacobian of `rates` at y = (0, e_vt), central differences.
        fn jacobian_fd(&self) -> Mat<f64> {
            let size = Z + self.n_vt();
            let mut y0 = vec![0.0; size];
            y0[Z..].copy_from_slice(&self.e_vt);
            let h = 1e-6;
            let mut j = Mat::<f64>::zeros(size, size);
            for c in 0..size {
                let (mut up, mut down) = (y0.clone(), y0.clone());
                up[c] += h;
                down[c] -= h;
                let (a, b) = (self.rates(&up), self.rates(&down));
                for r in 0..size {
                    j[(r, c)] = (a[r] - b[r]) / (2.0 * h);
                }
            }
            j
        }
        /// The Jacobian with the 2×2 curvature block (K = −e_vt·∂f/∂d, or H = ∂(g_t·d)/∂d,
        /// taken by differences) replaced by `part` of it (its eigenvalues mapped by
        /// `part`), and each error unit's decay kept if `decay`.
        fn jacobian_with(&self, part: impl Fn(f64) -> f64, decay: bool) -> Mat<f64> {
            let h = 1e-6;
            let field = |d: [f64; IMAGE_DIM]| -> [f64; IMAGE_DIM] {
                let g = self.g_t(d);
                match self.reading {
                    VisuoTactile::Likelihood => {
                        std::array::from_fn(|o| -self.e_vt[0] * 2.0 * self.b1 * g * d[o])
                    }
                    VisuoTactile::GatedFusion => std::array::from_fn(|o| g * d[o]),
                }
            };
            let mut c = [[0.0; IMAGE_DIM]; IMAGE_DIM];
            for b in 0..IMAGE_DIM {
                let (mut up, mut down) = (self.d, self.d);
                up[b] += h;
                down[b] -= h;
                let (fu, fd) = (field(up), field(down));
                for a in 0..IMAGE_DIM {
                    c[a][b] = (fu[a] - fd[a]) / (2.0 * h);
                }
            }
            let c = map_symmetric(c, part);
            let size = Z + self.n_vt();
            let g = self.g_t(self.d);
            let mut j = Mat::<f64>::zeros(size, size);
            for r in 0..Z {
                match self.reading {
                    VisuoTactile::Likelihood => {
                        let f: [f64; IMAGE_DIM] =
                            std::array::from_fn(|o| 2.0 * self.b1 * g * self.d[o]);
                        for col in 0..Z {
                            j[(r, col)] = (0..IMAGE_DIM)
                                .map(|a| {
                                    (0..IMAGE_DIM)
                                        .map(|b| self.big_d(a, r) * c[a][b] * self.big_d(b, col))
                                        .sum::<f64>()
                                })
                                .sum();
                        }
                        let dtf: f64 = (0..IMAGE_DIM).map(|o| self.big_d(o, r) * f[o]).sum();
                        j[(r, Z)] = -dtf;
                        j[(Z, r)] = dtf;
                    }
                    VisuoTactile::GatedFusion => {
                        for o in 0..IMAGE_DIM {
                            j[(r, Z + o)] = self.big_d(o, r);
                            j[(Z + o, r)] = -(0..IMAGE_DIM)
                                .map(|b| c[o][b] * self.big_d(b, r))
                                .sum::<f64>();
                        }
                    }
                }
            }
            if decay {
                for k in 0..self.n_vt() {
                    j[(Z + k, Z + k)] = -self.sigma_vt[k];
                }
            }
            j
        }
    }

    /// V·part(Λ)·Vᵀ of a symmetric 2×2 (the eigen-decomposition in closed form).
    fn map_symmetric(
        m: [[f64; IMAGE_DIM]; IMAGE_DIM],
        part: impl Fn(f64) -> f64,
    ) -> [[f64; IMAGE_DIM]; IMAGE_DIM] {
        let (p, q, r) = (m[0][0], 0.5 * (m[0][1] + m[1][0]), m[1][1]);
        let mean = 0.5 * (p + r);
        let radius = (0.25 * (p - r) * (p - r) + q * q).sqrt();
        let (l1, l2) = (mean + radius, mean - radius);
        // The first eigenvector, from whichever row is better conditioned.
        let v = if (l1 - p).abs() + q.abs() >= (l1 - r).abs() + q.abs() {
            [q, l1 - p]
        } else {
            [l1 - r, q]
        };
        let norm = v[0].hypot(v[1]);
        let v = if norm > 0.0 {
            [v[0] / norm, v[1] / norm]
        } else {
            [1.0, 0.0]
        };
        let w = [-v[1], v[0]];
        let (a, b) = (part(l1), part(l2));
        std::array::from_fn(|i| std::array::from_fn(|k| a * v[i] * v[k] + b * w[i] * w[k]))
    }

    fn radius(m: &Mat<f64>) -> f64 {
        m.eigenvalues()
            .unwrap()
            .iter()
            .map(|z| z.re.hypot(z.im))
            .fold(0.0, f64::max)
    }

    fn cases() -> Vec<Case> {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut out = Vec::new();
        for k in 0..44 {
            let reading = if k % 2 == 0 {
                VisuoTactile::Likelihood
            } else {
                VisuoTactile::GatedFusion
            };
            let b1 = 5.0 + 75.0 * next();
            // ‖d‖² on both sides of the likelihood's inflection 2·b1·‖d‖² = 1.
            let radius = (next() * 2.0 / (2.0 * b1)).sqrt();
            let angle = std::f64::consts::TAU * next();
            let n_vt = if reading == VisuoTactile::Likelihood {
                1
            } else {
                2
            };
            out.push(Case {
                reading,
                b1,
                amplitude: 0.5 + 2.5 * next(),
                // The last four at d = 0: the seen touch exactly where the hand is seen.
                d: if k < 40 {
                    [radius * angle.cos(), radius * angle.sin()]
                } else {
                    [0.0; IMAGE_DIM]
                },
                e_vt: (0..n_vt).map(|_| 4.0 * next() - 2.0).collect(),
                sigma_vt: [0.5 + 2.5 * next(), 0.5 + 2.5 * next()],
                jacobian: (0..IMAGE_DIM * N).map(|_| 2.0 * next() - 1.0).collect(),
            });
        }
        out
    }

    fn max_abs_diff(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
        let mut worst = 0.0_f64;
        for r in 0..a.nrows() {
            for c in 0..a.ncols() {
                worst = worst.max((a[(r, c)] - b[(r, c)]).abs());
            }
        }
        worst
    }

    #[test]
    fn the_assembled_jacobian_is_the_coupling_rates_derivative() {
        // The reference's own check: its assembly (K or H in place) against the
        // differences of the rates themselves.
        for (k, c) in cases().iter().enumerate() {
            let fd = c.jacobian_fd();
            let assembled = c.jacobian_with(|l| l, true);
            let scale = 1.0 + radius(&fd);
            assert!(max_abs_diff(&fd, &assembled) < 1e-5 * scale, "case {k}");
        }
    }

    #[test]
    fn the_stiffness_is_the_spectral_radius_of_the_couplings_jacobian() {
        for (k, c) in cases().iter().enumerate() {
            let want = radius(&c.jacobian_fd());
            let got = c.coupling().stiffness(&c.sigma_vt);
            assert!(
                (got - want).abs() <= 1e-3 * want,
                "case {k} ({:?}): stiffness {got}, the Jacobian's radius {want}",
                c.reading
            );
        }
    }

    #[test]
    fn the_explicit_step_is_stable_where_its_damped_map_is() {
        let (mut stable, mut unstable) = (0, 0);
        for (k, c) in cases().iter().enumerate() {
            let damped = match c.reading {
                VisuoTactile::Likelihood => c.jacobian_with(|l| l.min(0.0), true),
                VisuoTactile::GatedFusion => c.jacobian_with(|l| l.max(0.0), true),
            };
            for dt in [1e-4, 1e-3, 0.005, 0.02, 0.1, 0.5] {
                let mut map = damped.clone() * faer::Scale(dt);
                for i in 0..map.nrows() {
                    map[(i, i)] += 1.0;
                }
                // The directions that leave d unchanged are eigenvalues 1 of the map
                // (neutral); the differences' error moves them by ≪ 1e-7.
                let rho = radius(&map);
                let want = if rho <= 1.0 + 1e-7 {
                    true
                } else if rho >= 1.0 + 1e-4 {
                    false
                } else {
                    continue; // at the edge: the tolerance decides
                };
                assert_eq!(
                    c.coupling().explicit_stable(dt, &c.sigma_vt),
                    want,
                    "case {k} ({:?}), Δt {dt}: the damped Euler map's radius {rho}",
                    c.reading
                );
                if want {
                    stable += 1;
                } else {
                    unstable += 1;
                }
            }
        }
        assert!(
            stable > 10 && unstable > 10,
            "{stable} stable, {unstable} unstable"
        );
    }

    #[test]
    fn the_semi_implicit_step_solves_with_the_damped_jacobian() {
        for (k, c) in cases().iter().enumerate() {
            // Explicit: each error unit's decay; implicit: the coupling's damped part.
            let j = match c.reading {
                VisuoTactile::Likelihood => c.jacobian_with(|l| l.min(0.0), false),
                VisuoTactile::GatedFusion => c.jacobian_with(|l| l.max(0.0), false),
            };
            let size = j.nrows();
            for dt in [0.01, 0.05, 0.4] {
                let rates: Vec<f64> = (0..size).map(|i| (i as f64 * 0.7).sin() + 0.3).collect();
                let mut scratch = CoupledScratch::new(N, c.n_vt(), true);
                scratch.rates.copy_from_slice(&rates);
                scratch.semi_implicit(&c.coupling(), dt).unwrap();
                let a = Mat::<f64>::identity(size, size) - j.clone() * faer::Scale(0.5 * dt);
                let b = Mat::<f64>::from_fn(size, 1, |i, _| rates[i]);
                let want = a.partial_piv_lu().solve(&b);
                for i in 0..size {
                    let (got, want) = (scratch.rates[i], want[(i, 0)]);
                    assert!(
                        (got - want).abs() <= 1e-6 * (1.0 + want.abs()),
                        "case {k} ({:?}), Δt {dt}, rate {i}: {got} vs {want}",
                        c.reading
                    );
                }
            }
        }
    }

    #[test]
    fn a_singular_or_non_finite_system_has_no_solution() {
        // Rank 1: no unique solution.
        let mut singular = [1.0, 2.0, 2.0, 4.0];
        assert!(solve_in_place(&mut singular, &mut [1.0, 1.0]).is_none());
        let mut nan = [1.0, f64::NAN, 0.5, 1.0];
        assert!(solve_in_place(&mut nan, &mut [1.0, 1.0]).is_none());
        let mut infinite = [f64::INFINITY, 0.0, 0.0, 1.0];
        assert!(solve_in_place(&mut infinite, &mut [1.0, 1.0]).is_none());
        // A permutation needs the pivoting: the first pivot is 0 in place.
        let mut swap = [0.0, 2.0, 4.0, 0.0];
        let mut b = [6.0, 8.0];
        solve_in_place(&mut swap, &mut b).unwrap();
        assert_eq!(b, [2.0, 3.0]);
        // The pivot is the largest of its column below the diagonal: here row 1 of 3,
        // the last row holding a 0 there.
        let mut permutation = [0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let mut b = [1.0, 2.0, 3.0];
        solve_in_place(&mut permutation, &mut b).unwrap();
        assert_eq!(b, [2.0, 1.0, 3.0]);
        // The largest is the first (2 over 1 and 0): no row is swapped up.
        let mut first = [2.0, 1.0, 0.0, 1.0, 3.0, 0.0, 0.0, 1.0, 1.0];
        let mut b = [4.0, 7.0, 5.0];
        solve_in_place(&mut first, &mut b).unwrap();
        assert_eq!(b, [1.0, 2.0, 3.0]);
    }
}
