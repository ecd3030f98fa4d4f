"""``python -m rhi report``: the robot replication through the bindings beside the human
analysis, as tables and figures in one folder.

- Robot: ``rhi.Lab.replicate`` (the configuration's grid, ``seeds`` seeds per
  condition), computed and written by Rust exactly as ``rhi replicate`` writes them:
  ``trials.csv``/``.json``, ``summary.csv``/``.json`` (mean and SD of the drift per
  condition) and ``comparison.csv``/``.json`` (the robot beside Table I) — the same files,
  byte for byte, as ``rhi replicate`` for the same configuration.
- Humans: the paper's Table I with t and p recomputed (``rhi.stats.table1``) →
  ``table1.csv``, in the layout of Rust's own copy (``distance_cm, mean_mm, std_mm, df,
  t, p``, then ``n, t_recomputed, p_recomputed, p_bonferroni``), so that the file reads
  back into ``rhi calibrate --human``; the data set's own proprioceptive drift in the
  same layout → ``human_table1.csv`` (``rhi.stats.table1_layout``); a human data set, the SYNTHETIC one of
  ``rhi.stats.synthetic_experiment`` by default (distance × synchronous/asynchronous)
  or a user's CSV files (``--human-dir`` with ``localisations.csv`` and
  ``questionnaire.csv``, or ``--localisations``/``--questionnaire``; long or wide;
  ``--factors``, ``--illusion``/``--control``), analysed by
  ``rhi.stats.analyse_experiment`` → ``human_tests.csv`` (every measure against 0 per
  cell: CI, Cohen's d, BF10, corrected p, ``--correction``), ``human_ttests.csv`` (the
  proprioceptive drift in Table I's columns), ``human_contrasts.csv`` (synchronous −
  asynchronous per distance), ``human_anova.csv`` (rm/mixed ANOVA, sphericity-corrected),
  ``human_excluded.csv`` (who was excluded, from which measure and cell),
  ``human_partial_correlations.csv`` (the paper's, pooled) and
  ``human_rm_correlations.csv`` (repeated-measures correlations),
  ``human_item_tests.csv`` (rank tests of every questionnaire statement) and
  ``human_skipped.csv`` (what the data did not allow, and why). The human analysis runs
  before the robot, so a problem with the data fails at once.
- ``robot_partial_correlations.csv``: the same partial correlations on the robot's trials
  (modality both), with the robot illusion index (``rhi.stats.robot_measures``).
- ``human_comparison.csv``: per distance, Rust's comparison with the human statistics
  beside it (Table I's t and p recomputed, with Bonferroni p; the data set's drift after
  exclusion with its corrected p; both synchrony levels where the data have them),
  absolute (cm) and relative (drift / distance); printed as a table.
- Figures: the robot's, drawn by Rust exactly as ``rhi replicate`` draws them
  (``drift`` beside Table I, ``time_course`` of one trial, ``camera_view``; .svg and .png),
  with the trial's steps in ``time_course.csv``; and what only this report has, the data
  set's own drift beside the robot's: ``drift_vs_distance.png`` (absolute and relative
  drift).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import pandas as pd

from . import experiment, stats
from ._rhi import DEFAULT_PRESET, load_study, summarise
from ._tables import table, trial_table

__all__ = ["Report", "comparison_table", "main", "robot_summary", "run_report"]

PathLike = Union[str, "os.PathLike[str]"]


@dataclass
class Report:
    """What ``run_report`` computed and wrote."""

    out: Path
    trials: pd.DataFrame
    summary: pd.DataFrame
    table1: pd.DataFrame
    human_ttests: pd.DataFrame
    human_partial_correlations: pd.DataFrame
    robot_partial_correlations: pd.DataFrame
    human_synthetic: bool
    comparison: pd.DataFrame
    human_comparison: pd.DataFrame
    time_course: pd.DataFrame
    files: List[Path] = field(default_factory=list)
    #: One-sample tests of every measure per cell (``rhi.stats.one_sample_tests``).
    human_tests: Optional[pd.DataFrame] = None
    #: The rm/mixed ANOVA of every measure (``rhi.stats.rm_anova``).
    human_anova: Optional[pd.DataFrame] = None
    #: Synchronous − asynchronous per distance (``rhi.stats.contrast_tests``).
    human_contrasts: Optional[pd.DataFrame] = None
    #: Who was excluded, from which measure and cell (``rhi.stats.exclude_outliers``).
    human_excluded: Optional[pd.DataFrame] = None
    #: Repeated-measures correlations (``rhi.stats.rm_correlations``).
    human_rm_correlations: Optional[pd.DataFrame] = None
    #: The human design's factors.
    human_factors: Tuple[str, ...] = ()


def robot_summary(trials: pd.DataFrame) -> pd.DataFrame:
    """The summary per condition of a trial table, computed by Rust
    (``rhi_experiment::summarise``, what ``summary.csv`` of ``rhi replicate`` and
    ``rhi sweep`` holds): one row per condition — every column but the seed, swept
    estimator parameters included — in the order of first appearance, with n,
    drift_mean_cm, drift_sd_cm, relative_mean, relative_sd."""
    return table(summarise(trials.to_dict("records")))


def _ci95_half_width(sd: pd.Series, n: pd.Series) -> pd.Series:
    """Half-width of the 95 % confidence interval of a mean from its sample SD and n
    (Student's t with n − 1 df); NaN for n < 2."""
    from scipy import stats as sps

    n = pd.to_numeric(n, errors="coerce").astype(float)
    sd = pd.to_numeric(sd, errors="coerce").astype(float)
    q = pd.Series(np.where(n >= 2, sps.t.ppf(0.975, np.maximum(n - 1, 1)), np.nan), index=n.index)
    return q * sd / np.sqrt(n)


def comparison_table(
    table1: pd.DataFrame,
    human_tests: pd.DataFrame,
    comparison: pd.DataFrame,
    robot_summary: Optional[pd.DataFrame] = None,
    variant: Optional[str] = None,
) -> pd.DataFrame:
    """Rust's robot-vs-human comparison (``comparison``, as ``rhi.Lab.replicate``
    returns it) with the human statistics beside it, one row per distance (the union of
    the sources), every drift in cm (+ = toward the rubber hand):

    - ``human_table1_*``: Table I (mean, SD, n = df + 1, the 95 % CI half-width of the
      mean, t and p recomputed from its summary figures, and ``human_table1_p_bonferroni``
      over its six distances, as the paper corrects);
    - ``human_data_*``: the human data set's proprioceptive drift after exclusion (the
      ``proprioceptive_drift_mm`` rows of ``rhi.stats.one_sample_tests``, converted
      to cm: mean, SD, n, 95 % CI, p and ``p_corrected`` with the ``correction`` named);
      with a ``synchrony`` factor, the synchronous cells, and the asynchronous ones as
      ``human_data_async_*``;
    - ``robot_*``: the robot's synchronous trials (mean, SD over seeds, n seeds, as Rust
      computed them, and ``robot_ci95_cm``, the 95 % CI half-width of the mean over
      seeds); ``robot_async_*`` the asynchronous ones from ``robot_summary`` (Rust's
      summary: modality ``both``, visuo-tactile reading ``variant``, the first row per
      distance, as Rust picks the synchronous ones) when given;
    - each series' relative drift (mean / distance);
    - ``robot_readout``: how the robot's drift was read (``end``, ``cycle_mean`` or
      ``localisation``: the last step, the mean over the last stroke cycle, or the human
      pointing protocol).
    """
    rust = pd.DataFrame(
        {
            "distance_cm": comparison["distance_cm"].astype(float),
            "human_table1_mean_cm": comparison["human_mean_cm"],
            "human_table1_sd_cm": comparison["human_sd_cm"],
            "human_table1_n": comparison["human_n"],
            "robot_mean_cm": comparison["robot_mean_cm"],
            "robot_sd_cm": comparison["robot_sd_cm"],
            "robot_n": comparison["robot_n"],
            "human_table1_relative": comparison["human_relative"],
            "robot_relative": comparison["robot_relative"],
            # How the robot's drift was read (Rust's column; files of before: end).
            "robot_readout": comparison["readout"] if "readout" in comparison else "end",
        }
    )
    rust["robot_ci95_cm"] = _ci95_half_width(rust["robot_sd_cm"], rust["robot_n"])
    t1 = pd.DataFrame(
        {
            "distance_cm": table1["Condition"].astype(float),
            "human_table1_ci95_cm": _ci95_half_width(table1["std"] / 10.0, table1["n"]),
            "human_table1_t": table1["t_recomputed"],
            "human_table1_p": table1["p_recomputed"],
            "human_table1_p_bonferroni": table1["p_bonferroni"],
        }
    )
    out = rust.merge(t1, on="distance_cm", how="outer")
    if "measure" not in human_tests.columns:
        human_tests = pd.DataFrame(columns=["measure", "distance_cm", "n", "mean", "sd", "ci95_low",
                                            "ci95_high", "p", "p_corrected", "correction"])
    drift = human_tests[human_tests["measure"] == "proprioceptive_drift_mm"]
    extra = [c for c in drift.columns[: list(drift.columns).index("n")] if c not in ("measure", "distance_cm", "synchrony")]
    if extra:
        # More factors than distance and synchrony: no single value per distance.
        drift = drift.iloc[0:0]
    series = [("human_data", drift)]
    if "synchrony" in drift.columns:
        series = [
            ("human_data", drift[drift["synchrony"] == "synchronous"]),
            ("human_data_async", drift[drift["synchrony"] == "asynchronous"]),
        ]
    for prefix, rows in series:
        hd = pd.DataFrame(
            {
                "distance_cm": rows["distance_cm"].astype(float),
                f"{prefix}_mean_cm": rows["mean"] / 10.0,
                f"{prefix}_sd_cm": rows["sd"] / 10.0,
                f"{prefix}_n": rows["n"],
                f"{prefix}_ci95_low_cm": rows["ci95_low"] / 10.0,
                f"{prefix}_ci95_high_cm": rows["ci95_high"] / 10.0,
                f"{prefix}_p": rows["p"],
                f"{prefix}_p_corrected": rows["p_corrected"],
                f"{prefix}_correction": rows["correction"],
            }
        )
        out = out.merge(hd, on="distance_cm", how="outer")
    if robot_summary is not None:
        # As Rust picks the synchronous reference (`rhi_experiment::robot_reference`):
        # every modality on, the configured reading, the first summary per distance.
        s = robot_summary
        keep = (s["modality"] == "both") & (s["synchrony"] == "asynchronous")
        if variant is not None and "variant" in s.columns:
            keep &= s["variant"] == variant
        ra = s[keep].drop_duplicates("distance_cm", keep="first")
        if len(ra):
            out = out.merge(
                pd.DataFrame(
                    {
                        "distance_cm": ra["distance_cm"].astype(float),
                        "robot_async_mean_cm": ra["drift_mean_cm"],
                        "robot_async_sd_cm": ra["drift_sd_cm"],
                        "robot_async_n": ra["n"],
                    }
                ),
                on="distance_cm",
                how="outer",
            )
            out["robot_async_ci95_cm"] = _ci95_half_width(out["robot_async_sd_cm"], out["robot_async_n"])
    out = out.sort_values("distance_cm").reset_index(drop=True)
    for prefix in ("human_data", "human_data_async", "robot_async"):
        if f"{prefix}_mean_cm" in out.columns:
            out[f"{prefix}_relative"] = out[f"{prefix}_mean_cm"] / out["distance_cm"]
    for c in ("human_table1_n", "human_data_n", "human_data_async_n", "robot_n", "robot_async_n"):
        if c in out.columns:
            out[c] = pd.to_numeric(out[c]).astype("Float64").round().astype("Int64")
    return out


def _human_experiment(
    human_dir: Optional[PathLike],
    synthetic_seed: int,
    *,
    localisations: Optional[PathLike] = None,
    questionnaire: Optional[PathLike] = None,
    factors: Optional[Sequence[str]] = None,
    illusion: Optional[Sequence[str]] = None,
    control: Optional[Sequence[str]] = None,
    synthetic_synchrony: bool = True,
    score_range: Optional[Tuple[float, float]] = None,
    missing: str = "error",
) -> stats.HumanExperiment:
    if human_dir is None and localisations is None and questionnaire is None:
        return stats.synthetic_experiment(
            synthetic_seed,
            synchrony=("synchronous", "asynchronous") if synthetic_synchrony else None,
        )
    folder = Path(human_dir) if human_dir is not None else None
    loc = Path(localisations) if localisations is not None else None
    q = Path(questionnaire) if questionnaire is not None else None
    if loc is None:
        if folder is None:
            raise TypeError("--questionnaire needs --localisations (or --human-dir)")
        loc = folder / "localisations.csv"
    if q is None:
        if folder is None:
            raise TypeError("--localisations needs --questionnaire (or --human-dir)")
        q = folder / "questionnaire.csv"
    return stats.load_experiment(loc, q, factors=factors, illusion=illusion, control=control,
                                 score_range=score_range, missing=missing)


def _own_table1(tests: pd.DataFrame) -> pd.DataFrame:
    """The data set's synchronous proprioceptive drift in Table I's layout; empty when
    the design has no single row per distance (other factors) or no drift."""
    try:
        return stats.table1_layout(tests) if len(tests) else pd.DataFrame(columns=list(stats.TABLE1_LAYOUT))
    except (KeyError, ValueError):
        return pd.DataFrame(columns=list(stats.TABLE1_LAYOUT))


def _print(message: str, verbose: bool) -> None:
    if verbose:
        print(message, flush=True)


def run_report(
    out: PathLike = "report",
    *,
    seeds: Optional[int] = None,
    config: Optional[Mapping[str, Any]] = None,
    preset: str = DEFAULT_PRESET,
    human_dir: Optional[PathLike] = None,
    localisations: Optional[PathLike] = None,
    questionnaire: Optional[PathLike] = None,
    factors: Optional[Sequence[str]] = None,
    illusion: Optional[Sequence[str]] = None,
    control: Optional[Sequence[str]] = None,
    correction: str = "bonferroni",
    synthetic_seed: int = 0,
    figure_distance_cm: float = 15.0,
    verbose: bool = True,
    score_range: Optional[Tuple[float, float]] = None,
    missing: str = "error",
) -> Report:
    """Runs the robot replication and the human analysis and writes the report into
    ``out`` (created if needed). ``config`` is an experiment configuration dict (see
    ``rhi.experiment_config``) over ``preset``; ``seeds`` overrides its
    ``grid.seeds``.

    The human data: ``human_dir`` (a folder with ``localisations.csv`` and
    ``questionnaire.csv``) or the two files ``localisations``/``questionnaire``, long or
    wide, with the design's ``factors`` (default ``distance_cm`` and, if present,
    ``synchrony``) and the questionnaire's statement groups ``illusion``/``control``
    (see ``rhi.stats.load_experiment``); None = the SYNTHETIC data set drawn with
    ``synthetic_seed`` (distance × synchronous/asynchronous). ``correction``: the
    multiple-comparison correction of the human tests (``bonferroni``, ``holm``,
    ``fdr_bh``), over all cells of a measure. ``score_range``: the questionnaire's scale
    (inferred with a warning if not given); ``missing``: the missing-value policy
    (``error``, ``drop-response``, ``drop-participant``; see ``rhi.stats.missing``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from . import plot

    if correction not in stats.CORRECTIONS:
        raise TypeError(f"unknown correction {correction!r}; one of {', '.join(stats.CORRECTIONS)}")
    # The human data first: a mistake in a file fails before the robot runs.
    human = _human_experiment(
        human_dir,
        synthetic_seed,
        localisations=localisations,
        questionnaire=questionnaire,
        factors=factors,
        illusion=illusion,
        control=control,
        score_range=score_range,
        missing=missing,
    )
    t1 = stats.table1()
    analysis = stats.analyse_experiment(human, correction=correction)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    files: List[Path] = []
    started = time.perf_counter()

    # The robot: computed and written by Rust, as `rhi replicate` does.
    lab = experiment.lab_for(config, preset=preset)
    cfg = lab.config
    trial_cols, summary_cols, comparison_cols = lab.replicate(
        seeds=seeds, out=str(folder), figures=True
    )
    trials = trial_table(trial_cols)
    summary = table(summary_cols)
    robot = table(comparison_cols)
    for name in ("trials", "summary", "comparison"):
        files.extend([folder / f"{name}.csv", folder / f"{name}.json"])
    for name in ("drift", "time_course", "camera_view"):
        files.extend([folder / f"{name}.svg", folder / f"{name}.png"])
    side = cfg["grid"]["sides"][0]
    variant = cfg["estimator"]["visuo_tactile"]
    n_seeds = int(trials["seed"].nunique())
    _print(f"robot: {len(trials)} trials (preset {cfg['preset']!r}, {n_seeds} seeds)", verbose)

    # The humans (analysed above).
    ttests = analysis.ttests.get("proprioceptive_drift_mm", pd.DataFrame(columns=list(stats.TTEST_COLUMNS)))
    tests = analysis.tests if analysis.tests is not None else pd.DataFrame()
    pcs = analysis.partial_correlations if analysis.partial_correlations is not None else pd.DataFrame()
    comparison = comparison_table(t1, tests, robot, summary, variant=variant)
    _print(
        f"humans: {analysis.measures['participant'].nunique()} participants, factors "
        f"{' × '.join(analysis.factors)}, formats {human.formats or 'long'}; "
        f"{len(analysis.exclusion.excluded)} value(s) excluded (|x − mean| > "
        f"{analysis.exclusion.k:g} SD of the cell)",
        verbose,
    )
    for r in analysis.skipped.itertuples():
        _print(f"  skipped {r.analysis}{' of ' + r.measure if r.measure else ''}: {r.reason}", verbose)

    # The robot's illusion index against its drift, by the humans' correlation analysis.
    try:
        robot_pcs = stats.robot_partial_correlations(trials)
        robot_pcs_note = ""
    except ValueError as e:  # too few trials with a felt touch for a correlation
        robot_pcs = pd.DataFrame(columns=["x", "y", "covar", "n", "r", "df", "p-value", "method"])
        robot_pcs_note = f"(not computed: {e})"
    # One trial's time course.
    row, trace = experiment.run_trial(
        figure_distance_cm, lab=lab, seed=int(cfg["grid"]["first_seed"]), side=side, variant=variant
    )

    tables: Dict[str, pd.DataFrame] = {
        "table1.csv": stats.table1_layout(t1),
        "human_table1.csv": _own_table1(tests),
        "human_item_tests.csv": analysis.item_tests if analysis.item_tests is not None else pd.DataFrame(),
        "human_skipped.csv": analysis.skipped,
        "human_ttests.csv": ttests,
        "human_tests.csv": tests,
        "human_anova.csv": analysis.anova if analysis.anova is not None else pd.DataFrame(),
        "human_contrasts.csv": (
            analysis.contrasts if analysis.contrasts is not None else pd.DataFrame()
        ),
        "human_excluded.csv": analysis.exclusion.excluded,
        "human_partial_correlations.csv": pcs,
        "robot_partial_correlations.csv": robot_pcs,
        "human_rm_correlations.csv": (
            analysis.rm_correlations if analysis.rm_correlations is not None else pd.DataFrame()
        ),
        "human_comparison.csv": comparison,
        "time_course.csv": trace,
    }
    for name, df in tables.items():
        path = folder / name
        df.to_csv(path, index=False)
        files.append(path)
    (folder / "config.json").write_text(json.dumps(cfg, indent=2) + "\n", encoding="utf-8")
    files.append(folder / "config.json")

    human_label = "SYNTHETIC data set" if human.synthetic else "data set"
    # The data set beside the robot; the robot beside Table I is Rust's `drift` figure.
    own = comparison.drop(columns=[c for c in comparison.columns if c.startswith("human_table1")])
    fig = plot.drift_vs_distance(
        own,
        title="Proprioceptive drift: the data set and the robot",
        data_label=human_label,
        robot_seeds=n_seeds,
    )
    fig.savefig(folder / "drift_vs_distance.png", dpi=120)
    plt.close(fig)
    files.append(folder / "drift_vs_distance.png")

    if verbose:
        wanted = [
            "distance_cm",
            "human_table1_mean_cm",
            "human_table1_p_bonferroni",
            "human_data_mean_cm",
            "human_data_p_corrected",
            "human_data_async_mean_cm",
            "robot_mean_cm",
            "robot_sd_cm",
            "robot_async_mean_cm",
        ]
        shown = comparison[[c for c in wanted if c in comparison.columns]]
        print(f"\nHuman (Table I; {human_label}) vs robot proprioceptive drift, cm "
              f"(robot read-out: {cfg['trial']['readout']}) "
              "(+ = toward the rubber hand); p corrected: Table I Bonferroni over its 6 "
              f"distances, the data set {correction} over its cells:\n")
        print(shown.to_string(index=False, float_format=lambda v: f"{v:.3f}", na_rep="—"))
        cols = ["x", "y", "covar", "n", "r", "p-value"]
        print("\nIllusion index and drift, partial Pearson correlations pooled over trials "
              "(the paper's humans: all p > .05). Humans (the data set):\n")
        print(pcs[[c for c in cols if c in pcs.columns]].to_string(index=False, float_format=lambda v: f"{v:.3f}")
              if len(pcs) else "(no questionnaire in the data set)")
        visual_on = "visual_drift_cm" in trials.columns and bool(np.isfinite(trials["visual_drift_cm"]).any())
        print("\nRobot (illusion index = mean touched g_t/(a1·a2); "
              + ("visual drift: the model's estimate r̂ of the rubber hand):\n" if visual_on else
                 "no visual drift: the paper's model has no estimate of the rubber hand):\n"))
        print(robot_pcs_note or robot_pcs[cols].to_string(index=False, float_format=lambda v: f"{v:.3f}"))
        print(f"\nwrote {len(files)} files to {folder} in {time.perf_counter() - started:.1f} s")

    return Report(
        out=folder,
        trials=trials,
        summary=summary,
        table1=t1,
        human_ttests=ttests,
        human_partial_correlations=pcs,
        robot_partial_correlations=robot_pcs,
        human_synthetic=human.synthetic,
        comparison=robot,
        human_comparison=comparison,
        time_course=trace,
        files=files,
        human_tests=tests,
        human_anova=analysis.anova,
        human_contrasts=analysis.contrasts,
        human_excluded=analysis.exclusion.excluded,
        human_rm_correlations=analysis.rm_correlations,
        human_factors=analysis.factors,
    )


def _load_config(path: Optional[str]) -> Dict[str, Any]:
    """A configuration file: a study file (TOML, read by Rust's own loader, as
    ``rhi sweep --config``) or a JSON dict nested the same way."""
    if path is None:
        return {}
    if path.endswith(".toml"):
        return dict(load_study(path))
    return dict(json.loads(Path(path).read_text(encoding="utf-8")))


def _names(values: Optional[Sequence[str]]) -> Optional[List[str]]:
    """``--illusion Q1 Q2 Q3`` or ``--illusion Q1,Q2,Q3``."""
    if values is None:
        return None
    return [v for item in values for v in str(item).split(",") if v.strip()]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m rhi", description="rhi from Python.")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser(
        "report",
        help="robot replication + human analysis: comparison table and figures",
        description=__doc__.split("\n\n")[0] if __doc__ else None,
    )
    r.add_argument("--out", default="report", help="output folder (default: report)")
    r.add_argument("--seeds", type=int, default=None, help="seeds per condition (default: the config's grid.seeds)")
    r.add_argument("--config", default=None, help="experiment configuration, JSON or TOML (nested like rhi's TOML)")
    r.add_argument("--preset", default=DEFAULT_PRESET, help=f"estimator preset (default: {DEFAULT_PRESET})")
    r.add_argument("--duration-s", type=float, default=None, help="trial length, s (overrides trial.duration_s)")
    r.add_argument(
        "--readout", default=None, choices=["end", "cycle-mean", "localisation"],
        help="how a trial's drift is read (trial.readout; default: the config's, end)",
    )
    r.add_argument("--distances", type=float, nargs="+", default=None, help="robot distances, cm (grid.distances_cm)")
    human = r.add_mutually_exclusive_group()
    human.add_argument("--human-dir", default=None, help="folder with localisations.csv and questionnaire.csv")
    human.add_argument(
        "--synthetic", action="store_true", help="use the SYNTHETIC human data set (the default without human data)"
    )
    r.add_argument("--localisations", default=None, help="the localisations CSV (long or wide; instead of --human-dir)")
    r.add_argument("--questionnaire", default=None, help="the questionnaire CSV (long or wide; instead of --human-dir)")
    r.add_argument(
        "--factors", nargs="+", default=None,
        help="the design's condition columns (default: distance_cm, and synchrony if present)",
    )
    r.add_argument("--illusion", nargs="+", default=None, help="illusion statements (default S1 S2 S3)")
    r.add_argument("--control", nargs="+", default=None, help="control statements (default S4 … S10)")
    r.add_argument(
        "--correction", default="bonferroni", choices=sorted(stats.CORRECTIONS),
        help="multiple-comparison correction of the human tests, over all cells (default: bonferroni)",
    )
    r.add_argument("--synthetic-seed", type=int, default=0, help="seed of the synthetic data set (default 0)")
    r.add_argument(
        "--score-range", type=float, nargs=2, default=None, metavar=("LOW", "HIGH"),
        help="the questionnaire's scale, e.g. 1 7 (default: inferred from the scores, with a warning)",
    )
    r.add_argument(
        "--missing", default="error", choices=list(stats.MISSING_POLICIES),
        help="what to do with missing responses (default: error, naming the first)",
    )
    r.add_argument("--quiet", action="store_true", help="print nothing")
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The command line: ``python -m rhi report [options]``."""
    args = _parser().parse_args(argv)
    from . import RhiError

    try:
        if args.synthetic and (args.localisations or args.questionnaire):
            raise TypeError("--synthetic excludes --localisations/--questionnaire")
        config = _load_config(args.config)
        if args.duration_s is not None:
            config.setdefault("trial", {})["duration_s"] = args.duration_s
        if args.distances is not None:
            config.setdefault("grid", {})["distances_cm"] = list(args.distances)
        if args.readout is not None:
            config.setdefault("trial", {})["readout"] = args.readout.replace("-", "_")
        run_report(
            args.out,
            seeds=args.seeds,
            config=config,
            preset=args.preset,
            human_dir=args.human_dir,
            localisations=args.localisations,
            questionnaire=args.questionnaire,
            factors=_names(args.factors),
            illusion=_names(args.illusion),
            control=_names(args.control),
            correction=args.correction,
            synthetic_seed=args.synthetic_seed,
            verbose=not args.quiet,
            score_range=None if args.score_range is None else tuple(args.score_range),
            missing=args.missing,
        )
    except (RhiError, TypeError, ValueError, KeyError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0
