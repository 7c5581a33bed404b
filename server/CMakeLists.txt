# server/: the panel engine (a library with no gRPC dependency), its command-line tools and,
# later, the vortexd daemon.
add_subdirectory(panel)
add_subdirectory(tools)
