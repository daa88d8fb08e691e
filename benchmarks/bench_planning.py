"""Benchmark: the exact two-tap planner on the thesis's positioning task (section 7.1.1:
10 mm with 10 deg, aluminium disk, rod tapper) -- a batch of plans (compilation, then
warm), the plans executed with ``tapjax.tap`` and replanned until done (errors and
taps), and ``tapjax.simulate_positioning`` in closed loop with striker and world errors
(success rate, taps; the thesis's exact two-tap runs "consistently" took 5 or fewer).

    python benchmarks/bench_planning.py [--n 1000] [--runs 500] [--quick] [--kind KIND ...]

``--kind`` (repeatable: ``exact-two-tap``, ``conservative-two-tap``, ``multi-tap``,
``expected-distance``) times only the closed loop of those planners: planner
construction, compilation (a 2-run batch) and ``--runs`` runs warm, in the world of
``experiments/positioning_monte_carlo.py``.

``--total KIND`` measures the issue's figure "1,000 closed-loop runs of a disk planner
in <= 60 s, compilation included" in this fresh process: the table, the planner, the
compilation and the ``--runs`` runs (default 1,000) of
``tapjax.simulate_positioning_batch`` (refilled lanes, ``--lanes``), timed from
nothing; then, in the same run, the baseline ``jax.vmap`` of
``tapjax.simulate_positioning`` (a ``lax.scan`` over ``max_taps``) on the same runs --
its time and the ratio, and whether the two give identical runs (they must: each run
makes the same taps with the same keys).  The world is the experiment's, camera
included.

Timings on a shared 2-core machine are inflated by whatever else runs there.
"""

from __future__ import annotations

import argparse
import math
import time

import jax

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import tapjax as tj  # noqa: E402


def _timed(f, *args):
    t0 = time.perf_counter()
    out = jax.block_until_ready(f(*args))
    return out, time.perf_counter() - t0


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--n", type=int, default=1000)
    p.add_argument("--runs", type=int, default=None)
    p.add_argument("--quick", action="store_true")
    p.add_argument("--kind", action="append", default=None)
    p.add_argument("--total", default=None, help="a planner kind: 1,000 runs timed from nothing")
    p.add_argument("--lanes", type=int, default=128)
    a = p.parse_args()
    if a.total:
        return total(a.total, 40 if a.quick else (a.runs or 1000), a.lanes)
    if a.kind:
        return closed_loop(a.kind, 20 if a.quick else (a.runs or 500))
    n, runs = (50, 20) if a.quick else (a.n, a.runs or 500)
    s = tj.thesis_setup()
    table = tj.axisymmetric_table(s.body, s.surface)
    plan = tj.planner("exact-two-tap", table=table)
    many = jax.jit(jax.vmap(plan))

    def one_tap(p, t):  # a harmless central tap where none is planned (masked below)
        return tj.tap(s.body, s.surface, s.device.striker, s.contact_model, pose=p,
                      contact=jnp.where(t.done, jnp.array([-0.048, 0.0]), t.contact),
                      normal=jnp.where(t.done, jnp.array([1.0, 0.0]), t.normal),
                      speed=jnp.where(t.done, 0.2, t.speed), incidence=jnp.where(t.done, 0.0, t.incidence)).final_pose

    execute = jax.jit(jax.vmap(one_tap))
    rng = np.random.default_rng(0)
    start = jnp.asarray(np.column_stack([rng.uniform(-0.1, 0.1, (n, 2)), rng.uniform(-3, 3, n)]))
    ang = rng.uniform(-np.pi, np.pi, n)
    goal = start + jnp.asarray(np.column_stack([0.01 * np.cos(ang), 0.01 * np.sin(ang), np.full(n, math.radians(10))]))
    _, t_first = _timed(many, start, goal)
    _, t_warm = _timed(many, start + 1e-4, goal)
    print(f"plans: {n} in {t_warm:.2f} s warm ({n / t_warm:,.0f}/s); first call with compilation {t_first:.1f} s")
    pose, taps = start, np.zeros(n, int)
    for k in range(3):
        t = many(pose, goal)
        if k == 2:
            break
        taps += ~np.asarray(t.done)
        pose = jnp.where(t.done[:, None], pose, execute(pose, t))
    err = np.array(goal - pose)
    err[:, 2] = (err[:, 2] + np.pi) % (2 * np.pi) - np.pi
    print(f"executed with tap and replanned: {np.mean(np.asarray(t.done)):.1%} done, status converged "
          f"{np.mean(np.asarray(t.status) == 0):.1%}; max error {np.abs(err[:, :2]).max():.2g} m, "
          f"{np.abs(err[:, 2]).max():.2g} rad; taps histogram {np.bincount(taps).tolist()}")
    dev = s.device.replace(placement_sd=5e-4, angle_sd=math.radians(1.0), speed_sd=0.02)
    noise = tj.PositioningNoise(mu=0.05, torque_scale=0.1, e=0.02)
    sim = jax.jit(jax.vmap(lambda st, g, k: tj.simulate_positioning(plan, s.body, s.surface, dev, st, g, k,
                                                                    contact_model=s.contact_model, noise=noise,
                                                                    max_taps=10)))
    print("closed loop: placement 0.5 mm, angle 1 deg, speed 2 %; mu 5 %, torque scale 10 %, e 0.02 (sd per tap)")
    for seed in (0, 1):
        q, dt = _timed(sim, start[:runs], goal[:runs], jax.random.split(jax.random.PRNGKey(seed), runs))
        taps = np.asarray(q.taps)
        print(f"  seed {seed}: {runs} runs in {dt:.1f} s{' (with compilation)' if seed == 0 else ' warm'}; success "
              f"{np.mean(np.asarray(q.success)):.1%}, mean taps {taps.mean():.2f}, <= 5 taps {np.mean(taps <= 5):.1%}, "
              f"histogram {np.bincount(taps, minlength=11).tolist()}")


