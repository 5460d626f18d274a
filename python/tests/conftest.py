"""Shared fixtures: the repository's scenarios."""

import pathlib

import pytest

import skyrelay

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def paper():
    return skyrelay.Scenario.load(str(ROOT / "scenarios" / "paper.toml"))


@pytest.fixture
def short_paper(paper):
    """The paper scenario cut to 5 s (500 steps)."""
    return paper.with_overrides({"scenario.duration": 5.0})
