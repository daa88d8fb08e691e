"""Frames and taps: the frame-explicit strike (world twist at a pose, body twist by name),
``tap`` against ``strike`` + ``slide`` at random poses, the contact model in strikes and
from fits, and the world-frame chain inverse slide -> strike for that twist -> strike."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj

SURF = tj.Surface(0.21, torque_scale=1.3)
BALL = tj.Striker.sphere(0.0293, 0.0127)
MODEL = tj.ContactModel(0.2, 0.76)


def _rot(t):
    return np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])


BODIES = {"disk": tj.disk(0.049, 0.0525), "square": tj.rectangle(0.0762, 0.0762, 0.2051),
          "ellipse": tj.ellipse(0.035, 0.025, 0.0364)}


@pytest.mark.parametrize("name", list(BODIES))
def test_strike_is_frame_explicit(name):
    body = BODIES[name]
    c, n = tj.boundary_contact(body, 3.4 if name == "ellipse" else (3.5 if name == "square" else 3.0))
    rng = np.random.default_rng(1)
    base = tj.strike(body, BALL, contact=c, normal=n, speed=0.9, incidence=0.25, contact_model=MODEL)
    for theta in rng.uniform(-np.pi, np.pi, 5):
        pose = jnp.array([rng.normal(), rng.normal(), theta])
        r = tj.strike(body, BALL, contact=c, normal=n, speed=0.9, incidence=0.25, contact_model=MODEL, pose=pose)
        # the body-frame result does not depend on the pose; the world one rotates with it
        np.testing.assert_allclose(np.asarray(r.twist_body), np.asarray(base.twist), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(np.asarray(r.twist[:2]), _rot(theta) @ np.asarray(base.twist[:2]), rtol=1e-12,
                                   atol=1e-15)
        assert float(r.twist[2]) == pytest.approx(float(base.twist[2]), rel=1e-12)
        np.testing.assert_allclose(np.asarray(r.impulse), _rot(theta) @ np.asarray(r.impulse_body), rtol=1e-12,
                                   atol=1e-16)
    # mu_r/e keywords and a ContactModel are the same thing
    r2 = tj.strike(body, BALL, contact=c, normal=n, speed=0.9, incidence=0.25, mu_r=0.2, e=0.76)
    np.testing.assert_allclose(np.asarray(r2.twist), np.asarray(base.twist), rtol=1e-15)
    with pytest.raises(ValueError, match="not both"):
        tj.strike(body, BALL, contact=c, normal=n, speed=0.9, incidence=0.25, mu_r=0.2, e=0.7, contact_model=MODEL)
    with pytest.raises(ValueError, match="contact model"):
        tj.strike(body, BALL, contact=c, normal=n, speed=0.9, incidence=0.25)


@pytest.mark.parametrize("name", list(BODIES))
def test_tap_equals_strike_then_slide_at_random_poses(name):
    body = BODIES[name]
    rng = np.random.default_rng(7)
    s = 3.0 if name != "square" else 3.5
    c, n = tj.boundary_contact(body, s)
    for _ in range(3):
        pose = jnp.array([rng.normal(), rng.normal(), rng.uniform(-np.pi, np.pi)])
        speed, inc = rng.uniform(0.3, 1.2), rng.uniform(-0.5, 0.5)
        t = tj.tap(body, SURF, BALL, MODEL, pose=pose, contact=c, normal=n, speed=speed, incidence=inc)
        hit = tj.strike(body, BALL, contact=c, normal=n, speed=speed, incidence=inc, contact_model=MODEL, pose=pose)
        moved = tj.slide(body, SURF, hit.twist, pose[2])
        assert bool(t.converged)
        np.testing.assert_allclose(np.asarray(t.twist0), np.asarray(hit.twist), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(np.asarray(t.final_pose), np.asarray(pose + moved.displacement), rtol=1e-12,
                                   atol=1e-12)
        np.testing.assert_allclose(np.asarray(t.impulse), np.asarray(hit.impulse), rtol=1e-12, atol=1e-16)
        assert int(t.mode) == int(hit.mode)
    # translation invariance: moving the start moves the end by the same amount
    t0 = tj.tap(body, SURF, BALL, MODEL, pose=jnp.array([0.0, 0.0, 0.3]), contact=c, normal=n, speed=0.8,
                incidence=0.1)
    t1 = tj.tap(body, SURF, BALL, MODEL, pose=jnp.array([1.5, -2.0, 0.3]), contact=c, normal=n, speed=0.8,
                incidence=0.1)
    np.testing.assert_allclose(np.asarray(t1.final_pose - t0.final_pose), [1.5, -2.0, 0.0], atol=1e-12)


@pytest.mark.slow  # default-run budget: ~25 s
def test_tap_under_jit_vmap_and_jacfwd():
    body = BODIES["square"]
    c, n = tj.boundary_contact(body, 3.5)

    def final(speed, inc, theta):
        return tj.tap(body, SURF, BALL, MODEL, pose=jnp.stack([0.0, 0.0, theta]), contact=c, normal=n, speed=speed,
                      incidence=inc).final_pose

    batch = jax.jit(jax.vmap(final))(jnp.linspace(0.4, 1.0, 4), jnp.linspace(-0.3, 0.3, 4), jnp.linspace(0, 1, 4))
    for i, (sp, inc, th) in enumerate(zip(np.linspace(0.4, 1.0, 4), np.linspace(-0.3, 0.3, 4), np.linspace(0, 1, 4))):
        np.testing.assert_allclose(np.asarray(batch[i]), np.asarray(final(sp, inc, th)), rtol=1e-12, atol=1e-14)
    J = jax.jacfwd(final, argnums=(0, 1))(0.8, 0.1, 0.3)
    h = 1e-6
    fd = (np.asarray(final(0.8 + h, 0.1, 0.3)) - np.asarray(final(0.8 - h, 0.1, 0.3))) / (2 * h)
    np.testing.assert_allclose(np.asarray(J[0]), fd, rtol=1e-6, atol=1e-9)
    # the initial twist is linear in the striker speed (for every impact mode)
    tw = lambda sp: tj.tap(body, SURF, BALL, MODEL, contact=c, normal=n, speed=sp, incidence=0.1).twist0  # noqa: E731
    np.testing.assert_allclose(np.asarray(tw(1.0)), 2.0 * np.asarray(tw(0.5)), rtol=1e-13)


def test_contact_model_power_law_and_fitted_models():
    body = BODIES["disk"]
    c, n = jnp.array([-0.049, 0.0]), jnp.array([1.0, 0.0])
    model = tj.ContactModel.power_law(0.2, e0=0.6, k=0.25, v_ref=0.5)
    for speed in (0.25, 0.5, 1.0):
        r = tj.strike(body, BALL, contact=c, normal=n, speed=speed, incidence=0.2, contact_model=model)
        e = 0.6 * (speed * math.cos(0.2) / 0.5) ** -0.25
        ref = tj.strike(body, BALL, contact=c, normal=n, speed=speed, incidence=0.2, mu_r=0.2, e=min(e, 1.0))
        np.testing.assert_allclose(np.asarray(r.twist), np.asarray(ref.twist), rtol=1e-13)
    # a model fitted to (synthetic) impacts is accepted by strikes and taps as it is
    from test_impact_data import synthetic

    data, *_ = synthetic(n=200, mu=0.25, e=0.5)
    fit = tj.fit_impact_model(data, steps=300, learning_rate=0.05)
    assert isinstance(fit.model, tj.ContactModel) and fit.model.law == "poisson"
    assert float(fit.model.mu_r) == pytest.approx(fit.params["mu_r"], rel=1e-12)
    r = tj.strike(body, BALL, contact=c, normal=n, speed=0.6, incidence=0.1, contact_model=fit.model)
    ref = tj.strike(body, BALL, contact=c, normal=n, speed=0.6, incidence=0.1, mu_r=fit.params["mu_r"],
                    e=fit.params["e0"])
    np.testing.assert_allclose(np.asarray(r.twist), np.asarray(ref.twist), rtol=1e-12)
    t = tj.tap(body, SURF, BALL, fit.model, contact=c, normal=n, speed=0.6, incidence=0.1)
    assert bool(t.converged)


def test_world_frame_chain_inverse_slide_to_strike():
    """Wanted displacement from a rotated start -> solve_slide (world twist) -> where to
    strike (body frame) -> strike_for_twist with the pose -> strike at the pose: the same
    world twist, and the tap lands on the target."""
    body = BODIES["square"]
    theta0 = 0.7
    pose = jnp.array([0.3, -0.1, theta0])
    c0, n0 = tj.boundary_contact(body, 3.3)
    made = tj.tap(body, SURF, BALL, MODEL, pose=pose, contact=c0, normal=n0, speed=0.7, incidence=0.15)
    target = made.final_pose - pose  # a displacement a tap can make
    sol = tj.solve_slide(body, SURF, target, theta0, method="newton")
    assert bool(sol.converged)
    tb = sol.twist0_body
    eta = float(jnp.arctan2(tb[1], tb[0]))
    ratio = float(tb[2] / jnp.hypot(tb[0], tb[1]))
    where = tj.contact_point_mapping(body, ratio, eta, MODEL.mu_r)
    assert bool(where.found)
    st = tj.strike_for_twist(body, BALL, contact=where.point, normal=where.normal, twist=sol.twist0,
                             contact_model=MODEL, pose=pose)
    assert bool(st.feasible)
    hit = tj.strike(body, BALL, contact=where.point, normal=where.normal, speed=st.speed, incidence=st.incidence,
                    contact_model=MODEL, pose=pose)
    np.testing.assert_allclose(np.asarray(hit.twist), np.asarray(sol.twist0), rtol=1e-9, atol=1e-12)
    t = tj.tap(body, SURF, BALL, MODEL, pose=pose, contact=where.point, normal=where.normal, speed=st.speed,
               incidence=st.incidence)
    np.testing.assert_allclose(np.asarray(t.final_pose - pose), np.asarray(target), atol=1e-8)