def closed_loop(kinds, runs):
    from tapjax.experiments import positioning_monte_carlo as mc

    s = tj.thesis_setup()
    table = tj.axisymmetric_table(s.body, s.surface)
    dev = s.device.replace(**mc.WORLD)
    noise = tj.PositioningNoise(**mc.NOISE)
    psd = (mc.NOISE["mu"] * 0.17, mc.NOISE["torque_scale"] * 3.64, mc.NOISE["e"])
    rng = np.random.default_rng(0)
    start = jnp.asarray(np.column_stack([rng.uniform(-0.1, 0.1, (runs, 2)), rng.uniform(-3, 3, runs)]))
    ang = rng.uniform(-np.pi, np.pi, runs)
    goal = start + jnp.asarray(np.column_stack([0.01 * np.cos(ang), 0.01 * np.sin(ang),
                                                np.full(runs, math.radians(10))]))
    keys = jax.random.split(jax.random.PRNGKey(0), runs)
    for kind in kinds:
        t0 = time.perf_counter()
        extra = dict(device=dev, parameter_sd=psd) if kind == "expected-distance" else {}
        plan = tj.planner(kind, table=table, **extra)
        t_make = time.perf_counter() - t0
        sim = jax.jit(jax.vmap(lambda st, g, k: tj.simulate_positioning(plan, s.body, s.surface, dev, st, g, k,
                                                                        contact_model=s.contact_model, noise=noise,
                                                                        max_taps=mc.MAX_TAPS)))
        _, t_compile = _timed(sim, start[:2], goal[:2], keys[:2])
        q, dt = _timed(sim, start, goal, keys)
        taps = np.asarray(q.taps)[np.asarray(q.success)]
        print(f"{kind}: planner {t_make:.1f} s, compile+2 runs {t_compile:.1f} s, {runs} runs warm {dt:.1f} s; "
              f"success {np.mean(np.asarray(q.success)):.1%}, taps median {np.median(taps):.0f} p90 "
              f"{np.percentile(taps, 90):.0f} worst {taps.max()}, mean replans {np.mean(np.asarray(q.replans)):.2f}")


