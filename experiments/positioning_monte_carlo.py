"""Closed-loop positioning of the aluminium disk, Monte Carlo -- thesis sections 7.1-7.2
(exact two-tap, conservative two-tap, multi-tap plans), section 7.3.1 (the striker's
position rounded to 10 mm / 5 deg and 15 mm / 10 deg) and the expected-distance planner
(beyond the thesis), in a perturbed world (:func:`tapjax.simulate_positioning_batch`: the
closed loop of :func:`tapjax.simulate_positioning`, runs refilled into 128 lanes).  The
full run also tries a harder task (10 mm with 25 deg) with every planner, and positions
the wooden square of Ch. 6 in the same simulator (:func:`tapjax.staircase_planner`;
the thesis never did).

Set-up (thesis sections 5.2.5, 6.4, 7.1.1; :func:`tapjax.thesis_setup`): aluminium disk
48 mm, 245.5 g on formica, mu 0.17, torque scale 3.64; the rod tapper 113.8 g, e 0.86,
ball tip 5.5 mm; device range 1.7-35 mm of central translation.  Task: 10 mm with 10 deg
(about three times the rotation one 10 mm tap can give with the thesis's fitted impact;
here about 1.4 times, with the rigid-body impact of tapjax), tolerance 1 mm and 1 deg;
start poses and directions random (by the disk's symmetry they do not matter).

The world, per tap (standard deviations; sources):

* striker speed 2.5 % -- Table 6.9: the measured v0 of the aluminium-disk runs A-D vary
  by 1.1 %, 3.3 %, 4.2 %, 1.4 % (run sd / mean);
* mu 3 %, torque scale 10 % -- Table 6.8: the differences between the measured
  displacements and those simulated from the measured v0 vary by 1-3 % in translation
  and 3-14 % in rotation (what the slide adds to the impact's spread);
* e 0.02 (Table 6.14's spread of e at one speed is of this order);
* striker placement 0.5 mm and angle 0.5 deg (the Adept's placement relative to a body
  the camera located to 0.5-1 mm, section 7.1.1: the placement error *relative to the
  body* is the camera's; the thesis prints no number for the angle);
* world "vision": the camera as well, 0.25 mm per axis and 0.25 deg (section 7.1.1's
  0.5-1 mm accuracy read as a 2-4 sigma bound); success is then judged on the simulated
  pose (the thesis's runs were judged by the camera: both are printed).

The planners' error models: conservative two-tap ``e_theta = 0.25`` (Eq. 7.2; twice
the rotation spread of Table 6.8), multi-tap ``e_x = 0.1 deg/mm`` (Eq. 7.3; about twice
Table 6.8's rotation spread per translation), expected-distance: the world's spreads
(device errors and ``parameter_sd``) propagated through jacfwd of the tap, each tap
minimising the expected taps to go of its value table (``lookahead="value"``; its first
version, the two-tap lookahead, is printed beside it in the full run).  The full run also
prints the floor of each task (the fewest exact taps that can make it: 10 deg in 10 mm
lies outside one tap's cone), the best probability of finishing within 1-5 taps under the
expected-distance planner's linearised model over its candidate taps and over a finer set
(:meth:`~tapjax.planning.error_planners.ErrorPlanner.finish_within`) beside each row's
sampled fractions, and
whether the expected-distance planner needs fewer taps (median, p90, mean) than every
thesis planner that reaches the goal.  It also runs the thesis task with the rod's usable
incidence imposed (section 5.2.5: 15-20 deg; rows ``| incidence 15 deg`` and ``| incidence
20 deg``), every planner made for that device: with tapjax's rigid-body impact the
unlimited rod's cone (0.71 deg/mm) makes the task a two-tap one for every good planner,
while 15 deg leaves 0.15 deg/mm and a task of at least three taps, nearer the thesis's
five.  Rows ``expected-distance (96 candidates)`` are the same planner with four times its
default 24 candidate tap lengths per direction.  ``--only LABELS``
(row labels separated by ``;``) runs some rows only.

Figures (``run(..., quick)`` writes them; ``--plot DIR`` of the command line too): one
run per planner in the style of Figs. 7.4-7.15 (Cartesian view, the goal to the right of
the start, and the configuration-space view: position along the start-goal line and
rotation; intended taps dotted with a grey dot, actual taps black with the tap number),
the multi-tap cone sequence (Fig. 7.11) and the conservative error segments (Fig. 7.6),
and the histogram of taps.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

NAME = "positioning-monte-carlo"
THESIS = "Sec. 7.1-7.2 (Figs. 7.3-7.14), Sec. 7.3.1 (Fig. 7.15): positioning experiments, simulated"

TASK = (0.010, math.radians(10.0))
HARD_ROTATION = math.radians(25.0)  # a harder task (full run only): 10 mm with 25 deg
TWO_TAP = "expected-distance (two-tap lookahead)"  # the first version (rows of the full run)
INCIDENCE = (15.0, 20.0)  # deg (full run): rows with the rod's usable incidence of section 5.2.5 imposed
FINE = 96  # candidate tap lengths per direction of the rows "expected-distance (96 candidates)" (full run)
FINE_LABEL = f"expected-distance ({FINE} candidates)"
AIM = 0.7  # rows "aim": the planner's tolerance is this fraction of the task's (success still judged at 1 mm / 1 deg)
TOL = (1e-3, math.radians(1.0))
MAX_TAPS = 12
SQUARE_RUNS = 100  # the square's rows (full run): each tap solves the square's slide
LANES = 128  # simulate_positioning_batch: runs in flight at once (refilled lanes)
WORLD = dict(placement_sd=0.5e-3, angle_sd=math.radians(0.5), speed_sd=0.025)
NOISE = dict(mu=0.03, torque_scale=0.10, e=0.02)
VISION = dict(vision_position=0.25e-3, vision_angle=math.radians(0.25))
THESIS_SAYS = {
    "exact-two-tap": "consistently 5 or fewer taps; replanning common (Fig. 7.5: taps 2, 3, 5)",
    "conservative-two-tap": "not as good as exact: most runs about 5 taps, worst 11 (Fig. 7.8)",
    "multi-tap": "most consistent: all but one run 5 taps, no replanning",
    "expected-distance": "(not in the thesis)",
    "expected-distance (two-tap lookahead)": "(not in the thesis; the first version)",
    "round 10 mm / 5 deg": "goal always reached; typically 5-6 taps",
    "round 15 mm / 10 deg": "goal always reached; typically 5-6 taps (Fig. 7.15)",
}


def _stats(runs, max_taps):
    ok = np.asarray(runs.success)
    taps = np.asarray(runs.taps)
    reached = taps[ok]
    rep = np.asarray(runs.replans)
    pct = lambda q: float(np.percentile(reached, q)) if reached.size else float("nan")  # noqa: E731
    return dict(n=int(ok.size), success=float(ok.mean()), within10=float(np.mean(ok & (taps <= 10))),
                median=pct(50), mean=float(reached.mean()) if reached.size else float("nan"), p90=pct(90),
                worst=int(reached.max()) if reached.size else -1,
                replans_mean=float(rep.mean()), no_replan=float(np.mean(rep == 0)),
                seen_done=float(np.mean(np.asarray(runs.observed_done))),
                status=np.bincount(np.asarray(runs.status), minlength=8).tolist())


def run(out: Path, quick: bool = False, progress=None, only=None) -> dict:
    import jax
    import jax.numpy as jnp

    import tapjax as tj
    from tapjax.experiments._common import write_csv

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    n = 24 if quick else 1000
    s = tj.thesis_setup()
    body, surf, model = s.body, s.surface, s.contact_model
    t0 = time.perf_counter()
    table = tj.axisymmetric_table(body, surf)
    jax.block_until_ready(table.values)
    t_table = time.perf_counter() - t0
    world_dev = s.device.replace(**WORLD)
    noise = tj.PositioningNoise(**NOISE)
    noise_vision = tj.PositioningNoise(**NOISE, **VISION)
    psd = (NOISE["mu"] * float(surf.mu), NOISE["torque_scale"] * float(surf.torque_scale), NOISE["e"])

    rng = np.random.default_rng(0)
    start = np.column_stack([rng.uniform(-0.1, 0.1, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    ang = rng.uniform(-np.pi, np.pi, n)
    goal = start + np.column_stack([TASK[0] * np.cos(ang), TASK[0] * np.sin(ang), np.full(n, TASK[1])])
    start, goal = jnp.asarray(start), jnp.asarray(goal)

    lines = [f"{NAME} ({THESIS}); {n} runs per row, at most {MAX_TAPS} taps; task 10 mm with 10 deg, tolerance "
             "1 mm / 1 deg", "world: striker placement 0.5 mm, angle 0.5 deg, speed 2.5 %; mu 3 %, torque scale "
             "10 %, e 0.02 (sd per tap: Tables 6.8-6.9); 'vision' adds the camera 0.25 mm / 0.25 deg",
             f"table build {t_table:.1f} s"]
    kinds = ("multi-tap",) if quick else tj.PLANNER_KINDS  # quick: one compiled closed loop (the tests)
    if only is not None:
        kinds = tuple(k for k in kinds if any(k in label or label.startswith("round") and k == "exact-two-tap"
                                              for label in only))
    planners, timing = {}, {}
    for kind in kinds:
        t0 = time.perf_counter()
        opts = dict(table=table)
        if kind == "expected-distance":
            planners[kind] = tj.planner(kind, device=world_dev, parameter_sd=psd, **opts)
        else:
            planners[kind] = tj.planner(kind, **opts)
        timing[kind] = {"make": time.perf_counter() - t0}
    if "expected-distance" in planners and not quick:
        # the first version of the uncertainty-aware planner (two-tap lookahead), same cone
        planners[TWO_TAP] = planners["expected-distance"].replace(lookahead="two-tap")
        timing[TWO_TAP] = {"make": 0.0}
        kinds = kinds + (TWO_TAP,)
    if "expected-distance" in planners and not quick and (only is None or any(FINE_LABEL in x for x in only)):
        # the same planner with a finer candidate set (24 lengths per direction by default)
        t0 = time.perf_counter()
        planners[FINE_LABEL] = tj.planner("expected-distance", device=world_dev, parameter_sd=psd, candidates=FINE,
                                          table=table)
        timing[FINE_LABEL] = {"make": time.perf_counter() - t0}
        kinds = kinds + (FINE_LABEL,)
    # the thesis's rod with its usable incidence imposed (section 5.2.5: 15-20 deg): the same
    # planners for that device (the same compiled closed loop per kind)
    limited = {}
    for inc in ([] if quick else INCIDENCE):
        tag = _incidence_tag(inc)
        if only is not None and not any(label.endswith(tag) for label in only):
            continue
        dev_i = s.device.replace(max_incidence=math.radians(inc))
        limited[tag] = world_dev.replace(max_incidence=math.radians(inc))
        for kind in tj.PLANNER_KINDS:
            if kind not in kinds:
                continue
            opts = dict(table=table)
            planners[kind + tag] = (tj.planner(kind, device=limited[tag], parameter_sd=psd, **opts)
                                    if kind == "expected-distance" else tj.planner(kind, device=dev_i, **opts))

    @jax.jit
    def sim(plan, dev, nz, st, g, k):  # every planner is a pytree: one program per kind
        return tj.simulate_positioning_batch(plan, body, surf, dev, st, g, k, contact_model=model, noise=nz,
                                             max_taps=MAX_TAPS, tolerance=TOL, lanes=LANES)

    rows, results, csv_rows = [], {}, []
    keys = jax.random.split(jax.random.PRNGKey(1), n)
    ang_hard = np.column_stack([TASK[0] * np.cos(ang), TASK[0] * np.sin(ang), np.full(n, HARD_ROTATION)])
    goal_hard = start + jnp.asarray(ang_hard)
    configs = [(k, k, world_dev, noise) for k in ("multi-tap", "expected-distance", "exact-two-tap",
                                                  "conservative-two-tap") if k in kinds]
    configs += [] if quick else [("round 10 mm / 5 deg", "exact-two-tap", world_dev.replace(resolution=(0.010, math.radians(5.0))),
                 noise),
                ("round 15 mm / 10 deg", "exact-two-tap", world_dev.replace(resolution=(0.015, math.radians(10.0))),
                 noise)]
    configs += [(f"{k} + vision", k, world_dev, noise_vision) for k in ("exact-two-tap", "multi-tap",
                                                                         "expected-distance") if k in kinds]
    # the planner aiming at a box smaller than the task's (AIM of it), against the camera's
    # false "done" (the plan's tolerance is traced: the same compiled program)
    configs += [] if quick else [(f"{k} + vision, aim {AIM:g}", k, world_dev, noise_vision)
                                 for k in ("multi-tap", "expected-distance")]
    configs += [] if quick else [(f"{k} @ 25 deg", k, world_dev, noise) for k in tj.PLANNER_KINDS]
    configs += [] if quick else [(TWO_TAP, TWO_TAP, world_dev, noise),
                                 (f"{TWO_TAP} @ 25 deg", TWO_TAP, world_dev, noise),
                                 (FINE_LABEL, FINE_LABEL, world_dev, noise),
                                 (f"{FINE_LABEL} @ 25 deg", FINE_LABEL, world_dev, noise)]
    configs = [c + (c[1],) for c in configs]  # (label, kind, world device, noise, planner key)
    configs += [(k + tag, k, dev_t, noise, k + tag) for tag, dev_t in limited.items() for k in tj.PLANNER_KINDS]
    configs = [c for c in configs if c[4] in planners]
    if only is not None:
        configs = [c for c in configs if c[0] in only]
    sims = {}
    for label, kind, dev, nz, key in configs:
        g_cfg = goal_hard if " @ " in label else goal
        plan = planners[key]
        shape = jax.tree_util.tree_structure(plan)  # one compiled program per planner structure (static options)
        if shape not in sims:
            t0 = time.perf_counter()
            sims[shape] = sim.lower(plan, dev, nz, start, goal, keys).compile()
            timing[kind]["compile"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        if ", aim " in label:
            # the expected-distance value table is built for a tolerance: rebuilt for the aim
            plan = plan.with_tolerance(plan.tolerance * AIM)
        r = jax.block_until_ready(sims[shape](plan, dev, nz, start, g_cfg, keys))
        dt = time.perf_counter() - t0
        st = _stats(r, MAX_TAPS)
        st["seconds"] = dt
        results[label] = (r, st)
        base = label.split(" + ")[0]
        says = ("(10 mm with 25 deg: not in the thesis)" if " @ " in label else
                "(the rod's usable incidence, Sec. 5.2.5, imposed)" if " | " in label else
                THESIS_SAYS.get(base, THESIS_SAYS.get(label, "")))
        rows.append(f"  {label:36s} {100 * st['success']:6.1f} % {100 * st['within10']:6.1f} %  "
                    f"{st['median']:4.0f} {st['mean']:5.2f} {st['p90']:4.0f} {st['worst']:5d}   "
                    f"{st['replans_mean']:5.2f} "
                    f"{100 * st['no_replan']:5.0f} %  {100 * st['seen_done']:5.1f} %  {dt:6.1f} s   | "
                    f"{says}")
        csv_rows.append([label, kind, st["n"], st["success"], st["within10"], st["median"], st["mean"], st["p90"],
                         st["worst"],
                         st["replans_mean"], st["no_replan"], st["seen_done"], dt])
        np.savez(out / f"runs_{_slug(label)}.npz", **{f: np.asarray(getattr(r, f)) for f in
                                                    ("poses", "taps", "success", "replans", "status", "planned")})
        if progress is not None:
            progress(rows[-1] + f"   (compile {timing[kind].get('compile', 0.0):.1f} s)")
    lines.append("  planner / world                      success <=10 taps  med  mean  p90 worst  replans none   camera "
                 "done   warm    | thesis")
    lines += rows
    lines.append("  (the 'warm' seconds exclude compilation: each planner's closed loop is compiled once for the "
                 "batch, its time below)")
    for kind in kinds:
        tm = timing[kind]
        if "compile" not in tm:  # made, none of its rows run (--only)
            continue
        lines.append(f"  {kind}: planner made in {tm['make']:.1f} s, closed loop compiled in "
                     f"{tm.get('compile', float('nan')):.1f} s ({n} runs, {min(LANES, n)} lanes)")
    if "expected-distance" in planners:
        lines += _floor_lines(planners["expected-distance"].cone)
    for tag in limited:
        if "expected-distance" + tag in planners:
            lines += [f"{line} [rod incidence <= {tag.split()[-2]} deg]"
                      for line in _floor_lines(planners["expected-distance" + tag].cone, tasks=1)]
        ev = planners["expected-distance"]
        if getattr(ev, "value", None) is not None:
            for name, rot in (("thesis task", TASK[1]), ("harder task", HARD_ROTATION)):
                v = float(ev.value_of(jnp.zeros(3), jnp.array([TASK[0], 0.0, rot])))
                lines.append(f"expected-distance value table: {v:.2f} expected taps to go for the {name} "
                             f"({TASK[0] * 1e3:.0f} mm with {math.degrees(rot):.0f} deg)")
    worlds = [("", "thesis task 10 mm with 10 deg", TASK[1]), (" @ 25 deg", "harder task 10 mm with 25 deg",
                                                                  HARD_ROTATION)]
    worlds += [(tag, f"thesis task, rod incidence <= {tag.split()[-2]} deg", TASK[1]) for tag in limited]
    for suffix, name, rot in worlds:
        ev = planners.get("expected-distance" + suffix.replace(" @ 25 deg", ""))
        if ev is not None and getattr(ev, "value", None) is not None and any(_world_of(k) == suffix for k in results):
            lines += _bound_lines(ev, results, jnp, suffix, name, rot)
    for suffix, name, _ in worlds:
        thesis_rows = {k: results[f"{k}{suffix}"][1] for k in ("exact-two-tap", "conservative-two-tap", "multi-tap")
                       if f"{k}{suffix}" in results}
        for ours in ("expected-distance", FINE_LABEL):
            if f"{ours}{suffix}" in results and thesis_rows:
                lines.append(_fewer_line(name, ours, results[f"{ours}{suffix}"][1], thesis_rows))
    if not quick and only is None:
        lines += _square_rows(tj, jax, jnp, out, progress)
    files = [write_csv(out / "summary.csv", ["config", "planner", "runs", "success", "success_within_10", "median_taps",
                                             "mean_taps", "p90_taps", "worst_taps", "mean_replans", "no_replan",
                                             "camera_done",
                                             "seconds_warm"], csv_rows) or str(out / "summary.csv")]
    try:
        files += _figures(out, results, planners, start, goal, quick)
    except Exception as err:  # the table stands without the figures
        lines.append(f"figures failed: {type(err).__name__}: {err}")
    return {"name": NAME, "thesis": THESIS, "lines": lines, "files": files,
            "stats": {k: v[1] for k, v in results.items()}}


def _fewer_line(name, ours, ed, thesis_rows):
    """Whether the planner ``ours`` needs fewer taps than every thesis planner that reaches the goal."""
    reached = {k: v for k, v in thesis_rows.items() if v["success"] > 0}
    cmp = {q: all(ed[q] < v[q] for v in reached.values()) for q in ("median", "p90", "mean")}
    return (f"{name}: {ours} median / mean / p90 / worst {ed['median']:.0f} / "
            f"{ed['mean']:.2f} / {ed['p90']:.0f} / {ed['worst']}, success {100 * ed['success']:.1f} %; "
            + "; ".join(f"{k} {v['median']:.0f} / {v['mean']:.2f} / {v['p90']:.0f} / {v['worst']}, "
                        f"{100 * v['success']:.1f} %" for k, v in thesis_rows.items())
            + (f" -- fewer taps than every thesis planner that reaches the goal: median "
               f"{'yes' if cmp['median'] else 'no'}, p90 {'yes' if cmp['p90'] else 'no'}, mean "
               f"{'yes' if cmp['mean'] else 'no'}" if reached else
               " -- no thesis planner reaches the goal (nothing to compare the tap counts with)"))


def _incidence_tag(inc):
    return f" | incidence {inc:g} deg"


def _world_of(label):
    """The world suffix of a row label: '', ' @ 25 deg' or an incidence tag."""
    for tag in [" @ 25 deg"] + [_incidence_tag(inc) for inc in INCIDENCE]:
        if label.endswith(tag):
            return tag
    return ""


def _bound_lines(ev, results, jnp, suffix, name, rot, taps=5, finer=96):
    """The best probability of finishing within k taps under the expected-distance
    planner's model (:meth:`ErrorPlanner.finish_within`) over its candidate taps and over
    a finer set (``finer`` lengths per direction: how far it has converged; it can only
    be a lower estimate of what any tap could do), for one task and world, beside the
    fraction of each of its rows' runs that did."""
    goal = jnp.array([TASK[0], 0.0, rot])
    best = np.asarray(ev.finish_within(jnp.zeros(3), goal, taps=taps).best)
    more = np.asarray(ev.finish_within(jnp.zeros(3), goal, taps=taps, candidates=finer).best)
    lines = [f"model, {name}: under the expected-distance planner's linearised model the best probability of "
             f"finishing within 1..{taps} taps, tap by tap knowing the taps left, is "
             + " / ".join(f"{b:.3f}" for b in best) + f" over its candidate taps ({ev.candidates} lengths per "
             f"direction) and " + " / ".join(f"{b:.3f}" for b in more) + f" over {finer} (a finer set can only add)"]
    for label, (r, st) in results.items():
        if _world_of(label) == suffix and " + " not in label and not label.startswith("round"):
            taps_, ok = np.asarray(r.taps), np.asarray(r.success)
            frac = [float(np.mean(ok & (taps_ <= k))) for k in range(1, taps + 1)]
            lines.append(f"  {label:44s} sampled P(taps <= 1..{taps}) " + " / ".join(f"{f:.3f}" for f in frac))
    return lines


