"""The installed distribution is what fjpy/pyproject.toml and
fjpy/Cargo.toml say: named fj-control (the registry's `fj` is another
project), importing as `fj`, one version (the workspace's), type stubs
and py.typed shipped, and a Python floor that is true: the one
pyproject.toml states, the abi3 floor the wheel is built for, and the
interpreter these tests run on (which they need: tomllib is 3.11's)."""

import importlib.metadata as md
import re
import sys
import tomllib

import fj
from conftest import REPO

DIST = "fj-control"


def floor_of_pyproject():
    spec = tomllib.loads((REPO / "fjpy" / "pyproject.toml").read_text())["project"]["requires-python"]
    m = re.fullmatch(r">=(\d+)\.(\d+)", spec)
    assert m, spec
    return int(m[1]), int(m[2])


def floor_of_abi3():
    cargo = tomllib.loads((REPO / "fjpy" / "Cargo.toml").read_text())
    features = [f for f in cargo["dependencies"]["pyo3"]["features"] if f.startswith("abi3-py")]
    assert len(features) == 1, features
    digits = features[0].removeprefix("abi3-py")
    return int(digits[0]), int(digits[1:])


def test_the_python_floor_is_the_abi3_floor_and_this_interpreter_meets_it():
    assert floor_of_pyproject() == floor_of_abi3() == (3, 11)
    assert sys.version_info[:2] >= floor_of_pyproject()
    assert md.metadata(DIST)["Requires-Python"] == ">=3.11"


def test_the_distribution_is_fj_control_with_the_workspace_version():
    workspace = tomllib.loads((REPO / "Cargo.toml").read_text())["workspace"]["package"]["version"]
    assert md.version(DIST) == workspace == fj.__version__
    meta = md.metadata(DIST)
    assert meta["Name"] == DIST
    assert meta["License-Expression"] == "MIT OR Apache-2.0"
    assert "Typing :: Typed" in meta.get_all("Classifier")
    assert "fj.Model.load" in meta.get_payload()  # the README is the long description


def test_the_wheel_ships_stubs_and_py_typed():
    files = {str(f) for f in md.files(DIST) or []}
    assert "fj/__init__.pyi" in files and "fj/py.typed" in files, sorted(files)
    assert md.packages_distributions()["fj"] == [DIST]
