"""A small multiple-shooting Newton solver that emits the documented telemetry events.

It exists to exercise the sinks without the real engine (the telemetry tests, trying the
viewers): ``n/2`` uncoupled Duffing oscillators ``u'' = -w**2 u - c u**3 + f`` on a range
``x in [0, L]``, with ``u(0)`` and ``u(L)`` prescribed, solved by multiple shooting over
``m`` segments (RK4 with ``steps`` fixed steps per segment, forward-difference
sensitivities, damped Newton).  Every residual evaluation is one ``iterate`` event
carrying the node states and the dense trajectory.

Run ``python tests/telemetry/demo_solver.py --mcap x.mcap --rrd x.rrd`` to write both
files (the tests start it so, as a separate process, to kill it mid-solve).
"""
from __future__ import annotations

import argparse
import enum
import os
import sys
import time

import numpy as np

from logging_tools import as_sink

__all__ = ["solve_demo", "DemoStatus", "MESSAGES"]


class DemoStatus(enum.IntEnum):
    """Status of a demo solve (the ``status`` of the final record)."""

    RAISED = -1  #: an exception (or a signal) ended the solve; the files are still finished
    CONVERGED = 0
    MAX_ITER = 1
    SINGULAR = 2


MESSAGES = {
    DemoStatus.CONVERGED: "The residual norm fell below tol.",
    DemoStatus.MAX_ITER: "The maximum number of residual evaluations was reached; raise max_iter or "
                         "improve the guess.",
    DemoStatus.SINGULAR: "The Newton matrix is singular or the residual is not finite; check the guess.",
}


def _rhs(y, w, c, f):
    """dy/ds for y of shape (n, ...): pairs (u, v) with u' = v, v' = -w^2 u - c u^3 + f."""
    u, v = y[0::2], y[1::2]
    dy = np.empty_like(y)
    dy[0::2] = v
    dy[1::2] = -(w**2) * u - c * u**3 + f
    return dy


def _shoot(y0, h, steps, args, dense=False):
    """RK4 over one segment from each column of ``y0`` (n, m); returns end (n, m) [and path]."""
    y = y0.copy()
    path = [y.copy()] if dense else None
    for _ in range(steps):
        k1 = _rhs(y, *args)
        k2 = _rhs(y + 0.5 * h * k1, *args)
        k3 = _rhs(y + 0.5 * h * k2, *args)
        k4 = _rhs(y + h * k3, *args)
        y = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        if dense:
            path.append(y.copy())
    return (y, np.stack(path, axis=-1)) if dense else y  # path: (n, m, steps+1)


