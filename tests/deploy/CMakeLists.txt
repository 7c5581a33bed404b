# Deploy tests (deploy/README.md): the systemd unit, the container image, the Kubernetes
# manifests, the nginx router with three real replicas, metrics and the health probe. Python
# tests run with Debian's /usr/bin/python3 (python3-grpcio, python3-yaml), not a pyenv one.
set(_py /usr/bin/python3)
set(_here ${CMAKE_CURRENT_SOURCE_DIR})
set(_deploy ${PROJECT_SOURCE_DIR}/deploy)
find_program(VORTEXD_NGINX nginx PATHS /usr/sbin /usr/local/sbin)
find_program(VORTEXD_SYSTEMD_ANALYZE systemd-analyze)
find_program(VORTEXD_KUBECTL kubectl)

if(TARGET vortexd AND TARGET vortexd-health)
  add_test(NAME Deploy.MultiReplica
           COMMAND ${_py} ${_here}/test_multi_replica.py --vortexd $<TARGET_FILE:vortexd> --nginx ${VORTEXD_NGINX}
                   --sessions 30 --steps 3)
  add_test(NAME Deploy.SystemdNotify
           COMMAND ${_py} ${_here}/test_systemd_notify.py --vortexd $<TARGET_FILE:vortexd>
                   --health $<TARGET_FILE:vortexd-health>)
  add_test(NAME Deploy.MetricsAndHealthProbe
           COMMAND ${_py} ${_here}/test_metrics.py --vortexd $<TARGET_FILE:vortexd> --health $<TARGET_FILE:vortexd-health>)
  set_tests_properties(Deploy.MultiReplica Deploy.SystemdNotify Deploy.MetricsAndHealthProbe PROPERTIES TIMEOUT 60)
endif()

if(TARGET vortexd AND TARGET vortexd-health)
  add_test(NAME Deploy.SystemdUnit
           COMMAND ${_py} ${_here}/test_systemd_unit.py --vortexd $<TARGET_FILE:vortexd>
                   --health $<TARGET_FILE:vortexd-health> --systemd-analyze ${VORTEXD_SYSTEMD_ANALYZE})
  set_tests_properties(Deploy.SystemdUnit PROPERTIES TIMEOUT 60)
endif()

if(TARGET vortexd AND TARGET vortexd-health)
  # The container image, statically (no docker engine in CI); needs the built binaries.
  add_test(NAME Deploy.Dockerfile
           COMMAND ${_py} ${_here}/test_dockerfile.py --build-dir $<TARGET_FILE_DIR:vortexd>/..)
  set_tests_properties(Deploy.Dockerfile PROPERTIES TIMEOUT 60)
endif()

# The container image built and run for real (issue 18): deploy/docker/build-local.sh (buildah on
# a Debian base made by mmdebstrap, 3.4 min on 2 cores: the image's build stage compiles
# the daemon from scratch) and tests/deploy/run_image.sh (about 3 s). Too long for CI's budget,
# so off by default: -DVORTEXD_TEST_CONTAINER=ON registers it where buildah and mmdebstrap are
# installed (root needed).
option(VORTEXD_TEST_CONTAINER "Build and run the container image with buildah in CTest" OFF)
find_program(VORTEXD_BUILDAH buildah)
find_program(VORTEXD_MMDEBSTRAP mmdebstrap)
if(VORTEXD_TEST_CONTAINER AND VORTEXD_BUILDAH AND VORTEXD_MMDEBSTRAP AND TARGET vortexd-health)
  add_test(NAME Deploy.ContainerImage
           COMMAND bash -c "'${PROJECT_SOURCE_DIR}/deploy/docker/build-local.sh' && '${_here}/run_image.sh' '$<TARGET_FILE_DIR:vortexd-health>'")
  set_tests_properties(Deploy.ContainerImage PROPERTIES TIMEOUT 2400 RUN_SERIAL TRUE)
endif()

# The Kubernetes manifests, statically (no cluster in CI). kubectl is optional (Debian 12's
# kubernetes-client is 1.20): when found, its `kubectl kustomize` rendering is validated too.
set(_kubectl_args "")
if(VORTEXD_KUBECTL)
  set(_kubectl_args --kubectl ${VORTEXD_KUBECTL})
endif()
add_test(NAME Deploy.K8sManifests COMMAND ${_py} ${_here}/test_k8s.py --nginx ${VORTEXD_NGINX} ${_kubectl_args})
set_tests_properties(Deploy.K8sManifests PROPERTIES TIMEOUT 60)
