#!/usr/bin/env bash
# Builds deploy/docker/Dockerfile with buildah where no registry is reachable: the Debian 12 base
# image is made here from Debian's own packages (mmdebstrap) and stored locally under the name
# the Dockerfile's FROM asks for (docker.io/library/debian:bookworm), so the Dockerfile stays as
# it is for real registries. Needs root, buildah and mmdebstrap (Debian packages); the build
# runs with chroot isolation (no container runtime needed) and reaches the Debian mirror of
# /etc/apt/sources.list.d/debian.sources through the host's network.
# Usage: deploy/docker/build-local.sh [TAG]   (default localhost/vortexd:test)
set -euo pipefail
cd "$(dirname "$0")/../.."
tag=${1:-localhost/vortexd:test}
base=docker.io/library/debian:bookworm
for tool in buildah mmdebstrap; do
  command -v "$tool" >/dev/null || { echo "build-local: $tool is missing (apt-get install buildah mmdebstrap)" >&2; exit 2; }
done
if ! buildah inspect --type image "$base" >/dev/null 2>&1; then
  echo "build-local: making $base with mmdebstrap"
  tar=$(mktemp --suffix=.tar)
  trap 'rm -f "$tar"' EXIT
  mmdebstrap --quiet --variant=apt --format=tar bookworm "$tar" \
    "deb http://deb.debian.org/debian bookworm main" \
    "deb http://deb.debian.org/debian bookworm-updates main" \
    "deb http://deb.debian.org/debian-security bookworm-security main"
  ctr=$(buildah from scratch)
  buildah add --quiet "$ctr" "$tar" / >/dev/null
  buildah config --cmd /bin/bash --env PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin "$ctr"
  buildah commit --quiet "$ctr" "$base" >/dev/null
  buildah rm "$ctr" >/dev/null
fi
echo "build-local: building $tag from deploy/docker/Dockerfile"
buildah bud --isolation chroot --pull=never --layers=false -f deploy/docker/Dockerfile -t "$tag" .
buildah images --format '{{.Name}}:{{.Tag}} {{.Size}}' "$tag"
