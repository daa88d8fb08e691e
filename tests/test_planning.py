"""Devices, reachability and tap planning (thesis Ch. 4, 5, 7.1-7.2): closed forms of the
device (calibration line, pendulum, central-tap translation against tapjax.tap),
the one-tap reachability flags and their reasons, the reachable displacement cone
against in_impact_cone, the exact two-tap planner executed with tapjax.tap (the goal
reached to the solver's tolerance), and input errors that name the parameter.

The planner compiles once per session (a module fixture, used batched); tests that
compile further programs carry the ``slow`` marker."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tapjax as tj

SETUP = tj.thesis_setup()
BODY, SURF, MODEL, DEV = SETUP.body, SETUP.surface, SETUP.contact_model, SETUP.device
GOAL_ROT = math.radians(10.0)  # the thesis's task: 10 mm with 10 deg (section 7.1.1)


@pytest.fixture(scope="module")
def table():
    return tj.axisymmetric_table(BODY, SURF)


@pytest.fixture(scope="module")
def plan(table):
    return tj.planner("exact-two-tap", table=table)


@pytest.fixture(scope="module")
def plan_many(plan):
    """The jitted plan over a batch, one row at a time (one compilation; the vmapped plan
    is exercised by the slow tests)."""
    def many(pose, goal):
        rows = [plan(p, g) for p, g in zip(pose, goal)]
        return jax.tree_util.tree_map(lambda *a: jnp.stack(a), *rows)
    return many


@pytest.fixture(scope="module")
def execute():
    """The final poses of tapjax.tap of each planned tap of a batch (eager calls: cheaper
    to compile than a jitted batch); a row with no tap (done, or NaN speed) keeps its pose."""
    def one(p, t):
        if bool(t.done) or not np.isfinite(float(t.speed)):
            return p
        r = tj.tap(BODY, SURF, DEV.striker, MODEL, pose=p, contact=t.contact, normal=t.normal, speed=t.speed,
                   incidence=t.incidence, rtol=1e-12)
        assert int(r.status) == tj.RESULTS.converged
        return r.final_pose

    def many(pose, t):
        return jnp.stack([one(p, jax.tree_util.tree_map(lambda a: a[k], t)) for k, p in enumerate(pose)])
    return many


# ------------------------------------------------------------------------- devices


def test_calibrate_recovers_a_line_and_its_noise():
    rng = np.random.default_rng(0)
    x = np.linspace(1.0, 9.0, 40)
    noise = rng.normal(0.0, 0.01, x.size)
    noise -= np.polyval(np.polyfit(x, noise, 1), x)  # residual orthogonal to the line: the fit must return 0.07, 0.1
    cal = tj.calibrate(x, 0.07 * x + 0.1 + noise)
    np.testing.assert_allclose([float(cal.slope), float(cal.intercept)], [0.07, 0.1], rtol=1e-12)
    np.testing.assert_allclose(float(cal.rms), np.sqrt(np.mean(noise**2)), rtol=1e-10)
    np.testing.assert_allclose(float(cal.setting(cal.speed(3.3))), 3.3, rtol=1e-12)
    # the slope's derivative wrt the speeds is the least-squares weight (x - mean) / sum (x - mean)^2
    g = jax.grad(lambda y: tj.calibrate(x, y).slope)(jnp.asarray(0.07 * x))
    np.testing.assert_allclose(np.asarray(g), (x - x.mean()) / np.sum((x - x.mean()) ** 2), rtol=1e-10)


@pytest.mark.parametrize("args, name", [(([1.0, 1.0, 1.0], [1.0, 2.0, 3.0]), "settings"),
                                        (([1.0, 2.0], [1.0, 2.0, 3.0]), "speeds"),
                                        (([1.0], [1.0]), "settings"),
                                        (([1.0, np.nan], [1.0, 2.0]), "settings"),
                                        (([1.0, 2.0], [1.0, np.inf]), "speeds"),
                                        (([[1.0, 2.0]], [[1.0, 2.0]]), "settings")])
def test_calibrate_rejects_bad_input_naming_it(args, name):
    with pytest.raises(ValueError, match=name):
        tj.calibrate(*args)


def test_pendulum_speed_is_energy_conservation():
    L, a, g = 0.45, 0.7, 9.81
    v = float(tj.pendulum_speed(L, a, g))
    assert abs(0.5 * v * v - g * L * (1 - math.cos(a))) <= 1e-14  # kinetic = potential energy per unit mass
    assert float(tj.pendulum_speed(L, 0.0)) == 0.0
    # small angles: v = a sqrt(g L) (the linear pendulum's peak speed)
    np.testing.assert_allclose(float(tj.pendulum_speed(L, 1e-4)), 1e-4 * math.sqrt(9.81 * L), rtol=1e-8)
    for bad, name in [((-0.1, 0.5), "length"), ((0.4, -0.1), "release_angle"), ((0.4, 4.0), "release_angle")]:
        with pytest.raises(ValueError, match=name):
            tj.pendulum_speed(*bad)
    with pytest.raises(ValueError, match="g"):
        tj.pendulum_speed(0.4, 0.5, g=0.0)


def test_device_validation_names_the_field():
    rod = tj.Striker.rod(0.1)
    for kwargs, name in [(dict(speed_min=-0.1, speed_max=1.0), "speed_min"),
                         (dict(speed_min=0.5, speed_max=0.2), "speed_max"),
                         (dict(speed_min=0.1, speed_max=1.0, deceleration=-1.0), "deceleration"),
                         (dict(speed_min=0.1, speed_max=1.0, placement_sd=-1e-3), "placement_sd"),
                         (dict(speed_min=0.1, speed_max=1.0, angle_sd=np.nan), "angle_sd"),
                         (dict(speed_min=0.1, speed_max=1.0, speed_sd=-0.1), "speed_sd"),
                         (dict(speed_min=0.1, speed_max=1.0, resolution=(1e-3,)), "resolution"),
                         (dict(speed_min=0.1, speed_max=1.0, resolution=(1e-3, -1.0)), "resolution"),
                         (dict(speed_min=0.1, speed_max=1.0, tip_radius=-1e-3), "tip_radius"),
                         (dict(speed_min=0.1, speed_max=1.0, max_incidence=2.0), "max_incidence"),
                         (dict(speed_min=0.1, speed_max=1.0, max_incidence=0.0), "max_incidence")]:
        with pytest.raises(ValueError, match=name):
            tj.Device(rod, **kwargs)
    with pytest.raises(TypeError, match="striker"):
        tj.Device("rod", 0.1, 1.0)
    dev = tj.Device(rod, 0.1, 1.0, placement_sd=1e-3)
    leaves = jax.tree_util.tree_leaves(dev)
    assert len(leaves) == 3 + 9  # the striker's mass, inertia, offset and the device's nine numbers
    assert float(dev.replace(speed_max=2.0).speed_max) == 2.0


def test_tap_limits_closed_form_against_tap(execute):
    """The central tap's translation is v0^2 / (2 mu g), with v0 from the normal impulse
    (1 + e) v / (1/M + 1/m_s): both against a full tapjax.tap at the device's limits."""
    lim = tj.tap_limits(DEV, BODY, SURF, MODEL)
    m_s, M, e = 0.1138, BODY.mass, 0.86
    v0_per_v = (1 + e) / (M * (1 / M + 1 / m_s))
    np.testing.assert_allclose(float(lim.v0_per_speed), v0_per_v, rtol=1e-12)
    # the thesis's translation range of section 7.1.1 (what thesis_device is built from)
    np.testing.assert_allclose([float(lim.min_translation), float(lim.max_translation)], tj.devices.THESIS_TRANSLATIONS,
                               rtol=1e-12)
    speed = jnp.linspace(DEV.speed_min, DEV.speed_max, 6)
    z = jnp.zeros(6)
    central = tj.Tap(jnp.zeros((6, 3)), jnp.array([[-0.048, 0.0]] * 6), jnp.array([[1.0, 0.0]] * 6), z, speed, z > 0,
                     jnp.zeros(6, jnp.int32))
    moved = np.asarray(execute(jnp.zeros((6, 3)), central))
    np.testing.assert_allclose(moved[[0, -1], 0], [float(lim.min_translation), float(lim.max_translation)], rtol=1e-9)
    np.testing.assert_allclose(moved[:, 0], np.asarray(lim.translation_per_speed2 * speed**2), rtol=1e-9)
    np.testing.assert_allclose(moved[:, 1:], 0.0, atol=1e-14)
    with pytest.raises(ValueError, match="axisymmetric"):
        tj.tap_limits(DEV, tj.rectangle(0.05, 0.05, 0.2), SURF, MODEL)


