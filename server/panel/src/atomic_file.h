// Atomic replacement of a file (the VTK writers): a reader sees the old file or the new one,
// never a part of it.
#pragma once

#include <string>
#include <string_view>

namespace vortexd::panel::detail {

/// Writes content to path + ".tmp" and renames it onto path. On failure removes the temporary
/// file, leaves path as it was and throws std::runtime_error "cannot write <what> '<path>': ...".
void write_file_atomically(const std::string& path, std::string_view content,
                           const std::string& what);

}  // namespace vortexd::panel::detail
