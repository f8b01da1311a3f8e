"""Re-execute every notebook in this folder and save it with its outputs (figures included).

python notebooks/regenerate.py            # all notebooks
python notebooks/regenerate.py qmaze      # one
"""

from __future__ import annotations

import hashlib
import sys
import tempfile
from pathlib import Path

import nbformat
from nbclient import NotebookClient

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def sources_digest() -> str:
    """A digest of the code every notebook runs (``pipeline/`` and ``recipes/``): stored in a notebook when it is
    executed, so the suite can tell a notebook whose outputs predate that code."""
    h = hashlib.sha256()
    for path in sorted([*(ROOT / "pipeline").rglob("*.py"), *(ROOT / "recipes").glob("*.py")]):
        h.update(path.relative_to(ROOT).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def regenerate(path: Path) -> None:
    nb = nbformat.read(path, as_version=4)
    with tempfile.TemporaryDirectory() as tmp:  # runs write their files here, not into the repository
        NotebookClient(nb, timeout=900, kernel_name="python3", resources={"metadata": {"path": tmp}}).execute()
    nb.metadata["pipeline"] = {"sources_sha256": sources_digest()}
    nbformat.write(nb, path)
    figures = sum(1 for c in nb.cells for o in c.get("outputs", []) if "image/png" in o.get("data", {}))
    print(f"{path.name}: {figures} figure(s)")


if __name__ == "__main__":
    names = sys.argv[1:]
    for path in sorted(HERE.glob("*.ipynb")):
        if not names or path.stem in names:
            regenerate(path)
