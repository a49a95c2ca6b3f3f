"""The project's own files agree with its manifests: the licences the manifests name are in
the repository, CITATION.cff cites this version and the paper, and the URLs match."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

import artreg

ROOT = Path(__file__).resolve().parents[1]


def test_the_licence_files_are_the_ones_the_manifests_name() -> None:
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    cargo = tomllib.loads((ROOT / "Cargo.toml").read_text())
    assert pyproject["project"]["license"]["text"] == "MIT OR Apache-2.0"
    assert cargo["workspace"]["package"]["license"] == "MIT OR Apache-2.0"
    assert "Permission is hereby granted, free of charge" in (ROOT / "LICENSE-MIT").read_text()
    apache = (ROOT / "LICENSE-APACHE").read_text()
    assert "Apache License" in apache and "Version 2.0, January 2004" in apache


def test_citation_cites_this_version_and_the_paper() -> None:
    yaml = pytest.importorskip("yaml")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    assert str(cff["version"]) == artreg.__version__
    assert sorted(cff["license"]) == ["Apache-2.0", "MIT"]
    paper = cff["preferred-citation"]
    assert paper["type"] == "article" and paper["title"].startswith("ArtReg: Visuo-Tactile")
    assert [a["family-names"] for a in paper["authors"]] == ["Murali", "Kaboli"]
    urls = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["urls"]
    cargo = tomllib.loads((ROOT / "Cargo.toml").read_text())["workspace"]["package"]
    assert cff["repository-code"] == urls["Repository"] == cargo["repository"]
