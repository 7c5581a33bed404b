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

std::size_t Workspace::memory_bytes() const {
  if (!impl_) return 0;
  const auto of = [](const Eigen::MatrixXd& m) {
    return static_cast<std::size_t>(m.size()) * sizeof(double);
  };
  const auto lu = [&](const std::shared_ptr<detail::BlockLU>& f) {
    return f ? of(f->storage) + of(f->inverse) : std::size_t{0};
  };
  std::size_t n = of(impl_->work);
  for (const detail::BodyCache& c : impl_->cache) {
    n += c.bytes() + lu(c.lu) + (c.rest_lu != c.lu ? lu(c.rest_lu) : 0);
    for (const auto& [k, e] : c.table.entries) n += e->blocks.bytes() + lu(e->lu);
  }
  return n;
}

}  // namespace vortexd::panel
