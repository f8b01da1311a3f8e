"""Bad numbers, every recipe, generated from the configs: each numeric field (int or float, Optional and
tuples of them included) gets NaN, +-inf and -1 on its command line and must exit 2 with one line naming
its flag, before any run directory exists. A field added to a Config is covered without listing it here.

Where a value is legitimate it is in :data:`ALLOWED`, with the reason. What the code accepts but should not,
or refuses without naming the flag, is in :data:`KNOWN_BUGS` (strict xfail: fixing it turns the case into a
failure until its entry is removed).

The run never starts: ``pipeline.run.config.prepare_run_dir`` (where every recipe makes its run directory,
after its checks) raises here, so an accepted value costs nothing and is reported as accepted.
"""

from __future__ import annotations

import dataclasses
import re
import signal
import sys
import types
import typing

import pytest

import pipeline.run.config as run_config
from pipeline.run.cli import run_cli
from tests.conftest import ROOT, load_recipe

VALUES = ("nan", "inf", "-1")

# (recipe, field, value): why the value is a legitimate one
ALLOWED = {
    ("a2c_cartpole", "log_std_init", "-1"): "a log: -1 is a scale of e^-1 (range [-20, 5])",
    ("qmaze_tabular", "init", "-1"): "an initial Q value: negative is a pessimistic start (range [-1e12, 1e12])",
}

# (recipe, field, value): the production bug (reported; the fix is for the code, not this list)
KNOWN_BUGS: dict = {}  # none known today


def _numeric(hint) -> type | None:
    """int or float for a field typed ``int``, ``float``, ``X | None`` or ``tuple[X, ...]`` (and optional)."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        rest = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(rest) != 1:
            return None
        hint = rest[0]
    if typing.get_origin(hint) is tuple:
        args = typing.get_args(hint)
        hint = args[0] if len(args) == 2 and args[1] is Ellipsis else None
    return hint if hint in (int, float) else None


def _recipes_with_config() -> list[str]:
    names = []
    for path in sorted((ROOT / "recipes").glob("*.py")):
        if "\nclass Config" in path.read_text() or "\nConfig = " in path.read_text():
            names.append(path.stem)
    return names


def _generated() -> list[tuple[str, str, str]]:
    """(recipe, field, value) for every numeric field of every recipe's Config and every bad value."""
    keys = []
    for name in _recipes_with_config():
        config, _ = load_recipe(name)
        hints = typing.get_type_hints(config)
        numeric = [f.name for f in dataclasses.fields(config) if _numeric(hints[f.name]) is not None]
        # an int field's nan and inf are refused by the parser itself, before any check of the project's
        keys += [(name, f, v) for f in numeric for v in VALUES if _numeric(hints[f]) is float or v == "-1"]
    return keys


GENERATED = _generated()
CASES = [
    pytest.param(
        *key,
        marks=[pytest.mark.xfail(strict=True, reason=KNOWN_BUGS[key])] if key in KNOWN_BUGS else [],
        id=f"{key[0]} --{key[1].replace('_', '-')} {key[2]}",
    )
    for key in GENERATED
    if key not in ALLOWED
]


class _RunStarted(BaseException):
    """The recipe got past its checks (its run directory was about to be made)."""


def test_the_matrix_covers_every_learner_and_its_lists_are_live():
    covered = {(name, field) for name, field, _ in GENERATED}
    for name, field in [
        ("a2c_cartpole", "lr"),
        ("a2c_cartpole", "gae_lambda"),
        ("reinforce_linear", "lr"),
        ("reinforce_linear", "max_grad_norm"),
        ("qmaze_tabular", "alpha"),
        ("qmaze_tabular", "maze_seed"),  # Optional[int]
        ("a2c_cartpole", "hidden"),  # tuple[int, ...]
    ] + ([("dqn_cartpole", "lr")] if (ROOT / "recipes" / "dqn_cartpole.py").exists() else []):
        assert (name, field) in covered, (name, field)
    # every entry of the two lists is a generated case (a renamed or removed field leaves no stale entry)
    assert set(ALLOWED) <= set(GENERATED), set(ALLOWED) - set(GENERATED)
    assert set(KNOWN_BUGS) <= set(GENERATED), set(KNOWN_BUGS) - set(GENERATED)
    assert not set(ALLOWED) & set(KNOWN_BUGS)


@pytest.fixture(scope="module")
def no_run(tmp_path_factory):
    """A directory for the --out of every case (none may appear), and no run directory made by anything."""

    def started(*args, **kwargs):
        raise _RunStarted

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(run_config, "prepare_run_dir", started)
        yield tmp_path_factory.mktemp("bad_numbers")


@pytest.mark.parametrize("name,field,value", CASES)
def test_a_bad_number_exits_2_with_one_line_naming_its_flag(no_run, capsys, name, field, value):
    config, main = load_recipe(name)
    flag = "--" + field.replace("_", "-")
    out = no_run / f"{name}-{field}-{value}"
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        with pytest.raises(SystemExit) as exc:
            run_cli(config, main, [flag, value, "--out", str(out)], defaults=_defaults(name))
    except _RunStarted:
        pytest.fail(f"{name} {flag} {value} was accepted: the run was starting")
    finally:  # a session entered before the run directory leaves its signal handlers
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2
    assert len(err) == 1 and err[0].startswith("error: "), err
    assert re.search(rf"(?<![\w-]){re.escape(flag)}(?![\w-])", err[0]), err[0]  # --lr, not --lr-horizon
    assert not out.exists()


def _defaults(name: str):
    return getattr(sys.modules[f"_recipe_{name}"], "defaults", None)
