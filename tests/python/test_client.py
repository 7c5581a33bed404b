"""The Pythonic API against the real daemon: sessions, numpy in and out, fields, wakes,
checkpoints, context managers."""
import math

import numpy as np
import pytest

import vortexd
from conftest import small_wing

WIND = [30.0 * math.cos(math.radians(5)), 0.0, 30.0 * math.sin(math.radians(5))]


def test_server_info(client):
    info = client.server_info()
    assert info.api == "vortexd.v1"
    assert info.max_sessions == 8 and info.max_saved_states == 4  # the fixture's flags


def test_steps_advance_clock_and_index_and_give_lift(client):
    with client.create_session([small_wing()], density=1.2, label="api") as s:
        assert (s.time, s.step_index) == (0.0, 0)
        s.set_wind(np.array(WIND))
        r1 = s.step(0.01)
        r2 = s.step(0.02)
        assert r2.step_index == 2 == s.step_index
        assert r2.time == pytest.approx(0.03, abs=1e-15) and s.time == r2.time
        load = r2.load("wing")
        assert load.body == "wing" and load.force.shape == (3,) and load.force.dtype == np.float64
        assert load.force[2] > 100.0, "lift is up (z) for wind from below"
        assert 0.2 < load.cl < 0.5 and load.cl == load.coefficients.cl
        assert not r2.replayed and r2.summary.converged and r2.summary.iterations > 0
        with pytest.raises(ValueError):
            load.force[0] = 1.0  # frozen result
        assert r1.load("wing").force[2] != load.force[2]
        with pytest.raises(KeyError):
            r2.load("nope")


def test_context_manager_closes_the_session(client):
    with client.create_session([small_wing()]) as s:
        sid = s.id
        assert sid in [i.session_id for i in client.list_sessions()]
    assert s.closed
    assert sid not in [i.session_id for i in client.list_sessions()]
    with pytest.raises(RuntimeError):
        s.step(0.01)


def test_context_manager_closes_on_exception_and_keeps_it(client):
    with pytest.raises(ZeroDivisionError):
        with client.create_session([small_wing()]) as s:
            sid = s.id
            1 / 0
    assert sid not in [i.session_id for i in client.list_sessions()]


def test_attach_and_list(client, daemon):
    with client.create_session([small_wing()], label="attach-me") as s:
        s.set_wind(WIND)
        s.step(0.01)
        with vortexd.Client(daemon.address) as other:
            t = other.attach(s.id)
            assert t.step_index == 1 and t.info.label == "attach-me"
            assert t.info.bodies == ("wing",) and t.info.panels == s.info.panels > 0
            t.step(0.01)  # steps the same session
            t.step(0.01)
        with pytest.raises(vortexd.Aborted):
            s.step(0.01)  # our index is two behind: ABORTED, as the contract says
    with pytest.raises(vortexd.NotFound):
        client.attach("no-such-session")


def test_panel_fields_and_wake_as_numpy(client):
    with client.create_session([small_wing()], density=1.2,
                               wake=vortexd.WakeOptions(mode="prescribed")) as s:
        s.set_wind(WIND)
        for _ in range(4):
            s.step(0.01)
        snap = s.get_loads(panel_fields=True, wake_geometry=True)
        assert snap.step_index == 4 and snap.time == s.time
        f = snap.fields["wing"]
        p = s.info.panels
        assert f.corners.shape == (p, 4) and f.corners.dtype == np.int32 and f.panels == p
        assert f.cp.shape == f.pressure.shape == f.doublet.shape == f.source.shape == (p,)
        assert f.velocity.shape == (p, 3) and f.nodes.shape[1] == 3
        assert f.corners.max() < f.nodes.shape[0] and f.corners.min() >= -1
        # p - p_inf = q cp with q of the freestream at rest: consistent fields
        q = 0.5 * 1.2 * 30.0 ** 2
        np.testing.assert_allclose(f.pressure, q * f.cp, rtol=1e-9, atol=1e-9)
        # integrating -p n dA over the panels gives the reported force (lift, z)
        nodes = f.nodes
        force = np.zeros(3)
        for c, pr in zip(f.corners, f.pressure):
            pts = nodes[c[c >= 0]]
            area_vec = 0.5 * sum(np.cross(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts)))
            force -= pr * area_vec
        np.testing.assert_allclose(force, snap.load("wing").force, rtol=2e-2, atol=5.0)
        w = snap.wakes["wing"]
        assert w.rows >= 1 and w.nodes.shape == (w.rows + 1, w.slots, 3)
        assert w.strength.shape == (w.rows, w.segment_slots.shape[0])
        assert w.segment_slots.max() < w.slots
        # the wake trails downwind of the trailing edge (x > chord) and the newest row is at the TE
        assert w.nodes[-1, :, 0].min() > w.nodes[0, :, 0].max()
        assert abs(w.nodes[0, :, 0].mean() - 1.0) < 0.2
        # without the flags: empty dicts
        plain = s.get_loads()
        assert plain.fields == {} and plain.wakes == {}
        assert np.array_equal(plain.load("wing").force, snap.load("wing").force)


