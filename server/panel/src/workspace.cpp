#include "vortexd/panel/workspace.h"

#include <stdexcept>

#include "vortexd/panel/solver.h"
#include "workspace_impl.h"

namespace vortexd::panel {

Workspace::Workspace(std::shared_ptr<const Model> model)
    : impl_(std::make_unique<detail::WorkspaceImpl>()) {
  if (!model) throw std::invalid_argument("Workspace: model is null");
  impl_->cache.resize(model->bodies().size());
  impl_->model = std::move(model);
}

Workspace::Workspace(const Solver& solver) : Workspace(solver.shared_model()) {}

Workspace::~Workspace() = default;
Workspace::Workspace(Workspace&&) noexcept = default;
Workspace& Workspace::operator=(Workspace&&) noexcept = default;

const Model* Workspace::model() const { return impl_ ? impl_->model.get() : nullptr; }

}  // namespace vortexd::panel
