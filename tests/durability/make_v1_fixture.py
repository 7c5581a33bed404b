import sys, subprocess, time, os, shutil
ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
sys.path.insert(0, os.path.join(ROOT, 'client', 'python'))
import vortexd
from vortexd import specs
d = sys.argv[1]
def daemon(data):
    if os.path.exists(d + '/port'): os.remove(d + '/port')
    p = subprocess.Popen([os.path.join(ROOT, 'build', 'release', 'bin', 'vortexd'), '--listen', '127.0.0.1:0', '--port-file', d + '/port', '--data-dir', data, '--log-level', 'warn'])
    for _ in range(200):
        if os.path.exists(d + '/port') and open(d + '/port').read().strip(): break
        time.sleep(0.05)
    return p, '127.0.0.1:' + open(d + '/port').read().strip()
p, addr = daemon(d + '/data')
with vortexd.Client(addr) as c:
    body = specs.body('wing', [specs.wing(span=4.0, root_chord=1.0, naca='0012', airfoil_panels=12, spanwise_panels=6)], modes={'steering': 0.2})
    s = c.create_session([body], label='v1-fixture')
    s.set_state(wind=[10.0, 0.0, 1.0])
    for k in range(4):
        s.set_body('wing', mode_amplitudes={'steering': 0.1 * k})
        s.step(0.05)
    cp = s.save()
    sid = s.session_id if hasattr(s, 'session_id') else s.info.session_id
p.terminate(); p.wait()
shutil.copytree(d + '/data', d + '/copy')
p, addr = daemon(d + '/copy')
with vortexd.Client(addr) as c:
    s = c.attach(sid)
    r = s.step(0.05)
    f = r.load('wing').force
    print(sid, cp.id, r.step_index, ' '.join(float(x).hex() for x in f))
p.terminate(); p.wait()
