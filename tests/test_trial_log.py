"""The trial-log format (tapjax-trials/1): round trips, marker fits, and every malformed
log rejected with a message naming the file, trial and column.  numpy-level and fast:
nothing here slides or integrates."""

import json
import re
import sys

import jax
import numpy as np
import pytest

import tapjax
from tapjax.fitting.trial_log import (
    BODY_SHAPES,
    body_from_spec,
    body_spec,
    load_trials,
    markers_from_pose,
    pose_from_markers,
    save_trials,
    striker_from_spec,
    striker_spec,
)
from tapjax.fitting.trials import TRIAL_FORMAT, Trial, TrialLogError, TrialSet

GEOMETRY = np.array([[0.04, 0.01], [-0.03, 0.025], [0.005, -0.035]])
DISK = {"shape": "disk", "radius": 0.05, "mass": 0.2}


def _pose(t, spin=4.0, theta0=-1.0):
    return np.stack([0.3 * t - 0.1 * t**2, 0.05 * np.sin(3 * t), theta0 + spin * t], axis=-1)


def _trial_set(ids=("1", "b 2"), with_striker=True, with_markers=False):
    rng = np.random.default_rng(3)
    trials = []
    for n, tid in enumerate(ids):
        t = 0.5 + np.linspace(0.0, 1.0, 7 + n) ** 1.3
        pose = _pose(t, spin=3.0 + n)
        striker = None
        if with_striker and n == 0:
            striker = rng.normal(scale=0.1, size=(t.size, 2))
            striker[3:] = np.nan  # not tracked after the impact: empty cells
        markers = markers_from_pose(GEOMETRY, pose) + rng.normal(scale=1e-4, size=(t.size, 3, 2)) \
            if with_markers else None
        trials.append(Trial(id=tid, t=t, pose=pose, markers=markers, striker=striker,
                            contact=np.array([0.05, 0.001 * n]), normal=np.array([-1.0, 0.0])))
    return TrialSet(tuple(trials), body=tapjax.ellipse(0.06, 0.03, 0.15), marker_geometry=GEOMETRY,
                    striker=tapjax.Striker.sphere(0.0293, 0.01), surface_spec={"mu": 0.25, "g": 9.81},
                    metadata={"operator": "wh", "session": 3})


def _write(tmp_path, header, rows, sidecar=None, name="run"):
    """A csv log from a header string and rows of cells, plus its sidecar."""
    table = tmp_path / f"{name}.csv"
    table.write_text(header + "\n" + "".join(",".join(str(c) for c in r) + "\n" for r in rows))
    side = {"format": TRIAL_FORMAT, "body": DISK} if sidecar is None else sidecar
    if side is not False:
        (tmp_path / f"{name}.json").write_text(json.dumps(side))
    return table


def _pose_rows(ids=("1", "2"), k=4):
    return [[tid, 0.1 * i, 0.01 * i, 0.002 * i, 0.3 * i] for tid in ids for i in range(k)]


def _match(*parts):
    return ".*".join(re.escape(p) for p in parts)


# ----------------------------------------------------------------------- round trips


