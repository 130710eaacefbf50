#pragma once
/// Small helpers of travexplorer-sim: atomic file writes, hashing, locating the
/// bundled data directory, percentiles and number formatting.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace travexplorer::simapp {

/// Exit codes of travexplorer-sim.
inline constexpr int kExitOk = 0;
inline constexpr int kExitRuntime = 1;   ///< a runtime failure (an episode threw, a worker failed)
inline constexpr int kExitBadInput = 2;  ///< bad input: file, field, option, output directory

/// Writes `bytes` to `path` atomically (temporary file in the same directory,
/// then rename). Throws InputError naming the file on failure.
void write_file_atomic(const std::filesystem::path& path, const std::string& bytes);
/// Whole file as bytes. Throws InputError naming the file when it cannot be read.
[[nodiscard]] std::string read_file(const std::filesystem::path& path);
/// 64-bit FNV-1a of bytes.
[[nodiscard]] uint64_t fnv1a64(std::string_view bytes);
/// splitmix64 finaliser of a ^ b-mix: an order-sensitive combination of two keys.
[[nodiscard]] uint64_t mix_seed(uint64_t a, uint64_t b);
/// 16 lower-case hex digits.
[[nodiscard]] std::string hex64(uint64_t value);

/// The directory holding the bundled data (benchmark/, configs/). Looked up in
/// this order, the first that contains benchmark/default/episodes.json.gz wins:
/// $TRAVEXPLORER_DATA_DIR; <exe dir>/../../data (build tree <src>/<build>/bin);
/// <exe dir>/../share/travexplorer/data (installed); ./data; the source tree
/// the binary was built from. Empty path when none has it.
[[nodiscard]] std::filesystem::path find_data_dir();
/// Every directory find_data_dir() tries, in order (for the error message).
[[nodiscard]] std::vector<std::filesystem::path> data_dir_candidates();

/// Nearest-rank percentile (q in [0, 1]) of `values` (sorted in place); 0 when empty.
[[nodiscard]] double percentile(std::vector<double>& values, double q);
/// `value` rounded to `digits` decimals (stable text in the result files).
[[nodiscard]] double round_to(double value, int digits);
/// "1h02m", "3m04s", "12s".
[[nodiscard]] std::string format_duration(double seconds);

}  // namespace travexplorer::simapp