def _floor_lines(cone, tasks=2):
    """The fewest exact taps along the start-goal line for each task (no errors): k taps
    of lengths in the device's range with rotations within the cone (each at most ``c L``
    and the speed range's limit at that ratio), net translation ``D``; a brute-force
    search over tap lengths."""
    import jax.numpy as jnp

    lo, _ = (float(v) for v in cone.length_bounds())
    r = np.linspace(0.0, float(cone.c), 400)
    _, hi = (np.asarray(v) for v in cone.translation_range(jnp.asarray(r)))
    L = np.linspace(lo, np.nanmax(hi), 1200)
    # the largest rotation of one tap of length L: max r L over the ratios whose range reaches L
    rot = np.max(np.where(L[:, None] <= hi[None, :] * (1 + 1e-12), r[None, :] * L[:, None], -np.inf), axis=1)

    def best(k, D):
        """The largest rotation k taps can make with net translation D (signed lengths)."""
        s = np.concatenate([-L[::-1], L])
        rs = np.concatenate([rot[::-1], rot])
        if k == 1:
            return float(np.interp(D, L, rot, left=-np.inf, right=-np.inf))
        if k == 2:
            # s1 + s2 = D: s2 interpolated on the signed grid
            s2 = D - s
            ok = (np.abs(s2) >= lo) & (np.abs(s2) <= L[-1])
            return float(np.max(np.where(ok, rs + np.interp(np.abs(s2), L, rot), -np.inf)))
        s1, s2 = np.meshgrid(s[::4], s[::4], indexing="ij")
        r12 = np.add.outer(rs[::4], rs[::4])
        s3 = D - s1 - s2
        ok = (np.abs(s3) >= lo) & (np.abs(s3) <= L[-1])
        return float(np.max(np.where(ok, r12 + np.interp(np.abs(s3), L, rot), -np.inf)))

    lines = []
    best_one = float(np.max(rot))  # the largest rotation of one tap: k taps in any directions turn <= k times it
    for name, (D, A) in (("thesis task", TASK), ("harder task", (TASK[0], HARD_ROTATION)))[:tasks]:
        m = [best(k, D) for k in (1, 2, 3)]
        k_min = next((k for k, v in zip((1, 2, 3), m) if v >= A), None)
        spare = f" (and {k_min} only with {math.degrees(m[k_min - 1] - A):.1f} deg to spare)" if k_min else ""
        lines.append(f"floor, {name} ({D * 1e3:.0f} mm with {math.degrees(A):.0f} deg; cone "
                     f"{math.degrees(float(cone.c)) / 1e3:.2f} deg/mm): the most rotation of 1 / 2 / 3 exact taps with "
                     f"net {D * 1e3:.0f} mm is " + " / ".join(f"{math.degrees(v):.1f}" for v in m)
                     + f" deg, so no planner tapping along the start-goal line can make it in fewer than "
                     f"{k_min if k_min else '> 3'} taps{spare}; off the line, k taps turn at most "
                     + " / ".join(f"{k * math.degrees(best_one):.1f}" for k in (1, 2, 3))
                     + " deg (k times the largest rotation of one tap)")
    return lines


