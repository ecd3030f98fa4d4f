"""A SYNTHETIC human data set in the paper's design — not measured on anyone.

The paper's human data are not public. So that the analysis of ``rhi.stats`` runs end
to end, ``synthetic_experiment`` draws a data set with the design of the paper's
experiment: participants × distances (15, 20, …, 40 cm) × ten localisations of the real
and of the rubber index finger before and after stimulation, and the ten-statement
questionnaire on −100..100. Every table it makes carries a ``synthetic`` column (True)
and the ``rhi.stats.HumanExperiment`` has ``synthetic=True``; nothing drawn here
is evidence about people.

Generative model (all in mm on the localisation line, oriented from the real toward the
rubber hand; the real index finger at 0, the rubber one at 10 · distance_cm):

- per participant, a constant localisation bias for each hand, N(0, ``bias_sd_mm``);
- per participant and distance, a proprioceptive drift δ_p ~ N(μ_d, σ_true) and a visual
  drift δ_v ~ N(ν_d, τ_true), where σ_true is chosen so that the *measured* drift
  (mean of the post minus mean of the pre localisations, each with trial noise
  N(0, ``localisation_sd_mm``)) has SD σ_d: σ_true² = σ_d² − 2 s² / n_trials. By default
  μ_d and σ_d are Table I's mean and std per distance, so the analysis gives numbers of
  the same kind as the paper's;
- localisation = true position + bias (+ drift after stimulation) + trial noise;
- questionnaire score of statement S = clip(c_S + u + [S is an illusion statement] · a
  + ε, scale), with statement centres c_S (S1 15, S2 5, S3 −5, S4–S9 −30, S10 14, echoing
  the paper's remark that S10 scored above S3), a participant offset u ~ N(0, 10), a
  per-questionnaire illusion effect a and answer noise ε ~ N(0, ``score_noise_sd``).
  a is drawn so that the illusion index (mean S1–S3 − mean S4–S10) has, before
  clipping, mean ι_d and SD ``illusion_index_sd``; by default ι_d falls linearly from 35
  at 15 cm to 20 at 40 cm ("illusion scores ranged between 20 and 35").

The defaults for the visual drift are assumptions: the paper reports it only for 30 cm
(M 14.01, SD 29.72), which is used there; elsewhere mean 0, SD 25 mm.
"""

from __future__ import annotations

from typing import Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import pandas as pd

from .factors import normalise_synchrony
from .illusion import DEFAULT_CONTROL, DEFAULT_ILLUSION
from .load import PAPER_SCORE_RANGE, HumanExperiment, validate_localisations, validate_questionnaire
from .table1 import read_table1_csv

__all__ = ["PAPER_DISTANCES_CM", "STATEMENT_CENTRES", "synthetic_experiment"]

#: The paper's six distance conditions between real and rubber index finger, cm.
PAPER_DISTANCES_CM: Tuple[int, ...] = (15, 20, 25, 30, 35, 40)
#: Centre of each statement's score in the synthetic questionnaire (before the illusion
#: effect and the noise), on the paper's −100..100 scale.
STATEMENT_CENTRES: Dict[str, float] = {
    "S1": 15.0,
    "S2": 5.0,
    "S3": -5.0,
    **{f"S{i}": -30.0 for i in range(4, 10)},
    "S10": 14.0,
}

PerDistance = Union[float, Mapping[float, float], None]


def _per_distance(
    value: PerDistance, distances: Sequence[float], default: Dict[float, float], name: str
) -> np.ndarray:
    if value is None:
        table: Mapping[float, float] = default
    elif isinstance(value, Mapping):
        table = value
    else:
        return np.full(len(distances), float(value))
    try:
        out = np.array([float(table[d]) for d in distances])
    except KeyError as e:
        missing = e.args[0]
        raise ValueError(f"{name} has no value for distance {missing} cm; give one per distance") from None
    if not np.isfinite(out).all():
        raise ValueError(f"{name} must be finite")
    return out


