"""Shared helpers of fj's Python tests: the repository root and its model
files, read as fj's own source of truth."""

import pathlib
import tomllib

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def repo():
    return REPO


def model_file(name):
    """The model file `models/<name>.toml`, parsed."""
    return tomllib.loads((REPO / "models" / f"{name}.toml").read_text())
