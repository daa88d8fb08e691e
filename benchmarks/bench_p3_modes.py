"""P3 of the nonaxisymmetric-speed issue in both slide modes, with the device count and
lanes given: 10,000 random square and random-heptagon slides by ``slide_batch`` at rtol
1e-8, final-pose mode (``duration_rtol=inf``) and with durations, best of three after
compilation; errors against rtol 1e-12 slides of the first 300 twists (the same twists,
bodies and error measure as ``bench_inverse_and_batch.py --only P3``).

    JAX_NUM_CPU_DEVICES=2 python benchmarks/bench_p3_modes.py [lanes per device, default 128]
"""

import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)
import numpy as np  # noqa: E402

import tapjax as tj  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_inverse_and_batch import P3_RTOL, SURF, nonaxisymmetric_twists, random_polygon, weighted_err  # noqa: E402


def main(lanes):
    n = 10000
    print(f"device: cpu x {jax.local_device_count()}, float64, lanes {lanes} per device")
    for name, body in [("square", tj.rectangle(0.0762, 0.0762, 0.2051)), ("polygon", random_polygon())]:
        tw, th = nonaxisymmetric_twists(n)
        ref_res = tj.slide(body, SURF, tw[:300], th[:300], rtol=1e-12)
        ref, rdur = np.asarray(ref_res.displacement), np.asarray(ref_res.duration)
        for mode, dr in (("final-pose", float("inf")), ("with durations", None)):
            def f(t, h, dr=dr):
                return tj.slide_batch(body, SURF, t, h, rtol=P3_RTOL, lanes=lanes, duration_rtol=dr)
            r = jax.block_until_ready(f(tw, th))
            best = np.inf
            for _ in range(3):
                t0 = time.perf_counter()
                jax.block_until_ready(f(tw, th))
                best = min(best, time.perf_counter() - t0)
            e = weighted_err(np.asarray(r.displacement[:300]), ref, float(body.radius_of_gyration))
            ed = np.max(np.abs(np.asarray(r.duration[:300]) / rdur - 1))
            print(f"P3 {name} {mode}, {jax.local_device_count()} device(s): {n / best:,.0f} slides/s (target >= "
                  f"10,000/s), max rel. error {e[0]:.1e} (translation {e[1]:.1e}; target <= 1e-6), duration "
                  f"{ed:.1e}, {np.asarray(r.steps).mean():.1f} accepted steps, converged "
                  f"{100 * np.mean(np.asarray(r.converged)):.1f}%", flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 128)
