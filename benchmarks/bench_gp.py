"""Speed and accuracy of hrlkit's GP and acquisition maximiser, as ratios measured in one run.

    python benchmarks/bench_gp.py

1. One EI proposal of active policy search in 15-D with N = 85 points (goal < 0.5 s).
2. Adding one point to a GP at N = 1342 in 4-D (the V_Nav size) vs refitting from
   scratch (goal >= 20x faster).
3. Our posterior vs scikit-learn's GaussianProcessRegressor with the same fixed
   kernel (optimizer=None) on the same data: max abs difference (goal <= 1e-8) and
   the time ratio. Skipped when scikit-learn is not installed.
"""

from __future__ import annotations

import os
import platform
import time

import numpy as np
from _timing import median_time

from hrlkit import testfunctions
from hrlkit.bayesopt import ActivePolicySearch, BOSettings
from hrlkit.gp import GaussianProcess


def bench_proposal(hyper: str, repeat: int = 5) -> float:
    levy = testfunctions.get("levy", 15)
    rng = np.random.default_rng(0)
    opt = ActivePolicySearch(levy.bounds, settings=BOSettings(max_evals=200, hyperparameters=hyper), seed=0)
    for _ in range(85):
        x = levy.bounds[:, 0] + rng.random(15) * np.ptp(levy.bounds, axis=1)
        opt.tell(x, -levy(x))
    opt._design = []
    return median_time(opt._propose, repeat)


def bench_append(n: int = 1342, d: int = 4, appends: int = 20):
    rng = np.random.default_rng(1)
    X, y = rng.random((n, d)), rng.standard_normal(n)
    refit = median_time(lambda: GaussianProcess("matern52", 0.3, noise=1e-6).fit(X, y), 5)
    gp = GaussianProcess("matern52", 0.3, noise=1e-6).fit(X[: n - appends], y[: n - appends], capacity=2 * n)
    t0 = time.perf_counter()
    for i in range(n - appends, n):
        gp.add(X[i], y[i])
    add = (time.perf_counter() - t0) / appends
    ref = GaussianProcess("matern52", 0.3, noise=1e-6).fit(X, y)
    Xq = rng.random((200, d))
    err = max(float(np.max(np.abs(a - b))) for a, b in zip(gp.predict(Xq), ref.predict(Xq)))
    return add, refit, err


def bench_sklearn(n: int = 1342, d: int = 4, m: int = 500):
    try:
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, Matern
    except ImportError:
        return None
    rng = np.random.default_rng(2)
    X, Xq = rng.random((n, d)), rng.random((m, d))
    y = np.sin(4 * X).sum(1) + 3.0
    ls, noise = np.array([0.3, 0.4, 0.5, 0.6]), 1e-6
    rows = []
    for ours, sk_kernel in (("matern52", Matern(ls, "fixed", nu=2.5)), ("se", RBF(ls, "fixed"))):
        kernel = ConstantKernel(1.0, "fixed") * sk_kernel

        def sk(kernel=kernel):
            gpr = GaussianProcessRegressor(kernel, alpha=noise, optimizer=None, normalize_y=True).fit(X, y)
            mu, sd = gpr.predict(Xq, return_std=True)
            return mu, sd**2

        def us(ours=ours):
            return GaussianProcess(ours, ls, "constant", noise=noise).fit(X, y).predict(Xq)

        (mu_s, var_s), (mu_o, var_o) = sk(), us()
        rows.append(
            (
                ours,
                float(np.max(np.abs(mu_s - mu_o))),
                float(np.max(np.abs(var_s - var_o))),
                median_time(sk, 3),
                median_time(us, 3),
            )
        )
    return rows


def main() -> None:
    print(
        f"# bench_gp  {time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}  "
        f"{platform.processor() or platform.machine()}  cpus={os.cpu_count()}  numpy={np.__version__}"
    )
    for hyper in ("map", "anneal"):
        t = bench_proposal(hyper)
        print(
            f"EI proposal, 15-D, N=85, hyperparameters={hyper}: {t:.3f} s  "
            f"(goal < 0.5 s: {'met' if t < 0.5 else 'MISSED'})"
        )
    add, refit, err = bench_append()
    ratio = refit / add
    print(
        f"GP at N=1342, 4-D: add one point {add * 1e3:.2f} ms, refit {refit * 1e3:.1f} ms -> {ratio:.0f}x faster "
        f"(goal >= 20x: {'met' if ratio >= 20 else 'MISSED'}); append vs refit max |diff| {err:.1e}"
    )
    rows = bench_sklearn()
    if rows is None:
        print("scikit-learn not installed: comparison skipped (pip install hrlkit[bench])")
        return
    for kernel, dmu, dvar, t_sk, t_us in rows:
        ok = max(dmu, dvar) <= 1e-8
        print(
            f"vs sklearn GaussianProcessRegressor, {kernel}, N=1342, 500 queries: max|d mean| {dmu:.1e}, "
            f"max|d var| {dvar:.1e} (goal <= 1e-8: {'met' if ok else 'MISSED'}); "
            f"time sklearn {t_sk * 1e3:.0f} ms / ours {t_us * 1e3:.0f} ms = {t_sk / t_us:.2f}x"
        )


if __name__ == "__main__":
    main()
