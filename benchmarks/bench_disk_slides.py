"""Throughput of batched disk slides: tapjax vs the baseline a user would write.

Baseline: diffrax Tsit5 with a PID controller (rtol 1e-8) and an Event that stops at
rest, friction from 512-point polar Gauss quadrature over the disk (16 radial x 32
angular points).  Both run jit(vmap) over random twists in float64 on this machine, in
the same process.  Prints slides/s for each, their ratio, and each method's accuracy
against the exact closed forms (pure translation x_f = v0^2/(2 mu g), pure spin
theta_f = I w0^2 / (2 mu g int|r|dm)) and, for random twists, against tapjax at
rtol 1e-13 (which itself agrees with solve_ivp to 1e-9; see tests/test_sliding.py).

    python benchmarks/bench_disk_slides.py [--n 10000] [--n-baseline 200]
"""

from __future__ import annotations

import argparse
import time

import jax

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import tapjax as tj  # noqa: E402

R, M, MU, G = 0.05, 0.1, 0.25, 9.81


def random_twists(n, seed=0):
    rng = np.random.default_rng(seed)
    v = rng.uniform(0.1, 2.0, n)
    a = rng.uniform(-np.pi, np.pi, n)
    w = rng.uniform(-50, 50, n)
    return jnp.asarray(np.stack([v * np.cos(a), v * np.sin(a), w], 1))


def closed_form_twists():
    return jnp.asarray([[1.5, 0.0, 0.0], [0.3, -0.4, 0.0], [0.0, 0.0, 20.0], [0.0, 0.0, -35.0]])


def closed_form_values(tw):
    tw = np.asarray(tw)
    v = np.hypot(tw[:, 0], tw[:, 1])
    I = 0.5 * M * R**2
    xf = v**2 / (2 * MU * G)
    thf = np.sign(tw[:, 2]) * I * tw[:, 2] ** 2 / (2 * MU * G * (2 / 3) * M * R)
    return np.where(v > 0, xf, np.abs(thf)), v > 0


def tapjax_batch(surface, body):
    return jax.jit(jax.vmap(lambda t: tj.slide(body, surface, t).displacement))


def diffrax_batch():
    import diffrax

    xr, wr = np.polynomial.legendre.leggauss(16)
    rad = 0.5 * R * (xr + 1)
    wrad = 0.5 * R * wr * rad  # r dr
    ang = np.arange(32) * 2 * np.pi / 32
    RR, AA = np.meshgrid(rad, ang, indexing="ij")
    WW = np.broadcast_to(wrad[:, None] * (2 * np.pi / 32), RR.shape)
    px, py = jnp.asarray((RR * np.cos(AA)).ravel()), jnp.asarray((RR * np.sin(AA)).ravel())
    wq = jnp.asarray(WW.ravel()) * (M / (np.pi * R**2))
    inertia = 0.5 * M * R**2

    def rhs(t, y, args):
        vx, vy, w = y[0], y[1], y[2]
        ux, uy = vx - w * py, vy + w * px
        n = jnp.sqrt(ux * ux + uy * uy) + 1e-300
        fx, fy = -MU * G * jnp.sum(wq * ux / n), -MU * G * jnp.sum(wq * uy / n)
        tau = -MU * G * jnp.sum(wq * (px * uy - py * ux) / n)
        return jnp.stack([fx / M, fy / M, tau / inertia, vx, vy, w])

    k2 = inertia / M

    def stop(t, y, args, **kw):
        return y[0] ** 2 + y[1] ** 2 + k2 * y[2] ** 2 - args

    def one(tw):
        y0 = jnp.concatenate([tw, jnp.zeros(3)])
        r0sq = tw[0] ** 2 + tw[1] ** 2 + k2 * tw[2] ** 2
        sol = diffrax.diffeqsolve(
            diffrax.ODETerm(rhs), diffrax.Tsit5(), 0.0, 20.0, 1e-3, y0, args=1e-14 * r0sq,
            stepsize_controller=diffrax.PIDController(rtol=1e-8, atol=1e-12),
            event=diffrax.Event(stop), max_steps=100000)
        return sol.ys[-1, 3:]

    return jax.jit(jax.vmap(one))


