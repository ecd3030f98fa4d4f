"""Peer check of rhi_core::bci against scikit-neuromsi (PyPI `scikit-neuromsi`).

scikit-neuromsi's `Kording2007` is the one-dimensional Bayesian causal-inference model
of Körding et al. 2007 (ported from the BCI Toolbox of Zhu, Beierholm & Shams 2024).
What it exposes, read from its source (skneuromsi/bayesian/_kording2007.py, v1.0.2):

- `multisensory_estimator(...)` returns a dict: `"pc"`, the posterior probability of a
  common cause per sample (the same for every strategy); `"auditory"`, `"visual"`,
  `"multi"`, normalised *histograms* over `possible_locations` (bin width
  `position_res`) of the per-sample reports of mode 0, mode 1 and the fused estimate
  under the chosen strategy ("selection", "averaging", "matching"). The per-sample
  estimates themselves, the separate (C = 2) estimates and the likelihoods are not
  returned.
- `run(...)` draws the cues itself (x = position + sigma * standard normal, noise=True;
  with noise=False it adds exactly one sigma, so it cannot evaluate given cues) and
  returns an NDResult: the histograms (`get_modes()`) and `extra_["p_common_cause"]`.

Mode 0 is rhi's felt position of the real hand (x1), mode 1 the seen position of the
rubber hand (x2). Tested here: the posterior of a common cause to 1e-9 on a grid of
inputs for each strategy; the histograms of rhi's per-sample reports against
scikit-neuromsi's (equal up to samples within 1e-9 of a bin edge) and their means
within one bin; scikit-neuromsi's own noisy `run()` against rhi on the same draws,
and against rhi's own sampling (means within one bin).

scikit-neuromsi has no spatio-temporal Körding model. Its `Zhu2024` is two-dimensional
but normalises each dimension separately, pc = p_common·L1_a·L1_b / [(p_common·L1_a +
(1−p_common)·L2_a)(p_common·L1_b + (1−p_common)·L2_b)] = P_a·P_b / p_common, which is
not the posterior of one common cause for both dimensions (Samad et al. 2015, rhi). The
tests check rhi's joint posterior against the composition of two `Kording2007`
posteriors, and document Zhu2024's quantity against rhi's per-dimension posteriors.

rhi's values come from the Rust example `bci_grid` of rhi-core (built by
conftest.cargo_example), so that rhi_core::bci itself is checked, not the bindings.
"""

from __future__ import annotations

import io
import itertools
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import cargo_example
from skneuromsi.bayesian import Kording2007, Zhu2024

REPO = Path(__file__).resolve().parents[2]
STRATEGIES = ("selection", "averaging", "matching")
POSITION_RANGE = (-100.0, 100.0)
POSITION_RES = 1.0


