"""``python -m rhi report``: the robot replication through the bindings beside the human
analysis, as tables and figures in one folder.

- Robot: :meth:`rhi.Lab.replicate` (the configuration's grid, ``seeds`` seeds per
  condition), computed and written by Rust exactly as ``rhi replicate`` writes them:
  ``trials.csv``/``.json``, ``summary.csv``/``.json`` (mean and SD of the drift per
  condition) and ``comparison.csv``/``.json`` (the robot beside Table I) — the same files,
  byte for byte, as ``rhi replicate`` for the same configuration.
- Humans: the paper's Table I with t and p recomputed (:func:`rhi.stats.table1`) →
  ``table1.csv``; a human data set in the paper's design, the SYNTHETIC one of
  :func:`rhi.stats.synthetic_experiment` by default or a user's tidy CSV files
  (``--human-dir`` with ``localisations.csv`` and ``questionnaire.csv``), analysed by
  :func:`rhi.stats.analyse_experiment` → ``human_ttests.csv`` (one-sample t-tests of
  the proprioceptive drift per distance, Bonferroni) and ``human_partial_correlations.csv``.
- ``human_comparison.csv``: per distance, Rust's comparison with the human statistics
  beside it (Table I's t and p recomputed, the data set's drift after exclusion with
  Bonferroni-corrected p), absolute (cm) and relative (drift / distance); printed as a
  table.
- Figures (PNG): ``drift_vs_distance.png`` (absolute and relative drift, humans and
  robot) and ``time_course.png`` (one trial), with the trial's steps in
  ``time_course.csv``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

import pandas as pd

from . import experiment, stats
from ._rhi import load_study, summarise
from ._tables import table, trial_table

__all__ = ["Report", "comparison_table", "main", "robot_summary", "run_report"]

PathLike = Union[str, "os.PathLike[str]"]


@dataclass
class Report:
    """What :func:`run_report` computed and wrote."""

    out: Path
    trials: pd.DataFrame
    summary: pd.DataFrame
    table1: pd.DataFrame
    human_ttests: pd.DataFrame
    human_partial_correlations: pd.DataFrame
    human_synthetic: bool
    comparison: pd.DataFrame
    human_comparison: pd.DataFrame
    time_course: pd.DataFrame
    files: List[Path] = field(default_factory=list)


def robot_summary(trials: pd.DataFrame) -> pd.DataFrame:
    """The summary per condition of a trial table, computed by Rust
    (``rhi_experiment::summarise``, what ``summary.csv`` of ``rhi replicate`` and
    ``rhi sweep`` holds): one row per condition — every column but the seed, swept
    estimator parameters included — in the order of first appearance, with n,
    drift_mean_cm, drift_sd_cm, relative_mean, relative_sd."""
    return table(summarise(trials.to_dict("records")))


def comparison_table(
    table1: pd.DataFrame,
    human_ttests: pd.DataFrame,
    comparison: pd.DataFrame,
) -> pd.DataFrame:
    """Rust's robot-vs-human comparison (``comparison``, as :meth:`rhi.Lab.replicate`
    returns it) with the human statistics beside it, one row per distance (the union of
    the sources): Table I (``human_table1_*``, cm, with t and p recomputed from its
    summary figures), the human data set (``human_data_*``, cm, after exclusion, with
    Bonferroni-corrected p) and the robot's (``robot_*``, cm, over seeds, as Rust
    computed them), each with its relative drift (mean / distance)."""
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
        }
    )
    t1 = pd.DataFrame(
        {
            "distance_cm": table1["Condition"].astype(float),
            "human_table1_t": table1["t_recomputed"],
            "human_table1_p": table1["p_recomputed"],
        }
    )
    hd = pd.DataFrame(
        {
            "distance_cm": human_ttests["Condition"].astype(float),
            "human_data_mean_cm": human_ttests["mean"] / 10.0,
            "human_data_sd_cm": human_ttests["std"] / 10.0,
            "human_data_n": human_ttests["n"],
            "human_data_p_bonferroni": human_ttests["p_bonferroni"],
        }
    )
    out = rust.merge(t1, on="distance_cm", how="outer").merge(hd, on="distance_cm", how="outer")
    out = out.sort_values("distance_cm").reset_index(drop=True)
    out["human_data_relative"] = out["human_data_mean_cm"] / out["distance_cm"]
    for c in ("human_table1_n", "human_data_n", "robot_n"):
        out[c] = pd.to_numeric(out[c]).astype("Float64").round().astype("Int64")
    return out


def _human_experiment(human_dir: Optional[PathLike], synthetic_seed: int) -> stats.HumanExperiment:
    if human_dir is None:
        return stats.synthetic_experiment(synthetic_seed)
    folder = Path(human_dir)
    return stats.load_experiment(folder / "localisations.csv", folder / "questionnaire.csv")


def _print(message: str, verbose: bool) -> None:
    if verbose:
        print(message, flush=True)


def run_report(
    out: PathLike = "report",
    *,
    seeds: Optional[int] = None,
    config: Optional[Mapping[str, Any]] = None,
    preset: str = "calibrated",
    human_dir: Optional[PathLike] = None,
    synthetic_seed: int = 0,
    figure_distance_cm: float = 15.0,
    verbose: bool = True,
) -> Report:
    """Runs the robot replication and the human analysis and writes the report into
    ``out`` (created if needed). ``config`` is an experiment configuration dict (see
    :func:`rhi.experiment_config`) over ``preset``; ``seeds`` overrides its
    ``grid.seeds``. ``human_dir``: a folder with ``localisations.csv`` and
    ``questionnaire.csv``; None = the synthetic data set drawn with ``synthetic_seed``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from . import plot

    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    files: List[Path] = []
    started = time.perf_counter()

    # The robot: computed and written by Rust, as `rhi replicate` does.
    lab = experiment.lab_for(config, preset=preset)
    cfg = lab.config
    trial_cols, summary_cols, comparison_cols = lab.replicate(seeds=seeds, out=str(folder))
    trials = trial_table(trial_cols)
    summary = table(summary_cols)
    robot = table(comparison_cols)
    for name in ("trials", "summary", "comparison"):
        files.extend([folder / f"{name}.csv", folder / f"{name}.json"])
    side = cfg["grid"]["sides"][0]
    variant = cfg["estimator"]["visuo_tactile"]
    _print(f"robot: {len(trials)} trials (preset {cfg['preset']!r}, {trials['seed'].nunique()} seeds)", verbose)

    # The humans.
    t1 = stats.table1()
    human = _human_experiment(human_dir, synthetic_seed)
    analysis = stats.analyse_experiment(human)
    ttests = analysis.ttests["proprioceptive_drift_mm"]
    pcs = analysis.partial_correlations if analysis.partial_correlations is not None else pd.DataFrame()
    comparison = comparison_table(t1, ttests, robot)

    # One trial's time course.
    row, trace = experiment.run_trial(
        figure_distance_cm, lab=lab, seed=int(cfg["grid"]["first_seed"]), side=side, variant=variant
    )

    tables: Dict[str, pd.DataFrame] = {
        "table1.csv": t1,
        "human_ttests.csv": ttests,
        "human_partial_correlations.csv": pcs,
        "human_comparison.csv": comparison,
        "time_course.csv": trace,
    }
    for name, df in tables.items():
        path = folder / name
        df.to_csv(path, index=False)
        files.append(path)
    (folder / "config.json").write_text(json.dumps(cfg, indent=2) + "\n", encoding="utf-8")
    files.append(folder / "config.json")

    human_label = "SYNTHETIC data set" if human.synthetic else f"data set ({human.description})"
    fig = plot.drift_vs_distance(
        comparison, title=f"Proprioceptive drift: humans (Table I; {human_label}) and the robot"
    )
    fig.savefig(folder / "drift_vs_distance.png", dpi=120)
    plt.close(fig)
    files.append(folder / "drift_vs_distance.png")
    fig = plot.time_course(
        trace,
        settle_s=float(cfg["trial"]["settle_s"]),
        title=f"One trial: {figure_distance_cm:g} cm, synchronous, proprio. + visuo-tactile "
        f"(drift {row['drift_cm']:.2f} cm)",
    )
    fig.savefig(folder / "time_course.png", dpi=120)
    plt.close(fig)
    files.append(folder / "time_course.png")

    if verbose:
        shown = comparison[
            [
                "distance_cm",
                "human_table1_mean_cm",
                "human_table1_sd_cm",
                "human_table1_p",
                "human_data_mean_cm",
                "human_data_sd_cm",
                "robot_mean_cm",
                "robot_sd_cm",
                "human_table1_relative",
                "robot_relative",
            ]
        ]
        print(f"\nHuman (Table I; {human_label}) vs robot drift, cm:\n")
        print(shown.to_string(index=False, float_format=lambda v: f"{v:.3f}", na_rep="—"))
        print(f"\nwrote {len(files)} files to {folder} in {time.perf_counter() - started:.1f} s")

    return Report(
        out=folder,
        trials=trials,
        summary=summary,
        table1=t1,
        human_ttests=ttests,
        human_partial_correlations=pcs,
        human_synthetic=human.synthetic,
        comparison=robot,
        human_comparison=comparison,
        time_course=trace,
        files=files,
    )