# ------------------------------------------------------------------------- reachability


def _reach_cases(table):
    c = float(tj.max_rotation_ratio(BODY, SURF, MODEL, table=table))
    lim = tj.tap_limits(DEV, BODY, SURF, MODEL)
    lo, hi = float(lim.min_translation), float(lim.max_translation)
    x = 0.01
    return [
        ((x, 0.0, 0.5 * c * x), "reachable"),
        ((0.0, -x, -0.9 * c * x), "reachable"),  # any direction, either sense of rotation
        ((x, 0.0, 1.1 * c * x), "outside_impact_cone"),  # more rotation than the cone allows
        ((0.0, 0.0, 0.05), "outside_impact_cone"),  # a pure rotation is in no impact cone
        ((0.5 * lo, 0.0, 0.0), "below_speed_min"),
        ((1.2 * hi, 0.0, 0.0), "above_speed_max"),
        ((1.01 * lo, 0.0, 0.0), "reachable"),
        ((0.99 * hi, 0.0, 0.0), "reachable"),
    ]


def test_one_tap_reachability_flags_and_reasons(table):
    """Eager calls (the solve inside is jitted once): cheaper to compile than a jitted batch."""
    cases = _reach_cases(table)
    rs = [tj.one_tap_reachable(BODY, SURF, DEV, MODEL, jnp.array(d), theta0=jnp.asarray(th), table=table)
          for (d, _), th in zip(cases, np.linspace(-1.0, 2.0, len(cases)))]
    assert [r.why() for r in rs] == [cs[1] for cs in cases]
    assert [bool(r.reachable) for r in rs] == [cs[1] == "reachable" for cs in cases]
    # the speed flags agree with the speeds the strikes need
    speed = np.array([float(r.speed) for r in rs])
    assert speed[4] < float(DEV.speed_min) and speed[5] > float(DEV.speed_max)
    assert np.all((speed[[0, 1, 6, 7]] >= float(DEV.speed_min)) & (speed[[0, 1, 6, 7]] <= float(DEV.speed_max)))
    assert not bool(rs[2].in_cone) and bool(rs[0].in_cone)


