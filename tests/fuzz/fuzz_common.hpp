#pragma once
/// Shared pieces of the libFuzzer targets: a per-process scratch directory
/// for parsers that read files, and the one rule every target checks: a
/// parser of outside data may only reject input with InputError or
/// ConfigError (any other exception, a crash, a sanitizer report or a leak is
/// a finding).

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "travexplorer/core/error.hpp"

namespace travexplorer::fuzz {

/// Scratch directory of this fuzzing process (under $TMPDIR, one per pid).
inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::filesystem::path d =
        std::filesystem::path(tmp && *tmp ? tmp : "/tmp") / ("travexplorer-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

/// Writes `bytes` to scratch_dir()/name and returns the path.
inline std::string write_scratch(const std::string& name, std::string_view bytes) {
  const std::filesystem::path p = scratch_dir() / name;
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
  out.close();
  if (!out) __builtin_trap();  // the harness itself failed (disk full?)
  return p.string();
}

/// Fails the run (libFuzzer reports a crash with this input) when `cond` is false.
#define TRAVEXPLORER_FUZZ_CHECK(cond)                                                           \
  do {                                                                                          \
    if (!(cond)) {                                                                              \
      std::fprintf(stderr, "fuzz invariant violated: %s (%s:%d)\n", #cond, __FILE__, __LINE__); \
      __builtin_trap();                                                                         \
    }                                                                                           \
  } while (0)

/// Runs `f`; InputError/ConfigError (a clean rejection with a message) are
/// fine, everything else escapes to libFuzzer as a finding. The message of a
/// rejection must not be empty.
template <typename F>
void expect_clean(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    TRAVEXPLORER_FUZZ_CHECK(e.what()[0] != '\0');
  } catch (const ConfigError& e) {
    TRAVEXPLORER_FUZZ_CHECK(e.what()[0] != '\0');
  }
}

}  // namespace travexplorer::fuzz
