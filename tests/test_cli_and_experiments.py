"""The command line and the experiments in --quick mode (numbers checked against the
thesis statements they reproduce, not against earlier output)."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tapjax as tj
from tapjax import cli

ROOT = Path(__file__).resolve().parent.parent


def test_slide_json(capsys):
    rc = cli.main(["slide", "--shape", "disk", "--radius", "0.05", "--mass", "0.1", "--mu", "0.25",
                   "--twist", "1", "0", "0", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["converged"]
    assert out["displacement"]["dx_m"] == pytest.approx(1 / (2 * 0.25 * 9.81), rel=1e-12)


def test_slide_bad_values_give_a_message_not_a_traceback(capsys):
    rc = cli.main(["slide", "--mu", "-1", "--twist", "1", "0", "0"])
    err = capsys.readouterr().err
    assert rc == 2 and "mu must be >= 0" in err and "Traceback" not in err


def test_solve_json_round_trips_through_slide(capsys):
    rc = cli.main(["solve", "--shape", "disk", "--mu", "0.25", "--target", "0.1", "0.02", "1.5", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["converged"] and out["method"] == "auto"
    tw = out["twist0"]
    rc = cli.main(["slide", "--shape", "disk", "--mu", "0.25", "--twist", str(tw["vx_m_s"]), str(tw["vy_m_s"]),
                   str(tw["omega_rad_s"]), "--json"])
    d = json.loads(capsys.readouterr().out)["displacement"]
    # the CLI slide at its default tolerance (about 1e-9 relative: this disk slide crosses
    # its rim, where the direct integrator errs by ~3e-9 rad)
    assert rc == 0 and d["dx_m"] == pytest.approx(0.1, abs=1e-8) and d["dy_m"] == pytest.approx(0.02, abs=1e-8)
    assert d["dtheta_rad"] == pytest.approx(1.5, abs=1e-8)
    # and an independent tight slide: the solve (exact across the rim) meets its 1e-9 tolerance
    tight = tj.slide(tj.disk(0.05, 0.1), tj.Surface(0.25), [tw["vx_m_s"], tw["vy_m_s"], tw["omega_rad_s"]], rtol=1e-12)
    np.testing.assert_allclose(np.asarray(tight.displacement), [0.1, 0.02, 1.5], atol=1e-9)


def test_solve_reports_failure_in_its_exit_status(capsys):
    rc = cli.main(["solve", "--mu", "0", "--target", "0.1", "0", "1"])  # nothing stops without friction
    assert rc == 3 and "converged = False" in capsys.readouterr().out
    rc = cli.main(["solve", "--shape", "disk", "--method", "newton", "--target", "0.1", "0", "1"])
    assert rc == 2 and "method" in capsys.readouterr().err


def test_bad_flags_exit_with_usage():
    p = subprocess.run([sys.executable, "-m", "tapjax.cli", "slide", "--twist", "1"], capture_output=True, text=True)
    assert p.returncode == 2 and "usage" in p.stderr and "Traceback" not in p.stderr


# every experiment once (~80 s, mostly compilation): slow marker, run by .ci/run
@pytest.mark.slow
def test_reproduce_quick_writes_index_and_matches_thesis(reproduce_quick):
    rc, tmp_path = reproduce_quick
    assert rc == 0
    index = (tmp_path / "index.md").read_text()
    for name in ["disk-displacement-functions", "barbell-displacement-functions", "square-equivalent-disk"]:
        assert name in index
        assert any((tmp_path / name).glob("*.csv")) and any((tmp_path / name).glob("*.png"))
    # Eq. 6.1 (thesis: 43.7 mm): the disk with the square's pure-spin torque; for a square of
    # side s, int |r| dA / A = (s / 6) (sqrt(2) + asinh(1)), so R = (3/2) of that
    import re

    section = index[index.index("## square-equivalent-disk"):]  # other experiments quote R too
    r_mm = float(re.search(r"R = ([0-9.]+) mm", section).group(1))
    assert r_mm == pytest.approx(1.5 * 76.2 / 6 * (math.sqrt(2) + math.asinh(1.0)), abs=0.006)
    import csv

    rows = list(csv.DictReader(open(tmp_path / "inverse-bisection-vs-ratio" / "solves.csv")))
    assert rows and all(r["ratio_converged"] == "True" for r in rows)
    assert max(float(r["bisection_err_m"]) for r in rows) <= 0.05e-3 * 1.001  # the thesis's tolerance
    assert max(float(r["ratio_err_m"]) for r in rows) <= 1e-9
    rows = list(csv.DictReader(open(tmp_path / "nonaxisymmetric-inverse-methods" / "solves.csv")))
    assert {r["method"] for r in rows} == {"newton", "practical", "practical-newton"}
    for r in rows:  # converged means the independent tight slide meets the target
        if r["converged"] == "True":
            assert float(r["residual"]) <= 1e-8
    from tapjax.experiments import square_equivalent_disk as sq

    assert sq.equivalent_radius(0.0762) == pytest.approx(0.0437, abs=5e-5)
    # the torque of the equivalent disk in pure spin equals the square's by construction
    import tapjax as tj
    import jax.numpy as jnp

    s = tj.Surface(0.21)
    t_sq = tj.friction_wrench(tj.rectangle(0.0762, 0.0762, 0.2), s, jnp.array([0.0, 0.0, 1.0]))[2]
    t_dk = tj.friction_wrench(tj.disk(sq.equivalent_radius(0.0762), 0.2), s, jnp.array([0.0, 0.0, 1.0]))[2]
    assert float(t_sq) == pytest.approx(float(t_dk), rel=1e-12)
    assert math.isfinite(float(t_sq))


def test_slide_and_strike_an_ellipse_from_the_command_line(capsys):
    import jax.numpy as jnp

    import tapjax as tj

    rc = cli.main(["slide", "--shape", "ellipse", "--semi-axes", "0.035", "0.025", "--mass", "0.0364", "--mu", "0.25",
                   "--twist", "1", "0.2", "10", "--json"])
    out = json.loads(capsys.readouterr().out)
    want = tj.slide(tj.ellipse(0.035, 0.025, 0.0364), tj.Surface(0.25), jnp.array([1.0, 0.2, 10.0])).displacement
    assert rc == 0 and out["converged"]
    assert out["displacement"]["dtheta_rad"] == pytest.approx(float(want[2]), rel=1e-12)
    rc = cli.main(["strike", "--shape", "ellipse", "--mass", "0.0364", "--speed", "0.6", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["contact_m"] == pytest.approx([-0.035, 0.0], abs=1e-15)


@pytest.mark.slow
def test_reachability_and_positioning_experiments_quick(reproduce_quick):
    """The Ch. 4 and Ch. 7 experiments' quick runs (inside ``tapjax reproduce --quick``):
    backprojected starts tapped with tapjax.tap land on the goal, every two-tap goal has a
    region, staircase plans stay in the cone; the closed-loop positioning rows judge
    success on the simulated pose and count taps consistently."""
    import csv

    rc, out = reproduce_quick
    assert rc == 0
    d = out / "reachability-ch4"
    rows = list(csv.DictReader(open(d / "backprojection_round_trip.csv")))
    assert rows and all(r["in_backprojection"] == "True" and r["one_tap_reachable"] == "True" for r in rows)
    assert max(float(r["landing_error_m"]) for r in rows) < 1e-7
    rows = list(csv.DictReader(open(d / "two_tap_goals.csv")))
    assert all(r["region_nonempty_free"] == "True" for r in rows)
    # an independent search's subgoal always lies in a nonempty region
    assert all(r["region_nonempty_device"] == "True" for r in rows if r["two_tap_subgoal_found"] == "True")
    rows = list(csv.DictReader(open(d / "staircase_plans.csv")))
    assert rows and all(r["taps_along_eta_in_K"] == "True" for r in rows)
    assert max(float(r["landing_error_m"]) for r in rows) < 1e-7
    assert (d / "fig_4_1_4_2_4_8.png").exists()
    rows = list(csv.DictReader(open(out / "positioning-monte-carlo" / "summary.csv")))
    assert rows
    for r in rows:
        assert 0.0 <= float(r["success_within_10"]) <= float(r["success"]) <= 1.0
        # 10 deg in 10 mm lies outside one tap's cone (0.71 deg/mm): never done in one tap
        assert 2 <= float(r["median_taps"]) <= float(r["p90_taps"]) <= float(r["worst_taps"])
        assert float(r["success_within_10"]) >= 0.9, r  # the multi-tap planner reaches the goal
