"""Meta-tests of the notebooks: each is collected by nbval (or excluded with a reason) and saved from a clean run."""

import json
import re
import subprocess
import sys

import pytest

from grasplib import paths
from grasplib.notebooks import notebook_files

sys.path.insert(0, str(paths.REPO))
from conftest import NBVAL_EXCLUDED  # noqa: E402

NOTEBOOKS = notebook_files()


def test_every_notebook_is_collected_by_nbval_or_excluded_with_a_reason():
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "--nbval", "--collect-only", "-q", "notebooks"],
        cwd=paths.REPO, capture_output=True, text=True, timeout=300,
    ).stdout
    collected = {line.split("::")[0] for line in out.splitlines() if ".ipynb::" in line}
    for nb in NOTEBOOKS:
        rel = nb.relative_to(paths.REPO).as_posix()
        if rel in NBVAL_EXCLUDED:
            assert NBVAL_EXCLUDED[rel].strip(), f"{rel} is excluded from nbval without a reason"
        else:
            assert rel in collected, f"{rel} is neither collected by nbval nor excluded with a reason"
    for rel in NBVAL_EXCLUDED:
        assert (paths.REPO / rel).exists(), f"conftest.py excludes {rel}, which does not exist"


def test_the_test_command_runs_nbval():
    makefile = (paths.REPO / "Makefile").read_text()
    test_rule = makefile.split("\ntest:", 1)[1].split("\n\n", 1)[0]
    assert "--nbval" in test_rule and "nbval_sanitize.cfg" in test_rule


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_follows_the_house_conventions(nb):
    data = json.loads(nb.read_text())
    assert re.fullmatch(r"\d\d_[a-z0-9_]+\.ipynb", nb.name)
    assert data["metadata"]["kernelspec"]["name"] == "python3"
    cells = data["cells"]
    first = "".join(cells[0]["source"])
    assert cells[0]["cell_type"] == "markdown" and first.startswith(f"# {nb.name[:2]} · ") and "Reproduces:" in first
    code = [c for c in cells if c["cell_type"] == "code"]
    assert "parameters" in code[0]["metadata"].get("tags", []), "the first code cell must be tagged 'parameters'"
    counts = [c["execution_count"] for c in code]
    assert counts == list(range(1, len(code) + 1)), f"not saved from one clean top-to-bottom run: {counts}"
    for i, c in enumerate(code):
        assert not any(o["output_type"] == "error" for o in c["outputs"]), f"cell {i} holds an error"
        assert "pip install" not in "".join(c["source"]), "no pip install cells: environment.txt pins everything"