def test_incidence_limit_narrows_the_cone(table):
    """A device that cannot hit at more than 15 deg (the rod tapper, section 5.2.5): a tap
    inside the friction cone whose strike needs a steeper incidence is flagged."""
    dev = DEV.replace(max_incidence=math.radians(15.0))
    c = float(tj.max_rotation_ratio(BODY, SURF, MODEL, table=table))
    steep = tj.one_tap_reachable(BODY, SURF, dev, MODEL, jnp.array([0.01, 0.0, 0.5 * c * 0.01]), table=table)
    mild = tj.one_tap_reachable(BODY, SURF, dev, MODEL, jnp.array([0.01, 0.0, 0.1 * c * 0.01]), table=table)
    assert steep.why() == "incidence_limit" and abs(float(steep.nominal.incidence)) > math.radians(15.0)
    assert bool(steep.in_cone)  # (inside the friction cone: only the device's limit excludes it)
    assert mild.why() == "reachable" and abs(float(mild.nominal.incidence)) <= math.radians(15.0)


@pytest.mark.slow
def test_planner_respects_the_incidence_limit(table, execute):
    """With a 15 deg limit every planned strike stays within it, the goals are reached
    (executed with tapjax.tap), and the thesis's 10 mm / 10 deg task is flagged
    unreachable in two taps (the narrowed cone)."""
    dev = DEV.replace(max_incidence=math.radians(15.0))
    plan = jax.jit(jax.vmap(tj.planner("exact-two-tap", device=dev, table=table)))  # (batched: vmap)
    pose = jnp.zeros((6, 3))
    goal = jnp.array([[0.01, 0.0, math.radians(3.0)], [0.0, 0.012, -math.radians(2.0)], [0.005, 0.005, 0.0],
                      [0.02, 0.0, math.radians(4.0)], [0.01, 0.0, 0.2], [0.0, 0.01, GOAL_ROT]])
    for _ in range(2):
        t = plan(pose, goal)
        go = ~np.asarray(t.done) & (np.asarray(t.status) == 0)
        assert np.all(np.abs(np.asarray(t.incidence)[go]) <= math.radians(15.0) * (1 + 1e-9))
        pose = execute(pose, t)
    t = plan(pose, goal)
    assert np.all(np.asarray(t.done[:4]))
    np.testing.assert_allclose(np.asarray(pose[:4]), np.asarray(goal[:4]), atol=1e-7)
    assert np.all(np.asarray(t.status[4:]) == tj.RESULTS.unreachable)