def total(kind, runs, lanes):
    t00 = time.perf_counter()
    from tapjax.experiments import positioning_monte_carlo as mc

    s = tj.thesis_setup()
    table = tj.axisymmetric_table(s.body, s.surface)
    jax.block_until_ready(table.values)
    t_table = time.perf_counter() - t00
    dev = s.device.replace(**mc.WORLD)
    noise = tj.PositioningNoise(**mc.NOISE, **mc.VISION)
    psd = (mc.NOISE["mu"] * 0.17, mc.NOISE["torque_scale"] * 3.64, mc.NOISE["e"])
    t0 = time.perf_counter()
    extra = dict(device=dev, parameter_sd=psd) if kind == "expected-distance" else {}
    plan = tj.planner(kind, table=table, **extra)
    t_make = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    start = jnp.asarray(np.column_stack([rng.uniform(-0.1, 0.1, (runs, 2)), rng.uniform(-3, 3, runs)]))
    ang = rng.uniform(-np.pi, np.pi, runs)
    goal = start + jnp.asarray(np.column_stack([mc.TASK[0] * np.cos(ang), mc.TASK[0] * np.sin(ang),
                                                np.full(runs, mc.TASK[1])]))
    keys = jax.random.split(jax.random.PRNGKey(0), runs)
    kw = dict(contact_model=s.contact_model, noise=noise, max_taps=mc.MAX_TAPS, tolerance=mc.TOL)
    batch = jax.jit(lambda P, st, g, k: tj.simulate_positioning_batch(P, s.body, s.surface, dev, st, g, k,
                                                                      lanes=lanes, **kw))
    t0 = time.perf_counter()
    compiled = batch.lower(plan, start, goal, keys).compile()
    t_compile = time.perf_counter() - t0
    q, t_run = _timed(compiled, plan, start, goal, keys)
    t_total = time.perf_counter() - t00
    _, t_warm = _timed(compiled, plan, start, goal + 1e-6, keys)
    taps = np.asarray(q.taps)
    ok = np.asarray(q.success)
    print(f"{kind}, {runs} closed-loop runs (world of experiments/positioning_monte_carlo.py with the camera; at most "
          f"{mc.MAX_TAPS} taps): success {ok.mean():.1%}, taps median {np.median(taps[ok]):.0f} p90 "
          f"{np.percentile(taps[ok], 90):.0f} worst {taps[ok].max()}, total taps {taps.sum()}")
    print(f"  simulate_positioning_batch (lanes {lanes}): TOTAL {t_total:.1f} s from nothing = table {t_table:.1f} s "
          f"+ planner {t_make:.1f} s + compile {t_compile:.1f} s + run {t_run:.1f} s (warm rerun {t_warm:.1f} s, "
          f"{runs / t_warm:,.0f} runs/s)")
    base = jax.jit(jax.vmap(lambda P, st, g, k: tj.simulate_positioning(P, s.body, s.surface, dev, st, g, k, **kw),
                            (None, 0, 0, 0)))
    t0 = time.perf_counter()
    compiled_b = base.lower(plan, start, goal, keys).compile()
    t_compile_b = time.perf_counter() - t0
    r, t_run_b = _timed(compiled_b, plan, start, goal, keys)
    same = all(np.array_equal(np.asarray(getattr(q, f)), np.asarray(getattr(r, f)), equal_nan=True)
               for f in ("poses", "speeds", "planned", "final_pose") ) and all(
        np.array_equal(np.asarray(getattr(q, f)), np.asarray(getattr(r, f)))
        for f in ("taps", "success", "status", "taps_left", "replans", "observed_done"))
    t_total_b = t_table + t_make + t_compile_b + t_run_b
    print(f"  baseline vmap(simulate_positioning): total {t_total_b:.1f} s = table + planner + compile "
          f"{t_compile_b:.1f} s + run {t_run_b:.1f} s; batch / baseline: total {t_total_b / t_total:.2f}x faster, "
          f"run {t_run_b / t_run:.2f}x; identical runs: {same}")


if __name__ == "__main__":
    main()
