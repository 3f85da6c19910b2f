"""Shared fixtures: where the packaged FMUs are."""
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMU_DIR = ROOT / "target" / "fmu"


def fmu_path(name: str) -> pathlib.Path:
    path = FMU_DIR / f"{name}.fmu"
    if not path.exists():
        pytest.fail(f"{path} is missing: run `cargo xtask fmu` first")
    return path


@pytest.fixture(scope="session")
def hopper_fmu() -> pathlib.Path:
    return fmu_path("hopper")


@pytest.fixture(scope="session")
def pendulum_fmu() -> pathlib.Path:
    return fmu_path("pendulum")