def test_save_restore_is_bit_identical(client):
    with client.create_session([small_wing()], density=1.2) as s:
        s.set_wind(WIND)
        s.step(0.01)
        cp = s.save()
        assert (cp.step_index, cp.saved_states) == (1, 1) and cp.time == s.time
        first = [s.step(0.01).load("wing").force.copy() for _ in range(3)]
        s.set_body("wing", velocity=[0.0, 0.0, 2.0])  # a different branch
        s.step(0.01)
        info = s.restore(cp)
        assert info.step_index == 1 == s.step_index and s.time == cp.time
        s.set_body("wing", velocity=[0.0, 0.0, 0.0])
        again = [s.step(0.01).load("wing").force.copy() for _ in range(3)]
        for a, b in zip(first, again):
            assert a.tobytes() == b.tobytes()
        s.restore(cp, discard=True)
        with pytest.raises(vortexd.NotFound, match="checkpoint"):
            s.restore(cp)


def _flight(k):
    return {"wing": vortexd.BodyState(position=(0.1 * k, 0.0, 0.0), velocity=[0.0, 0.2, 0.3 * k],
                                      angular_velocity=[0.0, 0.02 * k, 0.0])}


def test_one_call_step_and_restore_before_step(client):
    """Step(bodies=, wind=) gives the bits of SetState + Step; a failing one changes nothing;
    restore_before_step takes the last step back and the retried step equals a fresh one."""
    with client.create_session([small_wing()], density=1.2) as two, \
            client.create_session([small_wing()], density=1.2) as one:
        for k in range(3):
            two.set_state(wind=WIND, bodies=_flight(k))
            a = two.step(0.01)
            b = one.step(0.01, wind=WIND, bodies=_flight(k))
            assert a.load("wing").force.tobytes() == b.load("wing").force.tobytes()
            assert a.load("wing").moment.tobytes() == b.load("wing").moment.tobytes()
        assert one.step_index == 3
        with pytest.raises(vortexd.InvalidArgument, match="unknown body 'nope'"):
            one.step(0.01, bodies={"nope": vortexd.BodyState(velocity=[1.0, 0.0, 0.0])})
        with pytest.raises(vortexd.InvalidArgument, match=r"bodies\[0\]\.velocity"):
            one.step(0.01, bodies={"wing": vortexd.BodyState(velocity=[math.nan, 0.0, 0.0])})
        with pytest.raises(vortexd.InvalidArgument, match="dt"):
            one.step(0.0, wind=[1.0, 2.0, 3.0], bodies=_flight(9))
        assert one.step_index == 3
        # Nothing of the failed calls was applied: the next steps still agree.
        before = one.get_loads(panel_fields=True, wake_geometry=True)
        rejected = one.step(0.02, bodies=_flight(3))
        assert rejected.step_index == 4
        with pytest.raises(vortexd.FailedPrecondition, match="before_step = 3"):
            one.restore_before_step(2)
        info = one.restore_before_step(3)
        assert info.step_index == 3 == one.step_index
        after = one.get_loads(panel_fields=True, wake_geometry=True)
        assert after.fields["wing"].doublet.tobytes() == before.fields["wing"].doublet.tobytes()
        assert after.wakes["wing"].nodes.tobytes() == before.wakes["wing"].nodes.tobytes()
        two.set_state(bodies=_flight(3))
        a = two.step(0.01)
        b = one.step(0.01, bodies=_flight(3))
        assert not b.replayed
        assert a.load("wing").force.tobytes() == b.load("wing").force.tobytes()


def test_body_state_inputs(client):
    with client.create_session([small_wing()], density=1.2) as s:
        s.set_wind(WIND)
        s.set_body("wing", vortexd.BodyState(position=(1.0, 2.0, 3.0),
                                             attitude=np.array([1.0, 0.0, 0.0, 0.0])))
        r = s.step(0.01, moment_points={"wing": [1.0, 2.0, 3.0]})
        assert np.array_equal(r.load("wing").reference_point, [1.0, 2.0, 3.0])
        with pytest.raises(ValueError, match="position"):
            s.set_body("wing", position=[1.0, 2.0])
        with pytest.raises(ValueError, match="attitude"):
            s.set_body("wing", attitude=[1.0, 0.0, 0.0])
        with pytest.raises(ValueError, match="wind"):
            s.set_wind([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]])


