include(Catch)
file(GLOB GRAINLAB_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(grainlab_tests ${GRAINLAB_TEST_SOURCES})
target_link_libraries(grainlab_tests PRIVATE grainlab_protocols Catch2::Catch2WithMain)
target_compile_definitions(grainlab_tests PRIVATE GRAINLAB_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  GRAINLAB_BINARY="$<TARGET_FILE:grainlab>")
add_dependencies(grainlab_tests grainlab)
catch_discover_tests(grainlab_tests)