def synthetic_experiment(
    seed: int = 0,
    *,
    n_participants: int = 20,
    distances_cm: Sequence[float] = PAPER_DISTANCES_CM,
    n_trials: int = 10,
    drift_mean_mm: PerDistance = None,
    drift_sd_mm: PerDistance = None,
    visual_drift_mean_mm: PerDistance = None,
    visual_drift_sd_mm: PerDistance = None,
    illusion_index_mean: PerDistance = None,
    illusion_index_sd: float = 20.0,
    localisation_sd_mm: float = 15.0,
    bias_sd_mm: float = 20.0,
    score_noise_sd: float = 20.0,
    score_range: Tuple[float, float] = PAPER_SCORE_RANGE,
    synchrony: Optional[Sequence[str]] = None,
    async_drift_mean_mm: PerDistance = 0.0,
    async_illusion_index_mean: PerDistance = -20.0,
) -> HumanExperiment:
    """Draw a synthetic human experiment in the paper's design (see the module docstring).

    ``seed`` seeds a ``numpy.random.default_rng``; the same arguments give the same
    tables. Per-distance parameters take one number for all distances or a mapping
    distance → value; ``None`` takes the defaults: proprioceptive drift mean and SD from
    Table I (mm), visual drift 0 ± 25 mm except 14.01 ± 29.72 mm at 30 cm, illusion index
    mean 35 at 15 cm falling linearly to 20 at 40 cm. ``localisation_sd_mm`` is the trial
    noise of one pointing response, ``bias_sd_mm`` the SD of a participant's constant
    localisation error. Write the result with ``HumanExperiment.to_csv``.

    ``synchrony``: None (the paper's design: synchronous stroking only, no synchrony
    column) or the levels to draw, e.g. ``("synchronous", "asynchronous")``: then every
    table has a ``synchrony`` factor, crossed with distance within participants, and the
    asynchronous cells have proprioceptive drift mean ``async_drift_mean_mm`` (default 0,
    the classic control) and illusion index mean ``async_illusion_index_mean`` (default
    −20), with the same spreads as the synchronous ones.
    """
    if int(seed) != seed:
        raise TypeError(f"seed must be an integer; got {seed!r}")
    if n_participants < 2 or n_trials < 1:
        raise ValueError("need n_participants ≥ 2 and n_trials ≥ 1")
    distances = [float(d) for d in distances_cm]
    if not distances or min(distances) <= 0 or len(set(distances)) != len(distances):
        raise ValueError(f"distances_cm must be distinct positive numbers; got {distances_cm!r}")
    spreads = {
        "illusion_index_sd": illusion_index_sd,
        "localisation_sd_mm": localisation_sd_mm,
        "bias_sd_mm": bias_sd_mm,
        "score_noise_sd": score_noise_sd,
    }
    for name, v in spreads.items():
        if not (np.isfinite(v) and v >= 0):
            raise ValueError(f"{name} must be a finite number ≥ 0; got {v!r}")

    t1 = read_table1_csv()
    t1_mean = {float(d): float(m) for d, m in zip(t1["distance_cm"], t1["mean_mm"])}
    t1_sd = {float(d): float(s) for d, s in zip(t1["distance_cm"], t1["std_mm"])}
    vis_mean = {d: (14.01 if d == 30.0 else 0.0) for d in distances}
    vis_sd = {d: (29.72 if d == 30.0 else 25.0) for d in distances}
    ill_mean = {d: 35.0 - 15.0 * (d - 15.0) / 25.0 for d in distances}

    mu_p = _per_distance(drift_mean_mm, distances, t1_mean, "drift_mean_mm")
    sd_p = _per_distance(drift_sd_mm, distances, t1_sd, "drift_sd_mm")
    mu_v = _per_distance(visual_drift_mean_mm, distances, vis_mean, "visual_drift_mean_mm")
    sd_v = _per_distance(visual_drift_sd_mm, distances, vis_sd, "visual_drift_sd_mm")
    mu_i = _per_distance(illusion_index_mean, distances, ill_mean, "illusion_index_mean")
    # The cells: distances (× synchrony levels, synchronous first as given).
    levels: Tuple[Optional[str], ...] = (None,)
    if synchrony is not None:
        levels = tuple(normalise_synchrony(v) or "" for v in synchrony)
        if not levels or "" in levels or len(set(levels)) != len(levels):
            raise ValueError(
                f"synchrony must name distinct levels among synchronous, asynchronous (or "
                f"sync, async); got {synchrony!r}"
            )
        mu_pa = _per_distance(async_drift_mean_mm, distances, {}, "async_drift_mean_mm")
        mu_ia = _per_distance(async_illusion_index_mean, distances, {}, "async_illusion_index_mean")
        asyn = [lv == "asynchronous" for lv in levels]
        mu_p = np.concatenate([mu_pa if a else mu_p for a in asyn])
        mu_i = np.concatenate([mu_ia if a else mu_i for a in asyn])
        sd_p = np.tile(sd_p, len(levels))
        mu_v = np.tile(mu_v, len(levels))
        sd_v = np.tile(sd_v, len(levels))
    cell_distance = [d for _ in levels for d in distances]
    cell_synchrony = [lv for lv in levels for _ in distances]

    # The measured drift adds the difference of two trial means to the true drift.
    measurement_var = 2.0 * localisation_sd_mm**2 / n_trials
    true_sd = {}
    for name, sd in (("drift_sd_mm", sd_p), ("visual_drift_sd_mm", sd_v)):
        short = sd**2 < measurement_var
        if short.any():
            raise ValueError(
                f"{name} {sd[short][0]:g} mm is below the SD the localisation noise alone gives "
                f"({np.sqrt(measurement_var):.3g} mm); lower localisation_sd_mm"
            )
        true_sd[name] = np.sqrt(sd**2 - measurement_var)

    statements = (*DEFAULT_ILLUSION, *DEFAULT_CONTROL)
    centres = np.array([STATEMENT_CENTRES[s] for s in statements])
    is_ill = np.array([s in DEFAULT_ILLUSION for s in statements])
    centre_index = centres[is_ill].mean() - centres[~is_ill].mean()
    noise_index_var = score_noise_sd**2 * (1.0 / is_ill.sum() + 1.0 / (~is_ill).sum())
    effect_sd = np.sqrt(max(illusion_index_sd**2 - noise_index_var, 0.0))

    rng = np.random.default_rng(int(seed))
    n_d = len(cell_distance)
    participants = [f"P{i + 1:02d}" for i in range(n_participants)]
    bias = rng.normal(0.0, bias_sd_mm, size=(n_participants, 2))  # real, rubber
    drift_p = mu_p + true_sd["drift_sd_mm"] * rng.standard_normal((n_participants, n_d))
    drift_v = mu_v + true_sd["visual_drift_sd_mm"] * rng.standard_normal((n_participants, n_d))
    offset = rng.normal(0.0, 10.0, size=n_participants)
    effect = (mu_i - centre_index) + effect_sd * rng.standard_normal((n_participants, n_d))

    lo, hi = float(score_range[0]), float(score_range[1])
    # Localisations, axes (participant, distance, hand [real, rubber], phase [pre, post], trial).
    dist_arr = np.asarray(cell_distance)
    true_pos = np.stack([np.zeros(n_d), 10.0 * dist_arr], axis=-1)  # (D, H)
    shift = np.stack([drift_p, drift_v], axis=-1)  # (P, D, H)
    after = np.array([0.0, 1.0])  # the drift applies to the post phase only
    centre = true_pos[None, :, :, None] + bias[:, None, :, None] + shift[..., None] * after
    noise = rng.normal(0.0, localisation_sd_mm, size=(n_participants, n_d, 2, 2, n_trials))
    position = centre[..., None] + noise
    axes = (n_participants, n_d, 2, 2, n_trials)
    grid = np.meshgrid(*(np.arange(k) for k in axes), indexing="ij")
    p_i, d_i, h_i, ph_i, t_i = (g.ravel() for g in grid)
    dist_labels = np.array([int(d) if d == int(d) else d for d in cell_distance], dtype=object)
    sync_labels = np.asarray(cell_synchrony, dtype=object)
    loc = pd.DataFrame(
        {
            "participant": np.asarray(participants, dtype=object)[p_i],
            "distance_cm": dist_labels[d_i],
            "phase": np.array(["pre", "post"], dtype=object)[ph_i],
            "hand": np.array(["real", "rubber"], dtype=object)[h_i],
            "trial": t_i + 1,
            "position_mm": position.ravel(),
        }
    )
    factors: Tuple[str, ...] = ("distance_cm",)
    if synchrony is not None:
        loc.insert(2, "synchrony", sync_labels[d_i])
        factors = ("distance_cm", "synchrony")
    # Questionnaires, axes (participant, distance, statement).
    scores = centres + offset[:, None, None] + is_ill * effect[..., None]
    scores = np.clip(scores + rng.normal(0.0, score_noise_sd, size=scores.shape), lo, hi)
    qaxes = (n_participants, n_d, len(statements))
    qgrid = np.meshgrid(*(np.arange(k) for k in qaxes), indexing="ij")
    qp, qd, qs = (g.ravel() for g in qgrid)
    q = pd.DataFrame(
        {
            "participant": np.asarray(participants, dtype=object)[qp],
            "distance_cm": dist_labels[qd],
            "statement": np.asarray(statements, dtype=object)[qs],
            "score": scores.ravel(),
        }
    )
    if synchrony is not None:
        q.insert(2, "synchrony", sync_labels[qd])
    loc["synthetic"] = True
    q["synthetic"] = True
    source = "<synthetic_experiment>"
    return HumanExperiment(
        localisations=validate_localisations(loc, factors=factors, source=source),
        questionnaire=validate_questionnaire(
            q, score_range=score_range, factors=factors, source=source
        ),
        score_range=(lo, hi),
        synthetic=True,
        description=(
            f"SYNTHETIC data from rhi.stats.synthetic_experiment(seed={int(seed)}): "
            f"{n_participants} simulated participants × {len(distances)} distances"
            + ("" if synchrony is None else f" × {len(levels)} synchrony levels")
            + f" × {n_trials} localisations; not measured on people"
        ),
        factors=factors,
        formats={"localisations": "long", "questionnaire": "long"},
    )
