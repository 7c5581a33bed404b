#!/usr/bin/python3
"""Writes the seed corpus of fuzz_service (tests/fuzz/corpus): one file per seed, byte 0 the
selector (RPC index | 0x10 for the live session), then the serialised request. Deterministic;
rerun after changing the seeds: /usr/bin/python3 tests/fuzz/make_corpus.py"""
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "client", "python"))
from vortexd.v1 import vortexd_pb2 as pb  # noqa: E402

LIVE = 0x10
seeds = {}

r = pb.CreateSessionRequest(label="wing")
w = r.bodies.add(name="wing").surfaces.add().wing
w.airfoil.naca = "2412"
w.airfoil_panels = 8
w.spanwise_panels = 3
w.span = 3
w.root_chord = 1
r.bodies[0].modes.add(name="steer", steering_scale=0.2)
r.wake.max_rows = 4
seeds["create_wing"] = (0, r)

r = pb.CreateSessionRequest()
b = r.bodies.add(name="box")
m = b.surfaces.add(name="box").mesh
for x in (0, 1):
    for y in (0, 1):
        for z in (0, 1):
            m.nodes.add(x=x, y=y, z=z)
for quad in ((0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)):
    m.corners.extend(quad)
b.reference.area = 1.0
seeds["create_mesh_box"] = (0, r)

r = pb.CreateSessionRequest()
w = r.bodies.add(name="kite").surfaces.add().wing
w.airfoil.contour.x.extend([1.0, 0.5, 0.0, 0.5, 1.0])
w.airfoil.contour.y.extend([0.0, 0.06, 0.0, -0.02, 0.0])
w.airfoil_panels = 8
w.span = 4
w.spanwise_panels = 2
w.arc_radius = 3
w.root_chord = 1
w.alignment = pb.WingSpec.ALIGN_TRAILING_EDGE
w.planform = pb.WingSpec.PLANFORM_ELLIPTIC
r.solver.linear_solver = pb.SolverOptions.LINEAR_DENSE_LU
r.wake.mode = pb.WakeOptions.WAKE_PRESCRIBED
seeds["create_contour_elliptic"] = (0, r)

s = pb.SetStateRequest()
s.wind.x, s.wind.z = 20, 2
bs = s.bodies.add(body="wing")
bs.position.z = 1
bs.attitude.w, bs.attitude.x = 0.99, 0.05
bs.velocity.x = -1
bs.angular_velocity.y = 0.1
bs.mode_amplitudes["steer"] = 0.3
seeds["set_state"] = (1 | LIVE, s)
seeds["set_state_unknown_body"] = (1 | LIVE, pb.SetStateRequest(bodies=[pb.BodyState(body="nope")]))
st = pb.StepRequest(dt=0.01, step_index=0)
st.moment_points["wing"].x = 0.25
seeds["step"] = (2 | LIVE, st)
seeds["step_retry"] = (2 | LIVE, pb.StepRequest(dt=0.01, step_index=1))
seeds["get_loads_fields"] = (3 | LIVE, pb.GetLoadsRequest(panel_fields=True, wake_geometry=True))
seeds["save"] = (4 | LIVE, pb.SaveStateRequest())
seeds["restore"] = (5 | LIVE, pb.RestoreStateRequest(checkpoint_id="cp-1"))
seeds["close_unknown"] = (6, pb.CloseSessionRequest(session_id="s-1-0000000000000000"))
seeds["list"] = (7, pb.ListSessionsRequest())
seeds["info"] = (8, pb.ServerInfoRequest())

out = os.path.join(HERE, "corpus")
os.makedirs(out, exist_ok=True)
for name, (selector, message) in sorted(seeds.items()):
    with open(os.path.join(out, name), "wb") as f:
        f.write(bytes([selector]) + message.SerializeToString(deterministic=True))
print(f"{len(seeds)} seeds in {out}")