def _load_config(path: Optional[str]) -> Dict[str, Any]:
    """A configuration file: a study file (TOML, read by Rust's own loader, as
    ``rhi sweep --config``) or a JSON dict nested the same way."""
    if path is None:
        return {}
    if path.endswith(".toml"):
        return dict(load_study(path))
    return dict(json.loads(Path(path).read_text(encoding="utf-8")))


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
    r.add_argument("--preset", default="calibrated", help="estimator preset (default: calibrated)")
    r.add_argument("--duration-s", type=float, default=None, help="trial length, s (overrides trial.duration_s)")
    r.add_argument("--distances", type=float, nargs="+", default=None, help="robot distances, cm (grid.distances_cm)")
    human = r.add_mutually_exclusive_group()
    human.add_argument("--human-dir", default=None, help="folder with localisations.csv and questionnaire.csv")
    human.add_argument(
        "--synthetic", action="store_true", help="use the SYNTHETIC human data set (the default without --human-dir)"
    )
    r.add_argument("--synthetic-seed", type=int, default=0, help="seed of the synthetic data set (default 0)")
    r.add_argument("--quiet", action="store_true", help="print nothing")
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The command line: ``python -m rhi report [options]``."""
    args = _parser().parse_args(argv)
    config = _load_config(args.config)
    if args.duration_s is not None:
        config.setdefault("trial", {})["duration_s"] = args.duration_s
    if args.distances is not None:
        config.setdefault("grid", {})["distances_cm"] = list(args.distances)
    from . import RhiError

    try:
        run_report(
            args.out,
            seeds=args.seeds,
            config=config,
            preset=args.preset,
            human_dir=args.human_dir,
            synthetic_seed=args.synthetic_seed,
            verbose=not args.quiet,
        )
    except (RhiError, TypeError, stats.HumanDataError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0

