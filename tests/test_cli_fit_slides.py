"""``tapjax fit-slides``: one real fit of a small simulated log through the CLI (module
fixture: --json --plot), then cheap checks that reuse its compiled programs (human
output and the exit-3 path with one iteration, figure paging, the status -> exit code
mapping) and error paths that never fit."""

import contextlib
import dataclasses
import io
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

import tapjax as tj
from tapjax.cli.fit_slides import exit_status
from tapjax.cli.main import main

from conftest import DISK_TRIALS

MU, TORQUE_SCALE = DISK_TRIALS["mu"], DISK_TRIALS["torque_scale"]
FIGURES = ("velocity_profiles.png", "residuals.png", "rms_residuals.png")


def _strict_json(text):
    def reject(c):
        raise AssertionError(f"non-standard JSON constant {c}")

    return json.loads(text, parse_constant=reject)


def _is_png(path):
    data = path.read_bytes()
    return len(data) > 1000 and data[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run(tmp_path_factory, disk_trials):
    """Simulate and write the log once; one fit through the CLI (--json --plot), the
    SlideFit it made kept (a spy on tapjax.fit_slides) for the cheap tests below."""
    tmp = tmp_path_factory.mktemp("fit_slides")
    log, figs = tmp / "log.csv", tmp / "figs"
    ts = disk_trials.trials  # the session's simulated disk log (its fits share one compiled program)
    tj.save_trials(ts, log)
    with open(log, "a") as f:  # a trial too short to fit: reported in "rejected", the others fitted
        f.write("short,0.0,-0.035,0,0.035,0\nshort,0.002,-0.035,0,0.035,0\n")
    seen = {}
    real = tj.fit_slides

    def spy(trials, *args, **kwargs):
        seen["fit"], seen["trials"], seen["kwargs"] = real(trials, *args, **kwargs), trials, kwargs
        return seen["fit"]

    buf = io.StringIO()
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(buf):
        mp.setattr(tj, "fit_slides", spy)
        with pytest.warns(UserWarning, match="short"):
            rc = main(["fit-slides", str(log), "--json", "--plot", str(figs)])
    return SimpleNamespace(rc=rc, out=_strict_json(buf.getvalue()), truth=ts.metadata["truth"], log=log, figs=figs,
                           tmp=tmp, **seen)


def ts_ids(run):
    return tuple(str(i) for i in range(len(DISK_TRIALS["twists"])))


def test_json_fit_recovers_the_truth(run):
    out = run.out
    assert run.rc == 0 and out["converged"] and out["status"] == "converged"
    assert run.kwargs["progress"] is False  # --json: no progress bar
    assert out["method"] == "trajectory" and out["mode"] == "slide" and out["params"] == ["mu", "torque_scale"]
    assert out["log"] == str(run.log) and list(out["rejected"]) == ["short"] and "samples" in out["rejected"]["short"]
    v, se = out["values"], out["stderr"]
    assert 0 < se["mu"] < 0.01 and 0 < se["torque_scale"] < 0.1
    assert abs(v["mu"] - MU) < 4 * se["mu"]
    assert abs(v["torque_scale"] - TORQUE_SCALE) < 4 * se["torque_scale"]
    c = np.array(out["correlation"])
    assert c.shape == (2, 2) and np.allclose(np.diag(c), 1.0) and np.allclose(c, c.T) and abs(c[0, 1]) < 0.98
    assert out["known"]["g"] == pytest.approx(9.81)
    assert 0.5e-4 < out["sigma_m"] < 2e-4  # the simulated noise: 0.1 mm
    ident = out["identifiability"]
    assert ident["rank"] == 2 and ident["warnings"] == [] and ident["determined"] == {"mu": True, "torque_scale": True}
    assert [t["id"] for t in out["trials"]] == list(ts_ids(run))
    for t, tw, t0 in zip(out["trials"], run.truth["twist0"], run.truth["t_impact"]):
        got = [t["twist0"][k] for k in ("vx_m_s", "vy_m_s", "omega_rad_s")]
        sd = [t["twist0_stderr"][k] for k in ("vx_m_s", "vy_m_s", "omega_rad_s")]
        assert np.all(np.abs(np.subtract(got, tw)) < 5 * np.asarray(sd) + 1e-9), (t["id"], got, tw)
        assert t["speed0_m_s"] == pytest.approx(math.hypot(got[0], got[1]))
        assert abs(t["t_impact_s"] - t0) < 5 * t["t_impact_stderr_s"] + 1e-9
        assert 0.5e-4 < t["rms_residual_m"] < 2e-4 and t["status"] == "converged"
        assert set(t["pose0"]) == {"x_m", "y_m", "theta_rad"}


def test_figures_written(run):
    assert run.out["figures"] == [str(run.figs / f) for f in FIGURES]
    for f in FIGURES:
        assert _is_png(run.figs / f), f


def test_human_output_and_exit_3_when_not_converged(run, capsys):
    # the compiled programs are cached: one iteration costs about a second
    with pytest.warns(UserWarning, match="short"):
        rc = main(["fit-slides", str(run.log), "--no-progress", "--max-iterations", "1", "--known", "g=9.81",
                   "--initial", "mu=0.2", "torque_scale=2"])
    out = capsys.readouterr().out
    assert rc == 3
    assert "status max_steps" in out and "Fisher information: numerical rank" in out
    assert "|v0| [m/s]" in out and "omega0 [rad/s]" in out and "t_impact [s]" in out and "RMS [mm]" in out
    rows = [line.split() for line in out.splitlines() if line.split()[:1] in (["0"], ["1"], ["2"], ["3"])]
    assert [r[0] for r in rows] == ["0", "1", "2", "3"] and all(len(r) == 6 for r in rows)
    assert "rejected trial short:" in out


def test_exit_status_mapping(run):
    assert exit_status(run.fit) == 0
    for code in (tj.RESULTS.max_steps, tj.RESULTS.not_converged, tj.RESULTS.nonfinite):
        assert exit_status(dataclasses.replace(run.fit, status=int(code))) == 3


def test_figures_page_over_many_trials(run):
    from tapjax.cli.figures import fit_figures

    files = fit_figures(run.fit, run.trials, run.tmp / "paged", per_page=3)
    names = [f.name for f in files]
    assert names == ["velocity_profiles_1.png", "velocity_profiles_2.png", "residuals_1.png", "residuals_2.png",
                     "rms_residuals.png"]
    assert all(_is_png(f) for f in files)


# ----------------------------------------------------------------------------- bad input (no fit)

def _bad_log(tmp_path):
    (tmp_path / "bad.json").write_text(json.dumps({"format": "tapjax-trials/1",
                                                   "body": {"shape": "disk", "radius": 0.048, "mass": 0.1}}))
    (tmp_path / "bad.csv").write_text("trial,t,x,y,theta\n0,0.0,0,0,0\n0,0.002,0,abc,0\n0,0.004,0,0,0\n")
    return tmp_path / "bad.csv"


def test_malformed_log_exit_2_names_file_and_column(tmp_path, capsys):
    path = _bad_log(tmp_path)
    rc = main(["fit-slides", str(path), "--json"])
    cap = capsys.readouterr()
    assert rc == 2 and cap.out == ""
    assert str(path) in cap.err and "column 'y'" in cap.err and "abc" in cap.err


def test_missing_log_exit_2(tmp_path, capsys):
    rc = main(["fit-slides", str(tmp_path / "nothing.csv")])
    assert rc == 2 and "no such file" in capsys.readouterr().err


def test_unknown_params_exit_2(tmp_path, capsys):
    rc = main(["fit-slides", str(tmp_path / "never-read.csv"), "--params", "mu", "friction"])
    err = capsys.readouterr().err
    assert rc == 2 and "'friction'" in err and all(k in err for k in tj.fitting.FIT_PARAMS)


def test_known_conflicts_and_malformed_assignments(tmp_path, capsys):
    path = str(tmp_path / "never-read.csv")
    assert main(["fit-slides", path, "--params", "mu", "--known", "mu=0.2"]) == 2
    assert "also in --params" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:  # argparse: not NAME=VALUE
        main(["fit-slides", path, "--known", "g"])
    assert exc.value.code == 2 and "NAME=VALUE" in capsys.readouterr().err
