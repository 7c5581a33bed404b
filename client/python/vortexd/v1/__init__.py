"""Generated protobuf messages (``vortexd_pb2``) and gRPC stubs (``vortexd_pb2_grpc``) of the
vortexd.v1 contract (``proto/vortexd/v1/vortexd.proto``), made by Debian's protoc and
grpc_python_plugin with ``client/python/tools/generate_stubs.py``. Do not edit the generated
files; ``tests/python/test_stubs.py`` fails when they drift from the proto."""
