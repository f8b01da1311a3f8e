import pytest
import torch

from pipeline.run.errors import ConfigError
from pipeline.run.rundir import prepare_run_dir, write_json
from pipeline.run.runtime import library_versions, seed_everything, select_device


def test_refuses_existing_run_unless_overwrite(tmp_path):
    d = prepare_run_dir(tmp_path / "r", "x")
    write_json(d / "summary.json", {"a": 1})
    with pytest.raises(ConfigError, match="already holds a run"):
        prepare_run_dir(tmp_path / "r", "x")
    assert prepare_run_dir(tmp_path / "r", "x", overwrite=True) == d


def test_write_json_atomic_and_converts(tmp_path):
    write_json(tmp_path / "s.json", {"t": torch.tensor([1.0, 2.0]), "nan": float("nan")})
    assert (tmp_path / "s.json").read_text().count("null") == 1
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_seed_everything_and_device():
    seed_everything(3)
    a = torch.rand(3)
    seed_everything(3)
    assert torch.equal(a, torch.rand(3))
    with pytest.raises(ValueError, match="seed"):
        seed_everything(-1)
    assert select_device("cpu") == torch.device("cpu")
    assert select_device().type in ("cpu", "cuda", "mps")
    assert library_versions()["torch"].startswith("2.13.0")


def test_cli_parse_errors_are_one_line_and_help_still_prints(capsys):
    from dataclasses import dataclass

    import pytest

    from pipeline.run.cli import run_cli

    @dataclass(frozen=True)
    class Tiny:
        n: int = 1
        flag: bool = True

    ran = []
    for argv in (["--n", "abc"], ["--bogus", "1"], ["--flag", "maybe"]):
        with pytest.raises(SystemExit, match="^2$") as exit_info:
            run_cli(Tiny, ran.append, argv=argv)
        err = capsys.readouterr().err
        assert exit_info.value.code == 2 and err.startswith("error: ") and len(err.strip().splitlines()) == 1, err
    assert "--n" in err or "abc" in err or "maybe" in err
    assert not ran
    with pytest.raises(SystemExit, match="^0$") as exit_info:
        run_cli(Tiny, ran.append, argv=["--help"])
    assert exit_info.value.code == 0 and "--n" in capsys.readouterr().out
    run_cli(Tiny, ran.append, argv=["--n", "3", "--no-flag"])
    assert ran == [Tiny(n=3, flag=False)]


def test_run_files_keep_the_users_umask(tmp_path):
    import os

    from pipeline.run.rundir import write_json

    old = os.umask(0o027)
    try:
        write_json(tmp_path / "a.json", {"x": 1})
    finally:
        os.umask(old)
    assert (tmp_path / "a.json").stat().st_mode & 0o777 == 0o640