def _square_rows(tj, jax, jnp, out, progress, n=SQUARE_RUNS):
    """Beyond the thesis: the wooden square of Ch. 6 positioned in the same simulator (its
    exact mechanics in the world), planned by tapjax.staircase_planner (staircase taps of
    section 4.2.1 over 5 directions x 4 faces; each tap solved on the square itself)."""
    from tapjax.experiments._common import write_csv

    sq, surf = tj.rectangle(0.0762, 0.0762, 0.2051), tj.Surface(0.21, torque_scale=2.17)  # Table 6.1
    ball, model = tj.Striker.sphere(0.0293, 0.0127), tj.ContactModel(0.2, 0.76)  # wrecking ball, Table 6.14
    perfect = tj.Device(ball, 0.02, 10.0, tip_radius=0.0127)
    plan = tj.staircase_planner(sq, surf, perfect, model)
    rng = np.random.default_rng(2)
    start = np.column_stack([rng.uniform(-0.1, 0.1, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    ang = rng.uniform(-np.pi, np.pi, n)
    goal = start + np.column_stack([TASK[0] * np.cos(ang), TASK[0] * np.sin(ang), np.full(n, TASK[1])])
    keys = jax.random.split(jax.random.PRNGKey(4), n)
    sim = jax.jit(lambda d, nz: tj.simulate_positioning_batch(plan, sq, surf, d, jnp.asarray(start), jnp.asarray(goal),
                                                              keys, contact_model=model, noise=nz, max_taps=MAX_TAPS,
                                                              lanes=32))
    worlds = [("error-free device", perfect, tj.PositioningNoise()),
              ("device errors", perfect.replace(**WORLD), tj.PositioningNoise()),
              ("device + world", perfect.replace(**WORLD), tj.PositioningNoise(**NOISE))]
    lines = [f"the square (76.2 mm, 205.1 g, mu 0.21, torque scale 2.17; wrecking ball, e 0.76, mu_r 0.2; beyond "
             f"the thesis), {n} runs per row, same task and tolerance, staircase planner (speed limits not imposed):"]
    rows = []
    for label, dev, nz in worlds:
        t0 = time.perf_counter()
        r = jax.block_until_ready(sim(dev, nz))
        st = _stats(r, MAX_TAPS)
        lines.append(f"  square, {label:20s} success {100 * st['success']:5.1f} %  taps median {st['median']:.0f} "
                     f"mean {st['mean']:.2f} p90 {st['p90']:.0f} worst {st['worst']}  ({time.perf_counter() - t0:.1f} s"
                     f"{' with compilation' if not rows else ''})")
        rows.append([label, st["n"], st["success"], st["median"], st["mean"], st["p90"], st["worst"]])
        if progress is not None:
            progress(lines[-1])
    write_csv(out / "square.csv", ["world", "runs", "success", "median_taps", "mean_taps", "p90_taps", "worst_taps"],
              rows)
    return lines


def _slug(label):
    return (label.replace(" + ", "_").replace(" / ", "_").replace(" | ", "_").replace(",", "").replace("@", "at")
            .replace("(", "").replace(")", "").replace(" ", "_"))


def _frame(start, goal):
    """World -> the thesis's plot frame: start at the origin, the goal to the right."""
    d = np.asarray(goal[:2] - start[:2])
    phi = math.atan2(d[1], d[0])
    c, s_ = math.cos(-phi), math.sin(-phi)

    def to(p):
        p = np.atleast_2d(np.asarray(p, float))
        xy = (p[:, :2] - np.asarray(start[:2])) @ np.array([[c, s_], [-s_, c]])
        th = np.degrees(p[:, 2] - float(start[2]))
        return xy * 1e3, th
    return to


def _figures(out, results, planners, start, goal, quick):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    for label, (r, st) in results.items():
        if " + " in label or " @ " in label or not st["success"] > 0:
            continue
        # a typical run: the median number of taps among the successes
        taps = np.asarray(r.taps)
        ok = np.asarray(r.success)
        pick = int(np.flatnonzero(ok & (taps == int(st["median"])))[0]) if np.any(ok & (taps == int(st["median"]))) \
            else 0
        poses = np.asarray(r.poses[pick])
        m = int(taps[pick])
        to = _frame(start[pick], goal[pick])
        xy, th = to(poses[:m + 1])
        planned = np.asarray(r.planned[pick])[:m]
        gxy, gth = to(np.asarray(goal[pick])[None])
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.4, 6.4))
        for k in range(m):
            a1.plot(xy[k:k + 2, 0], xy[k:k + 2, 1], "k-")
            a2.plot(xy[k:k + 2, 0], th[k:k + 2], "k-")
            if np.all(np.isfinite(planned[k])):
                want = poses[k] + planned[k]
                wxy, wth = to(want[None])
                a1.plot([xy[k, 0], wxy[0, 0]], [xy[k, 1], wxy[0, 1]], "k:", lw=0.8)
                a1.plot(wxy[0, 0], wxy[0, 1], "o", color="0.6", ms=4)
                a2.plot([xy[k, 0], wxy[0, 0]], [th[k], wth[0]], "k:", lw=0.8)
                a2.plot(wxy[0, 0], wth[0], "o", color="0.6", ms=4)
            a1.annotate(str(k + 1), xy[k + 1], textcoords="offset points", xytext=(3, 3), fontsize=8)
            a2.annotate(str(k + 1), (xy[k + 1, 0], th[k + 1]), textcoords="offset points", xytext=(3, 3), fontsize=8)
        for a, yv in ((a1, xy[:, 1]), (a2, th)):
            a.plot(xy[1:, 0], yv[1:], "ko", ms=4)
            a.plot(xy[0, 0], yv[0], "ko", ms=6)
            a.annotate("S", (xy[0, 0], yv[0]), textcoords="offset points", xytext=(-10, 4))
        a1.add_patch(plt.Circle((gxy[0, 0], gxy[0, 1]), 1.0, fill=False, ls="--"))
        a2.add_patch(plt.Rectangle((gxy[0, 0] - 1.0, gth[0] - 1.0), 2.0, 2.0, fill=False, ls="--"))
        kind = label if label in planners else "exact-two-tap"
        if kind == "multi-tap":
            u, H = planners[kind].cones()
            u, H = np.asarray(u) * 1e3, np.degrees(np.asarray(H))
            for k in range(min(H.shape[0], 6) - 1, -1, -1):
                h = np.where(H[k] > -90, H[k], np.nan)
                a2.fill_between(gxy[0, 0] + u, gth[0] - h, gth[0] + h, color=str(0.95 - 0.08 * k), lw=0, zorder=0)
        a1.set(xlabel="x (mm)", ylabel="y (mm)", title=f"{label}: Cartesian view (run {pick}, {m} taps)")
        a2.set(xlabel="x (mm)", ylabel="th (deg)", title="configuration space (along the start-goal line)")
        fig.tight_layout()
        name = out / f"run_{_slug(label)}.png"
        fig.savefig(name, dpi=90)
        plt.close(fig)
        files.append(str(name))
    # Fig. 7.11: the cone sequence; Fig. 7.6: the conservative error segment
    if "multi-tap" not in planners:
        return files
    u, H = planners["multi-tap"].cones()
    u, H = np.asarray(u) * 1e3, np.degrees(np.asarray(H))
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for k in range(H.shape[0] - 1, -1, -1):
        h = np.where(H[k] > -90, H[k], np.nan)
        ax.fill_between(u, -h, h, color=str(0.95 - 0.06 * k), lw=0.3, edgecolor="k")
    ax.set(xlabel="x (mm, goal at 0)", ylabel="th (deg)", title="multi-tap: cones 0..k about the goal (Fig. 7.11)")
    fig.tight_layout()
    fig.savefig(out / "cones.png", dpi=90)
    plt.close(fig)
    files.append(str(out / "cones.png"))
    if "conservative-two-tap" in planners:
        files.append(_fig_7_6(out, planners["conservative-two-tap"], plt))
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    bins = np.arange(0, MAX_TAPS + 2) - 0.5
    for label, (r, st) in results.items():
        if " + " in label or " @ " in label or " | " in label:
            continue
        t = np.asarray(r.taps)[np.asarray(r.success)]
        ax.hist(t, bins=bins, histtype="step", label=label)
    ax.set(xlabel="taps to the goal", ylabel="runs", title="taps to 1 mm / 1 deg")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "taps_histogram.png", dpi=90)
    plt.close(fig)
    files.append(str(out / "taps_histogram.png"))
    return files