def test_deformation_modes_and_node_positions(client):
    surf = vortexd.wing(naca="0012", span=6.0, root_chord=1.0, airfoil_panels=16,
                        spanwise_panels=8)
    with client.create_session([vortexd.body("kite", [surf], modes={"steer": 0.1})],
                               density=1.2) as s:
        s.set_wind(WIND)
        base = s.step(0.01).load("kite")
        snap = s.get_loads(panel_fields=True)
        nodes_w = snap.fields["kite"].nodes.copy()  # W = B (body at the origin, unrotated)
    with client.create_session([vortexd.body("kite", [surf], modes={"steer": 0.1})],
                               density=1.2) as s:
        s.set_wind(WIND)
        s.set_body("kite", mode_amplitudes={"steer": 1.0})
        steered = s.step(0.01).load("kite")
        assert steered.force[1] != base.force[1]
    with client.create_session([vortexd.body("kite", [surf])], density=1.2) as s:
        s.set_wind(WIND)
        s.set_body("kite", node_positions=nodes_w)  # the same nodes: the same loads
        same = s.step(0.01).load("kite")
        assert same.force.tobytes() == base.force.tobytes()


def test_deformation_rates_by_mode_and_by_node(client):
    surf = vortexd.wing(naca="0012", span=6.0, root_chord=1.0, airfoil_panels=16,
                        spanwise_panels=8)
    spec = vortexd.body("kite", [surf], modes={"steer": 0.1})
    with client.create_session([spec], density=1.2) as s:  # the mode's displacement per node
        s.set_wind(WIND)
        s.step(0.01)
        rest = s.get_loads(panel_fields=True).fields["kite"].nodes
        s.set_body("kite", mode_amplitudes={"steer": 1.0})
        s.step(0.01)
        mode = s.get_loads(panel_fields=True).fields["kite"].nodes - rest  # W = B here
    forces = {}
    for how, rates in (("still", {}), ("mode", {"mode_rates": {"steer": 3.0}}),
                       ("nodes", {"node_velocities": 3.0 * mode})):
        with client.create_session([spec], density=1.2) as s:
            s.set_wind(WIND)
            s.step(0.01)
            s.set_body("kite", mode_amplitudes={"steer": 1.0}, **rates)
            forces[how] = s.step(0.01).load("kite").force
    assert not np.allclose(forces["mode"], forces["still"], rtol=1e-6, atol=0)
    np.testing.assert_allclose(forces["nodes"], forces["mode"], rtol=1e-9)
    with client.create_session([spec], density=1.2) as s:
        with pytest.raises(vortexd.InvalidArgument, match="mode_rates and node_velocities"):
            s.set_body("kite", mode_rates={"steer": 1.0}, node_velocities=np.zeros((3, 3)))


def test_mesh_builder_round_trips_geometry(client):
    # a closed box (non-lifting): 8 nodes, 6 quads with outward normals, as the proto asks
    n = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                  [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], dtype=float)
    quads = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4],
                      [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]])
    box = vortexd.body("box", [vortexd.mesh(n, quads)], reference=vortexd.Reference(area=1.0))
    with client.create_session([box]) as s:
        s.set_wind([10.0, 0.0, 0.0])
        s.step(0.01)
        f = s.get_loads(panel_fields=True).fields["box"]
        assert np.array_equal(f.nodes, n) and np.array_equal(f.corners, quads)
    with pytest.raises(ValueError, match="corners"):
        vortexd.mesh(n, quads[:, :2])
    # each face on a patch of its own (a box's faces meet at sharp edges): a different surface
    # velocity fit, the same geometry; one label per panel or the builder refuses
    faces = vortexd.body("box", [vortexd.mesh(n, quads, patches=np.arange(6))],
                         reference=vortexd.Reference(area=1.0))
    assert list(faces.surfaces[0].mesh.patches) == list(range(6))
    with client.create_session([box]) as one, client.create_session([faces]) as six:
        for s in (one, six):
            s.set_wind([10.0, 0.0, 0.0])
            s.step(0.01)
        cp_one = one.get_loads(panel_fields=True).fields["box"].cp
        cp_six = six.get_loads(panel_fields=True).fields["box"].cp
        assert not np.allclose(cp_one, cp_six)
    with pytest.raises(ValueError, match="patches"):
        vortexd.mesh(n, quads, patches=[0, 1])


