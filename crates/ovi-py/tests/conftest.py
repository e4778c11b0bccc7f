"""Shared fixtures: the ovi CLI binary, the repository root."""

import os
import pathlib
import subprocess

import pytest

try:  # one small MLP per expert query: torch's threads only cost here (2 shared cores)
    import torch

    torch.set_num_threads(1)
except ImportError:
    pass

ROOT = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def ovi_bin() -> str:
    """The `ovi` binary: $OVI_BIN, else target/release/ovi, else target/debug/ovi, else built
    with `cargo build --release -p ovi-cli`."""
    env = os.environ.get("OVI_BIN")
    if env:
        return env
    for p in (ROOT / "target/release/ovi", ROOT / "target/debug/ovi"):
        if p.exists():
            return str(p)
    subprocess.run(["cargo", "build", "--release", "-p", "ovi-cli"], cwd=ROOT, check=True)
    return str(ROOT / "target/release/ovi")
