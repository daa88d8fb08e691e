"""Independent high-precision reference computations (numpy + scipy only).

Nothing here imports tapjax's physics: the friction integrals are computed by
adaptive quadrature in polar coordinates about the instantaneous centre of rotation
(each load becomes a smooth 1-D integral between breakpoints), and slides by
``scipy.integrate.solve_ivp`` at tight tolerance with a terminal event.
"""

from __future__ import annotations

import numpy as np
from scipy import integrate

QUAD = dict(epsabs=0.0, epsrel=1e-13, limit=500)


def _ray_interval_polygon(verts, c, e):
    """Interval [r1, r2] of rho >= 0 with c + rho e inside the convex CCW polygon."""
    lo, hi = 0.0, np.inf
    n = len(verts)
    for i in range(n):
        a, b = verts[i], verts[(i + 1) % n]
        d = b - a
        nrm = np.array([d[1], -d[0]]) / np.hypot(*d)  # outward for CCW
        # constraint: nrm . (c + rho e - a) <= 0
        s = nrm @ e
        r = nrm @ (a - c)
        if abs(s) < 1e-300:
            if r < 0:
                return 0.0, 0.0
            continue
        bound = r / s
        if s > 0:
            hi = min(hi, bound)
        else:
            lo = max(lo, bound)
    if hi <= lo:
        return 0.0, 0.0
    return lo, hi


def _ray_interval_circle(radius, c, e):
    # |c + rho e|^2 = R^2  ->  rho^2 + 2 rho (c.e) + |c|^2 - R^2 = 0
    b = c @ e
    disc = b * b - (c @ c - radius**2)
    if disc <= 0:
        return 0.0, 0.0
    s = np.sqrt(disc)
    r1, r2 = -b - s, -b + s
    if r2 <= 0:
        return 0.0, 0.0
    return max(r1, 0.0), r2


def _polar_integrals(interval, breaks):
    """(int e dA (2,), int |r - c| dA) by adaptive quadrature over phi."""
    def fx(phi):
        e = np.array([np.cos(phi), np.sin(phi)])
        r1, r2 = interval(e)
        return np.cos(phi) * (r2**2 - r1**2) / 2

    def fy(phi):
        e = np.array([np.cos(phi), np.sin(phi)])
        r1, r2 = interval(e)
        return np.sin(phi) * (r2**2 - r1**2) / 2

    def fr(phi):
        e = np.array([np.cos(phi), np.sin(phi)])
        r1, r2 = interval(e)
        return (r2**3 - r1**3) / 3

    brk = np.unique(np.concatenate([[0.0, 2 * np.pi], np.mod(breaks, 2 * np.pi)]))
    out = np.zeros(3)
    for lo, hi in zip(brk[:-1], brk[1:]):
        if hi - lo < 1e-15:
            continue
        out[0] += integrate.quad(fx, lo, hi, **QUAD)[0]
        out[1] += integrate.quad(fy, lo, hi, **QUAD)[0]
        out[2] += integrate.quad(fr, lo, hi, **QUAD)[0]
    return out[:2], out[2]


def _direct_loads(rho_max, breaks, v, w):
    """(int u_hat dA (2,), int r x u_hat dA) by nested adaptive quadrature in polar
    coordinates about the origin (the centroid).  Used when the ICR is far from the
    body, where the integrand is smooth and the ICR-polar form would cancel."""
    def uh(rho, phi):
        r = rho * np.array([np.cos(phi), np.sin(phi)])
        u = v + w * np.array([-r[1], r[0]])
        return r, u / np.hypot(*u)

    def comp(k):
        def inner(phi):
            def g(rho):
                r, u = uh(rho, phi)
                val = u[k] if k < 2 else r[0] * u[1] - r[1] * u[0]
                return val * rho
            return integrate.quad(g, 0.0, rho_max(phi), epsabs=0.0, epsrel=2e-14, limit=200)[0]
        return inner

    brk = np.unique(np.concatenate([[0.0, 2 * np.pi], np.mod(breaks, 2 * np.pi)]))
    out = np.zeros(3)
    for k in range(3):
        f = comp(k)
        for lo, hi in zip(brk[:-1], brk[1:]):
            out[k] += integrate.quad(f, lo, hi, epsabs=0.0, epsrel=1e-13, limit=200)[0]
    return out[:2], out[2]


