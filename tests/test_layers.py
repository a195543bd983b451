"""Imports point down the layers of docs/architecture.md (import-linter), and the table is the contract."""

from __future__ import annotations

import logging
import re
import tomllib

from importlinter.cli import lint_imports

from tests.conftest import ROOT


def _contract_layers() -> list[list[str]]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    (contract,) = config["tool"]["importlinter"]["contracts"]
    return [sorted(m.strip().strip("()") for m in layer.split("|")) for layer in contract["layers"]]


def test_no_import_goes_against_the_layers() -> None:
    # import-linter configures logging with dictConfig, which disables every logger that exists
    # already (missionctl's among them) for the rest of the session: give them back.
    before = {name: log.disabled for name, log in _loggers().items()}
    try:
        assert lint_imports(config_filename=str(ROOT / "pyproject.toml")) == 0
    finally:
        for name, log in _loggers().items():
            log.disabled = before.get(name, False)


def _loggers() -> dict[str, logging.Logger]:
    manager = logging.Logger.manager
    return {
        name: log for name, log in manager.loggerDict.items() if isinstance(log, logging.Logger)
    }


def test_the_documented_table_is_the_contract() -> None:
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| \d+ \| (.+?) \|", text, flags=re.M)
    documented = [sorted(re.findall(r"`([\w.]+)`", row)) for row in rows]
    assert documented == _contract_layers()
