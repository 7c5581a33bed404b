#include "atomic_file.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

namespace vortexd::panel::detail {

void write_file_atomically(const std::string& path, std::string_view content,
                           const std::string& what) {
  const std::string tmp = path + ".tmp";
  const std::string failed = "cannot write " + what + " '" + path + "': ";
  std::error_code ec;
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) {
      const int err = errno;
      throw std::runtime_error(failed + "cannot create '" + tmp + "': " + std::strerror(err));
    }
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    out.flush();
    const bool written = static_cast<bool>(out);
    out.close();
    if (!written || !out) {
      std::filesystem::remove(tmp, ec);
      throw std::runtime_error(failed + (written ? "closing '" : "write to '") + tmp + "' failed");
    }
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw std::runtime_error(failed + "renaming '" + tmp + "' failed: " + ec.message());
  }
}

}  // namespace vortexd::panel::detail