def wrench_polygon(verts, mass, mu, g, torque_scale, twist, theta=0.0):
    """Reference wrench for a convex polygon (vertices CCW about the centroid)."""
    verts = np.asarray(verts, float)
    x, y = verts[:, 0], verts[:, 1]
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    dens = mass / area
    vx, vy, w = twist
    c_, s_ = np.cos(theta), np.sin(theta)
    vb = np.array([c_ * vx + s_ * vy, -s_ * vx + c_ * vy])
    if w == 0.0:
        if np.hypot(*vb) == 0:
            return np.zeros(3)
        fb = dens * area * vb / np.hypot(*vb)
        # first moment about the centroid vanishes: r x v_hat integrates to zero
        tq = 0.0
    else:
        c = np.array([-vb[1], vb[0]]) / w
    if w != 0.0 and np.hypot(*c) > 2.5 * np.max(np.hypot(verts[:, 0], verts[:, 1])):
        def rho_max(phi):
            return _ray_interval_polygon(verts, np.zeros(2), np.array([np.cos(phi), np.sin(phi)]))[1]
        ang = [np.arctan2(p[1], p[0]) for p in verts]
        iu, it = _direct_loads(rho_max, ang, vb, w)
        fb, tq = dens * iu, dens * it
    elif w != 0.0:
        breaks = [np.arctan2(*(p - c)[::-1]) for p in verts]
        iv, ir = _polar_integrals(lambda e: _ray_interval_polygon(verts, c, e), breaks)
        sg = np.sign(w)
        fb = dens * sg * np.array([-iv[1], iv[0]])
        tq = dens * sg * (c @ iv + ir)
    f = -mu * g * np.array([c_ * fb[0] - s_ * fb[1], s_ * fb[0] + c_ * fb[1]])
    return np.array([f[0], f[1], -mu * g * torque_scale * tq])


def _disk_area_integrals(radius, c):
    d = np.hypot(*c)
    breaks = []
    if d > radius:
        phi0 = np.arctan2(-c[1], -c[0])
        half = np.arcsin(radius / d)
        breaks = [phi0 - half, phi0 + half]
    return _polar_integrals(lambda e: _ray_interval_circle(radius, c, e), breaks)


def wrench_annulus(inner, outer, mass, mu, g, torque_scale, twist):
    """Reference wrench for a disk (``inner = 0``) or an annulus."""
    vx, vy, w = twist
    v = np.array([vx, vy])
    area = np.pi * (outer**2 - inner**2)
    dens = mass / area
    if w == 0.0:
        if np.hypot(*v) == 0:
            return np.zeros(3)
        fb = mass * v / np.hypot(*v)
        tq = 0.0
    else:
        c = np.array([-v[1], v[0]]) / w
    if w != 0.0 and np.hypot(*c) > 2.5 * outer:
        iu, it = _direct_loads(lambda phi: outer, [], v, w)
        if inner > 0:
            iu2, it2 = _direct_loads(lambda phi: inner, [], v, w)
            iu, it = iu - iu2, it - it2
        fb, tq = dens * iu, dens * it
    elif w != 0.0:
        iv, ir = _disk_area_integrals(outer, c)
        if inner > 0:
            iv2, ir2 = _disk_area_integrals(inner, c)
            iv, ir = iv - iv2, ir - ir2
        sg = np.sign(w)
        fb = dens * sg * np.array([-iv[1], iv[0]])
        tq = dens * sg * (c @ iv + ir)
    return np.array([-mu * g * fb[0], -mu * g * fb[1], -mu * g * torque_scale * tq])


def wrench_ring(radius, mass, mu, g, torque_scale, twist):
    """Reference wrench for a thin ring: adaptive quadrature over the angle."""
    vx, vy, w = twist
    v = np.array([vx, vy])

    def uhat(phi):
        r = radius * np.array([np.cos(phi), np.sin(phi)])
        u = v + w * np.array([-r[1], r[0]])
        n = np.hypot(*u)
        return r, (u / n if n > 0 else np.zeros(2))

    brk = [0.0, 2 * np.pi]
    if w != 0:
        c = np.array([-v[1], v[0]]) / w
        brk.append(np.mod(np.arctan2(c[1], c[0]), 2 * np.pi))
    brk = np.unique(brk)
    out = np.zeros(3)
    for lo, hi in zip(brk[:-1], brk[1:]):
        out[0] += integrate.quad(lambda p: uhat(p)[1][0], lo, hi, **QUAD)[0]
        out[1] += integrate.quad(lambda p: uhat(p)[1][1], lo, hi, **QUAD)[0]
        out[2] += integrate.quad(lambda p: np.cross(*uhat(p)), lo, hi, **QUAD)[0]
    out *= mass / (2 * np.pi)
    return np.array([-mu * g * out[0], -mu * g * out[1], -mu * g * torque_scale * out[2]])


