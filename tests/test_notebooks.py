"""The notebooks of docs/notebooks, kept as jupytext percent scripts, run top to bottom in a
Jupyter kernel (nbclient) as a reader would run them, on the synthetic mill (seconds)."""
from __future__ import annotations

from pathlib import Path

import jupytext
from nbclient import NotebookClient

NOTEBOOKS = Path(__file__).resolve().parents[1] / "docs" / "notebooks"


def test_the_mill_notebook_runs_and_writes_its_figures(tmp_path, monkeypatch):
    monkeypatch.delenv("HETMILL_KINEMATICS", raising=False)  # its fallback: the synthetic mill
    monkeypatch.setenv("HETMILL_FIGURES", str(tmp_path / "figures"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    notebook = jupytext.read(NOTEBOOKS / "mill_from_python.py")
    NotebookClient(notebook, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path)}}).execute()
    for name in ("d50_field.png", "passing.png"):
        assert (tmp_path / "figures" / name).stat().st_size > 10_000, name
    printed = "".join(output.get("text", "") for cell in notebook.cells if cell.cell_type == "code"
                      for output in cell.get("outputs", []))
    assert "no segregation: whole-mill d50" in printed

