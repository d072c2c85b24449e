#!/usr/bin/env python3
"""Reference data for gaitlab-body's OpenSim agreement tests.

Produces, per model, a JSON file in this folder with
  * random poses within the coordinate ranges and OpenSim 4.6's ground positions of every
    body origin and every marker (forward kinematics), and
  * random states (q, qdot, qddot) with random external wrenches on both feet (force, point and
    torque in the lab frame) and the generalised forces of OpenSim's InverseDynamicsSolver,
    per coordinate (dependent, coupled coordinates such as Rajagopal's knee_angle_r_beta are
    reported separately, exactly as OpenSim does; the Rust test projects them),
  * OpenSim's wall time per ID solve (Python call, state setting included).

How OpenSim is driven (so that the comparison is exact):
  * every coordinate is unlocked (locked coordinates would make `setValue` a no-op);
  * the ForceSet is emptied (muscles would add passive forces); gravity stays;
  * q, u are written through Coordinate.setValue/setSpeedValue (no constraint projection);
    the dependent coordinate of every CoordinateCouplerConstraint gets q = s*f(q_ind) and
    consistent speed/acceleration (so the constraint is satisfied exactly);
  * external wrenches and gravity go in as rigid-body forces (SpatialVec per mobilized body:
    moment about the body origin and force, both in ground) into
    InverseDynamicsSolver.solve(state, udot, appliedMobilityForces=0, appliedBodyForces),
    which calls Simbody's calcResidualForceIgnoringConstraints (what the ID tool does).

Set up and run (never needed by the tests):
    python3 -m venv /root/.venvs/osim && /root/.venvs/osim/bin/pip install opensim numpy
    /root/.venvs/osim/bin/python data/opensim_refs/make_refs.py
It also writes a copy of a model produced by gaitlab's .osim writer back through OpenSim if
given `--check-written PATH...` (loads it, prints coordinate/body/marker counts).
"""
import json
import math
import os
import sys
import time

import numpy as np
import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
SHARED = os.path.abspath(os.path.join(HERE, "..", "..", "..", "shared", "data"))

MODELS = [
    # (tag, path relative to shared/data, n FK poses, n ID states)
    ("gait2354", "opensim-models/Models/Gait2354_Simbody/gait2354_simbody.osim", 50, 50),
    ("rajagopal2016", "opensim-models/Models/Rajagopal/Rajagopal2016.osim", 50, 50),
    ("gait2354_subject01_scaled", "opensim-reference/gait2354_subject01/subject01_simbody.osim", 12, 12),
    ("rajagopal_walk_scaled", "opensim-reference/rajagopal_walk/subject_scaled_walk.osim", 12, 12),
    ("moco_subject_walk_scaled", "opensim-core/OpenSim/Examples/Moco/example3DWalking/subject_walk_scaled.osim", 12, 12),
]


def coupler_info(model):
    """dependent coord name -> (independent name, python function value/d1/d2, scale)"""
    out = {}
    cs = model.getConstraintSet()
    for i in range(cs.getSize()):
        c = cs.get(i)
        if c.getConcreteClassName() != "CoordinateCouplerConstraint":
            continue
        cc = osim.CoordinateCouplerConstraint.safeDownCast(c)
        ind = cc.getIndependentCoordinateNames()
        assert ind.getSize() == 1
        f = cc.getFunction()
        out[cc.getDependentCoordinateName()] = (ind.get(0), f, osim.PropertyHelper.getValueDouble(cc.getPropertyByName("scale_factor")))
    return out


def feval(f, x, order):
    v = osim.Vector(1, x)
    if order == 0:
        return f.calcValue(v)
    comps = osim.StdVectorInt()
    for _ in range(order):
        comps.append(0)
    return f.calcDerivative(comps, v)


def sample_coord(rng, c):
    lo, hi = c.getRangeMin(), c.getRangeMax()
    rot = c.getMotionType() == 1  # Rotational
    if rot:
        lo, hi = max(lo, -math.pi), min(hi, math.pi)
    else:
        lo, hi = max(lo, -2.0), min(hi, 2.0)
    return rng.uniform(lo, hi), rot


