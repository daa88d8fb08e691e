"""The impact command line (strike, fit-impacts) and the impact experiments in --quick mode."""

import csv
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from tapjax import cli

ROOT = Path(__file__).resolve().parent.parent


def test_strike_json_matches_table_6_4_run_b(capsys):
    rc = cli.main(["strike", "--shape", "disk", "--radius", "0.049", "--mass", "0.0525", "--speed", "0.56",
                   "--incidence", "10", "--e", "0.54", "--json"])
    out = json.loads(capsys.readouterr().out)
    tw = out["twist0"]
    assert rc == 0 and out["mode"] == "C-sticking"
    # closed form of a central sticking impact (Eqs. A.36-A.37 solved forward, A.41-A.42)
    Ms, M = 0.0293, 0.0525
    Py = 1.54 * 0.56 * math.cos(math.radians(10)) / (1 / Ms + 1 / M)
    Px = 0.56 * math.sin(math.radians(10)) / (3.5 / Ms + 3 / M)
    assert math.hypot(tw["vx_m_s"], tw["vy_m_s"]) == pytest.approx(math.hypot(Px, Py) / M, rel=1e-12)
    assert abs(tw["omega_rad_s"]) == pytest.approx(Px * 0.049 / (0.5 * M * 0.049**2), rel=1e-12)


def test_strike_bad_values(capsys):
    rc = cli.main(["strike", "--speed", "1", "--e", "1.5"])
    assert rc == 2 and "e (coefficient of restitution)" in capsys.readouterr().err


def test_fit_impacts_on_a_user_log(tmp_path, capsys):
    sys.path.insert(0, str(ROOT / "tests"))
    from test_impact_data import synthetic

    _, n, d, q, P = synthetic(n=300, mu=0.25, e=0.55)
    np.savez(tmp_path / "log.npz", n=n, d=d, qdot_pre=q, p_true=P)
    rc = cli.main(["fit-impacts", str(tmp_path / "log.npz"), "--variant", "poisson", "--restitution", "constant",
                   "--mass", "0.05", "--radius-of-gyration", "0.02", "--steps", "2500", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["converged"]
    assert out["params"]["mu_r"] == pytest.approx(0.25, abs=3e-3) and out["params"]["e0"] == pytest.approx(0.55, abs=3e-3)
    assert out["heldout_median_rel_error"] < 1e-3
    rc = cli.main(["fit-impacts", str(tmp_path / "missing")])
    assert rc == 2 and "not found" in capsys.readouterr().err


# every experiment once (~80 s, mostly compilation): slow marker, run by .ci/run
@pytest.mark.slow
def test_impact_experiments_quick(reproduce_quick):
    rc, tmp_path = reproduce_quick
    assert rc == 0
    rows = list(csv.DictReader(open(tmp_path / "impact-tables" / "impact_tables.csv")))
    for r in rows:  # v0 and the velocity direction against the thesis's printed predictions
        assert abs(float(r["ours_v0"]) - float(r["printed_v0"])) <= 0.6
        assert abs(abs(float(r["ours_dir"])) - abs(float(r["printed_dir"]))) <= 0.05
        if r["table"] == "6.4":  # disk, sticking central impact: omega within the printed rounding (+0.3%)
            assert abs(float(r["ours_w0"]) - float(r["printed_w0"])) <= 0.003 * float(r["printed_w0"]) + 0.05
    index = (tmp_path / "index.md").read_text()
    import re

    # Eq. 3.7 for a uniform disk, R 0.05 m, mu_r 0.25: K = +-(M R / I) mu_r / sqrt(1 + mu_r^2)
    # (Table 8.1 prints 9.704; the ring 4.851)
    lo, hi = map(float, re.search(r"K = \[([-0-9.]+), ([-0-9.]+)\]", index).groups())
    bound = 2 / 0.05 * 0.25 / math.sqrt(1 + 0.25**2)
    assert hi == pytest.approx(bound, abs=1e-4) and lo == pytest.approx(-bound, abs=1e-4)

    errs = [float(x) for x in re.findall(r"max relative twist error ([0-9.e+-]+)", index)]
    assert len(errs) == 2 and max(errs) < 1e-10  # geometric inverse round trips
    assert any((tmp_path / "impact-cones").glob("*.png"))
