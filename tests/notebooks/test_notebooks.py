"""Every notebook runs to the end with a short-duration setting, and matches its source in notebooks/src/.

Each notebook has one cell tagged ``parameters``; the test inserts a cell after it that assigns the
short settings (as papermill does), executes the notebook with nbclient in a fresh kernel, and fails
on the first cell that raises. The FMUs and the .ssp are built once for the whole module.
"""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from quav_ftc.fmus.build import build_fmus
from quav_ftc.system.archive import build_ssp

NOTEBOOK_DIR = Path(__file__).resolve().parents[2] / "notebooks"
#: Seconds a single cell may take before the test fails (a hung kernel must not hang the suite).
CELL_TIMEOUT = 600


def _generator():
    spec = importlib.util.spec_from_file_location("make_notebooks", NOTEBOOK_DIR / "make_notebooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> dict:
    """The three FMUs and the .ssp archive, built once."""
    out = tmp_path_factory.mktemp("notebook_build")
    fmus = build_fmus(out / "fmus")
    return {"fmu_dir": out / "fmus", "ssp": build_ssp(out, fmus)}


def _short_settings(name: str, built: dict, out: Path) -> dict:
    """The overrides of each notebook's parameters cell: short runs, prebuilt FMUs, outputs into ``out``."""
    return {
        "01_reproduce_paper": {"DURATION": 6.0, "DISTURBANCE_WINDOW": (2.0, 3.0), "FAULT_ONSET": 4.0,
                               "TRANSIENT_END": 1.0, "JOBS": 2, "OUT": str(out)},
        "02_fmus_in_isolation": {"FMU_DIR": str(built["fmu_dir"]), "OUT": str(out)},
        "03_ssp_cosimulation": {"SSP": str(built["ssp"]), "STOP_TIME": 2.0, "CUSTOM_FAULT_ONSET": 1.0,
                                "CUSTOM_STOP_TIME": 2.0, "OUT": str(out)},
        "04_linearisation_vs_ladrc": {"QUICK": True, "OUT": str(out)},
    }[name]


def with_parameters(notebook, settings: dict):
    """``notebook`` with a cell assigning ``settings`` inserted after its ``parameters`` cell."""
    tagged = [i for i, cell in enumerate(notebook.cells) if "parameters" in cell.metadata.get("tags", [])]
    assert len(tagged) == 1, f"expected one cell tagged 'parameters', found {len(tagged)}"
    assigned = {target.id for node in ast.parse(notebook.cells[tagged[0]].source).body
                if isinstance(node, ast.Assign) for target in node.targets if isinstance(target, ast.Name)}
    unknown = set(settings) - assigned
    assert not unknown, f"the parameters cell does not define {sorted(unknown)} (it defines {sorted(assigned)})"
    source = "\n".join(f"{name} = {value!r}" for name, value in settings.items())
    cell = nbformat.v4.new_code_cell(source, metadata={"tags": ["injected-parameters"]})
    cell["id"] = "injected-parameters"
    notebook.cells.insert(tagged[0] + 1, cell)
    return notebook


NOTEBOOKS = sorted(p.stem for p in NOTEBOOK_DIR.glob("[0-9][0-9]_*.ipynb"))


def test_the_four_notebooks_exist():
    assert NOTEBOOKS == ["01_reproduce_paper", "02_fmus_in_isolation", "03_ssp_cosimulation",
                         "04_linearisation_vs_ladrc"]


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_matches_its_source_and_has_no_outputs(name):
    generator = _generator()
    source = NOTEBOOK_DIR / "src" / f"{name}.py"
    committed = (NOTEBOOK_DIR / f"{name}.ipynb").read_text(encoding="utf-8")
    assert committed == generator.notebook_text(generator.notebook_from_source(source)), (
        f"notebooks/{name}.ipynb is stale; run python3 notebooks/make_notebooks.py")
    notebook = nbformat.reads(committed, as_version=4)
    assert all(not cell.get("outputs") for cell in notebook.cells if cell.cell_type == "code")


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_without_error(name, built, tmp_path):
    notebook = nbformat.read(NOTEBOOK_DIR / f"{name}.ipynb", as_version=4)
    with_parameters(notebook, _short_settings(name, built, tmp_path / "out"))
    client = NotebookClient(notebook, timeout=CELL_TIMEOUT, kernel_name="python3",
                            resources={"metadata": {"path": str(NOTEBOOK_DIR)}})
    client.execute()  # raises CellExecutionError naming the cell and the traceback
    errors = [output for cell in notebook.cells if cell.cell_type == "code"
              for output in cell.get("outputs", []) if output.get("output_type") == "error"]
    assert not errors


def test_a_parameter_the_notebook_does_not_define_is_refused():
    notebook = nbformat.v4.new_notebook()
    notebook.cells.append(nbformat.v4.new_code_cell("DURATION = 50.0", metadata={"tags": ["parameters"]}))
    with pytest.raises(AssertionError, match="does not define"):
        with_parameters(notebook, {"DURATON": 30.0})