def solve_demo(sinks=None, *, n=6, m=20, steps=25, L=200e3, tol=1e-10, max_iter=30,
               state_names=None, delay_s=0.0, raise_at=None, guess_scale=1.0):
    """Solve the demo TPBVP, emitting telemetry to ``sinks``; return a result dict.

    Parameters
    ----------
    sinks : Sink, list of Sink or None
    n : int
        Number of states (even).
    m : int
        Number of shooting segments; the dense trajectory has ``m*steps + 1`` points.
    steps : int
        RK4 steps per segment.
    L : float
        Range in metres (``x_name = "range_m"``).
    tol, max_iter : float, int
        Stop when the residual 2-norm is below ``tol``; give up after ``max_iter``
        residual evaluations (``DemoStatus.MAX_ITER``, 1).
    state_names : list of str, optional
        Defaults to ``y0 ... y{n-1}``.
    delay_s : float
        Sleep this long after each iterate (for tests that kill the process).
    raise_at : int, optional
        Raise ``RuntimeError`` at this iteration (tests of the exception path).
    guess_scale : float
        Scale of the initial guess (larger is harder).

    Returns
    -------
    dict
        ``status`` (int, a :class:`DemoStatus`), ``success``, ``message``, ``niter``,
        ``nodes``, ``trajectory`` (the final record handed to ``sink.finish``).
    """
    if n % 2:
        raise ValueError("n must be even")
    sink = as_sink(sinks)
    names = list(state_names or [f"y{i}" for i in range(n)])
    pairs = n // 2
    w = np.linspace(1.0, 2.0, pairs)[:, None]
    c = np.full((pairs, 1), 0.5)
    f = np.linspace(0.5, -0.5, pairs)[:, None]
    a = np.linspace(0.2, 0.6, pairs)
    b = np.linspace(-0.4, 0.3, pairs)
    args = (w, c, f)
    h = 1.0 / (m * steps)
    s_nodes = np.arange(m) / m
    x_nodes = s_nodes * L
    x_dense = np.linspace(0.0, L, m * steps + 1)

    Y = np.zeros((n, m))
    Y[0::2] = guess_scale * (a[:, None] + (b - a)[:, None] * s_nodes)
    Y[1::2] = guess_scale * (b - a)[:, None]

    def residual(Y, dense=False):
        out = _shoot(Y, h, steps, args, dense=dense)
        end, path = out if dense else (out, None)
        cont = (end[:, :-1] - Y[:, 1:]).ravel(order="F")
        bc = np.concatenate([Y[0::2, 0] - a, end[0::2, -1] - b])
        return np.concatenate([cont, bc]), end, path

    def jacobian(Y, end, eps=1e-7):
        N = n * m
        J = np.zeros((N, N))
        sens = np.empty((n, n, m))  # d end[:, j] / d Y[k, j]
        for k in range(n):
            Yp = Y.copy()
            Yp[k] += eps
            sens[:, k, :] = (_shoot(Yp, h, steps, args) - end) / eps
        for j in range(m - 1):
            J[j * n:(j + 1) * n, j * n:(j + 1) * n] = sens[:, :, j]
            J[j * n:(j + 1) * n, (j + 1) * n:(j + 2) * n] = -np.eye(n)
        r0 = (m - 1) * n
        J[r0:r0 + pairs, 0:n] = np.eye(n)[0::2]
        J[r0 + pairs:, (m - 1) * n:] = sens[0::2, :, m - 1]
        return J

    sink.start({
        "solver": "tests.demo_solver",
        "problem": {"name": "duffing_demo", "n": n, "m": m, "k": 0, "L_m": L},
        "options": {"tol": tol, "max_iter": max_iter, "steps": steps, "guess_scale": guess_scale},
        "model": None, "state_names": names, "x_name": "range_m",
    })
    t0 = time.perf_counter()
    it, step, status = 0, None, DemoStatus.MAX_ITER
    path = None
    try:
        R, end, path = residual(Y, dense=True)
        while True:
            norm = float(np.linalg.norm(R))
            ncont = (m - 1) * n
            dense_y = np.concatenate([path[:, :, :-1].reshape(n, m * steps), end[:, -1:]], axis=1)
            sink.iterate({
                "iteration": it, "residual_norm": norm,
                "residual_norms": {"continuity": float(np.linalg.norm(R[:ncont])),
                                   "boundary": float(np.linalg.norm(R[ncont:]))},
                "step_norm": step, "wall_time_s": time.perf_counter() - t0,
                "nodes": {"x": x_nodes, "y": Y.copy()},
                "trajectory": {"x": x_dense, "y": dense_y},
            })
            if raise_at is not None and it >= raise_at:
                raise RuntimeError(f"demo failure requested at iteration {it}")
            if delay_s:
                time.sleep(delay_s)
            if not np.isfinite(norm):
                status = DemoStatus.SINGULAR
                break
            if norm < tol:
                status = DemoStatus.CONVERGED
                break
            if it + 1 >= max_iter:
                status = DemoStatus.MAX_ITER
                break
            try:
                dY = np.linalg.solve(jacobian(Y, end), -R).reshape((n, m), order="F")
            except np.linalg.LinAlgError:
                status = DemoStatus.SINGULAR
                break
            lam = 1.0
            while True:  # backtracking: every trial evaluation is an iterate
                Y_try = Y + lam * dY
                R_try, end_try, path_try = residual(Y_try, dense=True)
                it += 1
                if np.linalg.norm(R_try) < (1 - 0.25 * lam) * norm or lam < 1e-3 or it + 1 >= max_iter:
                    break
                sink.iterate({"iteration": it, "residual_norm": float(np.linalg.norm(R_try)),
                              "residual_norms": {}, "step_norm": float(lam * np.linalg.norm(dY)),
                              "wall_time_s": time.perf_counter() - t0, "line_search": True})
                lam *= 0.5
            Y, R, end, path = Y_try, R_try, end_try, path_try
            step = float(lam * np.linalg.norm(dY))
    except BaseException as exc:
        sink.log("error", f"{type(exc).__name__}: {exc}")
        sink.finish({"status": int(DemoStatus.RAISED), "success": False, "message": f"{type(exc).__name__}: {exc}",
                     "niter": it + 1})
        raise
    sink.log("info" if status == DemoStatus.CONVERGED else "warning", MESSAGES[status])
    final = {
        "status": int(status), "success": status == DemoStatus.CONVERGED, "message": MESSAGES[status], "niter": it + 1,
        "residual_norm": norm,
        "nodes": {"x": x_nodes, "y": Y.copy()},
        "trajectory": {"x": x_dense, "y": dense_y, "energy": 0.5 * (dense_y[1::2] ** 2).sum(0)},
    }
    sink.finish(final)
    return final


def main(argv=None) -> int:
    """``python tests/telemetry/demo_solver.py [--mcap F] [--rrd F] [--delay S] ...``"""
    from logging_tools import add_log_arguments, open_sinks

    p = argparse.ArgumentParser(prog="demo_solver.py", description=__doc__.splitlines()[0])
    add_log_arguments(p)
    p.add_argument("--n", type=int, default=6)
    p.add_argument("--m", type=int, default=20)
    p.add_argument("--tol", type=float, default=1e-10, help="0 never converges (status 1)")
    p.add_argument("--max-iter", type=int, default=30)
    p.add_argument("--delay", type=float, default=0.0, help="seconds to sleep after each iterate")
    p.add_argument("--solves", type=int, default=1, help="number of solves logged to the same files")
    p.add_argument("--ready-file", help="write the iteration number to this file after each iterate "
                                        "from --ready-after on, once the file sinks have it (for tests)")
    p.add_argument("--ready-after", type=int, default=1)
    args = p.parse_args(argv)

    class _Ready:  # after the file sinks in the tee: the iterate is already flushed
        def start(self, info): pass
        def log(self, level, text): pass
        def finish(self, final): pass
        def iterate(self, record):
            if args.ready_file and record["iteration"] >= args.ready_after:
                with open(args.ready_file + ".tmp", "w") as f:
                    f.write(str(record["iteration"]))
                os.replace(args.ready_file + ".tmp", args.ready_file)

    try:
        with open_sinks(mcap=args.mcap, rrd=args.rrd, name="demo", extra_sinks=[_Ready()]) as sink:
            for _ in range(args.solves):
                res = solve_demo(sink, n=args.n, m=args.m, tol=args.tol, max_iter=args.max_iter,
                                 delay_s=args.delay)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    print(f"status {res['status']}: {res['message']} ({res['niter']} evaluations)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
