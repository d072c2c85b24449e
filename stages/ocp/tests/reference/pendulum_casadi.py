"""Reference optimum of the pendulum swing-up with Ipopt (via CasADi), same discretised NLP as
the Rust crate builds (tests/common/mod.rs::pendulum + src/transcription):

  theta' = omega, omega' = u - 9.81 sin(theta);  theta: 0 -> pi, omega: 0 -> 0, T = 3,
  |u| <= 5, min int u^2 dt; variables per collocation point [theta, omega, u] in time order,
  then constraints: defects per interval ([interp; simpson] for Hermite-Simpson), then
  Hermite-Simpson midpoint-control interpolation rows. No variable scaling. Guess: theta linear
  0 -> pi, omega = pi/T, u = 0. Ipopt tol 1e-8, exact Hessian (and a limited-memory run for
  comparison).

Run:  /root/.venvs/casadi/bin/python pendulum_casadi.py   (writes pendulum_ipopt.json here)
"""
import json
import math
import os
import casadi as ca

G, T, UMAX = 9.81, 3.0, 5.0


def dyn(x, u):
    return [x[1], u - ca.sin(x[0]) * G]


def build(method, n):
    hs = method == "hermite_simpson"
    nodes = [k / n for k in range(n + 1)]
    taus = []
    for k in range(n + 1):
        taus.append(nodes[k])
        if hs and k < n:
            taus.append(0.5 * (nodes[k] + nodes[k + 1]))
    npts = len(taus)
    z = ca.SX.sym("z", 3 * npts)
    X = [[z[3 * k], z[3 * k + 1]] for k in range(npts)]
    U = [z[3 * k + 2] for k in range(npts)]
    g = []
    for k in range(n):
        h = T * (nodes[k + 1] - nodes[k])
        if not hs:
            fa, fb = dyn(X[k], U[k]), dyn(X[k + 1], U[k + 1])
            for i in range(2):
                g.append(X[k + 1][i] - X[k][i] - h * (fa[i] + fb[i]) * 0.5)
        else:
            a, m, b = 2 * k, 2 * k + 1, 2 * k + 2
            fa, fm, fb = dyn(X[a], U[a]), dyn(X[m], U[m]), dyn(X[b], U[b])
            for i in range(2):
                g.append(X[m][i] - (X[a][i] + X[b][i]) * 0.5 - h * (fa[i] - fb[i]) * 0.125)
            for i in range(2):
                g.append(X[b][i] - X[a][i] - h * (fa[i] + fm[i] * 4.0 + fb[i]) * (1.0 / 6.0))
    if hs:
        for k in range(n):
            a, m, b = 2 * k, 2 * k + 1, 2 * k + 2
            g.append(U[m] - (U[a] + U[b]) * 0.5)
    # quadrature weights (normalised), objective = sum qw * T * u^2
    qw = [0.0] * npts
    for k in range(n):
        d = nodes[k + 1] - nodes[k]
        if hs:
            qw[2 * k] += d / 6.0
            qw[2 * k + 1] += 4.0 * d / 6.0
            qw[2 * k + 2] += d / 6.0
        else:
            qw[k] += 0.5 * d
            qw[k + 1] += 0.5 * d
    f = sum(U[k] * U[k] * T * qw[k] for k in range(npts))
    lbx, ubx, x0 = [], [], []
    for k, tau in enumerate(taus):
        t = tau * T
        lth, uth = (-math.inf, math.inf)
        lom, uom = (-math.inf, math.inf)
        if k == 0:
            lth = uth = 0.0
            lom = uom = 0.0
        if k == npts - 1:
            lth = uth = math.pi
            lom = uom = 0.0
        lbx += [lth, lom, -UMAX]
        ubx += [uth, uom, UMAX]
        th0 = min(max(math.pi * t / T, lth), uth)
        om0 = min(max(math.pi / T, lom), uom)
        x0 += [th0, om0, 0.0]
    return z, f, ca.vertcat(*g), lbx, ubx, x0, taus


def solve(method, n, hessian="exact"):
    z, f, g, lbx, ubx, x0, taus = build(method, n)
    opts = {"ipopt.tol": 1e-8, "ipopt.print_level": 0, "print_time": False,
            "ipopt.hessian_approximation": hessian, "ipopt.max_iter": 3000}
    s = ca.nlpsol("s", "ipopt", {"x": z, "f": f, "g": g}, opts)
    r = s(x0=x0, lbx=lbx, ubx=ubx, lbg=0, ubg=0)
    st = s.stats()
    zz = [float(v) for v in r["x"].full().ravel()]
    return {
        "method": method,
        "n_intervals": n,
        "hessian": hessian,
        "status": st["return_status"],
        "iterations": int(st["iter_count"]),
        "objective": float(r["f"]),
        "tau": taus,
        "theta": zz[0::3],
        "omega": zz[1::3],
        "u": zz[2::3],
    }


if __name__ == "__main__":
    cases = []
    for method, n in [("trapezoidal", 50), ("hermite_simpson", 25)]:
        for hess in ["exact", "limited-memory"]:
            c = solve(method, n, hess)
            print(method, n, hess, c["status"], c["iterations"], c["objective"])
            cases.append(c)
    out = {"problem": "pendulum swing-up, see pendulum_casadi.py", "casadi": ca.__version__,
           "tol": 1e-8, "cases": cases}
    here = os.path.dirname(os.path.abspath(__file__))
    with open(os.path.join(here, "pendulum_ipopt.json"), "w") as fh:
        json.dump(out, fh, indent=1)
