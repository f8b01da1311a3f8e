"""The planted-bug list of ``benchmarks/planted_bugs.py`` fits the tree: every snippet it replaces occurs exactly once
in its file, every replacement plants something that still compiles, every test it runs exists, so the list cannot
rot silently when the code moves (the script itself refuses such a list, but only when someone runs it)."""

import importlib.util
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _load():
    """The script, loaded by path (benchmarks/ is not a package); its __main__ block does not run."""
    name = "_benchmarks_planted_bugs"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / "planted_bugs.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # the dataclasses resolve their annotations through it
        spec.loader.exec_module(module)
    return sys.modules[name]


PB = _load()


def test_there_are_at_least_30_mutations_with_unique_slug_ids():
    ids = [m.id for m in PB.MUTATIONS]
    assert len(ids) >= 30
    assert len(set(ids)) == len(ids), [i for i in ids if ids.count(i) > 1]
    assert all(re.fullmatch(r"[a-z0-9]+(-[a-z0-9]+)*", i) for i in ids), ids


def test_every_snippet_occurs_exactly_once_and_every_test_exists():
    for m in PB.MUTATIONS:
        text = (ROOT / m.where).read_text()
        assert PB.occurrences(text, m.old) == 1, (m.id, m.where, m.old)
        assert m.new != m.old, m.id
        assert m.what and m.tests, m.id
        for test in m.tests:
            assert (ROOT / test.split("::")[0]).is_file(), (m.id, test)
            assert "test_notebooks.py" not in test, (m.id, test)
    assert PB.problems(PB.MUTATIONS, ROOT) == []


def test_the_check_catches_a_snippet_that_moved():
    m = PB.MUTATIONS[0]
    moved = PB.Mutation(m.id, m.where, m.old + "\n# not there", m.new, m.what, m.tests)
    twice = PB.Mutation("twice", m.where, "\n", "\n\n", m.what, m.tests)
    broken = PB.Mutation("broken", m.where, m.old, m.old + " (", m.what, m.tests)
    gone = PB.Mutation("gone", m.where, m.old, m.new, m.what, ("tests/no_such_test.py",))
    found = PB.problems([moved, twice, broken, gone], ROOT)
    assert len(found) == 4
    assert "occurs 0 times" in found[0] and "times" in found[1] and "compile" in found[2] and "exist" in found[3]
