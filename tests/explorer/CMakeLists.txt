# The closed-loop tests drive the explorer inside the simulator.
foreach(t test_explorer_e2e test_continuous_e2e)
  if(TARGET ${t} AND TARGET travexplorer_sim)
    target_link_libraries(${t} PRIVATE travexplorer::sim)
  endif()
endforeach()
