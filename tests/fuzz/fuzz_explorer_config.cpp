// libFuzzer target: the explorer's YAML config (parse_explorer_config). An
// accepted config must validate and survive a to_yaml round trip unchanged.
#include <string>

#include "travexplorer/explorer/explorer.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace travexplorer;
  fuzz::expect_clean([&] {
    const std::string text(reinterpret_cast<const char*>(data), size);
    const ExplorerConfig config = parse_explorer_config(text, "fuzz.yaml");
    TRAVEXPLORER_FUZZ_CHECK(!config.validate());
    const std::string yaml = to_yaml(config);
    const ExplorerConfig again = parse_explorer_config(yaml, "roundtrip.yaml");
    TRAVEXPLORER_FUZZ_CHECK(to_yaml(again) == yaml);
  });
  return 0;
}
