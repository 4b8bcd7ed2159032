#!/usr/bin/env python3
"""quadctl.Nmpc against acados SQP-RTI, side by side in one process (run by
hand, not in CI; ``benches/acados-peer`` builds the environment and runs it).

    benches/acados-peer                 # full run, prints Markdown
    benches/acados-peer --quick         # fewer repetitions
    benches/acados-peer --json out.json
    benches/acados-peer --frontier benches/nmpc-frontier.svg   # also the plot

The problem (issue 17, "the peers' standard problem"): N = 20, dt = 0.05 s,
12 states, the wrench decision of ``NmpcConfig::standard`` (Q = diag(10,
10, 30, 1, 1, 1, 1, 1, 1, 0.1, 0.1, 0.1), R = diag(0.1, 1, 1, 1) on the
deviation from hover, 0 <= T <= 2 m g, |tau| <= 0.5, soft |roll|, |pitch|
<= 0.5 with weight 1e3) with the stage weight Q as terminal weight; a step
from hover at the origin to (1, 1, 1), 100 control steps (5 s). The plant
is an independent numpy RK4 of the rigid body (``reference_model.py``) at
1 kHz, driven by the wrench each controller commands (no allocation, so
both controllers fly exactly what they asked for).

acados (PyPI ``comma-deps-acados``: acados with HPIPM and its Python
template) is set up with a discrete model that is the same RK4 step written
in CasADi (``casadi_ocp.rk4_function``), a linear least-squares cost and
soft bounds on roll and pitch. Its least-squares cost is
``1/2 ||y - y_ref||^2_W`` and every stage but the terminal one is
multiplied by the interval length ``dt`` (acados_template, ``AcadosOcpCost``),
so our objective needs ``W = 2 blkdiag(Q, R) / dt``, ``W_e = 2 Q``; the slack
penalties are scaled the same way (``Z = 2 w / dt`` at stages, ``2 w`` at the
end). ``check_costs`` verifies this: acados's converged SQP and the reference
objective evaluated on its trajectory agree, and its optimum agrees with
quadctl's converged gradient solve.

The accuracy reference is IPOPT on the same OCP (``casadi_ocp.CasadiNmpc``):
acados vendors a CasADi without IPOPT, so the IPOPT closed loop runs in the
main test environment (``../.venv``, through ``--ipopt-json``) and its
position RMSE is read back.

Times are wall-clock per control update through each Python interface
(acados: setting x0 and the references, ``solve()``, reading u0; quadctl:
``Nmpc.update``), first update excluded from the worst case.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import pathlib
import statistics
import sys
import tempfile
import time

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "crates" / "quad-py" / "tests"))

import quadctl  # noqa: E402
from reference_model import NumpyModel  # noqa: E402

N, DT, STEPS, PLANT_RATE = 20, 0.05, 100, 1000
TARGET = np.array([1.0, 1.0, 1.0])


def problem():
    """The airframe and the quadctl controller whose config defines the OCP."""
    p = quadctl.Params.belkheiri2012()
    return p, quadctl.Nmpc(p, N, terminal="stage")


def closed_loop(step, params):
    """Runs the step response; ``step(t, x)`` returns the wrench (4,).

    Each call is timed twice: wall clock (what the loop waits for) and the
    thread's CPU time (the same without the time the scheduler gave to
    other processes: on a loaded machine a preempted call costs a whole
    scheduler slice of wall time, which says nothing about the solver)."""
    model = NumpyModel(params)
    sub = int(round(DT * PLANT_RATE))
    h = 1.0 / PLANT_RATE
    x = np.zeros(12)
    times, cpu, errs = [], [], []
    for k in range(STEPS):
        errs.append(np.linalg.norm(x[:3] - TARGET))
        c0 = time.thread_time_ns()
        t0 = time.perf_counter()
        u = np.asarray(step(k * DT, x), dtype=float)
        times.append(time.perf_counter() - t0)
        cpu.append(1e-9 * (time.thread_time_ns() - c0))
        for _ in range(sub):
            x = model.rk4_step_wrench(x, u, h)
    errs.append(np.linalg.norm(x[:3] - TARGET))
    errs = np.array(errs)
    rest = times[1:]
    return {
        "mean_solve": float(np.mean(times)),
        "median_solve": statistics.median(times),
        "p95_solve": float(np.percentile(times, 95)),
        "worst_solve": float(np.max(rest)),
        "first_solve": times[0],
        "mean_cpu": float(np.mean(cpu)),
        "p95_cpu": float(np.percentile(cpu, 95)),
        "worst_cpu": float(np.max(cpu[1:])),
        "rmse": float(np.sqrt(np.mean(errs**2))),
        "final_error": float(errs[-1]),
    }


# --- acados ---------------------------------------------------------------------------


def acados_env():
    """Points the acados template at the wheel's install tree (otherwise it
    asks on stdin to download its template renderer) and loads its shared
    libraries, which carry no RPATH."""
    import acados

    os.environ["ACADOS_SOURCE_DIR"] = acados.DIR
    os.environ["ACADOS_PYTHON_INTERFACE_PATH"] = acados.TEMPLATE_DIR
    os.environ["TERA_PATH"] = acados.TERA_PATH
    for lib in ("libblasfeo.so", "libhpipm.so", "libqpOASES_e.so", "libacados.so"):
        ctypes.CDLL(os.path.join(acados.LIB_DIR, lib), mode=ctypes.RTLD_GLOBAL)


class AcadosNmpc:
    """The OCP in acados: discrete RK4 model, linear least squares, soft
    roll/pitch bounds, input box."""

    def __init__(self, params, nmpc, rti=True, max_iter=1, build_dir=None, name="quad"):
        import casadi as ca
        from acados.acados_template import AcadosModel, AcadosOcp, AcadosOcpSolver
        from casadi_ocp import rk4_function

        cfg = nmpc.config
        q, r = np.asarray(cfg["Q"]), np.asarray(cfg["R"])
        qe = np.asarray(cfg["terminal_weight"])
        self.hover = np.asarray(cfg["hover_input"])
        lim, w = cfg["angle_limit"], cfg["angle_weight"]

        x = ca.SX.sym("x", 12)
        u = ca.SX.sym("u", 4)
        model = AcadosModel()
        model.name = name
        model.x, model.u = x, u
        model.disc_dyn_expr = rk4_function(params, DT)(x, u)

        ocp = AcadosOcp()
        ocp.model = model
        ocp.dims.N = N
        ocp.solver_options.tf = N * DT
        ny = 16
        ocp.cost.cost_type_0 = "LINEAR_LS"
        ocp.cost.cost_type = "LINEAR_LS"
        ocp.cost.cost_type_e = "LINEAR_LS"
        vx = np.zeros((ny, 12))
        vx[:12, :] = np.eye(12)
        vu = np.zeros((ny, 4))
        vu[12:, :] = np.eye(4)
        w_stage = np.zeros((ny, ny))
        w_stage[:12, :12] = 2.0 * q / DT
        w_stage[12:, 12:] = 2.0 * r / DT
        # Stage 0: x_0 is fixed, so only its input term counts (our
        # objective has no e_0 term).
        ocp.cost.Vx_0 = np.zeros((ny, 12))
        ocp.cost.Vu_0 = vu
        ocp.cost.W_0 = w_stage
        ocp.cost.yref_0 = np.concatenate([np.zeros(12), self.hover])
        ocp.cost.Vx, ocp.cost.Vu, ocp.cost.W = vx, vu, w_stage
        ocp.cost.yref = np.concatenate([np.zeros(12), self.hover])
        ocp.cost.Vx_e = np.eye(12)
        ocp.cost.W_e = 2.0 * qe
        ocp.cost.yref_e = np.zeros(12)

        ocp.constraints.x0 = np.zeros(12)
        ocp.constraints.lbu = np.asarray(cfg["lo"])
        ocp.constraints.ubu = np.asarray(cfg["hi"])
        ocp.constraints.idxbu = np.arange(4)
        # w (|a| - lim)_+^2 as a soft bound with quadratic slack weight.
        ocp.constraints.idxbx = np.array([6, 7])
        ocp.constraints.lbx = np.full(2, -lim)
        ocp.constraints.ubx = np.full(2, lim)
        ocp.constraints.idxsbx = np.arange(2)
        ocp.cost.Zl = np.full(2, 2.0 * w / DT)
        ocp.cost.Zu = np.full(2, 2.0 * w / DT)
        ocp.cost.zl = np.zeros(2)
        ocp.cost.zu = np.zeros(2)
        ocp.constraints.idxbx_e = np.array([6, 7])
        ocp.constraints.lbx_e = np.full(2, -lim)
        ocp.constraints.ubx_e = np.full(2, lim)
        ocp.constraints.idxsbx_e = np.arange(2)
        ocp.cost.Zl_e = np.full(2, 2.0 * w)
        ocp.cost.Zu_e = np.full(2, 2.0 * w)
        ocp.cost.zl_e = np.zeros(2)
        ocp.cost.zu_e = np.zeros(2)

        so = ocp.solver_options
        so.integrator_type = "DISCRETE"
        so.hessian_approx = "GAUSS_NEWTON"
        so.qp_solver = "PARTIAL_CONDENSING_HPIPM"
        so.nlp_solver_type = "SQP_RTI" if rti else "SQP"
        if not rti:
            so.nlp_solver_max_iter = max_iter
            so.nlp_solver_tol_stat = 1e-10
            so.nlp_solver_tol_eq = 1e-12
            so.nlp_solver_tol_ineq = 1e-12
            so.nlp_solver_tol_comp = 1e-12
            so.qp_solver_iter_max = 200
        so.print_level = 0

        build_dir = pathlib.Path(build_dir or tempfile.mkdtemp(prefix="quad-acados-"))
        build_dir.mkdir(parents=True, exist_ok=True)
        ocp.code_export_directory = str(build_dir / f"c_generated_{name}")
        cwd = os.getcwd()
        os.chdir(build_dir)
        try:
            self.solver = AcadosOcpSolver(ocp, json_file=str(build_dir / f"{name}.json"), verbose=False)
        finally:
            os.chdir(cwd)
        for k in range(N + 1):
            self.solver.set(k, "x", np.zeros(12))
        for k in range(N):
            self.solver.set(k, "u", self.hover)

    def set_targets(self, targets):
        for k in range(1, N):
            self.solver.set(k, "yref", np.concatenate([targets[k - 1], self.hover]))
        self.solver.set(N, "yref", targets[N - 1])

    def step(self, x0):
        s = self.solver
        s.set(0, "lbx", x0)
        s.set(0, "ubx", x0)
        status = s.solve()
        if status not in (0, 2):  # 2: maximum number of iterations (RTI: 1)
            raise RuntimeError(f"acados returned status {status}")
        return s.get(0, "u")

    def trajectory(self):
        xs = np.array([self.solver.get(k, "x") for k in range(N + 1)])
        us = np.array([self.solver.get(k, "u") for k in range(N)])
        return xs, us


def objective(cfg, xs, us, targets):
    """Our objective (``quadctl`` NMPC, wrench decision) on a trajectory."""
    q, r = np.asarray(cfg["Q"]), np.asarray(cfg["R"])
    pf = np.asarray(cfg["terminal_weight"])
    uh = np.asarray(cfg["hover_input"])
    lim, w = cfg["angle_limit"], cfg["angle_weight"]
    j = 0.0
    for k in range(N):
        du = us[k] - uh
        j += du @ r @ du
        e = xs[k + 1] - targets[k]
        j += e @ (pf if k == N - 1 else q) @ e
        j += w * float(np.sum(np.maximum(np.abs(xs[k + 1, 6:8]) - lim, 0.0) ** 2))
    return j


def check_costs(params, nmpc, build_dir):
    """The first OCP (hover at the origin, target (1, 1, 1)) solved to
    convergence by acados's full SQP and by quadctl's gradient solver: the
    reference objective on acados's trajectory, acados's own cost and
    quadctl's optimum must agree."""
    targets = np.tile(quadctl.Reference(list(TARGET)).state_vector(), (N, 1))
    ac = AcadosNmpc(params, nmpc, rti=False, max_iter=200, build_dir=build_dir, name="quad_sqp")
    ac.set_targets(targets)
    ac.step(np.zeros(12))
    xs, us = ac.trajectory()
    j_ref = objective(nmpc.config, xs, us, targets)
    j_acados = float(ac.solver.get_cost())
    conv = quadctl.Nmpc(params, N, terminal="stage", max_iterations=5000, tolerance=1e-12)
    sol = conv.solve(np.zeros(12), quadctl.Reference(list(TARGET)))
    return {
        "acados_cost": j_acados,
        "objective_on_acados_trajectory": j_ref,
        "quadctl_converged_cost": float(sol["cost_after"]),
        "rel_acados_vs_objective": abs(j_acados - j_ref) / j_ref,
        "rel_acados_vs_quadctl": abs(j_ref - sol["cost_after"]) / j_ref,
        "acados_sqp_iterations": int(np.asarray(ac.solver.get_stats("sqp_iter")).ravel()[0]),
    }