def timed(f, x, repeat=2):
    f(x).block_until_ready()  # compile
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        f(x).block_until_ready()
        best = min(best, time.perf_counter() - t0)
    return best


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--n", type=int, default=10000)
    p.add_argument("--n-baseline", type=int, default=200)
    a = p.parse_args()
    surface, body = tj.Surface(MU, G), tj.disk(R, M)
    tw = random_twists(a.n)
    f_tap = tapjax_batch(surface, body)
    t_tap = timed(f_tap, tw)
    # the axisymmetric table fast path: slide() on the whole batch (table built inside)
    f_tab = lambda t: tj.slide(body, surface, t, method="table").displacement  # noqa: E731
    t_tab = timed(f_tab, tw)
    tw_big = random_twists(10 * a.n, seed=1)
    t_tab_big = timed(f_tab, tw_big, repeat=1)
    tab_err_tw = tw[:500]
    d_ref = np.asarray(jax.jit(jax.vmap(lambda t: tj.slide(body, surface, t, rtol=1e-13).displacement))(tab_err_tw))
    d_tab = np.asarray(f_tab(tab_err_tw))
    tab_err = max(np.max(np.hypot(*(d_tab[:, :2] - d_ref[:, :2]).T) / np.hypot(*d_ref[:, :2].T)),
                  np.max(np.abs(d_tab[:, 2] - d_ref[:, 2]) / np.abs(d_ref[:, 2])))
    f_dfx = diffrax_batch()
    twb = tw[: a.n_baseline]
    t_dfx = timed(f_dfx, twb, repeat=1)
    rate_tap, rate_dfx = a.n / t_tap, a.n_baseline / t_dfx
    # accuracy: closed forms
    cf = closed_form_twists()
    want, is_trans = closed_form_values(cf)
    d_tap, d_dfx = np.asarray(f_tap(cf)), np.asarray(f_dfx(cf))
    get = lambda d: np.where(is_trans, np.hypot(d[:, 0], d[:, 1]), np.abs(d[:, 2]))  # noqa: E731
    err_tap = np.max(np.abs(get(d_tap) - want) / want)
    err_dfx = np.max(np.abs(get(d_dfx) - want) / want)
    # accuracy: random twists against a tight tapjax solve
    ref = np.asarray(jax.jit(jax.vmap(lambda t: tj.slide(body, surface, t, rtol=1e-13).displacement))(twb))
    rel = lambda d: np.max(np.abs(d - ref) / np.maximum(np.abs(ref), 1e-12 + np.abs(ref).max(0) * 1e-6))  # noqa: E731
    print(f"device: {jax.devices()[0].platform}, float64")
    print(f"tapjax  jit(vmap) slide:   {a.n:6d} disk slides in {t_tap:8.3f} s -> {rate_tap:10.1f} slides/s")
    print(f"diffrax Tsit5+Event+512pt: {a.n_baseline:6d} disk slides in {t_dfx:8.3f} s -> {rate_dfx:10.1f} slides/s")
    print(f"tapjax  slide(batch, method='table'): {a.n:6d} slides in {t_tab:8.3f} s -> {a.n / t_tab:10.1f} slides/s "
          f"(table built in the call); {10 * a.n} slides in {t_tab_big:.3f} s -> {10 * a.n / t_tab_big:.1f} slides/s")
    print(f"throughput ratio tapjax direct / diffrax = {rate_tap / rate_dfx:.1f}x; table {a.n} / diffrax = "
          f"{a.n / t_tab / rate_dfx:.1f}x; table {10 * a.n} / diffrax = {10 * a.n / t_tab_big / rate_dfx:.1f}x")
    print(f"table path max rel. error vs tight direct solve (500 random twists): {tab_err:.1e}")
    print(f"closed-form error (max rel.): tapjax {err_tap:.1e}, diffrax {err_dfx:.1e}")
    print(f"random twists, max rel. error vs tight solve: tapjax {rel(np.asarray(f_tap(twb))):.1e}, "
          f"diffrax {rel(np.asarray(f_dfx(twb))):.1e}")


if __name__ == "__main__":
    main()
