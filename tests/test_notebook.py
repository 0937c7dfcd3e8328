"""The example notebook runs from top to bottom (nbclient, in a fresh kernel)."""

from pathlib import Path

import pytest

pytestmark = pytest.mark.long

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "paper_walkthrough.ipynb"


def test_the_walkthrough_notebook_runs_and_shows_its_figures(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    # Committed without outputs: what runs is what a reader gets.
    assert all(not cell.get("outputs") for cell in notebook.cells if cell.cell_type == "code")
    client = nbclient.NotebookClient(
        notebook, timeout=600, kernel_name="python3", resources={"metadata": {"path": tmp_path}}
    )
    client.execute()
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 4  # the arm, the regions, the tracking figure, the failure
    text = "".join(o.get("text", "") for o in outputs)
    assert "completed max error" in text and "at rest" in text
    replay = [o for o in outputs if "text/html" in o.get("data", {})]
    assert replay and "iframe" in replay[0]["data"]["text/html"]
