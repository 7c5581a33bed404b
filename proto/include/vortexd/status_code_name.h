// The canonical name of a gRPC status code ("INVALID_ARGUMENT"), for messages and logs of the
// daemon and the clients. gRPC 1.51's C++ API has no public function for it.
#pragma once

#include <grpcpp/support/status.h>

namespace vortexd {

/// "OK", "CANCELLED", ... "UNAUTHENTICATED"; "UNKNOWN_CODE" for a value outside the enum.
const char* status_code_name(grpc::StatusCode code);

}  // namespace vortexd
