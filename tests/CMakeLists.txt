# One executable per test folder; the folder name is the CTest label
# (unit, physics, regression, slow). Tests register individually through
# gtest_discover_tests so that `ctest -L physics` selects them.
foreach(label unit physics regression slow)
  file(GLOB_RECURSE _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${label}/*.cpp)
  if(_srcs)
    add_executable(test_${label} ${_srcs})
    target_link_libraries(test_${label} PRIVATE shearlab_lib GTest::gtest_main shearlab_warnings)
    target_compile_definitions(test_${label} PRIVATE SHEARLAB_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
      SHEARLAB_BINARY="$<TARGET_FILE:shearlab>")
    # CLI tests run the shearlab binary: build it with the tests
    add_dependencies(test_${label} shearlab)
    gtest_discover_tests(test_${label} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
  endif()
endforeach()

# The floors of the source tree (docs/architecture.md): no include upward.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME Layout.NoUpwardIncludes
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check_layout.py ${PROJECT_SOURCE_DIR})
  set_tests_properties(Layout.NoUpwardIncludes PROPERTIES LABELS unit)
endif()

# The only writer of the golden reference (scripts/regen_golden.sh runs it);
# not a test.
add_executable(regen_golden ${CMAKE_CURRENT_SOURCE_DIR}/tools/regen_golden.cpp)
target_link_libraries(regen_golden PRIVATE shearlab_lib shearlab_warnings)
