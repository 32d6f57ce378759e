#pragma once
// Reading an input file whole, with the errors a user can act on: a directory, a missing or
// unreadable file is InputError(path, "", what it is), never an empty text that a parser then
// reports as "unexpected end of input"; a device or pipe is refused rather than read forever, and
// a file larger than the cap is refused before it is read (issue 28.10; docs/scenes.md, "Limits").
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "lapknot/common/error.hpp"

namespace lapknot {

// The largest input file read whole: scenes, trajectories, curricula, thread frames and results
// are far smaller (a 600 s RESULT.json of a 94-node thread at 50 frames per second is ~40 MB).
// Recordings are larger and pass their own cap (hw/recording.hpp).
inline constexpr std::uintmax_t kMaxInputFileBytes = std::uintmax_t{64} << 20;  // 64 MiB

// The bytes of an input file. `what` names it in the message ("file", "trajectory file", ...).
inline std::string read_input_file(const std::string& path, const std::string& what = "file",
                                   std::uintmax_t max_bytes = kMaxInputFileBytes) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) {
    throw InputError(path, "", "is a directory, not a " + what);
  }
  // A device or a pipe (/dev/zero, /dev/stdin) would be read until memory runs out, or forever
  // (issue 28.9, 28.10): only regular files are input files.
  if (std::filesystem::exists(path, error) && !std::filesystem::is_regular_file(path, error)) {
    throw InputError(path, "", "is not a regular file (a device, pipe or socket), not a " + what);
  }
  const std::uintmax_t size = std::filesystem::file_size(path, error);
  if (!error && size > max_bytes) {
    throw InputError(path, "", "is " + std::to_string(size) + " bytes; a " + what + " may have at most " +
                                   std::to_string(max_bytes) + " bytes (" + std::to_string(max_bytes >> 20) + " MiB)");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "", "cannot open the " + what);
  std::stringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError(path, "", "cannot read the " + what);
  return text.str();
}

}  // namespace lapknot
