"""Loading the tidy CSV files: round trip and errors that name file, column and row."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import rhi
import rhi.stats as rs

LOC_HEADER = "participant,distance_cm,phase,hand,trial,position_mm\n"
Q_HEADER = "participant,distance_cm,statement,score\n"


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _good_localisations():
    lines = []
    for hand in ("real", "rubber"):
        for phase in ("pre", "post"):
            for t in (1, 2):
                lines.append(f"P1,15,{phase},{hand},{t},{t * 1.5}")
    return LOC_HEADER + "\n".join(lines) + "\n"


def test_round_trip_of_synthetic_csv(tmp_path):
    exp = rs.synthetic_experiment(seed=3, n_participants=4)
    loc_path, q_path = exp.to_csv(tmp_path / "out")
    back = rs.load_experiment(loc_path, q_path)
    assert back.synthetic
    pd.testing.assert_frame_equal(back.localisations, exp.localisations, check_exact=False, rtol=1e-15)
    pd.testing.assert_frame_equal(back.questionnaire, exp.questionnaire, check_exact=False, rtol=1e-15)


def test_measured_data_is_not_marked_synthetic(tmp_path):
    loc = _write(tmp_path, "loc.csv", _good_localisations())
    q = _write(tmp_path, "q.csv", Q_HEADER + "P1,15,S1,10\n")
    exp = rs.load_experiment(loc, q)
    assert not exp.synthetic
    assert exp.localisations["trial"].dtype == np.int64
    assert exp.localisations["distance_cm"].dtype == np.int64
    assert exp.localisations["participant"].iloc[0] == "P1"


def _error(tmp_path, name, text, reader=rs.read_localisations, **kw):
    path = _write(tmp_path, name, text)
    with pytest.raises(rs.HumanDataError) as info:
        reader(path, **kw)
    err = info.value
    assert isinstance(err, ValueError)
    assert str(path) in str(err) and err.path == str(path)
    return err


def test_missing_column_named(tmp_path):
    text = _good_localisations().replace("position_mm", "pos")
    err = _error(tmp_path, "loc.csv", text)
    assert err.column == "position_mm" and err.row is None
    assert "'position_mm'" in str(err)


def test_bad_phase_names_column_and_row(tmp_path):
    lines = _good_localisations().splitlines()
    lines[3] = lines[3].replace(",post,", ",Pre,")  # data row 3, file line 4
    err = _error(tmp_path, "loc.csv", "\n".join(lines) + "\n")
    assert (err.column, err.row) == ("phase", 3)
    assert "column 'phase'" in str(err) and "row 3 (line 4)" in str(err) and "'Pre'" in str(err)


def test_bad_hand(tmp_path):
    lines = _good_localisations().splitlines()
    lines[5] = lines[5].replace(",rubber,", ",left,")
    err = _error(tmp_path, "loc.csv", "\n".join(lines) + "\n")
    assert (err.column, err.row) == ("hand", 5)


def test_non_numeric_position(tmp_path):
    lines = _good_localisations().splitlines()
    lines[2] = lines[2].rsplit(",", 1)[0] + ",abc"
    err = _error(tmp_path, "loc.csv", "\n".join(lines) + "\n")
    assert (err.column, err.row) == ("position_mm", 2)
    assert "not a finite number" in str(err)


def test_empty_cell(tmp_path):
    lines = _good_localisations().splitlines()
    lines[6] = lines[6].replace("P1,", ",", 1)
    err = _error(tmp_path, "loc.csv", "\n".join(lines) + "\n")
    assert (err.column, err.row) == ("participant", 6) and "missing value" in str(err)


def test_bad_trial_and_distance(tmp_path):
    lines = _good_localisations().splitlines()
    lines[1] = "P1,15,pre,real,1.5,1.5"
    err = _error(tmp_path, "loc.csv", "\n".join(lines) + "\n")
    assert (err.column, err.row) == ("trial", 1)
    lines[1] = "P1,-15,pre,real,1,1.5"
    err = _error(tmp_path, "loc2.csv", "\n".join(lines) + "\n")
    assert (err.column, err.row) == ("distance_cm", 1)


def test_duplicate_trial(tmp_path):
    text = _good_localisations() + "P1,15,post,rubber,2,9.0\n"
    err = _error(tmp_path, "loc.csv", text)
    assert (err.column, err.row) == ("trial", 9) and "repeats row 8" in str(err)


def test_missing_phase(tmp_path):
    lines = [l for l in _good_localisations().splitlines() if ",post,rubber," not in l]
    err = _error(tmp_path, "loc.csv", "\n".join(lines) + "\n")
    assert err.column == "phase" and err.row == 5
    assert "'post'" in str(err)


def test_score_out_of_scale_and_scale_parameter(tmp_path):
    text = Q_HEADER + "P1,15,S1,10\nP1,15,S2,-100\nP1,15,S3,100.5\n"
    err = _error(tmp_path, "q.csv", text, reader=rs.read_questionnaire)
    assert (err.column, err.row) == ("score", 3) and "-100..100" in str(err)
    path = _write(tmp_path, "q7.csv", Q_HEADER + "P1,15,S1,3\nP1,15,S2,8\n")
    err = _error(tmp_path, "q7.csv", path.read_text(), reader=rs.read_questionnaire, score_range=(1, 7))
    assert (err.column, err.row) == ("score", 2)
    assert len(rs.read_questionnaire(_write(tmp_path, "ok.csv", Q_HEADER + "P1,15,S1,3\n"), score_range=(1, 7))) == 1


def test_duplicate_answer(tmp_path):
    err = _error(tmp_path, "q.csv", Q_HEADER + "P1,15,S1,10\nP1,15,S2,5\nP1,15,S1,12\n", reader=rs.read_questionnaire)
    assert (err.column, err.row) == ("statement", 3)


def test_empty_file(tmp_path):
    err = _error(tmp_path, "loc.csv", "")
    assert err.column is None


def test_dataframe_input_is_validated_too():
    df = pd.DataFrame({"participant": ["A", "A"], "distance_cm": [15, 15], "phase": ["pre", "during"],
                       "hand": ["real", "real"], "trial": [1, 1], "position_mm": [0.0, 1.0]})
    with pytest.raises(rs.HumanDataError) as info:
        rs.proprioceptive_drift(df)
    assert (info.value.path, info.value.column, info.value.row) == ("<DataFrame>", "phase", 2)
    df["phase"] = ["pre", "post"]
    df.loc[1, "position_mm"] = np.inf
    with pytest.raises(rs.HumanDataError) as info:
        rs.proprioceptive_drift(df)
    assert (info.value.column, info.value.row) == ("position_mm", 2)


def test_human_data_error_is_an_rhi_error_and_a_value_error():
    # The package's promise: every domain error is an rhi.RhiError.
    from rhi.stats import HumanDataError

    assert issubclass(HumanDataError, rhi.RhiError)
    assert issubclass(HumanDataError, ValueError)
