# One executable per apps/*.cc (vikd_simulate, vikd_run, vikd_evaluate, ...).
file(GLOB app_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
foreach(src IN LISTS app_sources)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE ${VIKD_WARNINGS})
  target_link_libraries(${name} PRIVATE vikd gflags)
  target_compile_definitions(${name} PRIVATE VIKD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             VIKD_PYTHON="${VIKD_PYTHON}")
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endforeach()