@pytest.mark.parametrize("suffix", ["csv", "parquet"])
@pytest.mark.parametrize("form", ["pose", "markers"])
def test_save_load_round_trip(tmp_path, suffix, form):
    if suffix == "parquet":
        pytest.importorskip("pyarrow")
    ts = _trial_set(ids=("1", "b 2", "17"), with_markers=form == "markers")
    path = save_trials(ts, tmp_path / f"run.{suffix}", form=form)
    back = load_trials(path)
    assert back.ids == ("1", "b 2", "17") and back.rejected == {} and back.path == path
    for a, b in zip(ts, back):
        np.testing.assert_array_equal(b.t, a.t)
        if form == "pose":
            np.testing.assert_array_equal(b.pose, a.pose)
            assert b.markers is None
        else:
            np.testing.assert_array_equal(b.markers, a.markers)
            np.testing.assert_array_equal(b.pose, pose_from_markers(GEOMETRY, a.markers)[0])
            np.testing.assert_allclose(b.pose[:, :2], a.pose[:, :2], atol=5e-4)  # the 0.1 mm marker noise
            np.testing.assert_allclose(b.pose[:, 2], a.pose[:, 2], atol=1e-2)
        if a.striker is None:
            assert np.all(np.isnan(b.striker))
        else:
            np.testing.assert_array_equal(b.striker, a.striker)
            assert b.has_striker
        np.testing.assert_array_equal(b.contact, a.contact)
        np.testing.assert_array_equal(b.normal, a.normal)
    assert back.body_spec == body_spec(ts.body) and back.body.panels == ts.body.panels
    assert back.striker_spec == {"kind": "sphere", "mass": 0.0293, "radius": 0.01}
    assert float(back.striker.inertia) == pytest.approx(float(ts.striker.inertia), rel=1e-15)
    assert back.surface_spec == {"mu": 0.25, "g": 9.81} and back.metadata == {"operator": "wh", "session": 3}
    np.testing.assert_array_equal(back.marker_geometry, GEOMETRY)
    if suffix == "csv":
        text = path.read_text().splitlines()
        assert text[0].endswith("striker_x,striker_y") and text[4].endswith(",,")  # empty cells
    # and again: a loaded set saves and loads to the same numbers
    again = load_trials(save_trials(back, tmp_path / f"again.{suffix}"))
    for a, b in zip(back, again):
        np.testing.assert_array_equal(b.pose, a.pose)


def test_markers_written_from_poses(tmp_path):
    """form='markers' for trials without marker data places the markers from the poses."""
    ts = _trial_set(with_striker=False)
    back = load_trials(save_trials(ts, tmp_path / "run.csv", form="markers"))
    assert "striker_x" not in (tmp_path / "run.csv").read_text()
    for a, b in zip(ts, back):
        assert b.striker is None
        np.testing.assert_allclose(b.pose, a.pose, rtol=0, atol=1e-14)
        np.testing.assert_allclose(b.markers, markers_from_pose(GEOMETRY, a.pose), rtol=0, atol=1e-16)


def test_integer_ids_and_sidecar_json_path(tmp_path):
    pd = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    rows = _pose_rows(ids=(7, 3), k=5)
    frame = pd.DataFrame(rows, columns=["trial", "t", "x", "y", "theta"])
    frame.to_parquet(tmp_path / "ints.parquet", index=False)
    assert frame["trial"].dtype.kind == "i"
    side = {"format": TRIAL_FORMAT, "body": DISK, "trials": {"3": {"contact": [0.05, 0], "normal": [-2, 0]}}}
    (tmp_path / "ints.json").write_text(json.dumps(side))
    ts = load_trials(tmp_path / "ints.json")  # the sidecar finds its table
    assert ts.ids == ("7", "3") and ts["3"].num_samples == 5 and ts[1].id == "3"
    np.testing.assert_array_equal(ts["3"].normal, [-1.0, 0.0])  # normalised
    assert ts["7"].contact is None and float(ts.body.radius) == 0.05
    # the same ids written as text in a csv
    csv_ts = load_trials(_write(tmp_path, "trial,t,x,y,theta", rows, side, name="ints_csv"))
    assert csv_ts.ids == ("7", "3")
    for a, b in zip(ts, csv_ts):
        np.testing.assert_array_equal(a.pose, b.pose)


def test_interleaved_rows_and_theta_unwrapped_in_pose_form(tmp_path):
    th = np.angle(np.exp(1j * (2.5 + 1.1 * np.arange(8))))  # wrapped angles of a steady spin
    rows = []
    for i, a in enumerate(th):
        rows += [["b", i, 0, 0, a], ["a", i, 1, 1, -a]]
    ts = load_trials(_write(tmp_path, "trial,t,x,y,theta", rows))
    assert ts.ids == ("b", "a")
    np.testing.assert_allclose(ts["b"].pose[:, 2], np.unwrap(th))
    np.testing.assert_allclose(ts["b"].pose[:, 2], 2.5 + 1.1 * np.arange(8), atol=1e-12)
    np.testing.assert_allclose(ts["a"].pose[:, 2], -2.5 - 1.1 * np.arange(8), atol=1e-12)


