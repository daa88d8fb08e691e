"""tapjax's impact model against 1718 measured planar impacts (MIT MCube ellipse drops),
beside six published models (thesis Section 6.5.6 motivates the velocity-dependent
restitution variant).

Protocol (honest held-out comparison): the impacts are shuffled with a fixed seed and
split into K folds; each variant is fitted (optax Adam, jit) on K-1 folds and scored on
the held-out fold by the median relative impulse error |P - P_true| / |P_true|.  The
published models' columns (fitted by their authors on the whole dataset, so if anything
favoured) are scored on exactly the same held-out impacts.  Skipped with a message when
the data is absent.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

NAME = "impact-dataset"
THESIS = "Appendix A model on real impacts; Sec. 6.5.6 / Table 6.14 (e falls with impact speed)"

VARIANTS = [
    ("poisson", "constant"),
    ("poisson", "power"),
    ("newton", "constant"),
    ("newton", "power"),
    ("lcp", "constant"),
    ("lcp", "power"),
    ("tangential", "constant"),
    ("tangential", "power"),
]
QUICK_VARIANTS = [("tangential", "power")]  # one small case: the best variant, 2 folds


def run(out: Path, quick: bool = False, path=None) -> dict:
    import time

    import tapjax as tj

    from tapjax.experiments._common import write_csv

    try:
        data = tj.load_impact_dataset(path)
    except (FileNotFoundError, ImportError) as exc:
        return {"name": NAME, "thesis": THESIS, "lines": [f"skipped: {exc}"], "files": []}
    N = len(data.C0)
    folds = 2 if quick else 5
    steps = 600 if quick else 1500
    variants = QUICK_VARIANTS if quick else VARIANTS
    rng = np.random.default_rng(20171)
    order = rng.permutation(N)
    parts = np.array_split(order, folds)
    held = {}  # name -> list of per-fold medians
    pooled = {}  # name -> held-out errors of all folds
    fits = {}
    t0 = time.perf_counter()
    for k in range(folds):
        test = parts[k]
        train = np.concatenate([parts[j] for j in range(folds) if j != k])
        for name, P in data.published.items():
            err = tj.relative_impulse_error(P[test], data.P_true[test])
            held.setdefault(name, []).append(float(np.median(err)))
            pooled.setdefault(name, []).append(err)
        for variant, restitution in variants:
            label = f"tapjax {variant}/{restitution}"
            fit = tj.fit_impact_model(data, variant, restitution, indices=train, steps=steps)
            err = tj.relative_impulse_error(tj.predict_impulses(fit, data, test), data.P_true[test])
            held.setdefault(label, []).append(float(np.median(err)))
            pooled.setdefault(label, []).append(err)
            fits.setdefault(label, []).append(fit)
    elapsed = time.perf_counter() - t0
    rows = []
    for name, meds in held.items():
        allerr = np.concatenate(pooled[name])
        f = fits.get(name)
        params = {}
        conv = ""
        if f:
            params = {key: float(np.mean([x.params[key] for x in f])) for key in f[0].params}
            conv = f"{sum(x.converged for x in f)}/{len(f)}"
        rows.append([name, float(np.median(allerr)), float(np.mean(meds)), float(np.min(meds)), float(np.max(meds)),
                     params.get("mu_r", ""), params.get("e0", ""), params.get("k", ""), params.get("e_t", ""), conv])
    rows.sort(key=lambda r: r[1])
    write_csv(out / "impact_dataset_heldout.csv",
              ["model", "pooled_heldout_median", "mean_fold_median", "min_fold_median", "max_fold_median",
               "mu_r", "e0", "k", "e_t", "converged_folds"], rows)
    published = [r for r in rows if not r[0].startswith("tapjax")]
    ours = [r for r in rows if r[0].startswith("tapjax")]
    best_pub = min(published, key=lambda r: r[1]) if published else None
    lines = [f"{N} impacts ({len(data.excluded)} excluded as not approaching), {folds}-fold cross-validation "
             f"(seed 20171), {len(variants)} tapjax variants fitted {folds} times each in {elapsed:.1f} s"]
    lines.append("held-out median relative impulse error (pooled over folds; fold range):")
    for r in rows:
        extra = ""
        if r[0].startswith("tapjax"):
            extra = f"  [mu_r {r[5]:.4f}, e0 {r[6]:.4f}, k {r[7]:.3f}" + (f", e_t {r[8]:.3f}" if r[8] != "" else "") + \
                    f"; converged {r[9]}]"
        lines.append(f"  {r[0]:<28s} {r[1]:.4f}  ({r[3]:.4f}-{r[4]:.4f}){extra}")
    if best_pub is not None:
        full = {name: float(np.median(tj.relative_impulse_error(P, data.P_true))) for name, P in data.published.items()}
        lines.append("published columns on all impacts: " + ", ".join(f"{k} {v:.4f}" for k, v in sorted(full.items(), key=lambda t: t[1])))
        winner = ours[0]
        beaten = [r[0] for r in published if winner[1] < r[1]]
        lines.append(f"best tapjax variant: {winner[0]} at {winner[1]:.4f} vs best published {best_pub[0]} "
                     f"{best_pub[1]:.4f} ({100 * (1 - winner[1] / best_pub[1]):.1f}% lower); beats "
                     f"{len(beaten)}/{len(published)} published columns")
        routh = [r for r in ours if r[0].split()[1].split("/")[0] in ("poisson", "newton")]
        if routh:
            rb = routh[0]
            lines.append(f"best Routh-path variant (the thesis's model): {rb[0]} at {rb[1]:.4f}; beats "
                         f"{sum(rb[1] < r[1] for r in published)}/{len(published)} published columns")
        # energy check of the winning variant on all impacts (fitted on everything)
        v, r_ = winner[0].split()[1].split("/")
        fit = tj.fit_impact_model(data, v, r_, steps=steps)
        P = tj.predict_impulses(fit, data)
        dE = np.asarray(tj.impact_energy_change(data.B1, data.B2, data.B3, data.C0, data.S0, P[:, 0], P[:, 1]))
        lines.append(f"{winner[0]} fitted on all impacts: {fit.params}; kinetic energy increases in "
                     f"{int(np.sum(dE > 0))} of {N} impacts")
    return {"name": NAME, "thesis": THESIS, "lines": lines, "files": ["impact_dataset_heldout.csv"]}


if __name__ == "__main__":
    from tapjax.experiments._common import cli

    cli(run, NAME)
