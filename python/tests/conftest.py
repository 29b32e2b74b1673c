"""Shared helpers of the brids package's tests."""

from __future__ import annotations

import os
import pathlib

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


def in_ci() -> bool:
    """CI sets CI or BRIDS_CI: a missing tool fails there instead of skipping."""
    return bool(os.environ.get("CI") or os.environ.get("BRIDS_CI"))


def need(condition: bool, why: str) -> None:
    """Skip (locally) or fail (in CI) when a test's tool is missing."""
    if not condition:
        if in_ci():
            pytest.fail(f"{why} (required under CI)")
        pytest.skip(why)


@pytest.fixture
def brids_bin() -> pathlib.Path:
    """The `brids` binary: $BRIDS_BIN, else the workspace's release build."""
    path = pathlib.Path(os.environ.get("BRIDS_BIN", REPO / "target" / "release" / "brids"))
    need(path.is_file(), f"no brids binary at {path}: cargo build --release -p brids")
    return path