SPECS = [
    {"shape": "disk", "radius": 0.05, "mass": 0.2},
    {"shape": "ring", "radius": 0.04, "mass": 0.1},
    {"shape": "annulus", "inner_radius": 0.02, "outer_radius": 0.05, "mass": 0.3},
    {"shape": "rectangle", "width": 0.1, "height": 0.04, "mass": 0.25},
    {"shape": "polygon", "vertices": [[1.0, 1.0], [1.2, 1.0], [1.25, 1.1], [1.0, 1.15]], "mass": 0.2},
    {"shape": "points", "points": [[0.1, 0.3], [0.2, 0.3], [0.15, 0.4]], "masses": [0.1, 0.2, 0.05]},
    {"shape": "ellipse", "a": 0.06, "b": 0.02, "mass": 0.1},
    {"shape": "ellipse", "a": 0.06, "b": 0.02, "mass": 0.1, "panels": 40},
    {"shape": "radial_support", "radius": 0.05, "mass": 0.2, "weights": [0.3, 0.2, 0.5]},
    {"shape": "radial_support", "radius": 0.05, "mass": 0.2, "weights": [0.3, 0.7], "inertia": 1e-4},
]


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: s["shape"] + ("+panels" if "panels" in s else "") + ("+inertia" if "inertia" in s else ""))
def test_body_spec_round_trip(spec):
    body = body_from_spec(spec)
    again = body_spec(body)
    json.dumps(again)  # plain numbers and lists
    rebuilt = body_from_spec(again)
    assert type(rebuilt) is type(body)
    for a, b in zip(jax.tree_util.tree_leaves(body), jax.tree_util.tree_leaves(rebuilt)):
        np.testing.assert_allclose(np.asarray(b), np.asarray(a), rtol=0, atol=1e-15)
    assert float(rebuilt.mass) == pytest.approx(float(body.mass), rel=1e-15)
    assert float(rebuilt.inertia) == pytest.approx(float(body.inertia), rel=1e-13)
    if spec["shape"] == "ellipse":
        assert ("panels" in again) == ("panels" in spec) and rebuilt.panels == body.panels
    assert body_spec(body_from_spec({k: np.float64(v) if k == "mass" else v for k, v in spec.items()})) == again
    if spec["shape"] == "radial_support":
        assert ("inertia" in again) == ("inertia" in spec)
    assert set(BODY_SHAPES) == {"disk", "ring", "annulus", "rectangle", "polygon", "points", "ellipse",
                                "radial_support"}


def test_body_without_spec_and_spec_of_strikers():
    pm = tapjax.pressure_map([[0.1, 0.0], [-0.1, 0.0], [0.0, 0.1], [0.0, -0.1]], [1.0] * 4, 0.2, 1e-3)
    with pytest.raises(TypeError, match="PressureMap.*disk"):
        body_spec(pm)
    cases = [({"kind": "sphere", "mass": 0.03, "radius": 0.01}, tapjax.Striker.sphere(0.03, 0.01)),
             ({"kind": "rod", "mass": 0.1138}, tapjax.Striker.rod(0.1138)),
             ({"kind": "fixed"}, tapjax.Striker.fixed())]
    for spec, want in cases:
        got = striker_from_spec(spec)
        for a, b in zip(jax.tree_util.tree_leaves(got), jax.tree_util.tree_leaves(want)):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
        assert striker_spec(got) == spec
    assert striker_spec(striker_from_spec({"kind": "rod", "mass": 0.1, "radius": 0.005})) == {"kind": "rod",
                                                                                               "mass": 0.1}
    with pytest.raises(TypeError, match="Striker.general|sphere"):
        striker_spec(tapjax.Striker.general(0.1, 1e-4, (0.01, -0.02)))


# ---------------------------------------------------------------------- marker fits


