"""Shared fixtures of the stamo Python tests (run by ctest as Python.pytest with
PYTHONPATH set to the build's python/ folder, STAMO_BIN to the `stamo` program)."""
import os
import pathlib

import pytest

SOURCE_DIR = pathlib.Path(os.environ.get("STAMO_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))


@pytest.fixture(scope="session")
def source_dir():
    return SOURCE_DIR


@pytest.fixture(scope="session")
def stamo():
    import stamo as module
    return module
