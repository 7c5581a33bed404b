// A test hook in the Step handler: lets a test stop a Step at a known point (for example until
// the client's deadline has passed) instead of guessing with sleeps.
//
// Contract
// - The service calls the hook (when one is set; the vortexd binary never sets one) on the
//   thread of the Step call, at these points, with the call's grpc::ServerContextBase (null for an
//   in-process invoke()):
//     kStarted      the session is locked for the call and the request checked; the session
//                   has not started to step (nothing of it has changed yet).
//     kCancelCheck  each time the session or the solver asks whether the call was cancelled
//                   (between solver phases and just before the commit), before
//                   ServerContextBase::IsCancelled() is read. Only for calls with a context.
//     kCommitted    Session::step returned: the step is committed (or answered from the stored
//                   result of a retry); the answer has not been sent yet.
// - The hook may block (the call waits; other sessions are served). An exception it throws
//   makes the call INTERNAL, like any other exception of a handler.
#pragma once

#include <functional>

namespace grpc {
class ServerContextBase;
}

namespace vortexd::daemon {

enum class StepPoint { kStarted, kCancelCheck, kCommitted };

using StepHook = std::function<void(StepPoint point, const grpc::ServerContextBase* context)>;

}  // namespace vortexd::daemon