def test_markers_recover_a_multi_turn_spin(tmp_path):
    rng = np.random.default_rng(11)
    geometry = np.array([[0.05, 0.02], [-0.04, 0.03], [-0.01, -0.045], [0.03, -0.02]])  # not centred on the COM
    t = np.linspace(0.0, 1.0, 400)
    truth = _pose(t, spin=30.0, theta0=2.9)  # 30 rad: almost five turns
    noise = 1e-4
    markers = markers_from_pose(geometry, truth) + rng.normal(scale=noise, size=(t.size, 4, 2))
    header = "trial,t," + ",".join(f"m{k}_x,m{k}_y" for k in range(1, 5))
    rows = [["spin", repr(float(ti))] + [repr(float(v)) for v in m.ravel()] for ti, m in zip(t, markers)]
    side = {"format": TRIAL_FORMAT, "body": DISK, "markers": geometry.tolist()}
    tr = load_trials(_write(tmp_path, header, rows, side))["spin"]
    err = tr.pose - truth
    spread = np.sqrt(np.mean(np.sum((geometry - geometry.mean(0)) ** 2, axis=1)))
    assert np.max(np.abs(err[:, 2])) < 5 * noise / spread / 2  # ~ noise / (spread sqrt(M))
    assert np.max(np.hypot(err[:, 0], err[:, 1])) < 5 * noise
    assert np.std(err[:, 0]) == pytest.approx(noise / 2, rel=0.4)  # noise level, not better by luck
    assert tr.pose[-1, 2] - tr.pose[0, 2] == pytest.approx(30.0, abs=1e-2)  # unwrapped across turns
    np.testing.assert_array_equal(tr.markers, np.asarray(rows, dtype=object)[:, 2:].astype(float).reshape(-1, 4, 2))
    # exact markers: exact poses
    pose, residual = pose_from_markers(geometry, markers_from_pose(geometry, truth))
    np.testing.assert_allclose(pose, truth, rtol=0, atol=1e-13)
    assert np.max(residual) < 1e-15


# ------------------------------------------------------------------ malformed logs


def test_missing_files(tmp_path):
    with pytest.raises(TrialLogError, match=_match("nope.csv", "no such file")):
        load_trials(tmp_path / "nope.csv")
    table = _write(tmp_path, "trial,t,x,y,theta", _pose_rows(), sidecar=False)
    with pytest.raises(TrialLogError, match=_match("run.json", "missing the JSON sidecar")):
        load_trials(table)
    (tmp_path / "lone.json").write_text(json.dumps({"format": TRIAL_FORMAT}))
    with pytest.raises(TrialLogError, match=_match("lone.json", "lone.csv or lone.parquet")):
        load_trials(tmp_path / "lone.json")
    (tmp_path / "run.json").write_text(json.dumps({"format": TRIAL_FORMAT}))
    (tmp_path / "run.parquet").write_bytes(b"")
    with pytest.raises(TrialLogError, match=_match("run.json", "ambiguous", "run.csv", "run.parquet")):
        load_trials(tmp_path / "run.json")
    with pytest.raises(TrialLogError, match=_match("run.txt", ".csv or .parquet")):
        load_trials(tmp_path / "run.txt")


POSE = "trial,t,x,y,theta"
MARK = "trial,t,m1_x,m1_y,m2_x,m2_y,m3_x,m3_y"


def _marker_rows(ids=("1", "2"), k=4, geometry=GEOMETRY):
    rows = []
    for tid in ids:
        t = 0.1 * np.arange(k)
        for ti, m in zip(t, markers_from_pose(geometry, _pose(t))):
            rows.append([tid, ti] + m.ravel().tolist())
    return rows


def _with(rows, i, j, value):
    rows = [list(r) for r in rows]
    rows[i][j] = value
    return rows


MSIDE = {"format": TRIAL_FORMAT, "body": DISK, "markers": GEOMETRY.tolist()}

