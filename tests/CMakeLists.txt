# One executable per test folder; the folder name is the CTest label
# (unit, physics, regression, slow). Tests register individually through
# gtest_discover_tests so that `ctest -L physics` selects them. The Slurm
# test (tests/cluster/) is a script, labelled cluster.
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
  # The figure scripts (scripts/plot_shear.py, plot_calibration.py) need numpy and
  # matplotlib (scripts/deps.sh: Debian's python3-numpy, python3-matplotlib); the
  # interpreter found first (a pyenv shim, say) may lack them: then Debian's.
  set(SHEARLAB_PLOT_PYTHON ${Python3_EXECUTABLE})
  execute_process(COMMAND ${SHEARLAB_PLOT_PYTHON} -c "import matplotlib, numpy"
    RESULT_VARIABLE shearlab_plot_python_rc OUTPUT_QUIET ERROR_QUIET)
  if(NOT shearlab_plot_python_rc EQUAL 0 AND EXISTS /usr/bin/python3)
    execute_process(COMMAND /usr/bin/python3 -c "import matplotlib, numpy"
      RESULT_VARIABLE shearlab_plot_python_rc OUTPUT_QUIET ERROR_QUIET)
    if(shearlab_plot_python_rc EQUAL 0)
      set(SHEARLAB_PLOT_PYTHON /usr/bin/python3)
    endif()
  endif()
  if(NOT shearlab_plot_python_rc EQUAL 0)
    message(WARNING "no Python 3 with matplotlib and numpy (scripts/deps.sh installs them): Scripts.Plots will fail")
  endif()
  add_test(NAME Scripts.Plots COMMAND ${SHEARLAB_PLOT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_plots.py)
  # the tiny shear runs of ShearRunFigures (shearlab shear --vtk-every --plot)
  set_tests_properties(Scripts.Plots PROPERTIES LABELS unit TIMEOUT 180
    ENVIRONMENT "SHEARLAB_BINARY=$<TARGET_FILE:shearlab>")
  # Studies and calibrations on a real single-node Slurm cluster: the harness
  # installs slurm-wlm and munge (scripts/deps_cluster.sh), starts munged,
  # slurmctld and slurmd in a temporary folder and stops them afterwards, also
  # on failure; it bounds the test to 200 s itself (under TIMEOUT, which would
  # kill it without its clean-up), and exits 77 (skipped) where Slurm cannot
  # start: not root, no packages.
  add_test(NAME Cluster.Slurm
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cluster/slurm_harness.sh ${Python3_EXECUTABLE}
            ${CMAKE_CURRENT_SOURCE_DIR}/cluster/test_slurm.py $<TARGET_FILE:shearlab>)
  set_tests_properties(Cluster.Slurm PROPERTIES LABELS cluster SKIP_RETURN_CODE 77 TIMEOUT 300
    ENVIRONMENT SHEARLAB_CLUSTER_TIMEOUT=200)
endif()

# The only writer of the golden references, data/golden/*.json (scripts/regen_golden.sh runs it);
# not a test.
add_executable(regen_golden ${CMAKE_CURRENT_SOURCE_DIR}/tools/regen_golden.cpp)
target_link_libraries(regen_golden PRIVATE shearlab_lib shearlab_warnings)
