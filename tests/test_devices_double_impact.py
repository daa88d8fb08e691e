"""Double impacts of a free striker (thesis Fig. 5.2): the detected second contact
against the closed form of the 1-D central case (both branches: caught while the object
slides, caught after it has stopped), the physics of who catches whom (a striker that
keeps its speed after a low-e impact must catch the decelerating object; a light one
rebounds and never does, and then the tap is tapjax.tap's), and an off-centre case
whose contact is checked against the public slide trajectory.  One compiled program
(vmapped over the strike and the device's deceleration) serves the default tests."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj

R, M, MU, G = 0.048, 0.2455, 0.17, 9.81
BODY = tj.disk(R, M)
SURF = tj.Surface(MU, torque_scale=3.64)
TIP = 0.0055


def _device(m, k):
    return tj.Device(tj.Striker.rod(m), 0.01, 3.0, deceleration=k, tip_radius=TIP)


def _central_one(m, e, k, v, **kw):
    """A central tap (contact on the rim, along the inward normal)."""
    return tj.double_impact(BODY, SURF, _device(m, k), tj.ContactModel(0.5, e), contact=jnp.stack([-R, 0.0 * v]),
                            normal=jnp.array([1.0, 0.0]), speed=v, incidence=0.0 * v, resolve=False, samples=128, **kw)


def _central(cases):
    """One compiled program, called per case (cheaper to compile than the vmapped one,
    which the slow test checks against it)."""
    rows = [_central_one(*(jnp.asarray(x, dtype=float) for x in c)) for c in cases]
    return [np.stack([np.asarray(getattr(r, f)) for r in rows]) for f in ("caught", "time", "status",
                                                                            "striker_velocity")]


def _catch_time(m, e, k, v):
    """The closed form of the module docstring of tapjax.devices.double_impact (NaN: no catch)."""
    vo = (1 + e) * m * v / (m + M)
    vs = (m - e * M) * v / (m + M)
    a = MU * G
    if vs <= 0:
        return math.nan
    if a > k and 2 * e * v / (a - k) <= vo / a:
        return 2 * e * v / (a - k)
    d = vo * vo / (2 * a)  # the object at rest: the striker must travel d
    disc = vs * vs - 2 * k * d
    if disc < 0:
        return math.nan
    return d / vs if k == 0 else (vs - math.sqrt(disc)) / k


CASES = [  # m [kg], e, k [m/s^2], v [m/s]
    (0.4, 0.3, 0.3, 0.5),     # caught while both slide
    (0.4, 0.3, 0.0, 0.8),     # k = 0: caught while sliding
    (0.4, 0.6, 0.0, 0.5),     # the object stops first, a striker that keeps its speed reaches it
    (0.4, 0.6, 0.3, 0.5),     # stops first, the decelerating striker still reaches it
    (0.4, 0.6, 2.0, 0.5),     # stops first, the striker stops short
    (0.1138, 0.86, 0.0, 0.5),  # the thesis's rod on the aluminium disk: m < e M, it rebounds
    (0.2, 0.1, 1.0, 0.3),     # low e, the striker slower to decelerate than the object: caught
]


def _random_cases():
    # k = 0: the striker keeps its speed; m > e M follows the object, m < e M rebounds
    rng = np.random.default_rng(3)
    e = rng.uniform(0.05, 0.5, 6)
    v = rng.uniform(0.1, 1.0, 6)
    heavy = e * M * rng.uniform(1.2, 4.0, 6)
    light = e * M * rng.uniform(0.2, 0.9, 6)
    return [(float(a), float(b), 0.0, float(c)) for a, b, c in zip(np.r_[heavy, light], np.r_[e, e], np.r_[v, v])]


@pytest.fixture(scope="module")
def central():
    cases = CASES + _random_cases()
    return cases, _central(cases)


def test_central_catch_time_matches_the_closed_form(central):
    cases, (caught, t, status, vs) = central
    assert np.all(status == tj.RESULTS.converged)
    for i, case in enumerate(cases):
        want = _catch_time(*case)
        assert bool(caught[i]) == math.isfinite(want), case
        if math.isfinite(want):
            assert float(t[i]) == pytest.approx(want, rel=1e-9, abs=1e-12), case
        else:
            assert math.isnan(float(t[i]))
        # the striker leaves with (m - e M) v / (m + M) along the normal (momentum + restitution)
        assert float(vs[i, 0]) == pytest.approx((case[0] - case[1] * M) * case[3] / (case[0] + M), rel=1e-12)


def test_a_striker_that_keeps_its_speed_catches_a_decelerating_object(central):
    # k = 0 and m > e M: the striker follows at constant speed, the object decelerates: it
    # is caught for every e and speed; m < e M: it rebounds and never is
    cases, (caught, t, status, vs) = central
    heavy = [i for i, c in enumerate(cases) if i >= len(CASES) and c[0] > c[1] * M]
    light = [i for i, c in enumerate(cases) if i >= len(CASES) and c[0] < c[1] * M]
    assert len(heavy) == len(light) == 6
    assert np.all(caught[heavy]) and np.all(t[heavy] > 0)
    assert not np.any(caught[light]) and np.all(vs[light, 0] < 0)


@pytest.mark.slow
def test_off_centre_double_impact_against_the_trajectory_and_tap():
    """Off-centre strike of a spinning disk: at the detected time the public trajectory puts
    the rim at the tip; the second impact and the slide after it; no catch = tapjax.tap."""
    dev, model = _device(0.5, 0.2), tj.ContactModel(0.3, 0.25)
    pose = jnp.array([0.01, -0.02, 0.4])
    c = jnp.array([-R * math.cos(0.2), R * math.sin(0.2)])
    n = -c / R
    r = tj.double_impact(BODY, SURF, dev, model, contact=c, normal=n, speed=0.6, incidence=0.1, pose=pose)
    assert bool(r.caught) and int(r.status) == tj.RESULTS.converged
    tr = tj.slide_trajectory(BODY, SURF, r.first.twist, pose[2], times=jnp.array([float(r.time)]))
    centre = pose[:2] + tr.poses[0, :2]
    assert float(jnp.abs(tr.poses[0, 2] - r.pose_at_contact[2])) < 1e-9
    assert float(jnp.linalg.norm(r.striker_position - centre)) == pytest.approx(R + TIP, abs=1e-9)
    assert int(r.second.mode) >= 0 and float(r.second.C0) < 0
    # the second impact pushes the object on: it rests beyond where one impact would leave it
    d1 = float(jnp.linalg.norm(r.single_pose[:2] - pose[:2]))
    d2 = float(jnp.linalg.norm(r.final_pose[:2] - pose[:2]))
    assert d2 > d1
    light = tj.double_impact(BODY, SURF, _device(0.05, 0.0), model, contact=c, normal=n, speed=0.6, incidence=0.1,
                             pose=pose)
    t = tj.tap(BODY, SURF, tj.Striker.rod(0.05), model, pose=pose, contact=c, normal=n, speed=0.6, incidence=0.1)
    assert not bool(light.caught)
    np.testing.assert_allclose(light.final_pose, t.final_pose, atol=1e-9)


def test_square_outline_and_input_errors():
    sq = tj.rectangle(0.0762, 0.0762, 0.2051)
    dev, model = _device(0.4, 0.0), tj.ContactModel(0.5, 0.2)
    with pytest.raises(ValueError, match="speed"):
        tj.double_impact(BODY, SURF, dev, model, contact=[-R, 0.0], normal=[1.0, 0.0], speed=-1.0, incidence=0.0)
    with pytest.raises(ValueError, match="incidence"):
        tj.double_impact(BODY, SURF, dev, model, contact=[-R, 0.0], normal=[1.0, 0.0], speed=1.0, incidence=2.0)
    with pytest.raises(ValueError, match="samples"):
        tj.double_impact(BODY, SURF, dev, model, contact=[-R, 0.0], normal=[1.0, 0.0], speed=1.0, incidence=0.0,
                         samples=1)
    with pytest.raises(ValueError, match="outline"):
        tj.double_impact(tj.barbell(0.1, 0.1), SURF, dev, model, contact=[-R, 0.0], normal=[1.0, 0.0], speed=1.0,
                         incidence=0.0)
    with pytest.raises(TypeError, match="device"):
        tj.double_impact(BODY, SURF, dev.striker, model, contact=[-R, 0.0], normal=[1.0, 0.0], speed=1.0,
                         incidence=0.0)
    assert sq.has_boundary  # (polygon outlines are exercised by the slow square test)


@pytest.mark.slow
def test_square_central_double_impact_closed_form_under_vmap():
    """A square struck centrally on an edge translates like the disk: the same closed form
    (mu g deceleration of a translating body) through the polygon outline, vmapped over
    the strike (both branches: caught while sliding, and after the square has stopped)."""
    sq = tj.rectangle(0.0762, 0.0762, M)
    cases = [(0.4, 0.3, 0.3, 0.5), (0.4, 0.6, 0.3, 0.5), (0.1138, 0.86, 0.0, 0.5)]

    def one(m, e, k, v):
        return tj.double_impact(sq, tj.Surface(MU), _device(m, k), tj.ContactModel(0.5, e),
                                contact=jnp.stack([-0.0381 + 0.0 * v, 0.0 * v]), normal=jnp.array([1.0, 0.0]),
                                speed=v, incidence=0.0 * v, resolve=False, samples=128)

    r = jax.jit(jax.vmap(one))(*(jnp.asarray(c, dtype=float) for c in zip(*cases)))
    for i, case in enumerate(cases):
        want = _catch_time(*case)
        assert bool(r.caught[i]) == math.isfinite(want)
        if math.isfinite(want):
            assert float(r.time[i]) == pytest.approx(want, rel=1e-9)
            np.testing.assert_allclose(r.contact[i], [-0.0381, 0.0], atol=1e-9)
