#!/usr/bin/env python3
"""OpenSim reference for gaitlab's SmoothSphereHalfSpaceForce (stages/contact/src/smooth_sphere.rs).

For each model, draws random states (q within coordinate ranges, random u), lowers the pelvis so
that the lowest contact sphere indents the floor by a random 1-20 mm, and records, for every
SmoothSphereHalfSpaceForce whose sphere is within 5 mm of the floor or deeper:
  * the poses and spatial velocities in ground of the sphere's and the half-space's bodies
    (Simbody's mobilized bodies: R body->ground, origin p, angular velocity w, origin velocity v),
  * the sphere centre and its velocity in ground, the half-space frame's transform in ground,
  * OpenSim's getRecordValues (sphere force, sphere torque, half-space force, half-space torque;
    torques about each body's origin, all expressed in ground).
Model-level data: coordinate names, each force's parameters as OpenSim holds them, the sphere
radius/location and the half-space frame in their bodies.

Models are read from ../shared/data relative to the repository root (paths are resolved from this
file, so the working directory does not matter). Command used, from the repository root:
    /tmp/venv-osim/bin/python stages/contact/reference/smooth_sphere_opensim.py
"""
import json
import math
import os
import random

import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
SHARED = os.path.normpath(os.path.join(HERE, "../../../../shared/data"))
MOCO = "opensim-core/OpenSim/Examples/Moco"
NEAR_M = 0.005  # record forces whose indentation exceeds -NEAR_M


def vec(v):
    return [v.get(i) for i in range(3)]


def mat(r):
    return [[r.get(i, j) for j in range(3)] for i in range(3)]


def matvec(a, b):
    return [sum(a[i][k] * b[k] for k in range(3)) for i in range(3)]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def load_2d():
    return osim.Model(os.path.join(SHARED, MOCO, "example2DWalking/2D_gait.osim"))


def load_3d():
    d = os.path.join(SHARED, MOCO, "example3DWalking")
    model = osim.Model(os.path.join(d, "subject_walk_scaled.osim"))
    geoms = osim.ContactGeometrySet(os.path.join(d, "subject_walk_scaled_ContactGeometrySet.xml"))
    for i in range(geoms.getSize()):
        model.addContactGeometry(geoms.get(i).clone())
    forces = osim.ForceSet(os.path.join(d, "subject_walk_scaled_ContactForceSet.xml"))
    for i in range(forces.getSize()):
        model.addForce(forces.get(i).clone())
    model.finalizeConnections()
    return model


def contact_forces(model):
    out = []
    for c in model.getComponentsList():
        f = osim.SmoothSphereHalfSpaceForce.safeDownCast(c)
        if f is not None:
            out.append(f)
    return out


def frame_in_base(frame, loc, rot):
    """Location/rotation given in `frame` re-expressed in frame's base (body) frame."""
    x = frame.findTransformInBaseFrame()
    rb = mat(x.R())
    p = [a + b for a, b in zip(vec(x.p()), matvec(rb, loc))]
    return p, matmul(rb, rot)


def force_info(f):
    sp = osim.ContactSphere.safeDownCast(f.getConnectee("sphere"))
    hs = osim.ContactHalfSpace.safeDownCast(f.getConnectee("half_space"))
    sp_loc, _ = frame_in_base(sp.getFrame(), vec(sp.get_location()), mat(osim.Rotation()))
    ht = hs.getTransform()
    hs_loc, hs_rot = frame_in_base(hs.getFrame(), vec(ht.p()), mat(ht.R()))
    return {
        "name": f.getName(),
        "sphere": sp.getName(),
        "half_space": hs.getName(),
        "sphere_body": sp.getFrame().findBaseFrame().getName(),
        "half_space_body": hs.getFrame().findBaseFrame().getName(),
        "radius_m": sp.getRadius(),
        "sphere_location_in_body_m": sp_loc,
        "half_space_location_in_body_m": hs_loc,
        "half_space_rotation_in_body": hs_rot,
        "stiffness": f.get_stiffness(),
        "dissipation": f.get_dissipation(),
        "static_friction": f.get_static_friction(),
        "dynamic_friction": f.get_dynamic_friction(),
        "viscous_friction": f.get_viscous_friction(),
        "transition_velocity": f.get_transition_velocity(),
        "constant_contact_force": f.get_constant_contact_force(),
        "hertz_smoothing": f.get_hertz_smoothing(),
        "hunt_crossley_smoothing": f.get_hunt_crossley_smoothing(),
    }


def body_motion(frame, state):
    x = frame.getTransformInGround(state)
    v = frame.getVelocityInGround(state)
    return {"R": mat(x.R()), "p": vec(x.p()), "w": vec(v.get(0)), "v": vec(v.get(1))}