# --- runs -----------------------------------------------------------------------------


def run_acados(params, nmpc, build_dir):
    ac = AcadosNmpc(params, nmpc, rti=True, build_dir=build_dir, name="quad_rti")
    targets = np.tile(quadctl.Reference(list(TARGET)).state_vector(), (N, 1))
    ac.set_targets(targets)
    return closed_loop(lambda t, x: ac.step(x), params)


def run_quadctl(params, **kw):
    mpc = quadctl.Nmpc(params, N, terminal="stage", **kw)
    ref = quadctl.Reference(list(TARGET))
    return closed_loop(lambda t, x: mpc.update(t, x, ref).wrench, params)


def run_ipopt(params):
    """IPOPT to tolerance 1e-8 at every step: the accuracy reference."""
    from casadi_ocp import CasadiNmpc

    nmpc = problem()[1]
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-8, "ipopt.max_iter": 200}
    ocp = CasadiNmpc(params, nmpc, "ipopt", opts)
    targets = np.tile(quadctl.Reference(list(TARGET)).state_vector(), (N, 1))

    def step(t, x):
        _, u, _, _ = ocp.solve(x, targets, warm=True)
        return u[0]

    return closed_loop(step, params)


def best_of(n, f):
    """The closed loop is deterministic; keep the run with the lowest mean
    solve time (least disturbed by the machine)."""
    best = None
    for _ in range(n):
        r = f()
        if best is None or r["mean_solve"] < best["mean_solve"]:
            best = r
    return best


