"""OpenSim Moco's torque-driven tracking of the subject01 window gaitlab's D2 benchmark uses
(Gait2354, OpenSim's scaled model, IK coordinates low-passed at 6 Hz, the walk's GRF as external
loads), to time a comparable problem with the peer tool (issue: Moco ratio).

    python moco_track_subject01.py ../../../../shared/data OUT.json [threads]

Problem: MocoTrack, muscles removed, a CoordinateActuator on every coordinate (pelvis
residuals included: ModOpAddReserves), states tracking of the coordinates (and speeds from
them), minimum control effort, t = 0.6183-1.6 s, mesh interval (t1 - t0)/50 (50 intervals),
Moco's default transcription (Hermite-Simpson, explicit dynamics: changing the scheme or the
dynamics mode after MocoTrack built its tracked-states guess breaks the guess), CasADi + Ipopt
(MUMPS), tolerance 1e-6. Not identical to D2 (no residual bound, no ground-reaction controls,
effort instead of jerk, another scheme): the closest Moco problem on the same data and mesh.
"""
import json
import os
import tempfile
import sys
import time

import opensim as osim

shared = os.path.abspath(sys.argv[1])
out = os.path.abspath(sys.argv[2])
threads = int(sys.argv[3]) if len(sys.argv) > 3 else 1
ref = os.path.join(shared, "opensim-reference/gait2354_subject01")
pipe = os.path.join(shared, "opensim-models/Pipelines/Gait2354_Simbody")
t0, t1, n = 0.6183, 1.6, 50
os.chdir(tempfile.mkdtemp())  # MocoTrack writes its tracked-states file to the working folder

model = osim.ModelProcessor(os.path.join(ref, "subject01_simbody.osim"))
model.append(osim.ModOpRemoveMuscles())
model.append(osim.ModOpAddReserves(100.0))
model.append(osim.ModOpAddExternalLoads(os.path.join(pipe, "subject01_walk1_grf.xml")))

states = osim.TableProcessor(os.path.join(ref, "subject01_walk1_ik.mot"))
states.append(osim.TabOpLowPassFilter(6.0))
states.append(osim.TabOpUseAbsoluteStateNames())

track = osim.MocoTrack()
track.setName("subject01_torque_tracking")
track.setModel(model)
track.setStatesReference(states)
track.set_states_global_tracking_weight(1.0)
track.set_allow_unused_references(True)
track.set_track_reference_position_derivatives(True)
track.set_apply_tracked_states_to_guess(True)
track.set_initial_time(t0)
track.set_final_time(t1)
track.set_mesh_interval((t1 - t0) / n)
track.set_control_effort_weight(0.001)
study = track.initialize()
solver = osim.MocoCasADiSolver.safeDownCast(study.updSolver())
solver.set_optim_convergence_tolerance(1e-6)
solver.set_optim_constraint_tolerance(1e-6)
solver.set_optim_max_iterations(3000)
solver.set_parallel(0 if threads <= 1 else threads)

start = time.time()
sol = study.solve()
wall = time.time() - start
sol.unseal()
res = {
    "tool": "OpenSim Moco %s (MocoCasADiSolver, Ipopt)" % osim.__version__,
    "window_s": [t0, t1],
    "mesh_intervals": n,
    "threads": threads,
    "success": bool(sol.success()),
    "status": sol.getStatus(),
    "iterations": int(sol.getNumIterations()),
    "solver_duration_s": float(sol.getSolverDuration()),
    "wall_s": wall,
    "objective": float(sol.getObjective()),
}
with open(out, "w") as f:
    json.dump(res, f, indent=1)
print(json.dumps(res))