# (header, rows, sidecar, [fragments the message contains, in order])
TABLE_CASES = {
    "no trial column": ("t,x,y,theta", [r[1:] for r in _pose_rows()], None, ["column 'trial'", "'trial' and 't'"]),
    "no t column": ("trial,x,y,theta", [r[:1] + r[2:] for r in _pose_rows()], None, ["column 't'"]),
    "no object columns": ("trial,t", [r[:2] for r in _pose_rows()], None, ["x, y, theta", "m1_x, m1_y"]),
    "partial pose": ("trial,t,x,y", [r[:4] for r in _pose_rows()], None, ["column 'theta'", "x, y and theta"]),
    "one striker column": (POSE + ",striker_x", [r + [""] for r in _pose_rows()], None,
                           ["column 'striker_y'", "striker_x and striker_y"]),
    "unknown column": (POSE + ",frame", [r + [1] for r in _pose_rows()], None, ["column 'frame'", "allowed"]),
    "both forms": (POSE + ",m1_x,m1_y,m2_x,m2_y", [r + [0, 0, 1, 1] for r in _pose_rows()], MSIDE,
                   ["column 'x'", "one form"]),
    "missing marker column": ("trial,t,m1_x,m1_y,m2_x", [r[:5] for r in _marker_rows()], MSIDE,
                              ["column 'm2_y'", "numbered from 1"]),
    "one marker": ("trial,t,m1_x,m1_y", [r[:4] for r in _marker_rows()], MSIDE, ["column 'm2_x'", "at least two"]),
    "markers without geometry": (MARK, _marker_rows(), {"format": TRIAL_FORMAT, "body": DISK},
                                 ["run.csv", "column 'm1_x'", "'markers'", "run.json"]),
    "marker count": ("trial,t,m1_x,m1_y,m2_x,m2_y", [r[:6] for r in _marker_rows()], MSIDE,
                     ["run.csv", "column 'm3_x'", "2 markers", "lists 3"]),
    "non-numeric x": (POSE, _with(_pose_rows(), 5, 2, "abc"), None,
                      ["run.csv", "trial '2'", "column 'x'", "'abc'", "row 6"]),
    "non-numeric t": (POSE, _with(_pose_rows(), 2, 1, "1.2s"), None, ["trial '1'", "column 't'", "'1.2s'"]),
    "non-numeric striker": (POSE + ",striker_x,striker_y", [r + ["", ""] for r in _with(_pose_rows(), 1, 2, 0)][:1]
                            + [r + ["x1", "0"] for r in _pose_rows()][1:], None,
                            ["trial '1'", "column 'striker_x'", "'x1'"]),
    "time not increasing": (POSE, _with(_pose_rows(), 6, 1, 0.05), None,
                            ["run.csv", "trial '2'", "column 't'", "strictly increasing", "row 7", "row 6"]),
    "repeated time": (POSE, _with(_pose_rows(), 1, 1, 0.0), None, ["trial '1'", "column 't'", "t = 0.0 at row 2"]),
    "empty t": (POSE, _with(_pose_rows(), 3, 1, ""), None, ["trial '1'", "column 't'", "empty"]),
    "empty pose cell": (POSE, _with(_pose_rows(), 4, 3, ""), None, ["trial '2'", "column 'y'", "empty", "row 5"]),
    "nan pose cell": (POSE, _with(_pose_rows(), 4, 4, "nan"), None, ["trial '2'", "column 'theta'", "NaN"]),
    "inf pose cell": (POSE, _with(_pose_rows(), 4, 4, "inf"), None, ["trial '2'", "column 'theta'", "not finite"]),
    "nan marker cell": (MARK, _with(_marker_rows(), 2, 7, "NaN"), MSIDE, ["trial '1'", "column 'm3_y'", "NaN"]),
    "half a striker sample": (POSE + ",striker_x,striker_y",
                              [r + ["", ""] for r in _pose_rows()[:6]] + [r + ["", "0.1"] for r in _pose_rows()[6:]],
                              None, ["trial '2'", "column 'striker_x'", "both coordinates or neither"]),
    "inconsistent markers": (MARK, _marker_rows(geometry=GEOMETRY * [[1.0, 1.0], [1.0, 1.0], [1.3, 1.3]]), MSIDE,
                             ["run.csv", "trial '1'", "column 'm3_x'", "marker geometry", "marker_tolerance"]),
    "swapped markers": (MARK, _marker_rows(geometry=GEOMETRY[[1, 0, 2]]), MSIDE,
                        ["trial '1'", "column 'm", "marker order"]),
    "mirrored markers": (MARK, _marker_rows(geometry=GEOMETRY * [1.0, -1.0]), MSIDE, ["trial '1'", "RMS residual"]),
    "empty trial id": (POSE, _with(_pose_rows(), 2, 0, " "), None, ["column 'trial'", "empty trial id", "row 3"]),
    "ragged row": (POSE, _pose_rows()[:3] + [["1", 0.5, 0.1]], None, ["run.csv", "line 5 has 3 fields"]),
    "no rows": (POSE, [], None, ["run.csv", "no samples"]),
}


@pytest.mark.parametrize("case", list(TABLE_CASES))
def test_malformed_table(tmp_path, case):
    header, rows, side, parts = TABLE_CASES[case]
    with pytest.raises(TrialLogError, match=_match(*parts)):
        load_trials(_write(tmp_path, header, rows, side))