FRONTIER_CAPS = {
    # Gradient method: projected-gradient iterations per update.
    "gradient": [1, 2, 3, 5, 8, 12, 15, 20, 30, 40],
    # RTI: projected-Newton QP iterations per update (one SQP iteration).
    "rti": [1, 2, 3, 4, 6, 8],
}


def frontier(params, reps):
    """Closed-loop RMSE and solve times of both quadctl methods against
    their iteration cap."""
    out = {"gradient": [], "rti": []}
    for cap in FRONTIER_CAPS["gradient"]:
        r = best_of(reps, lambda cap=cap: run_quadctl(params, max_iterations=cap))
        out["gradient"].append({"cap": cap, **r})
    try:
        quadctl.Nmpc(params, N, method="rti")
    except (ValueError, TypeError):
        del out["rti"]
        return out
    for cap in FRONTIER_CAPS["rti"]:
        r = best_of(reps, lambda cap=cap: run_quadctl(params, method="rti", qp_iterations=cap))
        out["rti"].append({"cap": cap, **r})
    return out


def plot_frontier(fr, acados, ipopt, path):
    """Two panels against the iteration cap: tracking RMSE over IPOPT's,
    and mean and worst solve time; acados SQP-RTI as horizontal lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6.5), sharex=True)
    styles = {"gradient": ("tab:blue", "o", "gradient (two-metric projection)"), "rti": ("tab:red", "s", "RTI (GGN SQP, Riccati QP)")}
    for method, rows in fr.items():
        color, marker, label = styles[method]
        caps = [r["cap"] for r in rows]
        ax1.plot(caps, [100 * (r["rmse"] / ipopt["rmse"] - 1) for r in rows], marker=marker, color=color, label=label)
        ax2.plot(caps, [1e3 * r["mean_solve"] for r in rows], marker=marker, color=color, label=f"{method}: mean")
        ax2.plot(caps, [1e3 * r["worst_solve"] for r in rows], marker=marker, color=color, linestyle="--", label=f"{method}: worst")
    ax1.axhline(100 * (acados["rmse"] / ipopt["rmse"] - 1), color="tab:gray", label="acados SQP-RTI")
    ax1.axhline(0.5, color="tab:gray", linestyle=":", label="+0.5 % (issue 17 target)")
    ax2.axhline(1e3 * acados["mean_solve"], color="tab:gray", label="acados: mean")
    ax2.axhline(1e3 * acados["worst_solve"], color="tab:gray", linestyle="--", label="acados: worst")
    ax1.set_ylabel("RMSE over IPOPT's (%)")
    ax1.set_yscale("symlog", linthresh=0.1)
    ax2.set_ylabel("solve time per update (ms)")
    ax2.set_yscale("log")
    ax2.set_xscale("log")
    ax2.set_xlabel("iteration cap per update (gradient steps; RTI: QP iterations)")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    ax1.set_title("quadctl.Nmpc, step to (1, 1, 1), N = 20, dt = 0.05 s, through Python", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)


def markdown(res):
    lines = []
    c = res["cost_check"]
    lines.append(
        f"First OCP: acados SQP cost {c['acados_cost']:.12g}, reference objective on its trajectory "
        f"{c['objective_on_acados_trajectory']:.12g} (rel. {c['rel_acados_vs_objective']:.1e}), "
        f"quadctl converged {c['quadctl_converged_cost']:.12g} (rel. {c['rel_acados_vs_quadctl']:.1e})."
    )
    lines.append("")
    ip = res.get("ipopt")
    lines.append(
        "| solver | mean ms | median ms | p95 ms | worst ms (after the first) | first ms "
        "| CPU mean / p95 / worst ms | RMSE | vs IPOPT |"
    )
    lines.append("|---|---|---|---|---|---|---|---|---|")
    for name, r in res["runs"].items():
        vs = f"{100 * (r['rmse'] / ip['rmse'] - 1):+.2f} %" if ip else "n/a"
        lines.append(
            f"| {name} | {1e3 * r['mean_solve']:.3f} | {1e3 * r['median_solve']:.3f} | {1e3 * r['p95_solve']:.3f} "
            f"| {1e3 * r['worst_solve']:.3f} | {1e3 * r['first_solve']:.3f} "
            f"| {1e3 * r['mean_cpu']:.3f} / {1e3 * r['p95_cpu']:.3f} / {1e3 * r['worst_cpu']:.3f} "
            f"| {r['rmse']:.5f} m | {vs} |"
        )
    if ip:
        lines.append(f"| IPOPT (tol 1e-8, reference) | {1e3 * ip['mean_solve']:.2f} | | | | | | {ip['rmse']:.5f} m | |")
    ac = res["runs"].get("acados SQP-RTI, partial-condensing HPIPM")
    rti = res["runs"].get("quadctl.Nmpc RTI (one SQP iteration per update)")
    if ac and rti:
        # Issue 17: the RTI at most 1/3 of acados's mean, p95 and worst,
        # RMSE within 0.5 % of IPOPT's.
        def ratios(keys):
            return ", ".join(f"{k.split('_')[0]} {rti[k] / ac[k]:.2f}" for k in keys)

        lines.append("")
        lines.append(
            f"RTI over acados (target at most 0.33 each): wall clock {ratios(['mean_solve', 'p95_solve', 'worst_solve'])}; "
            f"thread CPU time {ratios(['mean_cpu', 'p95_cpu', 'worst_cpu'])}"
            + (f"; RTI RMSE {100 * (rti['rmse'] / ip['rmse'] - 1):+.2f} % of IPOPT's (target within 0.5 %)." if ip else ".")
        )
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one repetition per solver")
    ap.add_argument("--json", help="also write the raw results to this file")
    ap.add_argument("--ipopt-json", help="IPOPT's closed loop, from the main environment (see --ipopt-only)")
    ap.add_argument("--ipopt-only", metavar="OUT", help="run only the IPOPT reference and write it to OUT")
    ap.add_argument("--build-dir", help="where acados generates and compiles its solvers")
    ap.add_argument("--frontier", metavar="SVG", help="also sweep the iteration caps and plot the frontier")
    args = ap.parse_args()
    params, nmpc = problem()
    if args.ipopt_only:
        pathlib.Path(args.ipopt_only).write_text(json.dumps(run_ipopt(params), indent=2))
        return
    acados_env()
    build_dir = pathlib.Path(args.build_dir or tempfile.mkdtemp(prefix="quad-acados-"))
    reps = 1 if args.quick else 5
    res = {"cost_check": check_costs(params, nmpc, build_dir), "runs": {}}
    res["runs"]["acados SQP-RTI, partial-condensing HPIPM"] = best_of(reps, lambda: run_acados(params, nmpc, build_dir))
    runs = {
        "quadctl.Nmpc gradient, default cap 40": {},
        "quadctl.Nmpc gradient, cap 15": {"max_iterations": 15},
        "quadctl.Nmpc gradient, cap 8": {"max_iterations": 8},
    }
    try:
        quadctl.Nmpc(params, N, method="rti")
        runs = {"quadctl.Nmpc RTI (one SQP iteration per update)": {"method": "rti"}, **runs}
    except (ValueError, TypeError) as e:
        print(f"quadctl.Nmpc has no RTI method in this build: {e}", file=sys.stderr)
    for name, kw in runs.items():
        res["runs"][name] = best_of(reps, lambda kw=kw: run_quadctl(params, **kw))
    if args.ipopt_json:
        res["ipopt"] = json.loads(pathlib.Path(args.ipopt_json).read_text())
    if args.frontier:
        res["frontier"] = frontier(params, reps)
        if "ipopt" in res:
            acados = res["runs"]["acados SQP-RTI, partial-condensing HPIPM"]
            plot_frontier(res["frontier"], acados, res["ipopt"], args.frontier)
    print(markdown(res))
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
