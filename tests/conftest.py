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


DISK_TRIALS = dict(radius=0.048, mass=0.1, mu=0.17, torque_scale=3.0, markers=[[-0.035, 0.0], [0.035, 0.0]],
                   # trials "2" and "4" are pure translations
                   twists=[(0.3, 0.05, 5.0), (0.25, -0.1, -8.0), (0.35, 0.0, 0.0), (0.2, 0.1, 12.0),
                           (0.32, -0.04, 0.0), (0.28, 0.12, -3.0)])


@pytest.fixture(scope="session")
def disk_trials():
    """Six simulated disk trials (500 Hz, 0.1 mm marker noise, markers 70 mm apart) shared
    by the fitting and CLI tests, so that their fits share one compiled program."""
    from types import SimpleNamespace

    import tapjax as tj

    c = DISK_TRIALS
    body = tj.disk(c["radius"], c["mass"])
    surface = tj.Surface(c["mu"], torque_scale=c["torque_scale"])
    ts = tj.simulate_trials(body, surface, c["twists"], markers=c["markers"], noise=1e-4, seed=1)
    return SimpleNamespace(trials=ts, body=body, surface=surface, truth=ts.metadata["truth"], **c)


# pytest-xdist (pyproject's addopts: -n 2 --dist loadgroup): every test file is one group
# (its compiled programs and module-level counters stay in one worker), and the files
# that share a session fixture -- ``disk_trials`` (and its compiled fit), ``reproduce_quick``
# (every experiment run once) -- are one group.
_SHARED_GROUPS = {"test_slide_fit": "disk_trials", "test_cli_fit_slides": "disk_trials",
                  "test_cli_and_experiments": "reproduce_quick", "test_cli_impact": "reproduce_quick"}


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    for item in items:
        name = item.module.__name__.rsplit(".", 1)[-1]
        item.add_marker(pytest.mark.xdist_group(_SHARED_GROUPS.get(name, name)))