def main():
    rng = np.random.default_rng(20240611)
    for tag, rel, n_fk, n_id in MODELS:
        path = os.path.join(SHARED, rel)
        model = osim.Model(path)
        model.updForceSet().clearAndDestroy()
        cset = model.getCoordinateSet()
        for i in range(cset.getSize()):
            cset.get(i).set_locked(False)
        state = model.initSystem()
        couplers = coupler_info(model)
        coords = [cset.get(i) for i in range(cset.getSize())]
        cnames = [c.getName() for c in coords]
        bodies = [model.getBodySet().get(i) for i in range(model.getBodySet().getSize())]
        markers = [model.getMarkerSet().get(i) for i in range(model.getMarkerSet().getSize())]
        nu = state.getNU()
        # coordinate -> u index
        uidx = []
        for c in coords:
            for cc in coords:
                cc.setSpeedValue(state, 0.0)
            c.setSpeedValue(state, 1.0)
            u = state.getU()
            hits = [k for k in range(nu) if u.get(k) == 1.0]
            assert len(hits) == 1, (c.getName(), hits)
            uidx.append(hits[0])
        nmob = model.getBodySet().getSize() + 1
        g = model.getGravity()
        g = np.array([g.get(0), g.get(1), g.get(2)])

        def set_state(qv, qdv):
            for c, name in zip(coords, cnames):
                if name not in couplers:
                    c.setValue(state, qv[name], False)
            for c, name in zip(coords, cnames):
                if name in couplers:
                    ind, f, s = couplers[name]
                    qv[name] = s * feval(f, qv[ind], 0)
                    c.setValue(state, qv[name], False)
            model.realizePosition(state)
            if qdv is not None:
                for c, name in zip(coords, cnames):
                    if name in couplers:
                        ind, f, s = couplers[name]
                        qdv[name] = s * feval(f, qv[ind], 1) * qdv[ind]
                    c.setSpeedValue(state, qdv[name])
                model.realizeVelocity(state)

        def v3(v):
            return [v.get(0), v.get(1), v.get(2)]

        # ---------------- forward kinematics ----------------
        fk = []
        for _ in range(n_fk):
            qv = {}
            for c, name in zip(coords, cnames):
                if name not in couplers:
                    qv[name], _rot = sample_coord(rng, c)
            set_state(qv, None)
            fk.append({
                "q": [qv[n] for n in cnames],
                "bodies": [v3(b.getPositionInGround(state)) for b in bodies],
                "markers": [v3(m.getLocationInGround(state)) for m in markers],
            })

        # ---------------- inverse dynamics ----------------
        ids = osim.InverseDynamicsSolver(model)
        feet = [n for n in ("calcn_r", "calcn_l") if model.getBodySet().contains(n)]
        id_rows = []
        t_total = 0.0
        for _ in range(n_id):
            qv, qdv, qddv = {}, {}, {}
            for c, name in zip(coords, cnames):
                if name in couplers:
                    continue
                qv[name], rot = sample_coord(rng, c)
                qdv[name] = rng.uniform(-4, 4) if rot else rng.uniform(-1.5, 1.5)
                qddv[name] = rng.uniform(-30, 30) if rot else rng.uniform(-6, 6)
            set_state(qv, qdv)
            for name in cnames:
                if name in couplers:
                    ind, f, s = couplers[name]
                    qddv[name] = s * (feval(f, qv[ind], 1) * qddv[ind]
                                      + feval(f, qv[ind], 2) * qdv[ind] ** 2)
            loads = []
            for fb in feet:
                b = model.getBodySet().get(fb)
                o = np.array(v3(b.getPositionInGround(state)))
                loads.append({
                    "body": fb,
                    "force": [float(rng.normal(0, 150)), float(rng.uniform(100, 900)), float(rng.normal(0, 100))],
                    "point": (o + rng.uniform(-0.15, 0.15, 3)).tolist(),
                    "torque": rng.uniform(-15, 15, 3).tolist(),
                })
            t0 = time.perf_counter()
            # --- timed block: what a per-frame ID costs in OpenSim (state already set) ---
            bf = osim.VectorOfSpatialVec(nmob, osim.SpatialVec(osim.Vec3(0), osim.Vec3(0)))
            acc = {}
            for b in bodies:
                o = np.array(v3(b.getPositionInGround(state)))
                com = np.array(v3(b.findStationLocationInGround(state, b.getMassCenter())))
                fg = b.getMass() * g
                acc[b.getMobilizedBodyIndex()] = [np.cross(com - o, fg), fg.copy()]
            for L in loads:
                b = model.getBodySet().get(L["body"])
                o = np.array(v3(b.getPositionInGround(state)))
                F = np.array(L["force"])
                n = np.array(L["torque"]) + np.cross(np.array(L["point"]) - o, F)
                a = acc[b.getMobilizedBodyIndex()]
                a[0] = a[0] + n
                a[1] = a[1] + F
            for k, (n, F) in acc.items():
                bf.set(k, osim.SpatialVec(osim.Vec3(*n), osim.Vec3(*F)))
            udot = osim.Vector(nu, 0.0)
            for c, name, k in zip(coords, cnames, uidx):
                udot.set(k, qddv[name])
            tau = ids.solve(state, udot, osim.Vector(nu, 0.0), bf)
            t_total += time.perf_counter() - t0
            id_rows.append({
                "q": [qv[n] for n in cnames],
                "qd": [qdv[n] for n in cnames],
                "qdd": [qddv[n] for n in cnames],
                "loads": loads,
                "tau": [tau.get(k) for k in uidx],
            })
        # pure solver timing: repeat the last solve many times
        reps = 2000
        t0 = time.perf_counter()
        for _ in range(reps):
            ids.solve(state, udot, osim.Vector(nu, 0.0), bf)
        t_solve = (time.perf_counter() - t0) / reps

        out = {
            "model": rel,
            "opensim_version": osim.__version__,
            "note": "generated by make_refs.py; all coordinates unlocked, forces removed; SI units, radians",
            "gravity": g.tolist(),
            "coordinates": cnames,
            "coupled": {k: v[0] for k, v in couplers.items()},
            "bodies": [b.getName() for b in bodies],
            "markers": [m.getName() for m in markers],
            "fk": fk,
            "id": id_rows,
            "timing": {
                "id_per_state_s_incl_python_force_assembly": t_total / max(n_id, 1),
                "id_solver_call_only_s": t_solve,
                "ndof_u": nu,
            },
        }
        fn = os.path.join(HERE, f"{tag}.json")
        with open(fn, "w") as fh:
            json.dump(out, fh, separators=(",", ":"))
        print(f"{tag}: {len(fk)} FK poses, {len(id_rows)} ID states, "
              f"OpenSim ID solve {t_solve*1e6:.1f} us/call -> {fn}")


def check_written(paths):
    for p in paths:
        m = osim.Model(p)
        s = m.initSystem()
        print(f"{p}: OK bodies={m.getBodySet().getSize()} coords={m.getCoordinateSet().getSize()} "
              f"markers={m.getMarkerSet().getSize()} mass={m.getTotalMass(s):.6f}")


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "--check-written":
        check_written(sys.argv[2:])
    else:
        main()
