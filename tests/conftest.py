import atexit
import os
import shutil
import sys
import tempfile
from pathlib import Path

# JAX's persistent compilation cache in a temporary directory that child processes
# (notebook kernels, the 2-device subprocess, spawn workers, the wheel check) inherit
# through the environment: a program compiled once is not compiled again elsewhere.
if not os.environ.get("JAX_COMPILATION_CACHE_DIR"):
    _cache = tempfile.mkdtemp(prefix="tapjax-jax-cache-")
    os.environ["JAX_COMPILATION_CACHE_DIR"] = _cache
    atexit.register(shutil.rmtree, _cache, ignore_errors=True)
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES", "0")

import jax  # noqa: E402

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
