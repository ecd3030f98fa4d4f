"""Statistics of human rubber-hand experiments, for any design.

On numpy, scipy, pandas, pingouin and statsmodels; it never touches the native model
(``rhi._rhi``) except to read the paper's Table I.

- Design: the condition columns are *factors* (``factors=[...]``; default
  ``distance_cm`` and, where present, ``synchrony``, whose values may be spelled
  sync/async as everywhere in rhi; ``rhi.stats.factors``). They run through loading,
  validation, measures, exclusion (per cell), tests, correction and the report.
- Load: ``load_experiment`` reads the two tables (localisations and questionnaire;
  CSV files or DataFrames, long or wide, found and stated in
  ``HumanExperiment.formats``; either may be absent) into a validated
  ``HumanExperiment``, with a lab's own column names (``columns=``), the questionnaire's
  scale (``score_range=``, else inferred with a ``ScoreRangeWarning``) and one policy
  for missing values (``missing=``, ``rhi.stats.missing``); bad input raises
  ``HumanDataError`` (a ``ValueError``) naming file, column and row.
- Measures: ``proprioceptive_drift``, ``visual_drift`` (mean post − mean pre, mm)
  and ``illusion_index`` (mean S1–S3 − mean S4–S10, groups ``illusion=``/
  ``control=``), together in ``participant_measures``.
- Analysis: ``exclude_outliers`` (beyond k = 2 SD of the cell mean),
  ``ttest_by_condition`` (the paper's Table I columns), and the reviewers' tables
  from pingouin/statsmodels, each with a ``method`` column: ``one_sample_tests``
  (CI, Cohen's d, BF10, corrected p), ``contrast_tests`` (synchronous vs
  asynchronous), ``rm_anova`` (with sphericity correction), ``rm_correlations``
  beside the paper's pooled ``partial_correlations``, ``correct_pvalues``
  (Bonferroni, Holm, FDR), rank tests of questionnaire items (``item_tests``), effect
  sizes' CIs and power (``rhi.stats.effects``); all of it in ``analyse_experiment``,
  which runs every test the design allows and lists the others in
  ``HumanAnalysis.skipped`` with the reason.
- The paper's Table I: ``table1``, with t and p recomputed by
  ``ttest_from_summary``.
- Data without people: ``synthetic_experiment`` (SYNTHETIC, seeded) and the real
  published questionnaire of Motyka & Litwin (2019),
  ``read_motyka2019_questionnaire``.
"""

import inspect

from .analysis import SKIPPED_COLUMNS, HumanAnalysis, analyse_experiment, participant_measures
from .drift import drift, proprioceptive_drift, visual_drift
from .exclusion import MEASURES, Exclusion, exclude_outliers
from .factors import DEFAULT_FACTORS, SYNCHRONY_LEVELS, normalise_synchrony
from .hypothesis import (
    CORRECTIONS,
    IncompleteDataWarning,
    contrast_tests,
    correct_pvalues,
    design,
    one_sample_tests,
    rm_anova,
    rm_correlation,
    rm_correlations,
)
from .effects import d_confidence_interval, n_for_power, t_power
from .illusion import DEFAULT_CONTROL, DEFAULT_ILLUSION, illusion_index
from .items import ITEM_TEST_COLUMNS, item_tests
from .missing import MISSING_POLICIES, MissingDataWarning
from .inference import (
    TTEST_COLUMNS,
    PartialCorrelation,
    TTestResult,
    bonferroni,
    paired_ttest,
    partial_correlation,
    partial_correlations,
    ttest_1samp,
    ttest_by_condition,
    ttest_from_summary,
    welch_ttest,
)
from .load import (
    HANDS,
    LOCALISATION_COLUMNS,
    PAPER_SCORE_RANGE,
    PHASES,
    QUESTIONNAIRE_COLUMNS,
    SCORE_SCALES,
    HumanDataError,
    HumanExperiment,
    ScoreRangeWarning,
    infer_score_range,
    load_experiment,
    read_localisations,
    read_questionnaire,
    validate_localisations,
    validate_questionnaire,
    write_experiment,
)
from .motyka import (
    MOTYKA2019_CONDITIONS,
    MOTYKA2019_CONTROL,
    MOTYKA2019_DISTANCE_CM,
    MOTYKA2019_ILLUSION,
    MOTYKA2019_SCORE_RANGE,
    read_motyka2019_questionnaire,
)
from .synthetic import PAPER_DISTANCES_CM, STATEMENT_CENTRES, synthetic_experiment
from .table1 import TABLE1_LAYOUT, read_table1_csv, table1, table1_layout

from .robot import robot_measures, robot_partial_correlations

__all__ = [
    "ITEM_TEST_COLUMNS",
    "MISSING_POLICIES",
    "SCORE_SCALES",
    "SKIPPED_COLUMNS",
    "MissingDataWarning",
    "ScoreRangeWarning",
    "d_confidence_interval",
    "infer_score_range",
    "item_tests",
    "n_for_power",
    "t_power",
    "CORRECTIONS",
    "DEFAULT_FACTORS",
    "IncompleteDataWarning",
    "SYNCHRONY_LEVELS",
    "contrast_tests",
    "correct_pvalues",
    "design",
    "normalise_synchrony",
    "one_sample_tests",
    "rm_anova",
    "rm_correlation",
    "rm_correlations",
    "DEFAULT_CONTROL",
    "DEFAULT_ILLUSION",
    "HANDS",
    "LOCALISATION_COLUMNS",
    "MEASURES",
    "MOTYKA2019_CONDITIONS",
    "MOTYKA2019_CONTROL",
    "MOTYKA2019_DISTANCE_CM",
    "MOTYKA2019_ILLUSION",
    "MOTYKA2019_SCORE_RANGE",
    "PAPER_DISTANCES_CM",
    "PAPER_SCORE_RANGE",
    "PHASES",
    "QUESTIONNAIRE_COLUMNS",
    "STATEMENT_CENTRES",
    "TTEST_COLUMNS",
    "Exclusion",
    "HumanAnalysis",
    "HumanDataError",
    "HumanExperiment",
    "PartialCorrelation",
    "TTestResult",
    "analyse_experiment",
    "bonferroni",
    "drift",
    "exclude_outliers",
    "illusion_index",
    "load_experiment",
    "paired_ttest",
    "participant_measures",
    "partial_correlation",
    "partial_correlations",
    "robot_measures",
    "robot_partial_correlations",
    "proprioceptive_drift",
    "read_localisations",
    "read_motyka2019_questionnaire",
    "read_questionnaire",
    "read_table1_csv",
    "synthetic_experiment",
    "table1",
    "table1_layout",
    "TABLE1_LAYOUT",
    "ttest_1samp",
    "ttest_by_condition",
    "ttest_from_summary",
    "validate_localisations",
    "validate_questionnaire",
    "visual_drift",
    "welch_ttest",
    "write_experiment",
]


def _check_arguments() -> None:
    # Every public function checks its DataFrame (and HumanExperiment) arguments at the
    # call: a list or a dict where a table belongs raises TypeError naming the argument,
    # not an AttributeError from inside pandas.
    from .._checks import typed_arguments

    namespace = globals()
    for name in __all__:
        value = namespace[name]
        if inspect.isfunction(value):
            namespace[name] = typed_arguments(value, extra=(HumanExperiment,))


_check_arguments()