def _side(**changes):
    side = {"format": TRIAL_FORMAT, "body": DISK}
    side.update(changes)
    return {k: v for k, v in side.items() if v is not None}


SIDECAR_CASES = {
    "format missing": (_side(format=None), ["run.json", "no 'format' key", TRIAL_FORMAT]),
    "format wrong": (_side(format="tapjax-trials/2"), ["run.json", "'tapjax-trials/2'", TRIAL_FORMAT]),
    "unknown shape": (_side(body={"shape": "cube", "side": 1}), ["run.json", "'cube'", "disk, ring, annulus"]),
    "no shape": (_side(body={"radius": 1.0, "mass": 1.0}), ["needs a 'shape'"]),
    "missing argument": (_side(body={"shape": "disk", "mass": 1.0}), ["run.json", "'radius'", "radius, mass"]),
    "extra argument": (_side(body={"shape": "disk", "radius": 0.1, "mass": 1.0, "height": 2}),
                       ["no argument 'height'", "radius, mass"]),
    "non-numeric argument": (_side(body={"shape": "disk", "radius": "5cm", "mass": 1.0}),
                             ["'radius'", "a finite number", "'5cm'"]),
    "boolean argument": (_side(body={"shape": "disk", "radius": True, "mass": 1.0}), ["'radius'", "finite number"]),
    "negative argument": (_side(body={"shape": "disk", "radius": -0.1, "mass": 1.0}), ["radius must be > 0"]),
    "bad vertices": (_side(body={"shape": "polygon", "vertices": [1, 2, 3], "mass": 1.0}),
                     ["'vertices'", "[x, y] pairs"]),
    "non-convex polygon": (_side(body={"shape": "polygon", "mass": 1.0,
                                       "vertices": [[0, 0], [1, 0], [0.2, 0.2], [0, 1]]}), ["polygon", "convex"]),
    "annulus order": (_side(body={"shape": "annulus", "inner_radius": 0.05, "outer_radius": 0.02, "mass": 1.0}),
                      ["inner_radius must be < outer_radius"]),
    "unknown striker kind": (_side(striker={"kind": "hammer", "mass": 1.0}), ["'hammer'", "sphere, rod, fixed"]),
    "striker missing mass": (_side(striker={"kind": "sphere", "radius": 0.01}), ["needs 'mass'"]),
    "striker extra key": (_side(striker={"kind": "fixed", "mass": 1.0}), ["'fixed'", "no key 'mass'"]),
    "striker bad mass": (_side(striker={"kind": "rod", "mass": -1}), ["'mass'", "> 0"]),
    "surface key": (_side(surface={"mu": 0.3, "friction": 0.2}), ["'friction'", "mu, g, torque_scale"]),
    "surface value": (_side(surface={"g": 0}), ["'g'", "> 0"]),
    "trial not in log": (_side(trials={"9": {"contact": [0.05, 0.0]}}), ["run.json", "trial '9'", "1, 2"]),
    "contact not a 2-vector": (_side(trials={"2": {"contact": [0.05, 0.0, 0.0]}}),
                               ["run.json", "trial '2'", "'contact'", "2-vector"]),
    "normal not numeric": (_side(trials={"1": {"normal": ["a", "b"]}}), ["trial '1'", "'normal'", "2-vector"]),
    "normal zero": (_side(trials={"1": {"contact": [0.05, 0], "normal": [0, 0]}}), ["trial '1'", "non-zero"]),
    "unknown trial key": (_side(trials={"1": {"speed": 1.0}}), ["trial '1'", "'speed'", "contact, normal"]),
    "bad marker geometry": (_side(markers=[[0.0, 0.0]]), ["run.json", "'markers'", "two or more"]),
    "coincident markers": (_side(markers=[[0.01, 0.0], [0.01, 0.0]]), ["'markers'", "coincide"]),
}


@pytest.mark.parametrize("case", list(SIDECAR_CASES))
def test_malformed_sidecar(tmp_path, case):
    side, parts = SIDECAR_CASES[case]
    with pytest.raises(TrialLogError, match=_match(*parts)):
        load_trials(_write(tmp_path, POSE, _pose_rows(), side))


