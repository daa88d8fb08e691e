import sys
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)
sys.path.insert(0, str(Path(__file__).parent))

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def reproduce_quick(tmp_path_factory):
    """``tapjax reproduce --quick`` once per test session (several tests read its output)."""
    from tapjax import cli

    out = tmp_path_factory.mktemp("reproduce_quick")
    rc = cli.main(["reproduce", "--quick", "--out", str(out)])
    return rc, out
