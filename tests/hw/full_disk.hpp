#pragma once
// A disk that fills up under an open file: every later write to `path`'s open descriptor in this
// process fails with ENOSPC, as on a full filesystem. The descriptor is found in /proc/self/fd and
// /dev/full is put in its place (dup2), so the writer's FILE* stays valid and really fails.
#include <fcntl.h>
#include <unistd.h>

#include <filesystem>
#include <string>

namespace lapknot::test {

// Returns false if `path` is not open in this process (or /dev/full cannot be opened).
inline bool fill_disk_under(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path target = fs::canonical(path);
  int fd = -1;
  for (const auto& entry : fs::directory_iterator("/proc/self/fd")) {
    std::error_code error;
    const fs::path link = fs::read_symlink(entry.path(), error);
    if (!error && link == target) fd = std::stoi(entry.path().filename().string());
  }
  if (fd < 0) return false;
  const int full = ::open("/dev/full", O_WRONLY);
  if (full < 0) return false;
  const bool done = ::dup2(full, fd) == fd;
  ::close(full);
  return done;
}

}  // namespace lapknot::test
