"""The sensitivity of a tap (thesis section 7.3.2): jacfwd through the whole tap against
float64 central differences, against the thesis's re-derived chain (Eqs. 7.10-7.22) and
against the closed-form geometry of Fig. 7.16; the linearisation against the tap under
small striker errors; covariance propagation; statuses and input errors; the square and
a random convex quadrilateral (central differences and the symmetries of the mechanics).
Each Jacobian program through the whole tap takes about a minute to compile on two cores,
so those tests run under the ``slow`` marker (which ``.ci/run`` runs as its second step)."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj

R, M = 0.048, 0.2455
BODY = tj.disk(R, M)
SURF = tj.Surface(0.17, torque_scale=3.64)
ROD = tj.Striker.rod(0.1138)
MODEL = tj.ContactModel(0.5, 0.86)
TIP, K = 0.0055, 0.6


@pytest.fixture(scope="module")
def table():
    return tj.axisymmetric_table(BODY, SURF)


@pytest.fixture(scope="module")
def nominal(table):
    return tj.nominal_tap(BODY, SURF, ROD, MODEL, distance=0.02, rotation=math.radians(6.0), tip_radius=TIP,
                          deceleration=K, table=table)


@pytest.fixture(scope="module")
def sens_many(table):
    """One compiled batch of disk Jacobians on the table, shared by the tests."""
    return jax.jit(jax.vmap(lambda d, a: tj.tap_sensitivity(BODY, SURF, ROD, MODEL, distance=d, rotation=a,
                                                            tip_radius=TIP, deceleration=K, table=table,
                                                            physical=False)))


@pytest.fixture(scope="module")
def poses(table, nominal):
    return jax.jit(jax.vmap(lambda dev: tj.offset_tap(BODY, SURF, ROD, MODEL, nominal, dev, table=table).final_pose))


def _one(batch, n=0):
    return jax.tree_util.tree_map(lambda a: a[n], batch)


@pytest.mark.slow
def test_nominal_tap_reaches_its_target(nominal):
    assert bool(nominal.converged)
    np.testing.assert_allclose(np.asarray(nominal.final_pose), [0.02, 0.0, math.radians(6.0)], atol=1e-8)
    assert tj.IMPACT_MODES[int(nominal.mode)] == "C-sticking"


def _central(f, steps):
    pts = np.concatenate([np.diag(steps), -np.diag(steps)])
    out = np.asarray(f(jnp.asarray(pts)))
    return ((out[:4] - out[4:]) / (2 * np.asarray(steps)[:, None])).T


@pytest.mark.slow
def test_jacfwd_matches_central_differences_on_the_table(sens_many, poses):
    J = np.asarray(_one(sens_many(jnp.array([0.02]), jnp.array([math.radians(6.0)]))).striker)
    fd = _central(poses, np.array([2e-5, 2e-5, 2e-5, 2e-4]))
    scale = np.max(np.abs(J), axis=1, keepdims=True)
    assert np.max(np.abs(J - fd) / scale) <= 1e-6


@pytest.mark.slow
def test_jacfwd_matches_central_differences():
    nominal = tj.nominal_tap(BODY, SURF, ROD, MODEL, distance=0.02, rotation=math.radians(6.0), tip_radius=TIP,
                             deceleration=K)
    direct_pose = jax.jit(lambda dev: tj.offset_tap(BODY, SURF, ROD, MODEL, nominal, dev, rtol=1e-12).final_pose)
    J = np.asarray(jax.jacfwd(direct_pose)(jnp.zeros(4)))
    steps = np.array([2e-5, 2e-5, 2e-5, 2e-4])
    cols = []
    for c in range(4):
        e = np.zeros(4)
        e[c] = steps[c]
        cols.append((np.asarray(direct_pose(jnp.asarray(e))) - np.asarray(direct_pose(jnp.asarray(-e)))) / (2 * steps[c]))
    fd = np.stack(cols, 1)
    # relative to each row's scale (x, y in m, theta in rad)
    scale = np.max(np.abs(J), axis=1, keepdims=True)
    assert np.max(np.abs(J - fd) / scale) <= 1e-6


@pytest.mark.slow
def test_jacobian_equals_the_thesis_chain_with_rigid_body_compliance(table, sens_many):
    """Eqs. 7.10-7.22 (re-derived, displacement part by jacfwd of the slide) with the
    rigid-body B of a central sticking impact = jacfwd through geometry + strike + slide."""
    B1, B2, B3 = tj.impact_parameters(BODY, ROD, contact=(-R, 0.0), normal=(1.0, 0.0))
    assert abs(float(B3)) < 1e-15
    many = sens_many(jnp.array([0.02, 0.012]), jnp.radians(jnp.array([6.0, -4.0])))
    for n, (d, a) in enumerate(((0.02, 6.0), (0.012, -4.0))):
        s = _one(many, n)
        c = tj.central_impact_sensitivity(BODY, SURF, B1=B1, B2=B2, e=0.86, distance=d, rotation=math.radians(a),
                                          tip_radius=TIP, deceleration=K, table=table)
        assert bool(s.converged) and int(c.status) == 0
        Js, Jc = np.asarray(s.striker_thesis), np.asarray(c.striker_thesis)
        np.testing.assert_allclose(Js, Jc, atol=1e-7 * np.max(np.abs(Js)))
        assert float(s.norm) == pytest.approx(float(np.linalg.norm(Js, 2)), rel=1e-12)


@pytest.mark.slow
def test_striker_geometry_matches_the_closed_form_of_fig_7_16(nominal, table):
    """For a circle the tip centre touches at |c| = R + r; the normal turns by
    upsilon = -(j + i tan beta)/(R + r) to first order and the travel grows by i/cos beta."""
    n0, beta = np.asarray(nominal.normal), float(nominal.incidence)
    rng = np.random.default_rng(3)
    for _ in range(5):
        dev = rng.uniform(-1, 1, 4) * [4e-3, 4e-3, 0.1, 0.0]
        o = tj.offset_tap(BODY, SURF, ROD, MODEL, nominal, jnp.asarray(dev), table=table)
        c0 = np.asarray(nominal.contact) - TIP * n0 - dev[0] * n0 + dev[1] * np.array([-n0[1], n0[0]])
        b = beta + dev[2]
        d = np.array([math.cos(b) * n0[0] - math.sin(b) * n0[1], math.sin(b) * n0[0] + math.cos(b) * n0[1]])
        wd, w2 = -c0 @ d, c0 @ c0
        lam = wd - math.sqrt(wd * wd - w2 + (R + TIP) ** 2)
        tip = c0 + lam * d
        np.testing.assert_allclose(float(o.travel), lam, atol=1e-14)
        np.testing.assert_allclose(np.asarray(o.contact), tip * R / (R + TIP), atol=1e-14)
        np.testing.assert_allclose(float(o.speed), math.sqrt(float(nominal.speed) ** 2 - 2 * K * lam), rtol=1e-12)

    def normal_angle_and_travel(dev):
        o = tj.offset_tap(BODY, SURF, ROD, MODEL, nominal, dev, table=table)
        return jnp.stack([jnp.arctan2(o.normal[1], o.normal[0]), o.travel])

    Jg = np.asarray(jax.jacfwd(normal_angle_and_travel)(jnp.zeros(4)))
    np.testing.assert_allclose(Jg[0, :3], [-math.tan(beta) / (R + TIP), -1 / (R + TIP), 0.0], atol=1e-12)
    np.testing.assert_allclose(Jg[1, :3], [1 / math.cos(beta), 0.0, 0.0], atol=1e-12)


@pytest.mark.slow
def test_linearisation_error_is_second_order(sens_many, poses):
    """offset_tap(dev) - pose0 - J dev shrinks fourfold when the striker error halves."""
    J = np.asarray(_one(sens_many(jnp.array([0.02]), jnp.array([math.radians(6.0)]))).striker)
    f = poses
    rng = np.random.default_rng(0)
    dev = rng.uniform(-1, 1, (64, 4)) * [4e-3, 4e-3, math.radians(3.0), 0.02]
    p0 = np.asarray(f(jnp.zeros((1, 4))))[0]
    res = []
    for h in (1.0, 0.5, 0.25):
        err = np.asarray(f(jnp.asarray(dev * h))) - p0
        res.append(np.max(np.linalg.norm(err - (dev * h) @ J.T, axis=1)))
    assert 3.0 < res[0] / res[1] < 5.0 and 3.0 < res[1] / res[2] < 5.0


@pytest.mark.slow
def test_physical_jacobian_closed_forms(table):
    """Pure translation: x_f = v0^2/(2 mu g) at fixed v0 gives dx/dmu = -x/mu; the torque
    scale, e and mu_r (a central impact: no tangential impulse) do not move it; a sticking
    impact does not see mu_r."""
    s = tj.tap_sensitivity(BODY, SURF, ROD, MODEL, distance=0.02, rotation=0.0, tip_radius=TIP, deceleration=K)
    Jp = np.asarray(s.physical)
    assert Jp[0, 0] == pytest.approx(-0.02 / 0.17, rel=1e-7)
    assert abs(Jp[0, 1]) < 1e-9 and abs(Jp[2, 1]) < 1e-9
    # x ~ v0^2 ~ (1 + e)^2
    assert Jp[0, 2] == pytest.approx(2 * 0.02 / 1.86, rel=1e-7)
    s6 = tj.tap_sensitivity(BODY, SURF, ROD, MODEL, distance=0.02, rotation=math.radians(6.0), tip_radius=TIP,
                            deceleration=K, table=table)
    assert np.all(np.abs(np.asarray(s6.physical)[:, 3]) < 1e-9)
    assert np.asarray(s6.physical)[2, 1] < 0  # more torque, less rotation


def test_pose_uncertainty_is_the_linear_covariance():
    rng = np.random.default_rng(2)
    J = rng.normal(size=(3, 4))
    A = rng.normal(size=(4, 4))
    C = A @ A.T
    u = tj.pose_uncertainty(J, C)
    S = J @ C @ J.T
    np.testing.assert_allclose(np.asarray(u.covariance), S, rtol=1e-12)
    np.testing.assert_allclose(np.sort(np.asarray(u.axes) ** 2), np.sort(np.linalg.eigvalsh(S[:2, :2])), rtol=1e-10)
    ax = np.array([math.cos(float(u.angle)), math.sin(float(u.angle))])
    assert ax @ S[:2, :2] @ ax == pytest.approx(float(u.axes[0]) ** 2, rel=1e-10)
    assert float(u.sigma_theta) == pytest.approx(math.sqrt(S[2, 2]), rel=1e-12)
    with pytest.raises(ValueError, match="covariance"):
        tj.pose_uncertainty(J, np.eye(3))
    with pytest.raises(ValueError, match="positive semi-definite"):
        tj.pose_uncertainty(J, -np.eye(4))


def test_input_errors_name_the_parameter():
    for kw, name in ((dict(distance=-0.01), "distance"), (dict(tip_radius=-1e-3), "tip_radius"),
                     (dict(deceleration=float("nan")), "deceleration")):
        args = dict(distance=0.02, rotation=0.1)
        args.update(kw)
        with pytest.raises(ValueError, match=name):
            tj.tap_sensitivity(BODY, SURF, ROD, MODEL, **args)
    with pytest.raises(TypeError, match="contact_model"):
        tj.tap_sensitivity(BODY, SURF, ROD, None, distance=0.02, rotation=0.1)


@pytest.mark.slow
def test_statuses_and_input_errors(table):
    # a rotation no impulse inside the friction cone can give at this distance
    s = tj.tap_sensitivity(BODY, SURF, ROD, tj.ContactModel(0.1, 0.86), distance=0.002, rotation=math.radians(20.0),
                           table=table, physical=False)
    assert int(s.status) == tj.RESULTS.unreachable and np.all(np.isnan(np.asarray(s.striker)))
    with pytest.raises(RuntimeError, match="tap_sensitivity"):
        tj.tap_sensitivity(BODY, SURF, ROD, tj.ContactModel(0.1, 0.86), distance=0.002, rotation=math.radians(20.0),
                           table=table, physical=False, throw=True)
    for kw, name in ((dict(distance=-0.01), "distance"), (dict(tip_radius=-1e-3), "tip_radius"),
                     (dict(deceleration=float("nan")), "deceleration")):
        args = dict(distance=0.02, rotation=0.1)
        args.update(kw)
        with pytest.raises(ValueError, match=name):
            tj.tap_sensitivity(BODY, SURF, ROD, MODEL, table=table, **args)
    with pytest.raises(TypeError, match="contact_model"):
        tj.tap_sensitivity(BODY, SURF, ROD, None, distance=0.02, rotation=0.1)
    with pytest.raises(ValueError, match="deviation"):
        nom = tj.nominal_tap(BODY, SURF, ROD, MODEL, distance=0.02, rotation=0.1, table=table)
        tj.offset_tap(BODY, SURF, ROD, MODEL, nom, [0.0, 0.0])


@pytest.mark.slow
def test_vmap_mirror_symmetry_and_no_recompile(sens_many):
    d, a = jnp.array([0.02, 0.02]), jnp.radians(jnp.array([6.0, -6.0]))
    many = sens_many(d, a)
    one, m = _one(many, 0), _one(many, 1)
    before = sens_many._cache_size()
    sens_many(d * 0.9, a * 0.5)
    assert sens_many._cache_size() == before
    # mirror symmetry: -rotation mirrors the Jacobian (theta, y, beta, j change sign)
    S_out, S_in = np.diag([1.0, -1.0, -1.0]), np.diag([1.0, -1.0, -1.0, 1.0])
    np.testing.assert_allclose(np.asarray(m.striker), S_out @ np.asarray(one.striker) @ S_in,
                               atol=1e-9 * np.max(np.abs(np.asarray(one.striker))))


# ---------------------------------------------------------------- beyond disks
SQUARE = tj.rectangle(0.0762, 0.0762, 0.2051)
# a random convex quadrilateral: the same vertex count as the square, so one compiled
# program serves both (the body is a traced argument)
_ang = np.cumsum(np.random.default_rng(7).uniform(0.3, 1.0, 4))
QUAD = tj.polygon(0.05 * np.stack([np.cos(2 * np.pi * _ang / _ang[-1]), np.sin(2 * np.pi * _ang / _ang[-1])], 1), 0.2)
SSURF = tj.Surface(0.21, torque_scale=2.17)
BALL = tj.Striker.sphere(0.0293, 0.0127)
SMODEL = tj.ContactModel(0.2, 0.76)


@pytest.fixture(scope="module")
def polygon_sens():
    """Whole-tap Jacobians of a 20 mm / 6 deg tap of a polygon at body orientations and
    tap directions (direct integration, tight tolerance); one compilation."""
    return jax.jit(jax.vmap(lambda body, th, dr: tj.tap_sensitivity(
        body, SSURF, BALL, SMODEL, distance=0.02, rotation=math.radians(6.0), theta0=th, direction=dr,
        tip_radius=0.0127, physical=False, rtol=1e-12), in_axes=(None, 0, 0)))


@pytest.mark.slow
def test_polygon_sensitivity_against_central_differences_and_the_symmetries_of_the_mechanics(polygon_sens):
    """For the square and a random convex quadrilateral (one compiled batch, then one
    compiled forward tap): jacfwd through the whole tap against float64 central
    differences of offset_tap; turning body and tap direction together leaves the
    tap-frame Jacobian unchanged (rotational invariance: an orientation sweep is a
    direction sweep); a quarter turn of the square leaves the world-frame Jacobian
    unchanged (its symmetry); the norm changes with the orientation (a disk's cannot)."""
    forward = jax.jit(jax.vmap(lambda body, nom, dev: tj.offset_tap(body, SSURF, BALL, SMODEL, nom, dev,
                                                                     rtol=1e-12).final_pose, in_axes=(None, None, 0)))
    steps = np.array([2e-5, 2e-5, 2e-5, 2e-4])
    # a polygon is tappable only where a face's normal lies near the impulse (within the
    # friction cone): orientations that put a face's outward normal near -x (the tap is
    # along +x); lanes (orientation, direction): the square's quarter turn, and pairs
    # turned together by 1 rad
    v = np.asarray(QUAD.vertices)
    edge = np.roll(v, -1, axis=0) - v
    face = np.arctan2(-edge[:, 0], edge[:, 1])  # outward normals of a counter-clockwise polygon
    longest = np.argsort(-np.hypot(edge[:, 0], edge[:, 1]))[:3]
    c = math.pi - face[longest] + 0.05
    lanes = ((SQUARE, [0.1, 1.1, 0.1 + math.pi / 2, 0.05, -0.1, 0.15], [0.0, 1.0, 0.0, 0.0, 0.0, 0.0], 0, [(0, 1)]),
             (QUAD, [c[0], c[0] + 1, c[1], c[1] + 1, c[2], c[2] + 1], [0.0, 1.0, 0.0, 1.0, 0.0, 1.0], None,
              [(0, 1), (2, 3), (4, 5)]))
    for body, th, dr, first, pairs in lanes:
        many = polygon_sens(body, jnp.asarray(th), jnp.asarray(dr))
        ok = np.asarray(many.status) == 0
        reachable = [p_ for p_ in pairs if ok[p_[0]] and ok[p_[1]]]
        assert reachable, f"no reachable lane pair: statuses {np.asarray(many.status)}"
        n0 = reachable[0][0] if first is None else first
        s = _one(many, n0)
        assert bool(s.converged)
        J = np.asarray(s.striker)
        fd = _central(lambda pts: forward(body, s.nominal, pts), steps)
        scale = np.max(np.abs(J), axis=1, keepdims=True)
        assert np.max(np.abs(J - fd) / scale) <= 1e-6
        Jt = np.asarray(many.striker_thesis)
        for a_, b_ in reachable:
            np.testing.assert_allclose(Jt[b_], Jt[a_], atol=1e-6 * np.abs(Jt[a_]).max())
        norms = np.asarray(many.norm)
        if body is SQUARE:
            assert ok[2]
            Jw = np.asarray(many.striker)
            np.testing.assert_allclose(Jw[2], Jw[0], atol=1e-6 * np.abs(Jw[0]).max())
            # a flat face: the offset moves the contact along the face, the normal stays
            o = tj.offset_tap(SQUARE, SSURF, BALL, SMODEL, s.nominal, jnp.array([1e-3, 2e-3, 0.0, 0.0]))
            np.testing.assert_allclose(np.asarray(o.normal), np.asarray(s.nominal.normal), atol=1e-14)
            others = ok[3:] & (np.abs(norms[3:] - norms[0]) > 1e-3 * norms[0])
        else:
            others = [abs(norms[p_[0]] - norms[n0]) > 1e-3 * norms[n0] for p_ in reachable[1:]]
        # the norm depends on the orientation (a disk's cannot)
        assert np.any(others) or (body is QUAD and len(reachable) == 1)
