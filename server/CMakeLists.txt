# server/: the panel engine (a library with no gRPC dependency), its command-line tools, the
# session layer (sessions, checkpoints, idempotent steps; no gRPC either) and the vortexd daemon
# (the thin gRPC layer).
add_subdirectory(panel)
add_subdirectory(tools)
if(VORTEXD_BUILD_SERVICE)
  add_subdirectory(session)
  add_subdirectory(daemon)
endif()