def test_builder_rejects_unknown_enum_names():
    with pytest.raises(ValueError, match="spacing"):
        vortexd.wing(naca="0012", span=1, root_chord=1, spacing="log")
    with pytest.raises(ValueError, match="exactly one"):
        vortexd.wing(naca="0012", dat_text="x", span=1, root_chord=1)
    with pytest.raises(ValueError, match="mode"):
        vortexd.WakeOptions(mode="frozen").to_proto()


def test_closed_client_refuses_calls(daemon):
    c = vortexd.Client(daemon.address)
    c.close()
    with pytest.raises(RuntimeError, match="closed"):
        c.server_info()


def test_solve_steady_is_a_steady_step(client):
    # the paper's wing at 10 deg: vortexd-solve's steady CL (0.7616), time kept, index advanced
    surf = vortexd.wing(naca="0012", span=6.0, root_chord=1.0, airfoil_panels=32,
                        spanwise_panels=40, spacing="uniform")
    a = math.radians(10.0)
    with client.create_session([vortexd.body("wing", [surf])], density=1.2) as s:
        r = s.solve_steady(wind=[30.0 * math.cos(a), 0.0, 30.0 * math.sin(a)])
        assert r.step_index == 1 and r.time == 0.0 and s.step_index == 1
        cl = r.load("wing").coefficients.cl
        assert cl == pytest.approx(0.76158, abs=1e-4)
        nxt = s.step(0.01)  # an unsteady step continues from the steady wake
        assert nxt.step_index == 2
        assert nxt.load("wing").coefficients.cl == pytest.approx(cl, rel=0.003)


def _cube_sphere(n):
    """A closed cube-sphere of radius 1 m: 6 n x n quads, counter-clockwise seen from outside."""
    nodes, index, quads = [], {}, []

    def node(p):
        key = tuple(np.round(p, 12))
        if key not in index:
            index[key] = len(nodes)
            nodes.append(np.asarray(p, dtype=float) / np.linalg.norm(p))
        return index[key]

    g = np.linspace(-1.0, 1.0, n + 1)
    for axis in range(3):
        for sign in (1.0, -1.0):
            u_axis, v_axis = (axis + 1) % 3, (axis + 2) % 3
            for i in range(n):
                for j in range(n):
                    ids = []
                    for di, dj in ((0, 0), (1, 0), (1, 1), (0, 1)):
                        p = np.zeros(3)
                        p[axis], p[u_axis], p[v_axis] = sign, g[i + di], g[j + dj]
                        ids.append(node(p))
                    quads.append(ids if sign > 0 else ids[::-1])
    return np.array(nodes), np.array(quads)


def test_time_order_two_is_a_second_order_dphi_dt(client):
    # a sphere oscillating in still air, U(t) = U0 sin(w t): the potential-flow force is the
    # added mass's, F = -(rho V / 2) dU/dt. With time_order 2 its time error is second order;
    # the first-order default's is first order. 3 is refused.
    nodes, quads = _cube_sphere(6)
    sphere = vortexd.body("sphere", [vortexd.mesh(nodes, quads)],
                          reference=vortexd.Reference(area=math.pi))
    rho, u0, omega, t_end = 1.2, 1.0, 2.0 * math.pi, 0.3

    def error(order, dt):
        with client.create_session([sphere], density=rho,
                                   solver=vortexd.SolverOptions(time_order=order)) as s:
            s.set_wind([0.0, 0.0, 0.0])
            t = 0.0
            for _ in range(int(round(t_end / dt))):
                te = t + dt  # the pose and velocity at the solve's time, exactly
                u = u0 * math.sin(omega * te)
                x = u0 / omega * (1.0 - math.cos(omega * te))
                s.set_body("sphere", position=[x - dt * u, 0.0, 0.0], velocity=[u, 0.0, 0.0])
                r = s.step(dt)
                t = te
            exact = -0.5 * rho * (4.0 / 3.0 * math.pi) * u0 * omega * math.cos(omega * t)
            return abs(r.load("sphere").force[0] - exact)

    # measured (N, of an amplitude of 15.8 N): order 1: 1.01 / 0.54 at dt = 0.02 / 0.01 s (first
    # order); order 2: 0.052 / 0.065, the mesh's own error (6 x 6 panels per face)
    e = {order: [error(order, dt) for dt in (0.02, 0.01)] for order in (1, 2)}
    print("force error (dt 0.02, 0.01):", e)
    assert 0.4 < e[1][1] / e[1][0] < 0.6, e
    assert e[2][0] < 0.1 * e[1][0] and e[2][1] < 0.25 * e[1][1], e
    with pytest.raises(vortexd.VortexdError, match="time_order = 3"):
        client.create_session([sphere], solver=vortexd.SolverOptions(time_order=3))
