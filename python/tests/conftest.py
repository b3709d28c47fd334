import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _cli() -> Path:
    env = os.environ.get("BONDLAB_BIN")
    if env:
        return Path(env)
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "release" / "bondlab"


@pytest.fixture(scope="session")
def cli():
    """Runs the bondlab command line (the Rust side of every comparison): build it with
    `cargo build --release` or point BONDLAB_BIN at it."""
    exe = _cli()
    if not exe.exists():
        raise RuntimeError(f"{exe}: no bondlab binary (cargo build --release, or set BONDLAB_BIN)")

    def run(*args, check=True):
        p = subprocess.run(
            [str(exe), *map(str, args)], capture_output=True, text=True, env={**os.environ, "CI": "true"}
        )
        if check and p.returncode != 0:
            raise AssertionError(f"bondlab {' '.join(map(str, args))}: exit {p.returncode}\n{p.stderr}")
        return p

    return run