def _fig_7_6(out, plan, plt):
    """Fig. 7.6: the task's feasible subgoals (the cone at the start intersected with the
    goal's backprojection, configuration space along the start-goal line), the centres
    whose Eq. 7.2 error segment stays inside, and the planner's first tap with its
    segment."""
    import jax.numpy as jnp

    def conservative_interval(c, e, D, A, x1):
        """The first-tap rotations whose segment theta1 (1 +- e) lies in both cones
        (the closed form of tapjax/planning/error_planners.py, A >= 0)."""
        L1, L2 = np.abs(x1), np.abs(D - x1)
        return np.maximum(0.0, (A - c * L2) / (1.0 - e)), np.minimum(c * L1, A + c * L2) / (1.0 + e)

    D, A = TASK
    c, e = float(plan.cone.c), float(plan.rotation_error)
    x1 = np.linspace(-0.008, D + 0.008, 600)
    lo0, hi0 = (np.asarray(v) for v in conservative_interval(c, 0.0, D, A, x1))
    lo, hi = (np.asarray(v) for v in conservative_interval(c, e, D, A, x1))
    tap = plan(jnp.zeros(3), jnp.array([D, 0.0, A]))
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ok0, ok = lo0 <= hi0, lo <= hi
    ax.fill_between(1e3 * x1, np.degrees(np.where(ok0, lo0, np.nan)), np.degrees(np.where(ok0, hi0, np.nan)),
                    color="0.85", label="feasible subgoals (two exact taps)")
    ax.fill_between(1e3 * x1, np.degrees(np.where(ok, lo, np.nan)), np.degrees(np.where(ok, hi, np.nan)),
                    color="0.6", label=f"segment centres safe under Eq. 7.2 (e = {e:g})")
    xs = 1e3 * np.array([x1[0], 0.0, D, x1[-1]])
    ax.plot(xs, np.degrees(c * np.abs(xs) / 1e3), "k--", lw=0.8, label="cone at the start")
    ax.plot(xs, math.degrees(A) - np.degrees(c * np.abs(1e3 * D - xs) / 1e3), "k:", lw=0.8,
            label="backprojection of the goal")
    t = np.asarray(tap.target)
    if np.all(np.isfinite(t)):
        ax.plot([1e3 * t[0]] * 2, np.degrees([t[2] * (1 - e), t[2] * (1 + e)]), "r-", lw=3,
                label="first tap's error segment")
        ax.plot(1e3 * t[0], math.degrees(t[2]), "ro")
    ax.plot([0, 1e3 * D], [0, math.degrees(A)], "ks")
    ax.set(xlim=(1e3 * x1[0], 1e3 * x1[-1]), ylim=(-2, math.degrees(A) + 8), xlabel="x along start-goal (mm)",
           ylabel="th (deg)", title="conservative two-tap: subgoals and error segment (Fig. 7.6)")
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    name = out / "fig_7_6_conservative_segment.png"
    fig.savefig(name, dpi=90)
    plt.close(fig)
    return str(name)


if __name__ == "__main__":
    import argparse

    import jax

    jax.config.update("jax_enable_x64", True)
    p = argparse.ArgumentParser(description=f"tapjax experiment: {NAME}")
    p.add_argument("--quick", action="store_true", help="24 runs of the multi-tap planner (used by the tests)")
    p.add_argument("--out", "--plot", dest="out", default=f"results/{NAME}", help="output directory (figures, csv)")
    p.add_argument("--only", default=None,
                   help="row labels to run, separated by ';' (e.g. 'multi-tap;multi-tap @ 25 deg')")
    a = p.parse_args()
    only = None if a.only is None else [x.strip() for x in a.only.split(";")]
    for line in run(Path(a.out), a.quick, progress=lambda x: print(x, flush=True), only=only)["lines"]:
        print(line)
