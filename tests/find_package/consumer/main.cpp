// A tiny robot-software stand-in that links the installed library.
#include <cstdio>

#include <travexplorer/travexplorer.hpp>

int main() {
  travexplorer::BlockGrid<float> grid(0.0f);
  grid.at({1, 2, 3}) = 1.5f;
  if (grid.get({1, 2, 3}) != 1.5f) return 1;
  std::printf("consumer ok (travexplorer %s)\n", travexplorer::version());
  return 0;
}
