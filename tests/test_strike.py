"""Strikers, contact compliance (Eqs. A.8-A.10, A.38-A.49), collisions of bodies, boundary normals."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj


def test_special_cases_A38_A49():
    M, Ms, R = 0.0525, 0.0293, 0.049
    disk = tj.disk(R, M)
    B1, B2, B3 = tj.impact_parameters(disk, tj.Striker.sphere(Ms, 0.01), contact=(-R, 0.0), normal=(1.0, 0.0))
    np.testing.assert_allclose([B1, B2, B3], [7 / (2 * Ms) + 3 / M, 1 / Ms + 1 / M, 0.0], rtol=1e-14, atol=1e-14)
    B1, B2, B3 = tj.impact_parameters(disk, tj.Striker.rod(Ms), contact=(0.0, R), normal=(0.0, -1.0))
    np.testing.assert_allclose([B1, B2, B3], [1 / Ms + 3 / M, 1 / Ms + 1 / M, 0.0], rtol=1e-14, atol=1e-14)
    # general object, spherical striker (A.38-A.40): COM at (x, y) in the contact frame
    sq = tj.rectangle(0.08, 0.06, 0.2)
    c = jnp.array([-0.04, -0.012])
    B1, B2, B3 = tj.impact_parameters(sq, tj.Striker.sphere(Ms, 0.02), contact=c, normal=(1.0, 0.0))
    t, n = tj.contact_frame(jnp.array([1.0, 0.0]))
    x, y = -float(c @ t), -float(c @ n)
    I = float(sq.inertia)
    np.testing.assert_allclose([B1, B2, B3], [7 / (2 * Ms) + 1 / 0.2 + y * y / I, 1 / Ms + 1 / 0.2 + x * x / I, x * y / I],
                               rtol=1e-14)
    # fixed striker: only the object's terms
    B1f, B2f, _ = tj.impact_parameters(sq, tj.Striker.fixed(), contact=c, normal=(1.0, 0.0))
    np.testing.assert_allclose([B1f, B2f], [1 / 0.2 + y * y / I, 1 / 0.2 + x * x / I], rtol=1e-14)


def test_compliance_matches_velocity_response():
    """B is the contact-velocity response to a unit contact impulse (finite differences free)."""
    body = tj.polygon([[0, 0], [0.1, 0.0], [0.12, 0.07], [0.02, 0.09]], 0.4)
    striker = tj.Striker.general(0.15, 3e-5, (0.01, -0.03))
    c, nrm = tj.boundary_contact(body, 0.4)
    B1, B2, B3 = tj.impact_parameters(body, striker, contact=c, normal=nrm)
    # approach fast enough that the response is linear: frictionless, e = 0 -> Py known
    col = tj.collide(body, striker, contact=c, normal=nrm, twist=jnp.zeros(3), striker_twist=jnp.array([*(2.0 * nrm), 0.0]),
                     mu_r=0.0, e=0.0)
    np.testing.assert_allclose(col.contact_impulse[1], -col.C0 / B2, rtol=1e-13)
    W = np.array([[B1, -B3], [-B3, B2]])
    assert np.all(np.linalg.eigvalsh(W) > 0)


def test_collision_conserves_momenta():
    body = tj.rectangle(0.08, 0.05, 0.3)
    striker = tj.Striker.general(0.1, 2e-5, (0.004, -0.02))
    contact, normal = jnp.array([-0.04, 0.01]), jnp.array([1.0, 0.0])
    w0, ws0 = jnp.array([0.1, 0.0, 1.0]), jnp.array([1.0, 0.3, -2.0])
    c = tj.collide(body, striker, contact=contact, normal=normal, twist=w0, striker_twist=ws0, mu_r=0.5, e=0.7)
    lin = 0.3 * (c.twist[:2] - w0[:2]) + 0.1 * (c.striker_twist[:2] - ws0[:2])
    np.testing.assert_allclose(lin, 0.0, atol=1e-15)
    # angular momentum about the contact point (both bodies, impulse acts there)
    com_s = contact + 0.004 * jnp.array([0.0, -1.0]) - 0.02 * normal

    def L(tw, tws):
        return (0.3 * float(jnp.cross(-contact, tw[:2])) + float(body.inertia) * float(tw[2])
                + 0.1 * float(jnp.cross(com_s - contact, tws[:2])) + 2e-5 * float(tws[2]))

    np.testing.assert_allclose(L(c.twist, c.striker_twist), L(w0, ws0), rtol=1e-12, atol=1e-15)
    # a valid mode, and the contact points separate afterwards (Poisson: the relative normal
    # velocity of the object's contact point ends non-negative)
    assert 0 <= int(c.mode) < len(tj.IMPACT_MODES)
    t, n = tj.contact_frame(normal)
    arm_s = contact - com_s
    u = (c.twist[:2] + c.twist[2] * jnp.array([-contact[1], contact[0]])) - (
        c.striker_twist[:2] + c.striker_twist[2] * jnp.array([-arm_s[1], arm_s[0]]))
    assert float(u @ n) >= -1e-12
    assert float(c.C0) < 0  # they approached


def test_strike_matches_angle_convention_and_collide():
    body = tj.disk(0.05, 0.1)
    ball = tj.Striker.sphere(0.03, 0.01)
    beta = 0.3
    r = tj.strike(body, ball, contact=(-0.05, 0.0), normal=(1.0, 0.0), speed=0.8, incidence=beta, mu_r=0.3, e=0.6)
    B1, B2, B3 = tj.impact_parameters(body, ball, contact=(-0.05, 0.0), normal=(1.0, 0.0))
    ref = tj.impact_impulse(B1, B2, B3, -0.8 * np.cos(beta), 0.8 * np.sin(beta), 0.3, 0.6)  # Eqs. A.32-A.33
    np.testing.assert_allclose(r.contact_impulse, [ref.Px, ref.Py], rtol=1e-14)
    # CCW incidence on the left side: striker moves up-right; sticking friction gives +y velocity
    assert float(r.twist[1]) > 0 and float(r.twist[0]) > 0
    np.testing.assert_allclose(r.twist[:2], r.impulse / 0.1, rtol=1e-14)


def test_strike_input_errors():
    body = tj.disk(0.05, 0.1)
    ball = tj.Striker.sphere(0.03, 0.01)
    kw = dict(contact=(-0.05, 0.0), normal=(1.0, 0.0), mu_r=0.3, e=0.6)
    with pytest.raises(ValueError, match="speed"):
        tj.strike(body, ball, speed=-1.0, incidence=0.0, **kw)
    with pytest.raises(ValueError, match="incidence"):
        tj.strike(body, ball, speed=1.0, incidence=2.0, **kw)
    with pytest.raises(ValueError, match="normal"):
        tj.strike(body, ball, speed=1.0, incidence=0.0, **dict(kw, normal=(0.0, 0.0)))
    with pytest.raises(ValueError, match="mass"):
        tj.Striker.sphere(-0.1, 0.01)
    with pytest.raises(ValueError, match="e "):
        tj.strike(body, ball, speed=1.0, incidence=0.0, **dict(kw, e=1.5))
    with pytest.raises(TypeError, match="Striker"):
        tj.strike(body, "ball", speed=1.0, incidence=0.0, **kw)
    with pytest.raises(ValueError, match="approach"):  # separating
        tj.collide(body, ball, contact=(-0.05, 0.0), normal=(1.0, 0.0), twist=jnp.zeros(3),
                   striker_twist=jnp.array([-1.0, 0.0, 0.0]), mu_r=0.3, e=0.5)


def test_strike_jit_vmap_grad():
    body = tj.rectangle(0.08, 0.06, 0.2)
    ball = tj.Striker.sphere(0.03, 0.01)

    def f(speed, beta, y):
        return tj.strike(body, ball, contact=jnp.stack([-0.04, y]), normal=jnp.array([1.0, 0.0]), speed=speed,
                         incidence=beta, mu_r=0.3, e=0.6).twist

    fj = jax.jit(jax.vmap(f))
    args = (jnp.linspace(0.2, 1.0, 16), jnp.linspace(-0.5, 0.5, 16), jnp.linspace(-0.02, 0.02, 16))
    out = fj(*args)
    np.testing.assert_allclose(np.asarray(out), np.stack([np.asarray(f(*a)) for a in zip(*args)]), rtol=1e-14)
    J = jax.jacfwd(f, argnums=(0, 1, 2))(0.5, 0.1, 0.01)
    g = jax.grad(lambda s: f(s, 0.1, 0.01)[2])(0.5)
    np.testing.assert_allclose(g, J[0][2], rtol=1e-12)
    # the twist is linear in the speed (everything scales with the striker velocity)
    np.testing.assert_allclose(f(1.0, 0.1, 0.01), 2 * f(0.5, 0.1, 0.01), rtol=1e-13)


def test_boundary_contact_and_normals():
    sq = tj.rectangle(0.1, 0.06, 0.2)
    for s in [i + f for i in range(4) for f in (0.05, 0.3, 0.5, 0.95)]:
        p, n = tj.boundary_contact(sq, s)
        np.testing.assert_allclose(np.linalg.norm(n), 1.0, rtol=1e-14)
        # the normal points inward: a small step along it enters the rectangle
        q = np.asarray(p) + 1e-4 * np.asarray(n)
        assert abs(q[0]) < 0.05 and abs(q[1]) < 0.03
        np.testing.assert_allclose(tj.contact_normal(sq, p + 1e-6 * n), n, atol=1e-12)
    d = tj.disk(0.05, 1.0)
    p, n = tj.boundary_contact(d, 0.7)
    np.testing.assert_allclose(p, 0.05 * np.array([np.cos(0.7), np.sin(0.7)]), rtol=1e-14)
    np.testing.assert_allclose(tj.contact_normal(d, p), -p / 0.05, rtol=1e-14)
    with pytest.raises(ValueError, match="no boundary"):
        tj.boundary_contact(tj.barbell(0.1, 0.05), 0.0)
