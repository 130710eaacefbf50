# Per-benchmark extra links: bench_render needs the simulator library.
if(TARGET bench_render AND TARGET travexplorer_sim)
  target_link_libraries(bench_render PRIVATE travexplorer::sim)
endif()
