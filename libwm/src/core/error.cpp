#include "wm/error.hpp"

namespace wm {

static std::string compose(const std::string& file, const std::string& place, const std::string& message) {
  std::string s = file.empty() ? std::string() : file + ":";
  if (!place.empty()) s += place + ":";
  if (!s.empty()) s += " ";
  return s + message;
}

Error::Error(std::string file, std::string place, const std::string& message)
    : std::runtime_error(compose(file, place, message)),
      file_(std::move(file)),
      place_(std::move(place)),
      message_(message) {}

std::string at_line(std::size_t line) { return "line " + std::to_string(line); }
std::string at_byte(std::size_t offset) { return "byte " + std::to_string(offset); }

}  // namespace wm