@pytest.mark.slow
def test_one_tap_reachability_jit_vmap_and_forward(table):
    """The jitted, vmapped flags equal the eager ones (an invalid displacement is flagged);
    the forward taps of the reachable ones reach their displacement."""
    cases = _reach_cases(table) + [((np.nan, 0.0, 0.0), "invalid_input")]
    f = jax.jit(jax.vmap(lambda d: tj.one_tap_reachable(BODY, SURF, DEV, MODEL, d, table=table, forward=True)))
    r = f(jnp.array([cs[0] for cs in cases]))
    assert [tj.REACH_REASONS[int(k)] for k in r.reason] == [cs[1] for cs in cases]
    for k in (0, 1, 6, 7):
        np.testing.assert_allclose(np.asarray(r.nominal.final_pose[k]), cases[k][0], atol=1e-9)


def test_reachable_cone_edge_is_the_impact_cone_edge(table):
    """max_rotation_ratio maps the impact cone's edge: a slide just inside the ratio is
    in the impact cone (in_impact_cone on solve_slide's twist), just outside it is not."""
    c = tj.max_rotation_ratio(BODY, SURF, MODEL, table=table)
    targets = jnp.array([[0.02, 0.0, 0.999 * float(c) * 0.02], [0.02, 0.0, 1.001 * float(c) * 0.02]])
    tw = [tj.solve_slide(BODY, SURF, t, jnp.asarray(0.0), table=table, tol=1e-10).twist0 for t in targets]
    inside = [bool(tj.in_impact_cone(BODY, t, MODEL.mu_r)) for t in tw]
    assert inside == [True, False]
    # the cone's edge ratio in closed form for a circle (Eq. 3.7)
    k = BODY.mass * BODY.radius / BODY.inertia * 0.5 / math.sqrt(1.25)
    edge = np.asarray(tw[0][2] / jnp.linalg.norm(tw[0][:2]))
    assert edge <= k and edge >= 0.99 * k


def test_reachability_input_errors():
    with pytest.raises(ValueError, match="displacement"):
        tj.one_tap_reachable(BODY, SURF, DEV, MODEL, [0.01, 0.0])
    with pytest.raises(ValueError, match="displacement"):
        tj.one_tap_reachable(BODY, SURF, DEV, MODEL, [0.01, np.inf, 0.0])
    with pytest.raises(ValueError, match="axisymmetric"):
        tj.one_tap_reachable(tj.rectangle(0.05, 0.05, 0.2), SURF, DEV, MODEL, [0.01, 0.0, 0.0])
    with pytest.raises(TypeError, match="device"):
        tj.one_tap_reachable(BODY, SURF, DEV.striker, MODEL, [0.01, 0.0, 0.0])


# ------------------------------------------------------------------------- planner


def test_planner_kinds_and_options():
    with pytest.raises(ValueError, match="exact-two-tap"):
        tj.planner("nonsense")
    with pytest.raises(ValueError, match="tolerance"):
        tj.planner("exact-two-tap", tolerance=(1e-3, -1.0))
    with pytest.raises(ValueError, match="table=False"):
        tj.planner("exact-two-tap", body=tj.ring(0.048, 0.2455))


@pytest.fixture(scope="module")
def closed_loop(plan_many, execute):
    """The thesis's task (10 mm with 10 deg: more rotation than one tap gives), a tap
    within one tap's reach, one too short for the device and one too long, from random
    poses in random directions; then a goal already within tolerance and one beyond two
    maximal taps.  Each planned tap is executed with tapjax.tap, then replanned (three
    plans, one compiled batch)."""
    rng = np.random.default_rng(3)
    n = 6
    pose = np.column_stack([rng.uniform(-0.1, 0.1, n), rng.uniform(-0.1, 0.1, n), rng.uniform(-3, 3, n)])
    ang = rng.uniform(-np.pi, np.pi, n)
    dist = np.array([0.01, 0.012, 0.0013, 0.05, 5e-4, 0.5])
    rot = np.array([GOAL_ROT, -0.05, 0.0, 0.02, 0.01, 0.0])
    goal = pose + np.column_stack([dist * np.cos(ang), dist * np.sin(ang), rot])
    pose, goal = jnp.asarray(pose), jnp.asarray(goal)
    plans, poses = [], [pose]
    for k in range(3):
        t = plan_many(pose, goal)
        plans.append(t)
        if k < 2:
            pose = execute(pose, t)  # (no tap where done or unreachable)
            poses.append(pose)
    return goal, plans, poses


