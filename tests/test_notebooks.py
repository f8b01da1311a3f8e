from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))


def figures(nb) -> int:
    return sum(
        1 for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if "image/png" in o.get("data", {})
    )


def test_the_five_notebooks_are_there():
    assert {p.stem for p in NOTEBOOKS} >= {"agent_environment_loop", "a2c_by_hand", "qmaze", "lecture", "coursework"}


# the coursework notebook trains A2C on six seeds and the maze on three (~80 s of CPU), the DQN one ~10 s, the maze one
# compiles the engine and runs the recipe (~34 s), a2c_by_hand trains A2C by hand (23-41 s): executed by the slow
# run; their committed outputs, figures and prose are checked in the default run, and that they are the outputs of
# the code as it is (the digest test below)
SLOW = {"coursework.ipynb", "from_q_table_to_dqn.ipynb", "qmaze.ipynb", "a2c_by_hand.ipynb"}
PARAMS = [
    pytest.param(p, id=p.name, marks=pytest.mark.slow) if p.name in SLOW else pytest.param(p, id=p.name)
    for p in NOTEBOOKS
]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_teaches_and_is_committed_with_its_figures(path):
    committed = nbformat.read(path, as_version=4)
    assert figures(committed) >= 1, f"{path.name} is committed without a figure: run python notebooks/regenerate.py"
    cells = committed.cells
    silent = [
        i
        for i, c in enumerate(cells)
        if c.cell_type == "code" and (i == 0 or cells[i - 1].cell_type != "markdown" or len(cells[i - 1].source) < 80)
    ]
    assert not silent, f"{path.name}: code cells {silent} have no prose before them"
    assert not [o for c in cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]


@pytest.mark.parametrize("path", PARAMS)
def test_notebook_executes_with_its_figures(path, tmp_path):
    committed = nbformat.read(path, as_version=4)
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors
    assert figures(nb) >= figures(committed)  # every figure of the committed notebook renders inline again


def _regenerate():
    import importlib.util

    spec = importlib.util.spec_from_file_location("_notebooks_regenerate", NOTEBOOKS[0].parent / "regenerate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_committed_outputs_are_of_the_code_as_it_is(path):
    """A notebook's outputs were made by the code it imports as it is now: run python notebooks/regenerate.py
    after changing pipeline/ or recipes/ (its digest of them is stored in the notebook); no warning is in them."""
    committed = nbformat.read(path, as_version=4)
    stored = committed.metadata.get("pipeline", {}).get("sources_sha256")
    assert stored == _regenerate().sources_digest(), f"{path.name} predates the code: python notebooks/regenerate.py"
    stderr = [
        o for c in committed.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.get("name") == "stderr"
    ]
    assert not stderr, f"{path.name} has warnings in its outputs: {stderr[0]['text'][:200]}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_a_notebook_opens_with_objectives_and_ends_with_a_recap(path):
    cells = nbformat.read(path, as_version=4).cells
    assert "**What you will learn**" in cells[0].source and "**Roadmap**" in cells[0].source
    assert cells[-1].cell_type == "markdown" and cells[-1].source.startswith("## Recap")
    assert "pytorch.org/rl" in cells[-1].source  # links to TorchRL's documentation
