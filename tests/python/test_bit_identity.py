"""The Python client gives the same loads as the C++ client for the same calls, to the last bit.

The C++ side is vortexd_py_reference (tests/python/reference_client.cpp, ``loads`` mode): it
runs a fixed call sequence through vortexd::client and prints every double as a hex float.
:func:`run_python_sequence` makes the same calls through the Python client, on a session of the
same daemon; every value is compared by its bits (float.hex), not with a tolerance."""
import subprocess

import pytest

import vortexd
from conftest import REFERENCE_CLIENT

FIELDS = 18  # force, moment, reference point (3 each), q, CL CD CY Cl Cm Cn CL_t CDi_t


def row(tag, time, step_index, loads):
    out = []
    for l in loads:
        c = l.coefficients
        values = [*l.force, *l.moment, *l.reference_point, l.dynamic_pressure, c.cl, c.cd, c.cy,
                  c.cl_roll, c.cm, c.cn, c.cl_trefftz, c.cdi_trefftz]
        out.append((tag, float(time).hex(), str(step_index), l.body,
                    *(float(v).hex() for v in values)))
    return out


def run_python_sequence(client):
    """The sequence of reference_client.cpp::run_loads, call for call."""
    wake = vortexd.pb.WakeOptions(max_rows=30)
    wing = vortexd.body("wing", [vortexd.wing(naca="2412", span=6.0, root_chord=1.0,
                                              tip_chord=0.6, airfoil_panels=16,
                                              spanwise_panels=12, root_twist_deg=2.0)],
                        modes={"steer": 0.05})
    tail = vortexd.body("tail", [vortexd.wing(naca="0012", span=2.0, root_chord=0.5,
                                              airfoil_panels=16, spanwise_panels=6)])
    rows = []
    with client.create_session([wing, tail], density=1.2, wake=wake,
                               label="bit-identity") as s:
        s.set_wind([29.5, 0.3, 5.2])
        s.set_body("wing", position=[0.1, -0.2, 0.3], velocity=[0.5, 0.0, -0.2],
                   angular_velocity=[0.0, 0.1, 0.0],
                   attitude=[0.9987502603949663, 0.0, 0.04997916927067833, 0.0],
                   mode_amplitudes={"steer": 0.3})
        s.set_body("tail", position=[4.0, 0.0, 0.5])
        for dt in (0.01, 0.004, 0.02, 1e-5, 0.01):
            r = s.step(dt)
            rows += row("step", r.time, r.step_index, r.loads)
        cp = s.save()
        s.set_body("wing", velocity=[0.0, 0.0, 1.5])
        r = s.step(0.01)
        rows += row("branch", r.time, r.step_index, r.loads)
        s.restore(cp)
        r = s.step(0.01)
        rows += row("restored", r.time, r.step_index, r.loads)
        rows += row("loads", s.time, s.step_index, s.loads())
    return rows


def parse(text):
    rows = []
    for line in text.splitlines():
        parts = line.split()
        assert len(parts) == 4 + FIELDS, line
        tag, time, index, body, *values = parts
        # normalise C's %a spelling to Python's float.hex (both exact)
        rows.append((tag, float.fromhex(time).hex(), index, body,
                     *(float.fromhex(v).hex() for v in values)))
    return rows


def test_same_bits_as_the_cpp_client(daemon, client):
    cpp = subprocess.run([REFERENCE_CLIENT, "loads", daemon.address], capture_output=True,
                         text=True, timeout=300)
    assert cpp.returncode == 0, cpp.stderr
    expected = parse(cpp.stdout)
    got = run_python_sequence(client)
    assert len(expected) == len(got) == 2 * 8  # 8 records x 2 bodies
    mismatches = [(e, g) for e, g in zip(expected, got) if e != g]
    assert not mismatches, f"{len(mismatches)} rows differ; first: {mismatches[0]}"
    # the sequence is not degenerate: the branch differs from the restored step, which
    # equals itself on both sides; forces are non-zero
    by_tag = {(r[0], r[3]): r for r in got}
    assert by_tag[("branch", "wing")][4:] != by_tag[("restored", "wing")][4:]
    assert by_tag[("restored", "wing")][4:] == by_tag[("loads", "wing")][4:]
    assert float.fromhex(by_tag[("restored", "wing")][6]) > 100.0  # lift, N
    print(f"bit-identical: {len(got)} rows x {FIELDS} doubles")