def test_exact_two_tap_plans_reach_the_goal(closed_loop):
    """Every reachable goal is reached to the solver's tolerance (executed with
    tapjax.tap) in at most two taps, the taps within the device's speed range."""
    goal, plans, poses = closed_loop
    for t in plans:
        assert np.all(np.asarray(t.status[:5]) == tj.RESULTS.converged)
        s = np.asarray(t.speed[:4])[~np.asarray(t.done[:4])]
        assert np.all((s >= float(DEV.speed_min) * (1 - 1e-8)) & (s <= float(DEV.speed_max) * (1 + 1e-8)))
    assert np.all(np.asarray(plans[2].done[:5]))
    err = np.array(goal - poses[2])[:4]
    err[:, 2] = (err[:, 2] + np.pi) % (2 * np.pi) - np.pi
    assert np.max(np.abs(err[:, :2])) <= 1e-7 and np.max(np.abs(err[:, 2])) <= 1e-6
    # one tap where one suffices (case 1), two where the rotation or the range needs them
    taps = [[not bool(t.done[k]) for t in plans[:2]] for k in range(4)]
    assert [sum(t) for t in taps] == [2, 1, 2, 2]


def test_plan_done_and_unreachable(closed_loop):
    """A goal within tolerance is done (no tap); one beyond two maximal taps is flagged."""
    t = closed_loop[1][0]
    assert bool(t.done[4]) and int(t.status[4]) == tj.RESULTS.converged and float(t.speed[4]) == 0.0
    assert not bool(t.done[5]) and int(t.status[5]) == tj.RESULTS.unreachable and np.isnan(float(t.speed[5]))
    assert np.all(np.isnan(np.asarray(t.contact[5])))


def test_exact_two_tap_tolerance_is_traced(plan):
    """A tolerance given to the call replaces the planner's without recompiling (the
    planner is a pytree, its tolerance a leaf)."""
    from tapjax.planning import planners

    goal = jnp.array([0.0005, 0.0, math.radians(0.5)])
    t = plan(jnp.zeros(3), goal)
    compiled = planners._plan_exact._cache_size()
    t2 = plan(jnp.zeros(3), goal, jnp.array([1e-4, math.radians(0.1)]))
    t3 = plan(jnp.zeros(3), goal, jnp.array([1e-3, math.radians(0.4)]))
    assert bool(t.done) and not bool(t2.done) and not bool(t3.done)  # 0.5 deg > 0.4 deg
    assert planners._plan_exact._cache_size() == compiled
    with pytest.raises(ValueError, match="tolerance"):
        plan(jnp.zeros(3), goal, jnp.array([1e-3]))


# ------------------------------------------------------------------------- closed loop


def test_simulate_positioning_input_errors(plan):
    args = (BODY, SURF, DEV, jnp.zeros(3), jnp.array([0.01, 0.0, 0.1]), jax.random.PRNGKey(0))
    with pytest.raises(ValueError, match="max_taps"):
        tj.simulate_positioning(plan, *args, contact_model=MODEL, max_taps=0)
    with pytest.raises(TypeError, match="noise"):
        tj.simulate_positioning(plan, *args, contact_model=MODEL, noise={"mu": 0.1})
    with pytest.raises(TypeError, match="plan"):
        tj.simulate_positioning("exact-two-tap", *args, contact_model=MODEL)
    with pytest.raises(ValueError, match="start"):
        tj.simulate_positioning(plan, BODY, SURF, DEV, jnp.zeros(2), args[4], args[5], contact_model=MODEL)
    with pytest.raises(ValueError, match="mu"):
        tj.PositioningNoise(mu=-0.1)
    keys = jax.random.split(jax.random.PRNGKey(0), 4)
    batch = lambda st, g, k, **kw: tj.simulate_positioning_batch(plan, BODY, SURF, DEV, st, g, k,  # noqa: E731
                                                                 contact_model=MODEL, **kw)
    with pytest.raises(ValueError, match="starts"):
        batch(jnp.zeros(3), args[4], keys)
    with pytest.raises(ValueError, match="goals"):
        batch(jnp.zeros((4, 3)), jnp.zeros((3, 3)), keys)
    with pytest.raises(ValueError, match="keys"):
        batch(jnp.zeros((4, 3)), args[4], keys[:3])
    with pytest.raises(ValueError, match="lanes"):
        batch(jnp.zeros((4, 3)), args[4], keys, lanes=0)
    with pytest.raises(ValueError, match="starts"):
        batch(jnp.full((4, 3), jnp.nan), args[4], keys)


