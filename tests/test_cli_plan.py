"""``tapjax plan``: bad input exits 2 with a message naming the flag (before anything is
compiled: default tests); the planned tap of the thesis's task, executed with
tapjax.tap and replanned, reaches the goal, ``done`` at the goal, an unreachable goal
exits 3 with the reason (the planner compiles: slow)."""

import json
import math

import jax.numpy as jnp
import pytest

import tapjax as tj
from tapjax import cli


def _run(capsys, *argv):
    rc = cli.main(["plan", *argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.mark.parametrize("argv, flag", [
    (["--goal", "0.01", "0", "nan"], "--goal"),
    (["--goal", "0.01", "0", "0.1", "--pose", "0", "inf", "0"], "--pose"),
    (["--goal", "0.01", "0", "0.1", "--tolerance", "-1", "1"], "--tolerance"),
    (["--goal", "0.01", "0", "0.1", "--kind", "no-such-planner"], "--kind"),
    (["--goal", "0.01", "0", "0.1", "--option", "candidates=1", "--option", "candidates=2"], "--option"),
    (["--goal", "0.01", "0", "0.1", "--option", "tolerance=1"], "--option"),
])
def test_bad_input_exits_2_naming_the_flag(capsys, argv, flag):
    rc, out, err = _run(capsys, *argv)
    assert rc == 2 and flag in err and "Traceback" not in err


def test_negative_numbers_in_exponent_form_are_numbers(capsys):
    rc, _, err = _run(capsys, "--pose", "-1e-3", "-8.5e-19", "-.5", "--goal", "-2E-2", "0", "0", "--kind", "nope")
    assert rc == 2 and "--kind" in err  # parsed: the error is the kind's, not a usage error


def test_malformed_flags_exit_with_usage(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["plan", "--goal", "0.01", "0"])
    assert exc.value.code == 2 and "usage" in capsys.readouterr().err


@pytest.mark.slow
def test_plan_json_executes_to_the_goal_done_and_unreachable(capsys):
    setup = tj.thesis_setup()
    goal = [0.01, 0.0, 10.0]
    pose = [0.0, 0.0, 0.0]
    for step in range(3):
        rc, out, _ = _run(capsys, "--pose", *map(str, pose[:2]), str(math.degrees(pose[2])), "--goal",
                          *map(str, goal), "--degrees", "--json", "--simulate")
        doc = json.loads(out)
        assert rc == 0 and doc["tap"]["status"] == "converged" and doc["reason"] is None
        if doc["tap"]["done"]:
            break
        t = doc["tap"]
        r = tj.tap(setup.body, setup.surface, setup.device.striker, setup.contact_model, pose=jnp.asarray(pose),
                   contact=jnp.asarray(t["contact_m"]), normal=jnp.asarray(t["normal"]), speed=t["speed_m_s"],
                   incidence=t["incidence_rad"], rtol=1e-12)
        pred = doc["predicted_pose"]
        assert [pred["x_m"], pred["y_m"], pred["theta_rad"]] == pytest.approx([float(v) for v in r.final_pose],
                                                                               abs=1e-8)
        # the twist the command prints is the one tapjax.tap gives the body
        assert [t["twist0"][k] for k in ("vx_m_s", "vy_m_s", "omega_rad_s")] == pytest.approx(
            [float(v) for v in r.twist0], rel=1e-6, abs=1e-9)
        pose = [float(v) for v in r.final_pose]
    assert step >= 1 and doc["tap"]["done"]  # the thesis's task takes two taps (exact two-tap)
    assert math.hypot(pose[0] - 0.01, pose[1]) < 1e-6 and abs(pose[2] - math.radians(10.0)) < 1e-5
    # text output, and a goal beyond two maximal taps: exit 3 with the reason
    rc, out, err = _run(capsys, "--goal", "0.2", "0", "0")
    assert rc == 3 and "unreachable" in out and "above_speed_max" in err and "no feasible subgoal" in err