def rhi(mode: str, rows: pd.DataFrame) -> pd.DataFrame:
    """rhi's values for each row, from the example binary."""
    done = subprocess.run(
        [str(cargo_example("bci_grid")), mode],
        input=rows.to_csv(index=False, float_format="%.17g"),
        capture_output=True,
        text=True,
        cwd=REPO,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    out = pd.read_csv(io.StringIO(done.stdout))
    assert len(out) == len(rows)
    return out


def kording(
    model: Kording2007,
    x1: np.ndarray,
    x2: np.ndarray,
    *,
    s1: float,
    s2: float,
    sp: float,
    mu: float,
    pc: float,
    strategy: str,
) -> dict:
    """scikit-neuromsi's multisensory_estimator on given cues, its arguments prepared
    exactly as its run() prepares them."""
    v1, v2, vp = s1**2, s2**2, sp**2
    n = len(x1)
    assert model.n == n
    locations = np.arange(*model.position_range, model.position_res)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return model.multisensory_estimator(
            model.unisensory_estimator(v1, 1 / (1 / v1 + 1 / vp), vp, mu, x1),
            model.unisensory_estimator(v2, 1 / (1 / v2 + 1 / vp), vp, mu, x2),
            v1,
            v2,
            vp,
            mu,
            v1 * v2 + v1 * vp + v2 * vp,
            1 / (1 / v1 + 1 / v2 + 1 / vp),
            n,
            v1 + vp,
            v2 + vp,
            pc,
            strategy,
            locations,
            x1,
            x2,
        )


def histogram(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """scikit-neuromsi's binning: bins centred on arange(range, res), normalised."""
    locations = np.arange(*POSITION_RANGE, POSITION_RES)
    edges = np.append(locations - POSITION_RES / 2, locations[-1] + POSITION_RES / 2)
    counts = np.histogram(values, edges)[0]
    return counts / counts.sum(), edges


def near_edge_fraction(values: np.ndarray, edges: np.ndarray, tol: float = 1e-9) -> float:
    """Fraction of samples within tol of a bin edge, where two implementations that
    differ in the last bits may bin differently."""
    return float(np.mean(np.min(np.abs(values[:, None] - edges[None, :]), axis=1) < tol))


def assert_same_histogram(ours: np.ndarray, theirs: np.ndarray, what: str) -> None:
    mine, edges = histogram(ours)
    total_variation = 0.5 * np.abs(mine - theirs).sum()
    assert total_variation <= near_edge_fraction(ours, edges) + 1e-12, (
        f"{what}: histograms differ by {total_variation}"
    )
    locations = edges[:-1] + POSITION_RES / 2
    mean_theirs = float((theirs * locations).sum())
    assert abs(mean_theirs - ours.mean()) < POSITION_RES, (
        f"{what}: means {ours.mean()} vs {mean_theirs}"
    )


# The grid: parameters × cues.
PARAMS = list(
    itertools.product(
        (2.0, 15.0),  # sigma_felt (σ1), cm
        (1.0, 10.0),  # sigma_seen (σ2), cm
        (0.0, 5.0),  # prior_mean (μ_p), cm
        (20.0, 30.0),  # prior_sd (σ_p), cm
        (0.2, 0.5, 0.8),  # p_common
    )
)
FELT = np.linspace(-20.0, 20.0, 9)
SEEN = np.linspace(-30.0, 40.0, 15)


def grid_rows() -> pd.DataFrame:
    rows = []
    for s1, s2, mu, sp, pc in PARAMS:
        for x1, x2 in itertools.product(FELT, SEEN):
            rows.append(
                dict(
                    sigma_felt=s1, sigma_seen=s2, prior_mean=mu, prior_sd=sp,
                    p_common=pc, felt=x1, seen=x2,
                )
            )
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def grid() -> tuple[pd.DataFrame, pd.DataFrame]:
    rows = grid_rows()
    return rows, rhi("eval", rows)


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_posterior_of_common_cause_matches_on_grid(grid, strategy):
    rows, ours = grid
    worst = 0.0
    for (s1, s2, mu, sp, pc), block in rows.groupby(
        ["sigma_felt", "sigma_seen", "prior_mean", "prior_sd", "p_common"], sort=False
    ):
        x1, x2 = block["felt"].to_numpy(), block["seen"].to_numpy()
        model = Kording2007(n=len(x1), seed=0, position_range=POSITION_RANGE,
                            position_res=POSITION_RES)
        res = kording(model, x1, x2, s1=s1, s2=s2, sp=sp, mu=mu, pc=pc, strategy=strategy)
        theirs = np.asarray(res["pc"])
        assert np.all(np.isfinite(theirs))
        mine = ours.loc[block.index, "posterior"].to_numpy()
        worst = max(worst, float(np.max(np.abs(mine - theirs))))
    assert worst < 1e-9, worst
    # The grid is not degenerate: it spans both sides of 0.5 and the extremes.
    assert ours["posterior"].min() < 0.01 and ours["posterior"].max() > 0.95


@pytest.mark.parametrize("strategy", ("selection", "averaging"))
def test_estimate_histograms_match_on_grid(grid, strategy):
    # Deterministic strategies: the histograms of rhi's reports over the whole grid of
    # cues, per parameter set, against scikit-neuromsi's, for both hands and the fused
    # estimate.
    rows, ours = grid
    for (s1, s2, mu, sp, pc), block in rows.groupby(
        ["sigma_felt", "sigma_seen", "prior_mean", "prior_sd", "p_common"], sort=False
    ):
        x1, x2 = block["felt"].to_numpy(), block["seen"].to_numpy()
        model = Kording2007(n=len(x1), seed=0, position_range=POSITION_RANGE,
                            position_res=POSITION_RES)
        res = kording(model, x1, x2, s1=s1, s2=s2, sp=sp, mu=mu, pc=pc, strategy=strategy)
        mine = ours.loc[block.index]
        what = f"{strategy} σ1={s1} σ2={s2} μ={mu} σp={sp} pc={pc}"
        assert_same_histogram(mine[f"{strategy}_real"].to_numpy(), res["auditory"], what + " real")
        assert_same_histogram(
            mine[f"{strategy}_rubber"].to_numpy(), res["visual"], what + " rubber"
        )
        assert_same_histogram(mine["fused"].to_numpy(), res["multi"], what + " fused")


# Noisy trials: (real, rubber, σ1, σ2, σp, μ_p, p_common), positions in cm.
TRIALS = [
    (0.0, 20.0, 15.0, 1.0, 30.0, 0.0, 0.5),
    (0.0, 10.0, 6.0, 1.0, 30.0, 0.0, 0.5),
    (-15.0, 15.0, 2.0, 10.0, 20.0, 0.0, 0.5),
    (0.0, 35.0, 15.0, 1.0, 30.0, 0.0, 0.7),
]
N_TRIALS = 20_000


@pytest.mark.parametrize("trial", TRIALS)
@pytest.mark.parametrize("strategy", STRATEGIES)
def test_sknmsi_run_matches_rhi_on_its_own_draws(trial, strategy):
    # scikit-neuromsi's public run() with its own noise. Its draws are reproduced from
    # its documented generator (numpy default_rng(seed): felt cue noise, seen cue noise,
    # then, for matching, `match = 1 - random(n)`), and rhi evaluates the same cues with
    # the same matching draws (fused iff u < P, u = match).
    real, rubber, s1, s2, sp, mu, pc = trial
    seed = 7
    model = Kording2007(n=N_TRIALS, seed=seed, mode0="proprioceptive", mode1="visual",
                        position_range=POSITION_RANGE, position_res=POSITION_RES)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = model.run(
            proprioceptive_position=real, visual_position=rubber,
            proprioceptive_sigma=s1, visual_sigma=s2, prior_sigma=sp, prior_mu=mu,
            p_common=pc, strategy=strategy, noise=True,
        )
    rng = np.random.default_rng(seed)
    x1 = real + s1 * rng.standard_normal(N_TRIALS)
    x2 = rubber + s2 * rng.standard_normal(N_TRIALS)
    u = 1 - rng.random(N_TRIALS) if strategy == "matching" else np.full(N_TRIALS, np.nan)
    rows = pd.DataFrame(dict(sigma_felt=s1, sigma_seen=s2, prior_mean=mu, prior_sd=sp,
                             p_common=pc, felt=x1, seen=x2, u=u))
    ours = rhi("eval", rows)
    theirs_pc = np.asarray(res.extra_["p_common_cause"])
    assert np.max(np.abs(ours["posterior"].to_numpy() - theirs_pc)) < 1e-9
    col = "matching" if strategy == "matching" else strategy
    modes = res.get_modes()
    what = f"{strategy} {trial}"
    assert_same_histogram(ours[f"{col}_real"].to_numpy(),
                          modes["proprioceptive"].to_numpy(), what + " real")
    assert_same_histogram(ours[f"{col}_rubber"].to_numpy(),
                          modes["visual"].to_numpy(), what + " rubber")


@pytest.fixture(scope="module")
def rhi_sampled() -> pd.DataFrame:
    rows = pd.DataFrame(
        [dict(sigma_felt=s1, sigma_seen=s2, prior_mean=mu, prior_sd=sp, p_common=pc,
              real=real, rubber=rubber, n=N_TRIALS, seed=11)
         for real, rubber, s1, s2, sp, mu, pc in TRIALS]
    )
    return rhi("simulate", rows)


@pytest.mark.parametrize("index", range(len(TRIALS)))
@pytest.mark.parametrize("strategy", STRATEGIES)
def test_mean_estimates_agree_with_sknmsi_histograms(rhi_sampled, index, strategy):
    # Independent sampling on both sides (rhi: ChaCha8 cue noise and matching draws;
    # scikit-neuromsi: numpy): rhi's mean reports agree with the means of
    # scikit-neuromsi's position histograms within one bin.
    real, rubber, s1, s2, sp, mu, pc = TRIALS[index]
    model = Kording2007(n=N_TRIALS, seed=3, mode0="proprioceptive", mode1="visual",
                        position_range=POSITION_RANGE, position_res=POSITION_RES)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = model.run(
            proprioceptive_position=real, visual_position=rubber,
            proprioceptive_sigma=s1, visual_sigma=s2, prior_sigma=sp, prior_mu=mu,
            p_common=pc, strategy=strategy, noise=True,
        )
    locations = np.arange(*POSITION_RANGE, POSITION_RES)
    modes = res.get_modes()
    ours = rhi_sampled.iloc[index]
    for hand, mode in (("real", "proprioceptive"), ("rubber", "visual")):
        theirs = float((modes[mode].to_numpy() * locations).sum())
        assert abs(ours[f"{strategy}_{hand}"] - theirs) < POSITION_RES, (strategy, hand)
    assert abs(ours["mean_posterior"] - res.extra_["mean_p_common_cause"]) < 0.02


def test_joint_space_time_posterior_composes_two_kording_posteriors():
    # rhi's two-dimensional posterior (Samad et al. 2015: one C for both dimensions,
    # likelihoods multiplied) from the two one-dimensional Kording2007 posteriors:
    # odds = odds_space · odds_time / prior odds.
    space = dict(s1=15.0, s2=1.0, sp=30.0, mu=0.0)
    time = dict(s1=0.1, s2=0.08, sp=1.0, mu=0.0)  # felt onset = x1, seen onset = x2
    space_cues = [(a, b) for a in np.linspace(-5, 5, 3) for b in np.linspace(-10, 40, 11)]
    time_cues = [(a, b) for a in np.linspace(0.0, 0.3, 4) for b in (0.0, 0.05, 0.6)]
    pairs = list(itertools.product(space_cues, time_cues))
    x1 = np.array([p[0][0] for p in pairs])
    x2 = np.array([p[0][1] for p in pairs])
    t1 = np.array([p[1][0] for p in pairs])
    t2 = np.array([p[1][1] for p in pairs])
    for pc in (0.2, 0.5, 0.9):
        n = len(x1)
        m = Kording2007(n=n, seed=0, position_range=POSITION_RANGE, position_res=POSITION_RES)
        p_space = np.asarray(kording(m, x1, x2, pc=pc, strategy="averaging", **space)["pc"])
        p_time = np.asarray(kording(m, t1, t2, pc=pc, strategy="averaging", **time)["pc"])
        logit = lambda p: np.log(p) - np.log1p(-p)  # noqa: E731
        expected = 1 / (1 + np.exp(-(logit(p_space) + logit(p_time) - logit(pc))))
        rows = pd.DataFrame(dict(
            sigma_felt=space["s1"], sigma_seen=space["s2"], prior_mean=space["mu"],
            prior_sd=space["sp"], p_common=pc, felt=x1, seen=x2,
            sigma_felt_s=time["s1"], sigma_seen_s=time["s2"], prior_mean_s=time["mu"],
            prior_sd_s=time["sp"], felt_s=t1, seen_s=t2,
        ))
        ours = rhi("eval", rows)["posterior"].to_numpy()
        assert np.max(np.abs(ours - expected)) < 1e-9

        # scikit-neuromsi's Zhu2024 on the same cues (space as its "numerosity"
        # dimension): its pc is P_space·P_time/p_common with rhi's one-dimensional
        # posteriors, a different quantity from rhi's joint posterior.
        rows_space = rows[["sigma_felt", "sigma_seen", "prior_mean", "prior_sd",
                           "p_common", "felt", "seen"]]
        rows_time = pd.DataFrame(dict(sigma_felt=time["s1"], sigma_seen=time["s2"],
                                      prior_mean=time["mu"], prior_sd=time["sp"],
                                      p_common=pc, felt=t1, seen=t2))
        p_space_rhi = rhi("eval", rows_space)["posterior"].to_numpy()
        p_time_rhi = rhi("eval", rows_time)["posterior"].to_numpy()
        z = Zhu2024(n=n, seed=0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            zres = z.multisensory_estimator(
                x1, x2, t1, t2, space["s1"], space["s2"], time["s1"], time["s2"],
                space["mu"], space["sp"], time["mu"], time["sp"], pc, "averaging",
                np.arange(-100, 100, 1.0), np.arange(-2, 2, 0.01),
                z.unisensory_estimator(x1, space["s1"], space["mu"], space["sp"]),
                z.unisensory_estimator(x2, space["s2"], space["mu"], space["sp"]),
                z.unisensory_estimator(t1, time["s1"], time["mu"], time["sp"]),
                z.unisensory_estimator(t2, time["s2"], time["mu"], time["sp"]),
            )
        zhu_pc = np.asarray(zres["pc"])
        assert np.max(np.abs(zhu_pc - p_space_rhi * p_time_rhi / pc)) < 1e-9
        assert np.max(np.abs(zhu_pc - ours)) > 1e-3
