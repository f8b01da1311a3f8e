"""Sizes up to the coursework report's 500: what limits them is the memory estimate, refused in one line."""

import pytest

from pipeline.algos import tabular_td
from pipeline.algos.tabular_td.memory import check_sizes, size_needs
from pipeline.run.errors import ConfigError
from tests.conftest import run_recipe


def test_memory_estimate_grows_with_the_states_not_the_entrance_variants_and_refuses_by_field():
    small, big = (sum(n.bytes for n in size_needs(s, 8, 8)) for s in (40, 500))
    # the entrance variants are solved a chunk at a time: size 500 fits this machine (all at once: ~24 GB)
    assert small < 50e6 and 2e9 < big < 6e9
    solver = [n.bytes for n in size_needs(500, 8, 8) if "exact solvers" in n.what]
    assert solver and solver[0] < 0.2 * 6 * 498 * 500**2 * 4 * 8
    check_sizes([40, 100], 8, 8, available=10**9)
    with pytest.raises(ConfigError, match=r"size 500 needs ~.* of memory \(the exact solvers") as err:
        check_sizes([40, 500], 8, 8, available=10**9)
    assert err.value.fields == ("sizes",)


def test_above_the_reports_largest_size_is_refused_before_any_run_directory(tmp_path):
    proc = run_recipe("qmaze_tabular", "--sizes", "501", "--out", str(tmp_path / "x"), check=False)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert f"--sizes must be in [5, {tabular_td.MAX_SIZE}]" in proc.stderr and tabular_td.MAX_SIZE == 500
    assert not (tmp_path / "x").exists()
