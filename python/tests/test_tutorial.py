"""The tutorial notebook (docs/tutorial/human_data.ipynb) runs end to end in a Jupyter
kernel (nbclient), on the synthetic study and on the Motyka & Litwin questionnaire. The
Motyka files are not in the repository: without them the test skips, and under CI=true
fails (python/tests/conftest.py), like the other tests of that data."""

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
NOTEBOOK = REPO / "docs" / "tutorial" / "human_data.ipynb"


def _motyka() -> Path:
    env = os.environ.get("RHI_SHARED_DIR")
    shared = Path(env) if env else REPO.parent / "shared"
    return shared / "external" / "motyka2019" / "questionnaire.csv"


def _outputs(cell) -> str:
    text = []
    for out in cell.get("outputs", []):
        if out.get("output_type") == "stream":
            text.append(out.get("text", ""))
        elif "data" in out:
            text.append(out["data"].get("text/plain", ""))
    return "".join(text)


def test_the_tutorial_runs_end_to_end():
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    if not _motyka().is_file():
        pytest.skip(f"Motyka 2019 data not found: {_motyka()} (set RHI_SHARED_DIR to the shared folder)")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(NOTEBOOK.parent)}}
    )
    client.execute()  # raises CellExecutionError, with the cell and its traceback, on any error
    text = "\n".join(_outputs(c) for c in nb.cells if c.cell_type == "code")
    # The synthetic study: the blank response and the skipped visual drift are said.
    assert "1 missing value(s)" in text and "skipped all of visual_drift_mm" in text
    # The figures were drawn (one PNG per figure call).
    pngs = sum("image/png" in o.get("data", {}) for c in nb.cells for o in c.get("outputs", []))
    assert pngs >= 5
    # The real study ran: its 50 participants and its mixed design.
    assert "50 participants; factors: distance_cm (between), synchrony (within)" in text