def test_invalid_json_and_marker_tolerance(tmp_path):
    table = _write(tmp_path, POSE, _pose_rows())
    (tmp_path / "run.json").write_text("{\"format\": ")
    with pytest.raises(TrialLogError, match=_match("run.json", "not valid JSON")):
        load_trials(table)
    # 2 mm of marker error passes the default tolerance and fails a tighter one
    rows = [r[:2] + (np.asarray(r[2:]) + 2e-3 * np.array([1, 0, -1, 0, 0, 0])).tolist() for r in _marker_rows()]
    table = _write(tmp_path, MARK, rows, MSIDE, name="mk")
    assert len(load_trials(table)) == 2
    with pytest.raises(TrialLogError, match=_match("trial '1'", "column 'm", "1 mm")):
        load_trials(table, marker_tolerance=1e-3)


def test_parquet_cells_checked(tmp_path):
    pd = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    rows = _pose_rows()
    frame = pd.DataFrame(rows, columns=["trial", "t", "x", "y", "theta"])
    frame["striker_x"] = [np.nan] * 4 + [0.1] * 4
    frame["striker_y"] = [None] * 4 + [0.2] * 4
    frame.to_parquet(tmp_path / "ok.parquet", index=False)
    (tmp_path / "ok.json").write_text(json.dumps(_side()))
    ts = load_trials(tmp_path / "ok.parquet")
    assert not ts["1"].has_striker and ts["2"].has_striker
    frame["y"] = [repr(v) for v in frame["y"]]  # numbers as text are read too
    frame.loc[5, "y"] = "oops"
    frame.to_parquet(tmp_path / "bad.parquet", index=False)
    (tmp_path / "bad.json").write_text(json.dumps(_side()))
    with pytest.raises(TrialLogError, match=_match("bad.parquet", "trial '2'", "column 'y'", "'oops'", "row 6")):
        load_trials(tmp_path / "bad.parquet")


def test_parquet_needs_pandas(tmp_path, monkeypatch):
    (tmp_path / "run.parquet").write_bytes(b"")
    (tmp_path / "run.json").write_text(json.dumps(_side()))
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match=re.escape("pip install 'tapjax[shards]'")):
        load_trials(tmp_path / "run.parquet")
    with pytest.raises(ImportError, match="pandas and pyarrow"):
        save_trials(_trial_set(), tmp_path / "out.parquet")


def test_short_trial_rejected_with_a_warning(tmp_path):
    rows = _pose_rows(ids=("a",), k=5) + _pose_rows(ids=("b",), k=2) + _pose_rows(ids=("c",), k=3)
    side = _side(trials={"b": {"contact": [0.05, 0.0]}})
    with pytest.warns(UserWarning, match=_match("run.csv", "trial 'b' rejected", "2 samples", "at least 3")):
        ts = load_trials(_write(tmp_path, POSE, rows, side))
    assert ts.ids == ("a", "c")
    assert list(ts.rejected) == ["b"] and "2 samples" in ts.rejected["b"]


def test_save_errors(tmp_path):
    ts = _trial_set()
    with pytest.raises(ValueError, match="csv or .parquet"):
        save_trials(ts, tmp_path / "run.txt")
    with pytest.raises(ValueError, match="form"):
        save_trials(ts, tmp_path / "run.csv", form="wide")
    with pytest.raises(ValueError, match="marker_geometry"):
        save_trials(TrialSet(ts.trials, body=ts.body), tmp_path / "run.csv", form="markers")
    pm = tapjax.pressure_map([[0.1, 0.0], [-0.1, 0.0], [0.0, 0.1], [0.0, -0.1]], [1.0] * 4, 0.2, 1e-3)
    with pytest.raises(TypeError, match="PressureMap"):
        save_trials(TrialSet(ts.trials, body=pm), tmp_path / "run.csv")
    with pytest.raises(TrialLogError, match="'cube'"):
        save_trials(TrialSet(ts.trials, body_spec={"shape": "cube"}), tmp_path / "run.csv")
    bad = Trial(id="x", t=np.array([0.0, 0.0, 1.0]), pose=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="trial 'x'.*strictly increasing"):
        save_trials(TrialSet((bad,)), tmp_path / "run.csv")
    with pytest.raises(ValueError, match="no trials"):
        save_trials(TrialSet(()), tmp_path / "run.csv")
    with pytest.raises(ValueError, match="unique"):
        save_trials(TrialSet(ts.trials[:1] * 2), tmp_path / "run.csv")
