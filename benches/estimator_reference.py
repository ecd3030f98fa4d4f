"""numpy reference of one free-energy estimator step (SPEC.md §1), side by side with the
Rust one measured by criterion (benches/estimator.rs).

The Rust bench writes `<target>/estimator_bench/data.json`: for each case (N training
points, visuo-tactile reading) the GP's training data and hyperparameters, the estimator
configuration, the cycle of sensations the steps run through, the state before one step
(with the cycle's first sensations) and the state after it.
This script

1. fits the same GP in numpy (K + (σ_n² + jitter)·I, Cholesky, α = K⁻¹(Y − mean)),
2. runs the same step from the recorded state and checks it against the recorded
   state after the step (rtol 1e-9): the two implementations compute the same thing,
3. times successive steps through the same cycle of 64 noisy sensations as the Rust
   bench (median of several runs) — subcommand `time`,
4. does 2 and 3 for a numba peer, if numba is installed: the same step in one `@njit`
   function over flat float64 arrays with explicit loops, a whole run of successive steps
   inside it (no Python between steps), its first step checked against the recorded Rust
   step (rtol 1e-9) and the run timed after a warm-up call that compiles it, and
5. reads criterion's medians for the Rust step and for the fixed-size floor kernel of
   benches/estimator.rs (`estimator_floor`, N = 46 only) and prints steps/s of all four
   and the ratios — subcommand `report`.

Run it through `benches/estimator_compare.sh`, which times numpy and numba before and after
the criterion run (the machine's load changes; the mean of the two brackets Rust's
measurement) and then reports.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

try:
    import numba
except ImportError:  # numba is optional: its columns then say so
    numba = None


class Gp:
    """The GP of SPEC.md §2 in numpy: SE kernel with per-dimension length scales."""

    def __init__(self, case: dict) -> None:
        self.x_train = np.asarray(case["x_train"], dtype=float)
        y = np.asarray(case["y_train"], dtype=float)
        self.inv_l2 = 1.0 / np.asarray(case["length_scales"], dtype=float) ** 2
        self.sf2 = float(case["signal_variance"])
        self.mean = y.mean(axis=0)  # Mean::Data: the training mean of each output
        diff = self.x_train[:, None, :] - self.x_train[None, :, :]
        k = self.sf2 * np.exp(-0.5 * (diff**2 @ self.inv_l2))
        k[np.diag_indices_from(k)] += case["noise_variance"] + case["jitter"]
        chol = np.linalg.cholesky(k)
        self.alpha = np.linalg.solve(chol.T, np.linalg.solve(chol, y - self.mean))

    def mean_and_jacobian(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """g(x) (O) and ∂g/∂x (O×D): −Λ⁻¹(x − X)ᵀ(k(x, X)ᵀ ∘ α) (the paper's appendix)."""
        diff = x - self.x_train
        k = self.sf2 * np.exp(-0.5 * ((diff * diff) @ self.inv_l2))
        value = self.mean + k @ self.alpha
        jacobian = -((diff * self.inv_l2).T @ (k[:, None] * self.alpha)).T
        return value, jacobian


class State:
    """The estimator state and what is derived from it, as in rhi_core::fe::State."""

    __slots__ = ("belief", "e_p", "e_v", "e_vt", "e_x", "free_energy", "g_t", "g_t_gradient", "g_v", "jac", "prior")

    @classmethod
    def from_record(cls, r: dict, n: int) -> State:
        s = cls()
        for name in ("belief", "prior", "e_x", "e_p", "e_v", "e_vt", "g_v", "g_t_gradient"):
            setattr(s, name, np.asarray(r[name], dtype=float))
        s.jac = np.asarray(r["g_v_jacobian"], dtype=float).reshape(2, n)
        s.g_t = float(r["g_t"])
        s.free_energy = float(r["free_energy"])
        return s

    def flat(self) -> np.ndarray:
        return np.concatenate(
            [self.belief, self.prior, self.e_x, self.e_p, self.e_v, self.e_vt, self.g_v, self.jac.ravel(),
             [self.g_t], self.g_t_gradient, [self.free_energy]]
        )


class Sensations:
    """One step's sensations as numpy arrays (every field present in the bench)."""

    __slots__ = ("delta", "o_v", "s_p", "s_t", "s_v")

    def __init__(self, r: dict) -> None:
        self.s_p = np.asarray(r["joints_rad"], dtype=float)
        self.s_v = np.asarray(r["own_hand"], dtype=float)
        self.s_t = float(r["touch"])
        self.o_v = np.asarray(r["seen_touch"], dtype=float)
        self.delta = float(r["synchrony_s"])


class Estimator:
    """One explicit Euler step of SPEC.md §1, every term on (modality both, own-arm vision)."""

    def __init__(self, case: dict) -> None:
        c = case["config"]
        self.gp = Gp(case)
        self.gated = case["reading"] == "gated_fusion"
        self.dt = c["dt_s"]
        self.sigma_x = np.asarray(c["sigma_x"], dtype=float)
        self.sigma_p = np.asarray(c["sigma_p"], dtype=float)
        self.sigma_v = np.asarray(c["sigma_v"], dtype=float)
        self.sigma_vt = np.asarray(c["sigma_vt"], dtype=float)
        self.lam, self.a1, self.b1, self.a2, self.b2 = c["lambda"], c["a1"], c["b1"], c["a2"], c["b2"]

    def touch(self, s: Sensations, g_v: np.ndarray, jac: np.ndarray) -> tuple[float, np.ndarray]:
        """g_t = s_t·a1·exp(−b1‖g_v − o_v‖²)·a2·exp(−b2 δ²) and g_t' = g_t(−2 b1)(g_v − o_v)ᵀ g_v'."""
        d = g_v - s.o_v
        g_t = s.s_t * self.a1 * np.exp(-self.b1 * (d @ d)) * self.a2 * np.exp(-self.b2 * s.delta**2)
        return g_t, (-2.0 * self.b1 * g_t) * (d @ jac)

    def step(self, cur: State, s: Sensations) -> State:
        dt = self.dt
        g_t, g_t_gradient = self.touch(s, cur.g_v, cur.jac)
        rate = -cur.e_x + cur.e_p + cur.jac.T @ cur.e_v
        if self.gated:
            rate += cur.jac.T @ cur.e_vt
            drive_vt = g_t * (s.o_v - cur.g_v)
        else:
            rate += g_t_gradient * cur.e_vt[0]
            drive_vt = s.s_t - g_t
        nxt = State()
        nxt.belief = cur.belief + dt * rate
        nxt.prior = cur.prior + dt * self.lam * cur.e_x  # μ̇_x = λ e_x (SPEC.md §1)
        nxt.e_x = cur.e_x + dt * (cur.belief - cur.prior - self.sigma_x * cur.e_x)
        nxt.e_p = cur.e_p + dt * (s.s_p - cur.belief - self.sigma_p * cur.e_p)
        nxt.e_v = cur.e_v + dt * (s.s_v - cur.g_v - self.sigma_v * cur.e_v)
        sigma_vt = self.sigma_vt if self.gated else self.sigma_vt[:1]
        nxt.e_vt = cur.e_vt + dt * (drive_vt - sigma_vt * cur.e_vt)
        nxt.g_v, nxt.jac = self.gp.mean_and_jacobian(nxt.belief)
        nxt.g_t, nxt.g_t_gradient = self.touch(s, nxt.g_v, nxt.jac)
        fe = ((nxt.belief - nxt.prior) ** 2 / (2 * self.sigma_x)).sum()
        fe += ((s.s_p - nxt.belief) ** 2 / (2 * self.sigma_p)).sum()
        fe += ((s.s_v - nxt.g_v) ** 2 / (2 * self.sigma_v)).sum()
        if self.gated:
            fe += nxt.g_t * ((s.o_v - nxt.g_v) ** 2 / (2 * self.sigma_vt)).sum()
        else:
            fe += (s.s_t - nxt.g_t) ** 2 / (2 * self.sigma_vt[0])
        nxt.free_energy = fe
        return nxt


def time_numpy(est: Estimator, start: State, cycle: list[Sensations], steps: int, repeats: int) -> float:
    """Median seconds per step over `repeats` runs of `steps` successive steps through the
    sensation cycle, as the Rust bench does."""
    per_step = []
    step = est.step
    for _ in range(repeats):
        state = start
        t0 = time.perf_counter()
        for k in range(steps):
            state = step(state, cycle[k % len(cycle)])
        per_step.append((time.perf_counter() - t0) / steps)
    return statistics.median(per_step)


def numba_steps(steps, gated, start, out, s_p, s_v, s_t, o_v, delta, x_dims, alpha_sf2, mean, inv_l2,
                sigma_x, sigma_p, sigma_v, sigma_vt, dt, lam, a1, b1, a2, b2):
    """`steps` successive steps of `Estimator.step` from the flat state `start` through the
    sensation cycle (row k % len(s_t) of s_p, s_v, s_t, o_v, delta); the last state into
    `out`. Compiled by numba's `njit` (plain Python without it, and far slower).

    The flat state is belief, prior, e_x, e_p (D each), e_v, e_vt, g_v (O each; e_vt[1] is
    0 for the likelihood reading), g_v' (O×D row-major), g_t, g_t' (D), −F. The GP is
    x_dims (D×N, the training inputs by dimension), alpha_sf2 (O×N, α·σ_f²), its constant
    mean (O) and 1/l² (D). Scratch arrays are allocated once, before the loop."""
    n_dim, n_train = x_dims.shape
    n_out = alpha_sf2.shape[0]
    i_p, i_ex, i_ep = n_dim, 2 * n_dim, 3 * n_dim
    i_ev = 4 * n_dim
    i_evt = i_ev + n_out
    i_gv = i_evt + n_out
    i_jac = i_gv + n_out
    i_gt = i_jac + n_out * n_dim
    i_gg = i_gt + 1
    i_fe = i_gg + n_dim
    cur = start.copy()
    nxt = np.empty_like(start)
    gradient = np.empty(n_dim)
    diff = np.empty((n_dim, n_train))
    kernel = np.empty(n_train)
    jac_sum = np.empty(n_dim)
    n_cycle = s_t.shape[0]
    for step in range(steps):
        c = step % n_cycle
        # g_t and g_t' at the current belief.
        scale = s_t[c] * a1 * a2 * math.exp(-b2 * delta[c] * delta[c])
        dist2 = 0.0
        for o in range(n_out):
            d = cur[i_gv + o] - o_v[c, o]
            dist2 += d * d
        g_t = scale * math.exp(-b1 * dist2)
        for j in range(n_dim):
            acc = 0.0
            for o in range(n_out):
                acc += (cur[i_gv + o] - o_v[c, o]) * cur[i_jac + o * n_dim + j]
            gradient[j] = -2.0 * b1 * g_t * acc
        # The Euler step.
        for j in range(n_dim):
            rate = -cur[i_ex + j] + cur[i_ep + j]
            for o in range(n_out):
                rate += cur[i_jac + o * n_dim + j] * cur[i_ev + o]
            if gated:
                for o in range(n_out):
                    rate += cur[i_jac + o * n_dim + j] * cur[i_evt + o]
            else:
                rate += gradient[j] * cur[i_evt]
            nxt[j] = cur[j] + dt * rate
            nxt[i_p + j] = cur[i_p + j] + dt * lam * cur[i_ex + j]
            nxt[i_ex + j] = cur[i_ex + j] + dt * (cur[j] - cur[i_p + j] - sigma_x[j] * cur[i_ex + j])
            nxt[i_ep + j] = cur[i_ep + j] + dt * (s_p[c, j] - cur[j] - sigma_p[j] * cur[i_ep + j])
        for o in range(n_out):
            nxt[i_ev + o] = cur[i_ev + o] + dt * (s_v[c, o] - cur[i_gv + o] - sigma_v[o] * cur[i_ev + o])
            if gated:
                drive = g_t * (o_v[c, o] - cur[i_gv + o])
                nxt[i_evt + o] = cur[i_evt + o] + dt * (drive - sigma_vt[o] * cur[i_evt + o])
            elif o == 0:
                nxt[i_evt] = cur[i_evt] + dt * (s_t[c] - g_t - sigma_vt[0] * cur[i_evt])
            else:
                nxt[i_evt + o] = 0.0
        # The GP's mean and Jacobian at the new belief: k_i = σ_f² exp(−½ Σ_j (x_j − X_ij)²/l_j²),
        # g = m + Σ_i k_i α_i, ∂g_o/∂x_j = −Σ_i k_i α_io (x_j − X_ij)/l_j².
        for i in range(n_train):
            s2 = 0.0
            for j in range(n_dim):
                r = nxt[j] - x_dims[j, i]
                diff[j, i] = r
                s2 += r * r * inv_l2[j]
            kernel[i] = math.exp(-0.5 * s2)
        for o in range(n_out):
            value = 0.0
            for j in range(n_dim):
                jac_sum[j] = 0.0
            for i in range(n_train):
                w = kernel[i] * alpha_sf2[o, i]
                value += w
                for j in range(n_dim):
                    jac_sum[j] += w * diff[j, i]
            nxt[i_gv + o] = mean[o] + value
            for j in range(n_dim):
                nxt[i_jac + o * n_dim + j] = jac_sum[j] * -inv_l2[j]
        # g_t, g_t' and −F at the new belief.
        dist2 = 0.0
        for o in range(n_out):
            d = nxt[i_gv + o] - o_v[c, o]
            dist2 += d * d
        g_t = scale * math.exp(-b1 * dist2)
        nxt[i_gt] = g_t
        for j in range(n_dim):
            acc = 0.0
            for o in range(n_out):
                acc += (nxt[i_gv + o] - o_v[c, o]) * nxt[i_jac + o * n_dim + j]
            nxt[i_gg + j] = -2.0 * b1 * g_t * acc
        fe = 0.0
        for j in range(n_dim):
            fe += (nxt[j] - nxt[i_p + j]) ** 2 / (2.0 * sigma_x[j])
            fe += (s_p[c, j] - nxt[j]) ** 2 / (2.0 * sigma_p[j])
        for o in range(n_out):
            fe += (s_v[c, o] - nxt[i_gv + o]) ** 2 / (2.0 * sigma_v[o])
        if gated:
            seen = 0.0
            for o in range(n_out):
                seen += (o_v[c, o] - nxt[i_gv + o]) ** 2 / (2.0 * sigma_vt[o])
            fe += g_t * seen
        else:
            fe += (s_t[c] - g_t) ** 2 / (2.0 * sigma_vt[0])
        nxt[i_fe] = fe
        cur, nxt = nxt, cur
    out[:] = cur


NUMBA_STEPS = numba.njit(numba_steps) if numba is not None else None


class NumbaCase:
    """What `numba_steps` needs for one case: flat float64 arrays and scalars, the GP
    fitted in numpy as `Gp` does (fitting is not part of the step)."""

    def __init__(self, case: dict, cycle: list[Sensations]) -> None:
        est = Estimator(case)
        gp = est.gp
        self.gated = est.gated
        self.n_vt = 2 if est.gated else 1
        self.arrays = (
            np.array([s.s_p for s in cycle]), np.array([s.s_v for s in cycle]),
            np.array([s.s_t for s in cycle]), np.array([s.o_v for s in cycle]), np.array([s.delta for s in cycle]),
            np.ascontiguousarray(gp.x_train.T), np.ascontiguousarray((gp.alpha * gp.sf2).T), gp.mean.copy(),
            gp.inv_l2.copy(), est.sigma_x, est.sigma_p, est.sigma_v, est.sigma_vt,
        )
        self.scalars = (float(est.dt), float(est.lam), float(est.a1), float(est.b1), float(est.a2), float(est.b2))

    def flat(self, s: State) -> np.ndarray:
        """`State.flat` with e_vt padded to 2 values, the layout of `numba_steps`."""
        v = s.flat()
        return v if self.gated else np.insert(v, 4 * len(s.belief) + 2 + 1, 0.0)

    def unflat(self, v: np.ndarray, n_joints: int) -> np.ndarray:
        """The layout of `State.flat` back from that of `numba_steps` (e_v has 2 values)."""
        return v if self.gated else np.delete(v, 4 * n_joints + 2 + 1)

    def run(self, steps: int, start: np.ndarray, out: np.ndarray) -> None:
        NUMBA_STEPS(steps, self.gated, start, out, *self.arrays, *self.scalars)


def time_numba(nc: NumbaCase, start: np.ndarray, steps: int, repeats: int) -> float:
    """Median seconds per step over `repeats` calls of one compiled run of `steps` steps."""
    out = np.empty_like(start)
    nc.run(min(steps, 1000), start, out)  # warm-up (compiled by the check already)
    per_step = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        nc.run(steps, start, out)
        per_step.append((time.perf_counter() - t0) / steps)
    return statistics.median(per_step)


def rust_seconds(criterion_dir: Path, reading: str, n: int, group: str = "estimator_step") -> float | None:
    """criterion's median of `<group>/<reading>/<n>`, s (None if it was not run)."""
    path = criterion_dir / group / reading / str(n) / "new" / "estimates.json"
    if not path.exists():
        return None
    return json.loads(path.read_text())["median"]["point_estimate"] * 1e-9


def rel_err(got: np.ndarray, expected: np.ndarray) -> float:
    return float(np.max(np.abs(got - expected) / np.maximum(np.abs(expected), 1e-12)))


def check_and_time(args: argparse.Namespace) -> int:
    """Checks numpy's and numba's steps against Rust's and writes their seconds per step to
    --out (numba's as null without numba)."""
    data_path = args.target / "estimator_bench" / "data.json"
    cases = json.loads(data_path.read_text())
    timings = []
    failed = False
    for case in cases:
        n_joints = len(case["before"]["belief"])
        est = Estimator(case)
        before = State.from_record(case["before"], n_joints)
        expected = State.from_record(case["after"], n_joints).flat()
        cycle = [Sensations(r) for r in case["cycle"]]
        err = rel_err(est.step(before, cycle[0]).flat(), expected)
        if not err < 1e-9:
            failed = True
            print(f"{case['reading']} N={case['n']}: numpy and Rust steps differ, rel {err:.1e}", file=sys.stderr)
        seconds = time_numpy(est, before, cycle, args.steps, args.repeats)
        timing = {"reading": case["reading"], "n": case["n"], "max_rel_err": err, "seconds": seconds,
                  "numba_max_rel_err": None, "numba_seconds": None}
        if NUMBA_STEPS is not None:
            nc = NumbaCase(case, cycle)
            start = nc.flat(before)
            out = np.empty_like(start)
            nc.run(1, start, out)  # the first call compiles
            numba_err = rel_err(nc.unflat(out, n_joints), expected)
            if not numba_err < 1e-9:
                failed = True
                print(f"{case['reading']} N={case['n']}: numba and Rust steps differ, rel {numba_err:.1e}",
                      file=sys.stderr)
            # As many steps at N as numba_steps at N = 46 take (the step's cost grows with N).
            steps = max(1000, args.numba_steps * 46 // case["n"])
            timing["numba_max_rel_err"] = numba_err
            timing["numba_seconds"] = time_numba(nc, start, steps, args.repeats)
        timings.append(timing)
    args.out.write_text(json.dumps(timings))
    return 1 if failed else 0


def report(args: argparse.Namespace) -> int:
    """Prints steps/s of Rust (criterion's median), the floor kernel (criterion's median, N = 46
    only), numba and numpy (means of the timing files), and the ratios."""
    runs = [json.loads(path.read_text()) for path in args.numpy]
    floor_path = args.target / "estimator_bench" / "floor.json"
    floor_err = {}
    if floor_path.exists():
        floor_err = {(f["reading"], f["n"]): f["max_rel_err"] for f in json.loads(floor_path.read_text())}
    numba_version = f"numba {numba.__version__}" if numba is not None else "numba not installed"
    print(f"numpy {np.__version__}, {numba_version}, python {sys.version.split()[0]}; "
          f"numpy and numba timed {len(runs)}x around the Rust bench")
    print("max rel err: against the recorded Rust step. rust/floor: Rust's time over the floor's "
          "(target <= 1.2); rust/numba, rust/numpy: how many times faster Rust is (numba: >= 1.5)")
    print(f"{'reading':>13} {'N':>4} {'max rel err':>12} {'numba err':>10} {'floor err':>10}"
          f" {'rust steps/s':>13} {'floor steps/s':>13} {'numba steps/s':>21} {'numpy steps/s':>13}"
          f" {'rust/floor':>10} {'rust/numba':>10} {'rust/numpy':>10}")

    def rate(seconds: float | None, width: int = 13) -> str:
        return f"{1 / seconds:{width}.0f}" if seconds else f"{'-':>{width}}"

    def ratio(num: float | None, den: float | None, digits: int) -> str:
        return f"{num / den:9.{digits}f}x" if num and den else f"{'-':>10}"

    def err_col(value: float | None) -> str:
        return f"{value:10.1e}" if value is not None else f"{'-':>10}"

    for i, case in enumerate(runs[0]):
        key = (case["reading"], case["n"])
        numpy_s = statistics.mean(run[i]["seconds"] for run in runs)
        numba_runs = [run[i]["numba_seconds"] for run in runs if run[i].get("numba_seconds")]
        numba_s = statistics.mean(numba_runs) if numba_runs else None
        rust_s = rust_seconds(args.target / "criterion", case["reading"], case["n"])
        floor_s = rust_seconds(args.target / "criterion", case["reading"], case["n"], "estimator_floor")
        err = max(run[i]["max_rel_err"] for run in runs)
        numba_errs = [run[i]["numba_max_rel_err"] for run in runs if run[i].get("numba_max_rel_err") is not None]
        rust_col = rate(rust_s) if rust_s else f"{'(not run)':>13}"
        numba_col = rate(numba_s, 21) if numba_s else f"{'(numba not installed)' if numba is None else '-':>21}"
        print(f"{case['reading']:>13} {case['n']:>4} {err:12.1e} {err_col(max(numba_errs, default=None))}"
              f" {err_col(floor_err.get(key))} {rust_col} {rate(floor_s)} {numba_col} {rate(numpy_s)}"
              f" {ratio(rust_s, floor_s, 2)} {ratio(numba_s, rust_s, 2)} {ratio(numpy_s, rust_s, 0)}")
        spread = "/".join(f"{1 / run[i]['seconds']:.0f}" for run in runs)
        numba_spread = "/".join(f"{1 / s:.0f}" for s in numba_runs) or "-"
        print(f"{'':>19}numpy runs: {spread} steps/s; numba runs: {numba_spread} steps/s")
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--target", type=Path, default=Path("target"), help="cargo target directory")
    sub = parser.add_subparsers(dest="command", required=True)
    timing = sub.add_parser("time", help="check numpy and numba against the recorded Rust step, time them")
    timing.add_argument("--out", type=Path, required=True, help="JSON file for the timings")
    timing.add_argument("--steps", type=int, default=10000, help="numpy steps per timing run")
    timing.add_argument("--numba-steps", type=int, default=200000,
                        help="numba steps per timing run at N = 46 (scaled by 46/N for larger N)")
    timing.add_argument("--repeats", type=int, default=5, help="timing runs of each (median)")
    rep = sub.add_parser("report", help="print steps/s of all and the ratios")
    rep.add_argument("numpy", type=Path, nargs="+", help="JSON files written by `time`")
    args = parser.parse_args()
    return check_and_time(args) if args.command == "time" else report(args)


if __name__ == "__main__":
    sys.exit(main())
