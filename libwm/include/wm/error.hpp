// wm/error.hpp — typed errors of libwm (docs/design.md §13).
//
// Library code never exits and never prints: it throws one of these. Only a tool's main()
// turns them into the exit codes of docs/cli.md (InputError → 3, OutputError → 4, UsageError → 2,
// anything else → 5). what() is the one-line message the tool prints after "wm-TOOL: error: ",
// always of the form "FILE:PLACE: what is wrong" (PLACE may be empty).
#pragma once

#include <stdexcept>
#include <string>

namespace wm {

class Error : public std::runtime_error {
public:
  Error(std::string file, std::string place, const std::string& message);
  const std::string& file() const noexcept { return file_; }
  const std::string& place() const noexcept { return place_; }
  const std::string& message() const noexcept { return message_; }

private:
  std::string file_, place_, message_;
};

// Bad input: unreadable, malformed, non-manifold, not semi-regular where required. Exit code 3.
class InputError : public Error {
public:
  using Error::Error;
};

// The output cannot be written. Exit code 4.
class OutputError : public Error {
public:
  using Error::Error;
};

// An option or a combination of options is invalid. Exit code 2.
class UsageError : public Error {
public:
  explicit UsageError(const std::string& message) : Error("", "", message) {}
};

// Helpers for the place part of a message.
std::string at_line(std::size_t line);    // "line 12"
std::string at_byte(std::size_t offset);  // "byte 4096"

}  // namespace wm