@pytest.mark.slow
def test_simulate_positioning_closed_loop(plan):
    """Without errors the closed loop makes the planned taps and ends on the goal; with
    errors in the world and the striker it replans, and its success flag is the final
    pose's distance to the goal (checked here independently); a run is a pure function of
    its key."""
    noisy_dev = DEV.replace(placement_sd=3e-4, angle_sd=math.radians(1.0), speed_sd=0.02, resolution=(1e-4, 1e-3))
    noise = tj.PositioningNoise(mu=0.05, torque_scale=0.1, e=0.02)

    def run(dev, nz):
        return jax.jit(jax.vmap(lambda st, g, k: tj.simulate_positioning(plan, BODY, SURF, dev, st, g, k,
                                                                         contact_model=MODEL, noise=nz, max_taps=6)))

    n = 6
    rng = np.random.default_rng(5)
    start = jnp.asarray(np.column_stack([rng.uniform(-0.1, 0.1, (n, 2)), rng.uniform(-3, 3, n)]))
    ang = rng.uniform(-np.pi, np.pi, n)
    goal = start + jnp.asarray(np.column_stack([0.01 * np.cos(ang), 0.01 * np.sin(ang), np.full(n, GOAL_ROT)]))
    keys = jax.random.split(jax.random.PRNGKey(0), n)
    exact = run(DEV, None)(start, goal, keys)
    assert np.all(np.asarray(exact.success)) and np.all(np.asarray(exact.taps) == 2)
    assert np.max(np.abs(np.asarray(exact.error))) <= 1e-7
    noisy_sim = run(noisy_dev, noise)
    noisy = noisy_sim(start, goal, keys)
    err = np.asarray(noisy.error)
    within = (np.hypot(err[:, 0], err[:, 1]) <= 1e-3) & (np.abs(err[:, 2]) <= math.radians(1.0))
    assert np.array_equal(np.asarray(noisy.success), within)
    assert np.array_equal(np.asarray(noisy.status) == tj.RESULTS.converged, within)
    taps = np.asarray(noisy.taps)
    assert np.all((taps >= 1) & (taps <= 6))
    np.testing.assert_array_equal(np.asarray(noisy.poses)[np.arange(n), taps], np.asarray(noisy.final_pose))
    assert np.isfinite(np.asarray(noisy.speeds)[0, :taps[0]]).all()
    again = noisy_sim(start, goal, keys)
    np.testing.assert_array_equal(np.asarray(again.final_pose), np.asarray(noisy.final_pose))


@pytest.mark.slow
def test_subgoal_away_from_the_goal(table, execute):
    """With away=True the first tap may go away from the goal: for the thesis's task both
    the overshoot and the backward subgoal need |A| / c of translation (the cone's
    geometry), and the backward one is nearer the start; its two taps reach the goal."""
    d = jnp.array([0.01, 0.0, GOAL_ROT])
    sub = jax.jit(lambda d, away: tj.two_tap_subgoal(BODY, SURF, DEV, MODEL, d, table=table, away=away),
                  static_argnums=1)
    fwd, back = sub(d, False), sub(d, True)
    c = float(tj.max_rotation_ratio(BODY, SURF, MODEL, table=table)) * (1 - 1e-3)
    assert float(fwd.line[0]) > 0.01 and float(back.line[0]) < 0.0
    np.testing.assert_allclose([float(fwd.total), float(back.total)], GOAL_ROT / c, rtol=1e-3)
    assert float(fwd.ratio) <= c * (1 + 1e-12) and float(back.ratio) <= c * (1 + 1e-12)
    np.testing.assert_allclose(np.asarray(back.first + back.second), d, atol=1e-15)
    pose = jnp.zeros(3)
    for step in (back.first, back.second):
        r = tj.one_tap_reachable(BODY, SURF, DEV, MODEL, step, theta0=pose[2], table=table, forward=True)
        assert r.why() == "reachable"
        pose = tj.tap(BODY, SURF, DEV.striker, MODEL, pose=pose, contact=r.nominal.contact, normal=r.nominal.normal,
                      speed=r.nominal.speed, incidence=r.nominal.incidence, rtol=1e-12).final_pose
    np.testing.assert_allclose(np.asarray(pose), d, atol=1e-8)
