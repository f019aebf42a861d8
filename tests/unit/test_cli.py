"""The command line's help and where it reads and writes FMUs (cosim/common/paths.py's documented order)."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from cosim.cli import MAIN_SCENARIOS, build_parser
from cosim.common import paths


def parsers() -> list[tuple[str, argparse.ArgumentParser]]:
    """The main parser and every command's."""
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return [("tras-cosim", parser), *((f"tras-cosim {name}", sub) for name, sub in commands.choices.items())]


def test_every_command_and_argument_has_help_without_markup() -> None:
    for name, parser in parsers():
        text = parser.format_help()
        assert "``" not in text and ":func:" not in text, name
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                assert all(choice.help for choice in action._choices_actions), name
            else:
                where = f"{name}: {action.option_strings or action.dest}"
                assert action.help and action.help != argparse.SUPPRESS, where


def test_the_help_lists_the_packaged_scenarios_and_campaigns(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for folder, names in (("scenarios", ("zeta", "alpha")), ("campaigns", ("c-1",))):
        (tmp_path / folder).mkdir()
        for name in names:
            (tmp_path / folder / f"{name}.toml").write_text("")
    monkeypatch.setattr("cosim.system.scenario.SCENARIO_DIR", tmp_path / "scenarios")
    monkeypatch.setattr("cosim.sweep.campaign.CAMPAIGN_DIR", tmp_path / "campaigns")
    parser = dict(parsers())
    listing = parser["tras-cosim"].format_help()
    assert "built-in scenarios: alpha, zeta (run SCENARIO also takes a scenario TOML file)" in listing
    assert "built-in campaigns: c-1 (sweep CAMPAIGN also takes a campaign TOML file)" in listing
    assert f"main scenarios (run without a command): {', '.join(MAIN_SCENARIOS)}" in listing
    assert "a built-in scenario (alpha, zeta) or a scenario TOML file" in " ".join(
        parser["tras-cosim run"].format_help().split())


@pytest.fixture
def elsewhere(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A working directory without ``artifacts/``, no project variables, HOME in it."""
    for name in (paths.ARTIFACTS_ENV, "XDG_CACHE_HOME"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_fmus_are_read_from_the_variable_then_the_working_directory_then_the_package(
        elsewhere: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert paths.artifacts_dir() == paths.PROJECT_ROOT / "artifacts"  # this checkout's, in an editable install
    monkeypatch.setattr(paths, "checkout_root", lambda: None)  # as in an installed wheel
    assert paths.artifacts_dir() == paths.PACKAGED_ARTIFACTS == paths.PACKAGE_DIR / "artifacts"
    (elsewhere / "artifacts").mkdir()
    assert paths.artifacts_dir() == elsewhere / "artifacts"
    monkeypatch.setenv(paths.ARTIFACTS_ENV, str(elsewhere / "mine"))
    assert paths.artifacts_dir() == elsewhere / "mine"


def test_builds_never_write_into_an_installed_package(elsewhere: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert paths.build_dir() == paths.PROJECT_ROOT / "artifacts"  # an editable install builds into its checkout
    monkeypatch.setattr(paths, "checkout_root", lambda: None)
    assert paths.build_dir() == elsewhere / "home" / ".cache" / "tras-cosim" / "artifacts"
    monkeypatch.setenv("XDG_CACHE_HOME", str(elsewhere / "cache"))
    assert paths.build_dir() == elsewhere / "cache" / "tras-cosim" / "artifacts"
    (elsewhere / "artifacts").mkdir()
    assert paths.build_dir() == elsewhere / "artifacts"
    monkeypatch.setenv(paths.ARTIFACTS_ENV, str(elsewhere / "mine"))
    assert paths.build_dir() == elsewhere / "mine"


def test_a_checkout_is_told_from_an_installed_package() -> None:
    assert paths.checkout_root() == paths.PROJECT_ROOT and (paths.PROJECT_ROOT / "pyproject.toml").is_file()
    assert not paths.PACKAGED_ARTIFACTS.exists()  # setup.py creates it in the wheel only


@pytest.mark.parametrize("arguments", [["-q", "run", "paper"], ["run", "paper", "-q"], ["-q", "bench"],
                                       ["bench", "-q"], ["-q", "sweep", "rig-200"], ["sweep", "rig-200", "-q"]])
def test_quiet_counts_before_or_after_the_command(arguments: list[str]) -> None:
    assert build_parser().parse_args(arguments).quiet
    assert not build_parser().parse_args([a for a in arguments if a != "-q"]).quiet


def test_the_parser_loads_neither_scipy_nor_matplotlib() -> None:
    """Every command starts fast: building the parser (for ``--help``, ``info``, ``run``) imports neither the fit's
    scipy nor the report's matplotlib; the commands that need them import them when they run."""
    import subprocess
    import sys

    code = ("import sys; from cosim.cli import build_parser; build_parser(); "
            "print(' '.join(m for m in ('scipy', 'matplotlib') if m in sys.modules))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert loaded == "", f"building the parser imported {loaded}"