def half_space_frame(f, state):
    hs = osim.ContactHalfSpace.safeDownCast(f.getConnectee("half_space"))
    x = hs.getFrame().getTransformInGround(state)
    ht = hs.getTransform()
    r0 = mat(x.R())
    p = [a + b for a, b in zip(vec(x.p()), matvec(r0, vec(ht.p())))]
    return {"R": matmul(r0, mat(ht.R())), "p": p}


def indentation(f, state):
    """OpenSim's indentation, evaluated in ground (only to choose states and records)."""
    sp = osim.ContactSphere.safeDownCast(f.getConnectee("sphere"))
    c = vec(sp.getFrame().findStationLocationInGround(state, sp.get_location()))
    h = half_space_frame(f, state)
    n = [h["R"][i][0] for i in range(3)]
    return sum((c[i] - h["p"][i]) * n[i] for i in range(3)) + sp.getRadius()


def random_q(model, state, rng):
    cs = model.getCoordinateSet()
    for i in range(cs.getSize()):
        c = cs.get(i)
        name = c.getName()
        lo, hi = c.getRangeMin(), c.getRangeMax()
        if name.startswith("pelvis_"):
            rot = c.getMotionType() == 1
            lo, hi = (-0.4, 0.4) if rot else (-1.0, 1.0)
        if name == "pelvis_ty":
            lo, hi = 0.9, 1.0
        c.setValue(state, rng.uniform(lo, hi), False)


def random_u(model, state, rng):
    scale = rng.choice([0.02, 0.3, 2.0])
    cs = model.getCoordinateSet()
    for i in range(cs.getSize()):
        cs.get(i).setSpeedValue(state, rng.uniform(-scale, scale))


def lower_pelvis(model, state, forces, rng):
    model.realizePosition(state)
    deepest = max(indentation(f, state) for f in forces)
    ty = model.getCoordinateSet().get("pelvis_ty")
    ty.setValue(state, ty.getValue(state) + deepest - rng.uniform(0.001, 0.02), False)


def record_state(model, state, forces, coords):
    model.realizeVelocity(state)
    cs = model.getCoordinateSet()
    rec = {
        "q": [cs.get(c).getValue(state) for c in coords],
        "u": [cs.get(c).getSpeedValue(state) for c in coords],
        "bodies": {},
        "half_spaces": {},
        "contacts": [],
    }
    for k, f in enumerate(forces):
        d = indentation(f, state)
        if d < -NEAR_M:
            continue
        sp = osim.ContactSphere.safeDownCast(f.getConnectee("sphere"))
        hs = osim.ContactHalfSpace.safeDownCast(f.getConnectee("half_space"))
        for fr in (sp.getFrame().findBaseFrame(), hs.getFrame().findBaseFrame()):
            rec["bodies"].setdefault(fr.getName(), body_motion(fr, state))
        rec["half_spaces"].setdefault(hs.getName(), half_space_frame(f, state))
        loc = sp.get_location()
        rv = f.getRecordValues(state)
        rec["contacts"].append({
            "force": k,
            "indentation_m": d,
            "sphere_centre_m": vec(sp.getFrame().findStationLocationInGround(state, loc)),
            "sphere_centre_velocity_mps": vec(sp.getFrame().findStationVelocityInGround(state, loc)),
            "record": [rv.get(i) for i in range(rv.getSize())],
        })
    return rec


def run(label, model, n_states, seed, rel_file):
    state = model.initSystem()
    forces = contact_forces(model)
    cs = model.getCoordinateSet()
    coords = [cs.get(i).getName() for i in range(cs.getSize())]
    rng = random.Random(seed)
    states = []
    for _ in range(n_states):
        random_q(model, state, rng)
        random_u(model, state, rng)
        lower_pelvis(model, state, forces, rng)
        states.append(record_state(model, state, forces, coords))
    out = {
        "opensim_version": osim.GetVersionAndDate(),
        "model_file": rel_file,
        "seed": seed,
        "coordinates": coords,
        "forces": [force_info(f) for f in forces],
        "states": states,
    }
    path = os.path.join(HERE, f"smooth_sphere_{label}.json")
    with open(path, "w") as fh:
        json.dump(out, fh, separators=(",", ":"))
    n_c = sum(1 for s in states for c in s["contacts"] if c["indentation_m"] > 0)
    print(f"{path}: {n_states} states, {n_c} forces in contact")


def main():
    run("2d_gait", load_2d(), 250, 15, f"../shared/data/{MOCO}/example2DWalking/2D_gait.osim")
    run("3d_walking", load_3d(), 200, 16, f"../shared/data/{MOCO}/example3DWalking/subject_walk_scaled.osim"
        " + subject_walk_scaled_ContactGeometrySet.xml + subject_walk_scaled_ContactForceSet.xml")


if __name__ == "__main__":
    main()
