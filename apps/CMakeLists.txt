# Each app folder with a CMakeLists.txt is built; the ones that need the
# simulator library return early without it.
if(NOT TARGET travexplorer_sim)
  message(STATUS "travexplorer apps: demo, sim, simdata, soak and go2-simbridge skipped "
                 "(they need travexplorer::sim, TRAVEXPLORER_BUILD_SIM is OFF)")
endif()
file(GLOB app_dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${app_dirs})
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
