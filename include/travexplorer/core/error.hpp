#pragma once
/// Errors in two tiers: TRAVEXPLORER_ASSERT for broken preconditions (a
/// programmer's mistake, aborts with the condition's text), and exceptions for
/// outcomes a user can cause (bad config, bad file), caught by the apps and
/// turned into one message and a non-zero exit.

#include <cstdio>
#include <cstdlib>
#include <optional>
#include <stdexcept>
#include <string>

namespace travexplorer {

/// A readable reason why a Config is invalid: the field and what was expected.
struct ConfigIssue {
  std::string field;    ///< e.g. "VoxelMap.resolution_m"
  std::string message;  ///< e.g. "must be > 0 (got -0.05)"
  [[nodiscard]] std::string what() const { return field + ": " + message; }
};

/// Result of Config::validate(): empty when the config is valid.
using Validation = std::optional<ConfigIssue>;

/// Thrown by constructors given an invalid Config.
class ConfigError : public std::invalid_argument {
 public:
  explicit ConfigError(const ConfigIssue& issue) : std::invalid_argument(issue.what()), field_(issue.field) {}
  [[nodiscard]] const std::string& field() const { return field_; }

 private:
  std::string field_;
};

/// Bad outside input (a file, a message, a pose): names where and what.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
  /// "file:line: field: message" with the parts that are known.
  InputError(const std::string& file, int line, const std::string& field, const std::string& message)
      : std::runtime_error(compose(file, line, field, message)) {}

 private:
  static std::string compose(const std::string& file, int line, const std::string& field, const std::string& message) {
    std::string out;
    out.reserve(file.size() + field.size() + message.size() + 16);
    out.append(file);
    if (line > 0) out.append(":").append(std::to_string(line));
    if (!field.empty()) {
      if (!out.empty()) out.append(": ");
      out.append(field);
    }
    if (!out.empty()) out.append(": ");
    out.append(message);
    return out;
  }
};

/// Throws ConfigError when `config.validate()` reports an issue.
template <typename Config>
void ensure_valid(const Config& config) {
  if (Validation issue = config.validate()) throw ConfigError(*issue);
}

namespace internal {
[[noreturn]] inline void assert_fail(const char* cond, const char* file, int line, const char* msg) {
  std::fprintf(stderr, "travexplorer: assertion `%s` failed at %s:%d: %s\n", cond, file, line, msg);
  std::abort();
}
}  // namespace internal

}  // namespace travexplorer

/// Precondition check that stays on in release builds; names the condition.
#define TRAVEXPLORER_ASSERT(cond, msg)                                                  \
  do {                                                                                  \
    if (!(cond)) ::travexplorer::internal::assert_fail(#cond, __FILE__, __LINE__, msg); \
  } while (0)