def wrench_points(pts, masses, mu, g, torque_scale, twist, theta=0.0):
    pts = np.asarray(pts, float)
    c_, s_ = np.cos(theta), np.sin(theta)
    R = np.array([[c_, -s_], [s_, c_]])
    pw = pts @ R.T
    v = np.array(twist[:2])
    w = twist[2]
    u = v[None] + w * np.stack([-pw[:, 1], pw[:, 0]], 1)
    n = np.hypot(u[:, 0], u[:, 1])
    uh = np.where(n[:, None] > 0, u / np.where(n > 0, n, 1)[:, None], 0.0)
    f = -mu * g * np.sum(masses[:, None] * uh, 0)
    t = -mu * g * torque_scale * np.sum(masses * (pw[:, 0] * uh[:, 1] - pw[:, 1] * uh[:, 0]))
    return np.array([f[0], f[1], t])


def _ray_interval_ellipse(a, b, c, e):
    """Interval [r1, r2] of rho >= 0 with c + rho e inside the ellipse x^2/a^2 + y^2/b^2 <= 1
    (scaled to the unit circle, then the circle's formula)."""
    cs, es = c / np.array([a, b]), e / np.array([a, b])
    A, B, C = es @ es, cs @ es, cs @ cs - 1.0
    disc = B * B - A * C
    if disc <= 0:
        return 0.0, 0.0
    s = np.sqrt(disc)
    r2 = (-B + s) / A
    if r2 <= 0:
        return 0.0, 0.0
    r1 = (-B - s) / A
    return max(r1, 0.0), r2


def wrench_ellipse(a, b, mass, mu, g, torque_scale, twist, theta=0.0):
    """Reference wrench for a uniform ellipse (semi-axes a along body x, b along body y):
    adaptive quadrature in polar coordinates about the ICR, with breakpoints where the
    ray length has a kink (directions tangent to the ellipse, and to the level ellipse
    through the ICR); nested adaptive quadrature about the centre when the ICR is far."""
    dens = mass / (np.pi * a * b)
    vx, vy, w = twist
    c_, s_ = np.cos(theta), np.sin(theta)
    vb = np.array([c_ * vx + s_ * vy, -s_ * vx + c_ * vy])
    ext = max(a, b)
    if w == 0.0:
        if np.hypot(*vb) == 0:
            return np.zeros(3)
        fb, tq = mass * vb / np.hypot(*vb), 0.0
    else:
        c = np.array([-vb[1], vb[0]]) / w
    if w != 0.0 and np.hypot(*c) > 2.5 * ext:
        def rho_max(phi):
            return 1.0 / np.sqrt((np.cos(phi) / a) ** 2 + (np.sin(phi) / b) ** 2)
        iu, it = _direct_loads(rho_max, [0.0, np.pi / 2, np.pi, 3 * np.pi / 2], vb, w)
        fb, tq = dens * iu, dens * it
    elif w != 0.0:
        g_ = c / np.array([a * a, b * b])
        breaks = list(np.linspace(0, 2 * np.pi, 33))
        if np.hypot(*g_) > 0:
            p0 = np.arctan2(g_[1], g_[0]) + np.pi / 2
            breaks += [p0, p0 + np.pi]
        cs = c / np.array([a, b])
        if cs @ cs > 1:
            rp = np.hypot(*cs)
            beta = np.arcsin(1.0 / rp)
            t = -cs / rp
            for sgn in (-1.0, 1.0):
                rot = np.array([[np.cos(sgn * beta), -np.sin(sgn * beta)], [np.sin(sgn * beta), np.cos(sgn * beta)]])
                e = (rot @ t) * np.array([a, b])
                breaks.append(np.arctan2(e[1], e[0]))
        iv, ir = _polar_integrals(lambda e: _ray_interval_ellipse(a, b, c, e), breaks)
        sg = np.sign(w)
        fb = dens * sg * np.array([-iv[1], iv[0]])
        tq = dens * sg * (c @ iv + ir)
    f = -mu * g * np.array([c_ * fb[0] - s_ * fb[1], s_ * fb[0] + c_ * fb[1]])
    return np.array([f[0], f[1], -mu * g * torque_scale * tq])


def random_twists(n, seed=0):
    """``(n, 3)`` world-frame twists of the kind the batch tests use: speed uniform in
    [0.2, 2] m/s in a uniform direction, spin uniform in [-30, 30] rad/s."""
    rng = np.random.default_rng(seed)
    v = rng.uniform(0.2, 2.0, n)
    a = rng.uniform(-np.pi, np.pi, n)
    w = rng.uniform(-30.0, 30.0, n)
    return np.stack([v * np.cos(a), v * np.sin(a), w], 1)
