#!/usr/bin/env bash
# Runs the container image built by deploy/docker/build-local.sh for real and checks it from the
# host: the image's entrypoint as the image's non-root user with a data volume mounted (buildah
# run --isolation chroot, the host's network: podman run fails here, crun: "cgroups in hybrid
# mode not supported"), the health probe, a session with steps over the port, SIGTERM (drain,
# exit 0), and a restart on the same volume that recovers the session.
# Usage: tests/deploy/run_image.sh BUILD_BIN [TAG]   (BUILD_BIN: vortexd-health on the host)
set -euo pipefail
bin=$1 tag=${2:-localhost/vortexd:test}
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
work=$(mktemp -d)
ctr=""
cleanup() {
  [ -n "$ctr" ] && buildah rm "$ctr" >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT

buildah inspect --type image "$tag" >/dev/null || { echo "run_image: no image $tag (deploy/docker/build-local.sh)"; exit 1; }
user=$(buildah inspect --type image --format '{{.OCIv1.Config.User}}' "$tag")
entrypoint=$(buildah inspect --type image --format '{{range .OCIv1.Config.Entrypoint}}{{.}} {{end}}' "$tag")
[ "${user%%:*}" != "0" ] && [ -n "$user" ] || { echo "run_image: the image runs as '$user'"; exit 1; }
echo "run_image: $tag, user $user, entrypoint: $entrypoint"
size=$(buildah images --format '{{.Size}}' "$tag" | head -1)
echo "run_image: image size $size"

mkdir -p "$work/data"
chown "${user%%:*}:${user##*:}" "$work/data"
chmod 0750 "$work/data"
port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
mport=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
ctr=$(buildah from --quiet "$tag")

# The entrypoint with the arguments a `docker run IMAGE ARGS` would append: loopback ports.
start() {
  # shellcheck disable=SC2086
  buildah run --isolation chroot --user "$user" -v "$work/data:/var/lib/vortexd" "$ctr" -- \
    $entrypoint --listen "127.0.0.1:$port" --metrics-listen "127.0.0.1:$mport" \
    > "$work/daemon-$1.log" 2>&1 &
  runner=$!
  local t0 t1
  t0=$(date +%s.%N)
  for _ in $(seq 1 300); do
    if "$bin/vortexd-health" "127.0.0.1:$port" --timeout 1 >/dev/null 2>&1; then
      t1=$(date +%s.%N)
      echo "run_image: run $1: SERVING after $(echo "$t1 - $t0" | bc) s"
      return 0
    fi
    kill -0 "$runner" 2>/dev/null || { echo "run_image: the daemon exited:"; cat "$work/daemon-$1.log"; exit 1; }
    sleep 0.1
  done
  echo "run_image: not SERVING after 30 s"; cat "$work/daemon-$1.log"; exit 1
}

stop() {
  local pid
  pid=$(pgrep -f -- "--listen 127.0.0.1:$port" | grep -v "^$runner\$" | while read -r p; do
          [ "$(ps -o comm= -p "$p")" = "vortexd" ] && echo "$p"; done | head -1)
  [ -n "$pid" ] || { echo "run_image: no vortexd process"; exit 1; }
  [ "$(ps -o uid= -p "$pid" | tr -d ' ')" = "${user%%:*}" ] || { echo "run_image: vortexd runs as uid $(ps -o uid= -p "$pid")"; exit 1; }
  kill -TERM "$pid"
  local status=0
  wait "$runner" || status=$?
  echo "run_image: run $1: SIGTERM -> exit $status"
  [ "$status" = 0 ] || { cat "$work/daemon-$1.log"; exit 1; }
}

start 1
PYTHONPATH="$repo/client/python" /usr/bin/python3 - "127.0.0.1:$port" "$work/session" <<'PY'
import sys
import vortexd
address, out = sys.argv[1], sys.argv[2]
with vortexd.Client(address) as c:
    surf = vortexd.wing(naca="0012", span=4.0, root_chord=1.0, airfoil_panels=12, spanwise_panels=6)
    s = c.create_session([vortexd.body("wing", [surf])], label="container")
    s.set_wind([10.0, 0.0, 0.7])
    for _ in range(5):
        r = s.step(0.02)
    cl = r.load("wing").coefficients.cl
    assert s.step_index == 5 and 0.2 < cl < 0.6, (s.step_index, cl)
    open(out, "w").write(f"{s.id} {cl!r}\n")
    print(f"run_image: session {s.id}: 5 steps, CL {cl:.5f}")
PY
stop 1
start 2
PYTHONPATH="$repo/client/python" /usr/bin/python3 - "127.0.0.1:$port" "$work/session" <<'PY'
import sys
import vortexd
address, saved = sys.argv[1], open(sys.argv[2]).read().split()
sid, cl = saved[0], float(saved[1])
with vortexd.Client(address) as c:
    infos = {i.session_id: i for i in c.list_sessions()}
    assert sid in infos, f"session {sid} not recovered: {list(infos)}"
    assert infos[sid].step_index == 5 and infos[sid].label == "container", infos[sid]
    s = c.attach(sid)
    got = s.get_loads().load("wing").coefficients.cl
    assert got == cl, (got, cl)
    s.step(0.02)
    print(f"run_image: recovered {sid} at step 5 (CL {got:.5f}, bit for bit), stepped to {s.step_index}")
PY
stop 2
echo "run_image: OK"
