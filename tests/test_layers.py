"""The import-linter contracts of pyproject.toml hold (also without `make lint`)."""

import tomllib
from pathlib import Path

from importlinter.cli import lint_imports

ROOT = Path(__file__).resolve().parents[1]


def test_pyproject_declares_the_layer_contracts():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    contracts = {tuple(c["source_modules"]): c["forbidden_modules"] for c in config["contracts"]}
    assert contracts[("synth_data",)] == ["dancebench"]
    system = next(k for k in contracts if "dancebench.capture" in k)
    assert {"synth_data", "dancebench.bench", "dancebench.metrics",
            "dancebench.studies"} <= set(contracts[system])
    assert {"synth_data", "dancebench.studies", "dancebench.bench"} <= set(
        contracts[("dancebench.metrics",)])


def test_import_contracts_are_kept(monkeypatch, capsys):
    monkeypatch.chdir(ROOT)  # lint-imports reads ./pyproject.toml and analyses this tree
    monkeypatch.syspath_prepend(str(ROOT))
    code = lint_imports(no_cache=True)
    out = capsys.readouterr().out
    assert code == 0, out
    assert "0 broken" in out
